"""Where a whole command's fixed cost goes (issue 23, item 3): ``python -m
bench.profile_commands [sweep] [run]`` runs each command in a fresh process with a timer around
its stages (plain perf_counter wrappers, no profiler: cProfile inflates matplotlib's many small
calls 1.5-2x) and prints milliseconds per stage:

* ``sweep``: ``isofmu sweep scenarios/fig22_14_frequency_ratio.toml --engine batch``;
* ``run``: the default ``isofmu run`` (scenarios/elcentro_isolated_vs_fixed.toml).

Stages: the interpreter's start (the process's wall clock minus the time inside it), importing
isofmu.cli, loading the scenario (reading the record inside it), the FMU's staleness check
(GUID of its sources), the runs, writing (CSVs; the response spectra of the floor-spectrum
CSVs, whose first call imports scipy.signal), drawing (matplotlib's import, each savefig by
format), summary.json and report.html. Stages nest (indented); the rest is "other". Nothing
in the product is changed: the wrappers are set in this process only. The machine is shared:
the numbers are noisy, compare them within one run."""

import argparse
import functools
import os
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
COMMANDS = {"sweep": ["sweep", "scenarios/fig22_14_frequency_ratio.toml", "--engine", "batch"],
            "run": ["run"]}
T0 = time.perf_counter()
TIMES = defaultdict(float)
CALLS = defaultdict(int)
FIRST = {}


def _wrap(owner, attr, label, first=None):
    """Time every call of owner.attr under label (and the first call under ``first``)."""
    fn = getattr(owner, attr)

    @functools.wraps(fn)
    def timed(*args, **kw):
        t0 = time.perf_counter()
        try:
            return fn(*args, **kw)
        finally:
            dt = time.perf_counter() - t0
            TIMES[label] += dt
            CALLS[label] += 1
            if first and first not in FIRST:
                FIRST[first] = dt
    setattr(owner, attr, timed)


def _savefig(fn):
    @functools.wraps(fn)
    def timed(self, fname, *args, format=None, **kw):
        t0 = time.perf_counter()
        try:
            return fn(self, fname, *args, format=format, **kw)
        finally:
            label = f"  savefig {format or Path(str(fname)).suffix.lstrip('.')}"
            TIMES[label] += time.perf_counter() - t0
            CALLS[label] += 1
    return timed


#: (label, nesting, what it is) in print order
STAGES = [("import isofmu.cli", 0), ("scenario load (+ record)", 0),
          ("  record reading", 1), ("FMU staleness check", 0), ("runs (compute)", 0),
          ("writing (CSVs, spectra CSVs)", 0), ("  response spectra", 1),
          ("figures (draw)", 0), ("  matplotlib import (_plt)", 1), ("  savefig svg", 1),
          ("  savefig png", 1), ("summary.json", 0), ("report.html", 0)]
#: printed apart: it overlaps the stages (matplotlib's import is inside drawing)
IMPORTS = "imports (outermost, anywhere)"


def _time_imports():
    """Count the time of outermost import statements (nested ones are inside them), and
    which stage was open: a stage's own imports are part of it."""
    import builtins
    original, depth = builtins.__import__, [0]

    def timed(name, globals=None, locals=None, fromlist=(), level=0):
        if depth[0] or (name in sys.modules and not fromlist):
            return original(name, globals, locals, fromlist, level)
        depth[0] += 1
        t0 = time.perf_counter()
        try:
            return original(name, globals, locals, fromlist, level)
        finally:
            depth[0] -= 1
            TIMES["imports (outermost, anywhere)"] += time.perf_counter() - t0
    builtins.__import__ = timed


def child(name, out):
    _time_imports()
    t = time.perf_counter()
    import isofmu.cli as cli
    TIMES["import isofmu.cli"] = time.perf_counter() - t
    from isofmu.analysis import spectra
    from isofmu.inputs import ground_motion
    from isofmu.results import figures, report
    from isofmu.studies import driver, protocol, sweep
    _wrap(cli, "_load_or_error", "scenario load (+ record)")
    _wrap(ground_motion, "read_record", "  record reading")
    _wrap(cli, "_fmu", "FMU staleness check")
    for cls in (protocol.CaseStudy, sweep.Sweep):
        _wrap(cls, "compute", "runs (compute)")
        _wrap(cls, "write", "writing (CSVs, spectra CSVs)")
        _wrap(cls, "draw", "figures (draw)")
    _wrap(spectra, "response_spectra", "  response spectra", first="first response_spectra")
    _wrap(report, "write", "report.html")
    original = driver.write_text

    def write_text(path, text):
        t0 = time.perf_counter()
        try:
            return original(path, text)
        finally:
            if Path(path).name == "summary.json":
                TIMES["summary.json"] += time.perf_counter() - t0
    driver.write_text = write_text
    first_plt = figures._plt

    def plt_and_savefig():
        plt = first_plt()
        from matplotlib.figure import Figure
        if not getattr(Figure.savefig, "_bench", False):
            Figure.savefig = _savefig(Figure.savefig)
            Figure.savefig._bench = True
        return plt
    figures._plt = plt_and_savefig
    _wrap(figures, "_plt", "  matplotlib import (_plt)", first="first _plt")
    code = 0
    t = time.perf_counter()
    try:
        code = cli.main([*COMMANDS[name], "--out", out]) or 0
    except SystemExit as err:
        code = err.code
    TIMES["cli.main"] = time.perf_counter() - t
    TIMES["inside"] = time.perf_counter() - T0
    print("\n--- stages ---")
    for key in list(TIMES) + [k for k in FIRST]:
        value = TIMES[key] if key in TIMES else FIRST[key]
        print(f"{key}\t{value * 1e3:.1f}\t{CALLS.get(key, 1)}")
    sys.stdout.flush()
    os._exit(code or 0)  # as the CLI does after an FMU load (isofmu.engine.process)


def measure(name):
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        run = subprocess.run([sys.executable, "-m", "bench.profile_commands", "--child", name,
                              str(Path(tmp) / "out")], cwd=ROOT, capture_output=True, text=True)
        wall = time.perf_counter() - t0
    if run.returncode != 0 or "--- stages ---" not in run.stdout:
        sys.exit(f"profile_commands: {name} failed: {run.stderr.strip()[-1500:]}")
    rows = {}
    for line in run.stdout.split("--- stages ---", 1)[1].strip().splitlines():
        key, ms, calls = line.split("\t")
        rows[key] = (float(ms), int(calls))
    return wall * 1e3, rows


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("commands", nargs="*", default=list(COMMANDS),
                        help=f"of {', '.join(COMMANDS)} (default: both)")
    parser.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        return child(*args.child)
    unknown = [c for c in args.commands if c not in COMMANDS]
    if unknown:
        parser.error(f"unknown command {unknown[0]!r}: choose from {', '.join(COMMANDS)}")
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (shared: noisy)")
    for name in args.commands:
        wall, rows = measure(name)
        inside = rows["inside"][0]
        print(f"\nisofmu {' '.join(COMMANDS[name])}: {wall:.0f} ms wall")
        print(f"  {'interpreter start + site (wall - inside)':44s} {wall - inside:8.1f} ms")
        top = 0.0
        for key, _ in STAGES:
            if key in rows:
                ms, calls = rows[key]
                top += ms if not key.startswith(" ") else 0.0
                print(f"  {key:44s} {ms:8.1f} ms" + (f"  ({calls} calls)" if calls > 1 else ""))
        for key in ("first response_spectra", "first _plt"):
            if key in rows:
                print(f"  {'  of which the ' + key + ' call':44s} {rows[key][0]:8.1f} ms")
        print(f"  {'other (study imports, staging, table)':44s} {inside - top:8.1f} ms")
        print(f"  {'all imports (overlap the stages)':44s} {rows[IMPORTS][0]:8.1f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

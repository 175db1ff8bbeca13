"""Whole commands against OpenSeesPy on the same work (issue 23): ``python -m
bench.bench_commands`` times, wall clock, side by side in one run, each command as a fresh
process (interpreter start, imports, reading the record, the runs, writing, figures):

* (a) ``isofmu sweep scenarios/fig22_14_frequency_ratio.toml --engine batch`` (its CSV,
  summary and figure) against bench/opensees_sweep.py (the same 200 runs in a plain OpenSeesPy
  script, a CSV of the peaks, no figure): target isofmu / OpenSeesPy <= 0.5;
* (b) the default ``isofmu run`` (README's main job: scenarios/elcentro_isolated_vs_fixed.toml,
  two cases, their CSVs, the figures, summary and report.html) against bench/opensees_main.py
  (the same two cases, their CSVs and one matplotlib figure): target <= 1.5; ``isofmu run
  --engine batch`` beside it for information.

Each output goes to a temporary folder (``--out``); the FMUs and the engine are built before
timing. The peer scripts are written from the Handbook's data alone; that they compute the same
physics is checked here: their peaks against the C engine's with the Newmark integrator at the
same step (the same discretisation, so ~1e-6 and below; the isofmu commands run the exact
integrator, whose peaks differ from Newmark's by its period error, ~2e-3: printed too).
Times are the best of ``--repeat`` (default 1); the machine is shared, so they are noisy."""

import argparse
import csv
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
BENCH = ROOT / "bench"
SWEEP = ROOT / "scenarios" / "fig22_14_frequency_ratio.toml"
TARGETS = {"sweep": 0.5, "run": 1.5}


def isofmu_command():
    """The console script next to this interpreter (what users type), else ``-m isofmu``."""
    script = Path(sys.executable).parent / "isofmu"
    return [str(script)] if script.exists() else [sys.executable, "-m", "isofmu"]


def opensees_env():
    """This environment with OpenSeesPy's libraries on LD_LIBRARY_PATH (so the peer scripts
    do not re-execute themselves)."""
    from isofmu.interop.opensees import library_dir
    lib = library_dir()
    if lib is None:
        sys.exit("bench_commands: OpenSeesPy is not installed (pip install -e '.[test]')")
    return dict(os.environ, LD_LIBRARY_PATH=f"{lib}:{os.environ.get('LD_LIBRARY_PATH', '')}")


def wall(cmd, out, repeat, env=None):
    """Best wall-clock seconds of ``cmd + ['--out', out]`` over ``repeat`` fresh processes
    (the folder emptied before each); exits on a failure."""
    best = float("inf")
    for _ in range(repeat):
        shutil.rmtree(out, ignore_errors=True)
        t0 = time.perf_counter()
        run = subprocess.run([*cmd, "--out", str(out)], cwd=ROOT, env=env,
                             capture_output=True, text=True)
        best = min(best, time.perf_counter() - t0)
        if run.returncode != 0:
            sys.exit(f"bench_commands: {' '.join(map(str, cmd))} failed ({run.returncode}): "
                     f"{run.stderr.strip()[-1500:]}")
    return best


def read_table(path):
    """(header, rows as floats) of a CSV, the non-numeric columns dropped."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    keep = [i for i, v in enumerate(rows[1]) if _number(v)]
    return [rows[0][i] for i in keep], np.array([[float(r[i]) for i in keep] for r in rows[1:]])


def _number(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


def newmark_sweep():
    """The C engine's Fig. 22.14 peaks with Newmark 1/2, 1/4 at the record's step:
    (ratios, peaks (points, equipment/structure/base acceleration))."""
    from isofmu.engine import batch
    from isofmu.fmu.structure_interface import NEWMARK
    from isofmu.inputs import motion
    from isofmu.inputs.scenario import load
    from isofmu.studies.sweep import axes_of, points_of
    scenario = load(SWEEP, warn=None)
    points = points_of(scenario, axes_of(scenario)[0])
    n = int(round(scenario.stop_time / scenario.step))
    inputs = motion.step_inputs(scenario.motion, np.arange(n) * scenario.step,
                                scenario.input_hold)
    peaks = batch.simulate([dict(p.params, integrator=NEWMARK) for p in points], inputs,
                           scenario.step, scenario.outputs, peaks_only=True)
    return np.array([p.values[0] for p in points]), peaks


def newmark_main():
    """The C engine's histories of the default scenario's cases with Newmark 1/2, 1/4:
    {case name: (outputs, array (steps + 1, outputs))}."""
    from isofmu.engine.batch import BatchRunner
    from isofmu.fmu.structure_interface import NEWMARK
    from isofmu.inputs import motion
    from isofmu.inputs.scenario import DEFAULT_SCENARIO, load
    scenario = load(DEFAULT_SCENARIO, warn=None)
    n = int(round(scenario.stop_time / scenario.step))
    inputs = motion.step_inputs(scenario.motion, np.arange(n) * scenario.step,
                                scenario.input_hold)
    return {c.name: (scenario.outputs,
                     BatchRunner().run(inputs, scenario.step, scenario.outputs,
                                       dict(c.params, integrator=NEWMARK)))
            for c in scenario.cases}


def _rel(a, b):
    return float(np.max(np.abs(np.asarray(a) / np.asarray(b) - 1.0)))


def verdict(ratio, target):
    return f"{ratio:5.2f}x (target <= {target:g}x: {'met' if ratio <= target else 'NOT met'})"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1)
    args = parser.parse_args(argv)
    from isofmu.engine.batch import why_not
    from isofmu.packaging.build import ensure_built
    from isofmu.packaging.fmus import NATIVE, STRUCTURE
    if why_not() is not None:
        sys.exit(f"bench_commands: {why_not()}")
    ensure_built(STRUCTURE)
    ensure_built(NATIVE)
    env = opensees_env()
    isofmu = isofmu_command()
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t = {"sweep": wall([*isofmu, "sweep", str(SWEEP), "--engine", "batch"],
                           tmp / "sweep", args.repeat),
             "os_sweep": wall([sys.executable, str(BENCH / "opensees_sweep.py")],
                              tmp / "os_sweep", args.repeat, env),
             "run": wall([*isofmu, "run"], tmp / "run", args.repeat),
             "run_batch": wall([*isofmu, "run", "--engine", "batch"], tmp / "run_batch",
                               args.repeat),
             "os_main": wall([sys.executable, str(BENCH / "opensees_main.py")],
                             tmp / "os_main", args.repeat, env)}
        ours = read_table(tmp / "sweep" / "sweep.csv")[1]
        peer = read_table(tmp / "os_sweep" / "sweep.csv")[1]
        main_ours = {name: read_table(tmp / "run" / f"{name.replace(' ', '_')}.csv")
                     for name in ("isolated", "fixed base")}
        main_peer = {name: read_table(tmp / "os_main" / f"{name.replace(' ', '_')}.csv")
                     for name in ("isolated", "fixed base")}
        figures = len(list((tmp / "run").glob("*.svg")))  # the lean default: SVG only
        files = len(list((tmp / "run").iterdir()))

    print(f"wall clock of whole commands, fresh processes, best of {args.repeat}; load average "
          f"{load:.1f} on {os.cpu_count()} CPUs (shared with other work: the times are noisy)\n")
    print("(a) the Fig. 22.14 sweep, 200 runs of El Centro (2688 steps)")
    print(f"    isofmu sweep {SWEEP.relative_to(ROOT)} --engine batch "
          f"(CSV, summary, figure): {t['sweep']:7.3f} s")
    print(f"    bench/opensees_sweep.py (plain OpenSeesPy, CSV, no figure):      "
          f"{t['os_sweep']:7.3f} s")
    print(f"    isofmu / OpenSeesPy: {verdict(t['sweep'] / t['os_sweep'], TARGETS['sweep'])}")
    ratios, newmark = newmark_sweep()
    k = int(np.argmax(newmark[:, 0]))
    print(f"    same physics: the tuned point w_e/w_s = {ratios[k]:.4f}, peak equipment "
          f"acceleration OpenSeesPy {peer[k, 1]:.6f}, engine (Newmark) {newmark[k, 0]:.6f} "
          f"m/s2: rel. {_rel(peer[k, 1], newmark[k, 0]):.1e}; all 200 x 3 peaks: max rel. "
          f"{_rel(peer[:, 1:], newmark):.1e} (target ~1e-4)")
    print(f"    isofmu sweep (exact integrator) at that point {ours[k, 2]:.6f} m/s2: rel. "
          f"{_rel(ours[k, 2], peer[k, 1]):.1e} from OpenSeesPy (Newmark's period error)\n")

    print("(b) the main job, El Centro isolated vs fixed base")
    print(f"    isofmu run (default: the pythonfmu FMU; {files} files: 2 case CSVs, spectra "
          f"CSVs, {figures} figures (SVG), summary, report): {t['run']:7.3f} s")
    print(f"    bench/opensees_main.py (plain OpenSeesPy, 2 CSVs, 1 figure):   "
          f"{t['os_main']:7.3f} s")
    print(f"    isofmu run / OpenSeesPy: {verdict(t['run'] / t['os_main'], TARGETS['run'])}")
    print(f"    (isofmu run --engine batch: {t['run_batch']:.3f} s, "
          f"{t['run_batch'] / t['os_main']:.2f}x)")
    engine = newmark_main()
    worst = []
    for name, (head, peer_rows) in main_peer.items():
        names, hist = engine[name]
        cols = [head.index(next(h for h in head if h.startswith(o + " "))) for o in names]
        got = np.max(np.abs(peer_rows[:, cols]), axis=0)
        want = np.max(np.abs(hist), axis=0)
        worst += [abs(g / w - 1.0) for g, w in zip(got, want) if w > 0]
        if name == "isolated":
            i = names.index("structure.acceleration")
            mine = np.max(np.abs(main_ours[name][1][:, cols[i]]))
            print(f"    same physics: isolated peak structure acceleration OpenSeesPy "
                  f"{got[i]:.6f}, engine (Newmark) {want[i]:.6f} m/s2: rel. "
                  f"{abs(got[i] / want[i] - 1):.1e}; isofmu run (exact) {mine:.6f}")
    print(f"    every nonzero peak of both cases' {len(names)} outputs, OpenSeesPy vs engine "
          f"(Newmark): max rel. {max(worst):.1e} (target ~1e-4)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

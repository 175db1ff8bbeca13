"""Command line: ``isofmu <command>`` (run, sweep, design, modal, system, export-crosscheck)."""

import argparse
import sys
from pathlib import Path

EXIT_BAD_INPUT = 2


def _error(message):
    print(f"isofmu: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _fmu(args, model_name="IsolatedStructureEquipment"):
    """(path, None) of the FMU to run: --fmu, checked, or dist/'s, built if missing or stale;
    (None, exit code) after a one-line error."""
    import subprocess
    import zipfile
    from .build import DEFAULT_FMU, ensure_built
    from .run import fmu_info
    if not args.fmu:
        try:
            return ensure_built(DEFAULT_FMU), None
        except subprocess.CalledProcessError:
            print("isofmu: building the FMU failed (see the messages above)", file=sys.stderr)
            return None, 3
    fmu = Path(args.fmu)
    if not fmu.is_file():
        return None, _error(f"--fmu {fmu}: no such file")
    try:
        name = fmu_info(fmu)["model_name"]
    except (zipfile.BadZipFile, KeyError, OSError, SyntaxError):  # ParseError is a SyntaxError
        return None, _error(f"--fmu {fmu}: not an FMU (no readable modelDescription.xml)")
    if name != model_name:
        return None, _error(f"--fmu {fmu}: is the FMU of {name!r}, not {model_name!r}")
    return fmu, None


def _out_and_fmu(args, scenario):
    """(out, fmu, None), or (None, None, exit code) after a one-line error."""
    out = Path(args.out) if args.out else Path("results") / scenario.name
    if out.exists() and not out.is_dir():
        return None, None, _error(f"--out {out}: exists and is not a folder")
    fmu, code = _fmu(args)
    return out, fmu, code


def _carry_out(job, out, scheduler=None):
    """(result, None) of job(), or (None, exit code) after a one-line message: 2 for bad input
    or an unwritable --out, 3 when the FMU fails."""
    from .records import RecordError
    from .runner import FmuError
    from .scenario import ScenarioError
    try:
        return job(), None
    except (ScenarioError, RecordError) as err:
        return None, _error(err)
    except FmuError as err:
        print(f"isofmu: the FMU failed: {err}", file=sys.stderr)
        return None, 3
    except OSError as err:
        if scheduler and not isinstance(err, (FileNotFoundError, PermissionError,
                                              NotADirectoryError, FileExistsError)):
            return None, _error(f"--scheduler {scheduler}: {err}")  # e.g. nothing listens
        return None, _error(f"--out {out}: cannot write the results ({err.strerror or err})")


def _modal(args):
    from . import model
    p = model.parameters({"fixed_base": args.fixed_base})
    print(f"{'quantity':32s} {'value':>12s}  unit")
    for name, value, unit in model.modal_table(p):
        print(f"{name:32s} {value:12.4f}  {unit}")
    return 0


def _run(args):
    from .records import RecordError
    from .run import format_summary, run
    from .scenario import DEFAULT_SCENARIO, ScenarioError, load

    path = Path(args.scenario) if args.scenario else DEFAULT_SCENARIO
    try:
        scenario = load(path)
    except (ScenarioError, RecordError) as err:
        return _error(err)
    if scenario.sweep is not None:  # a sweep scenario: run its sweep with the defaults
        args.workers = args.scheduler = None
        args.resume = False
        args.scenario = str(path)
        return _sweep(args)
    out, fmu, code = _out_and_fmu(args, scenario)
    if fmu is None:
        return code
    summary, code = _carry_out(lambda: run(scenario, fmu, out, quiet=args.quiet), out)
    if summary is None:
        return code
    print(format_summary(summary))
    print(f"results in {out}/: {', '.join(summary['files'])}")
    failed = [e for e in summary["expectations"] if not e["passed"]]
    if args.check and failed:
        print(f"isofmu: {len(failed)} expectation(s) failed", file=sys.stderr)
        return 1
    return 0


def _load_or_error(path):
    from .records import RecordError
    from .scenario import ScenarioError, load
    try:
        return load(path), None
    except (ScenarioError, RecordError) as err:
        return None, _error(err)


def _sweep(args):
    from .sweep import format_summary, run_sweep

    scenario, code = _load_or_error(Path(args.scenario))
    if scenario is None:
        return code
    if scenario.sweep is None:
        return _error(f"{args.scenario}: has no [sweep] table (use 'isofmu run' for a single "
                      "run)")
    if args.workers is not None and args.workers < 1:
        return _error(f"--workers {args.workers}: must be at least 1")
    out, fmu, code = _out_and_fmu(args, scenario)
    if fmu is None:
        return code
    summary, code = _carry_out(
        lambda: run_sweep(scenario, fmu, out, workers=args.workers, scheduler=args.scheduler,
                          resume=args.resume, quiet=args.quiet), out, args.scheduler)
    if summary is None:
        return code
    print(format_summary(summary))
    print(f"results in {out}/: sweep.csv, summary.json, sweep.png")
    if args.check and not all(e["passed"] for e in summary["expectations"]):
        print("isofmu: an expectation failed", file=sys.stderr)
        return 1
    return 0


def _parse_value(text):
    import tomllib
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _design(args):
    from . import kernel
    from .scenario import ScenarioError, _Checker, model_layer, resolve_parameters

    layers = []
    where_file = Path(args.scenario) if args.scenario else Path("command line")
    if args.scenario:
        scenario, code = _load_or_error(where_file)
        if scenario is None:
            return code
        layers.append((f'[[case]] "{scenario.cases[0].name}"', scenario.cases[0].overrides))
    chk = _Checker(where_file)
    given = {}
    for item in args.param or []:
        if "=" not in item:
            return _error(f"--param {item!r}: expected NAME=VALUE")
        name, value = item.split("=", 1)
        given[name.strip()] = _parse_value(value.strip())
    try:
        layers.append(("--param", model_layer(chk, given, "--param")))
        p, _ = resolve_parameters(chk, layers)
    except ScenarioError as err:
        return _error(err)
    if p["structure.stiffness"] == 0 or p["equipment.stiffness"] == 0:
        which = "structure" if p["structure.stiffness"] == 0 else "equipment"
        return _error(f"--param {which}.stiffness = 0: w_{which[0]} = 0, the frequency ratio "
                      "and the guideline (eq. 22.26) are undefined")
    calc = dict(zip([c[0] for c in kernel.CALCULATED], kernel.calculated_parameters(p)))
    n = 2 if p["fixed_base"] else 3
    print("natural frequencies (eq. 22.12): " +
          ", ".join(f"{calc[f'natural_frequency[{i}]']:.4f}" for i in range(1, n + 1)) +
          f" rad/s ({'fixed base' if p['fixed_base'] else 'isolated'})")
    print(f"w_e = {calc['equipment.frequency']:.4f}, w_s = {calc['structure.frequency']:.4f}, "
          f"w_b = {calc['bearing.frequency']:.4f} rad/s")
    ratio, crit = calc["equipment_frequency_ratio"], calc["critical_frequency_ratio"]
    print(f"equipment frequency ratio w_e/w_s = {ratio:.4f}")
    if p["fixed_base"]:
        print("fixed base: the guideline (eq. 22.26) concerns the isolated building's "
              "fundamental frequency and does not apply")
        return 0
    print(f"isolation frequency estimate (eq. 22.13): {calc['isolation_frequency_estimate']:.4f}"
          " rad/s")
    w_s = calc["structure.frequency"]
    tuning = calc["isolation_frequency_estimate"] / w_s  # the building on its bearings, eq. 22.13
    print(f"critical ratio (eq. 22.26) = {crit:.4f}; tuning ratio w_1/w_s = {tuning:.4f} "
          f"(w_1 by eq. 22.13: the equipment resonates with the isolated building)")
    k_max = p["equipment.mass"] * (crit * w_s) ** 2
    if ratio <= crit:
        print(f"SATISFIED: w_e/w_s = {ratio:.4f} <= {crit:.4f}, margin {crit / ratio - 1:.1%} "
              f"(the equipment mounting may stiffen up to k_e = {k_max:.4g} N/m)")
    else:
        print(f"NOT SATISFIED: w_e/w_s = {ratio:.4f} > {crit:.4f} ({ratio / crit:.3g} times the "
              f"critical ratio); to isolate the equipment, k_e <= {k_max:.4g} N/m (now "
              f"{p['equipment.stiffness']:.4g} N/m)")
    if abs(ratio / tuning - 1) < 0.15:
        print(f"WARNING: w_e/w_s is within 15 % of the tuning ratio {tuning:.4f}: the equipment "
              "resonates with the isolated building (Fig. 22.14's peak)")
    return 0


def _export_crosscheck(args):
    from .crosscheck import CrossCheckError, export, verify

    if args.stop_time is not None and not (0 < args.stop_time < 1e6):
        return _error(f"--stop-time {args.stop_time}: must be a positive number of seconds")
    fmu, code = _fmu(args)
    if fmu is None:
        return code
    try:
        result = export(args.dir, fmu=fmu, stop_time=args.stop_time)
    except CrossCheckError as err:
        return _error(err)
    except OSError as err:
        return _error(f"{args.dir}: cannot write the cross-check files ({err.strerror or err})")
    print(f"wrote {result.model_dir}/: {', '.join(result.files)} (0 to {result.stop_time:g} s, "
          f"step {result.step:g} s); fmpy's cross-check validation found no problems")
    if args.verify:
        try:
            problems = verify(result.model_dir)
        except ImportError as err:
            return _error(f"--verify needs scipy (pip install -e '.[test]'): {err}")
        for problem in problems:
            print(f"isofmu: {problem}", file=sys.stderr)
        if problems:
            return 1
        print("fmpy run of the FMU against the reference: passed")
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="isofmu", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run a scenario file (default: the El Centro scenario)")
    p.add_argument("scenario", nargs="?", help="scenario TOML file")
    p.add_argument("--out", help="output folder (default results/<scenario name>/)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--check", action="store_true",
                   help="exit with 1 if an [[expect]] bound is not met")
    p.add_argument("--fmu", help="FMU to run (default: dist/, built if missing or stale)")
    p.set_defaults(func=_run)
    p = sub.add_parser("sweep", help="a scenario over a grid of parameters (its [sweep] table)")
    p.add_argument("scenario", help="scenario TOML file with a [sweep] table")
    p.add_argument("--workers", type=int, help="local worker processes (default: CPU count)")
    p.add_argument("--scheduler", help="address of a Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", help="output folder (default results/<scenario name>/)")
    p.add_argument("--resume", action="store_true", help="skip points already finished")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--check", action="store_true",
                   help="exit with 1 if a [[sweep.expect]] bound is not met")
    p.add_argument("--fmu", help="FMU to run (default: dist/, built if missing or stale)")
    p.set_defaults(func=_sweep)
    p = sub.add_parser("design", help="check the equipment against the design guideline "
                                      "(eq. 22.26)")
    p.add_argument("scenario", nargs="?", help="scenario file (its [model] and first case)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="parameter by FMU name or derived key, e.g. "
                        "equipment.frequency_ratio=0.15 (repeatable)")
    p.set_defaults(func=_design)
    p = sub.add_parser("modal", help="natural frequencies and design quantities (Table 22.2)")
    p.add_argument("--fixed-base", action="store_true")
    p.set_defaults(func=_modal)
    p = sub.add_parser("system", help="write the SSP system isolated_building.ssp (El Centro "
                       "source -> the FMU); --run runs it with libcosim or fmpy")
    from .system import add_arguments, command  # standard library only at import
    add_arguments(p)
    p.set_defaults(func=command)
    p = sub.add_parser("export-crosscheck",
                       help="write the FMI Cross-Check files (fmus/2.0/cs/linux64/...) below DIR")
    p.add_argument("dir", metavar="DIR", help="root of a cross-check repository (or any folder)")
    p.add_argument("--fmu", help="FMU to export (default: dist/, built if missing or stale)")
    p.add_argument("--stop-time", type=float,
                   help="end of the experiment in s, on the record's 0.02 s grid "
                        "(default 19.98: 1000 samples)")
    p.add_argument("--verify", action="store_true",
                   help="also run the FMU with fmpy and compare with the reference (needs scipy)")
    p.set_defaults(func=_export_crosscheck)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("isofmu: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

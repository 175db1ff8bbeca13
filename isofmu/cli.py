"""Command line: ``isofmu <command>`` (run, modal)."""

import argparse
import sys
from pathlib import Path

EXIT_BAD_INPUT = 2


def _error(message):
    print(f"isofmu: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _modal(args):
    from . import model
    p = model.parameters({"fixed_base": args.fixed_base})
    print(f"{'quantity':32s} {'value':>12s}  unit")
    for name, value, unit in model.modal_table(p):
        print(f"{name:32s} {value:12.4f}  {unit}")
    return 0


def _run(args):
    from .build import DEFAULT_FMU, ensure_built
    from .records import RecordError
    from .run import format_summary, run
    from .runner import FmuError
    from .scenario import DEFAULT_SCENARIO, ScenarioError, load

    path = Path(args.scenario) if args.scenario else DEFAULT_SCENARIO
    try:
        scenario = load(path)
    except (ScenarioError, RecordError) as err:
        return _error(err)
    out = Path(args.out) if args.out else Path("results") / scenario.name
    if out.exists() and not out.is_dir():
        return _error(f"--out {out}: exists and is not a folder")
    if args.fmu:
        fmu = Path(args.fmu)
        if not fmu.is_file():
            return _error(f"--fmu {fmu}: no such file")
    else:
        fmu = ensure_built(DEFAULT_FMU)
    try:
        summary = run(scenario, fmu, out, quiet=args.quiet)
    except (ScenarioError, RecordError) as err:
        return _error(err)
    except FmuError as err:
        print(f"isofmu: the FMU failed: {err}", file=sys.stderr)
        return 3
    print(format_summary(summary))
    print(f"results in {out}/: {', '.join(summary['files'])}")
    failed = [e for e in summary["expectations"] if not e["passed"]]
    if args.check and failed:
        print(f"isofmu: {len(failed)} expectation(s) failed", file=sys.stderr)
        return 1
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
    p = sub.add_parser("modal", help="natural frequencies and design quantities (Table 22.2)")
    p.add_argument("--fixed-base", action="store_true")
    p.set_defaults(func=_modal)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("isofmu: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())

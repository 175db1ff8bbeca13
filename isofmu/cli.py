"""Command line: ``isofmu <command>``."""

import argparse
import sys

import numpy as np


def _modal(args):
    from . import model
    p = model.parameters({"fixed_base": args.fixed_base})
    print(f"{'quantity':32s} {'value':>12s}  unit")
    for name, value, unit in model.modal_table(p):
        print(f"{name:32s} {value:12.4f}  {unit}")
    return 0


def _demo(args):
    from .build import ensure_built
    from .records import read_record
    from .simulate import simulate
    _modal(args)
    fmu = ensure_built()
    rec = read_record(args.record)
    t, a = rec.time, rec.accel
    keep = t <= args.duration + 1e-9
    res = simulate(t[keep], a[keep], rec.dt, fmu=fmu, params={"fixed_base": args.fixed_base})
    print(f"\nEl Centro 1940 NS, first {args.duration:g} s, dt {rec.dt:g} s "
          f"({'fixed base' if args.fixed_base else 'isolated'}):")
    for name in ("equipment.peak_acceleration", "structure.peak_acceleration",
                 "base.peak_acceleration", "base.peak_displacement"):
        print(f"  {name:30s} {res[name][-1]:10.4f}")
    return 0


def main(argv=None):
    parser = argparse.ArgumentParser(prog="isofmu", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("modal", help="natural frequencies and design quantities (Table 22.2)")
    p.add_argument("--fixed-base", action="store_true")
    p.set_defaults(func=_modal)
    p = sub.add_parser("demo", help="modal table and a short El Centro run through the FMU")
    p.add_argument("--fixed-base", action="store_true")
    p.add_argument("--record", default="records/elcentro_1940_ns.csv")
    p.add_argument("--duration", type=float, default=10.0)
    p.set_defaults(func=_demo)
    args = parser.parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())

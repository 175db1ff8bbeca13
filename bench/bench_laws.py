"""Per bearing law, the engine against OpenSeesPy (issue 23): ``python -m bench.bench_laws``
runs one El Centro run (NS, PGA 3.4155 m/s2, 2688 steps of 0.02 s, the record linear between
samples) of every law in the registry (``isofmu.fmu.laws.LAWS``) through

* (a) the C engine (``isofmu.engine.batch.BatchRunner``: one call per run),
* (b) the native FMU in fmpy's lean loop (``isofmu.engine.runner.FmuRunner``), and
* (c) OpenSeesPy with OpenSees' own materials (``isofmu.interop.opensees.bearing_materials``;
  ``analyze(N, dt)`` in one call with an envelope recorder, Newmark 1/2, 1/4, Newton; model
  set-up included; in a child process, ``bench.bench_batch.opensees``),

side by side in one run: best (median) of ``--repeat`` runs of the peaks of bench_batch's four
outputs, the ratio OpenSeesPy / engine against the issue's target of 20x for every law, and the
largest difference between the engine's and the FMU's histories of every output relative to
that output's peak (must be <= 1e-12). The law parameters are bench_bearings' (the lead-rubber
and pendulum bearings of scenarios/elcentro_bearings.toml), the flat slider's mu = 0.05; the
sliders get a stick stiffness with a 1 mm slip displacement in every engine (OpenSees has no
rigid stick). Imports and loading the FMU are not counted."""

import argparse
import os
import sys

import numpy as np

from bench.bench_batch import OUTPUTS, _job, opensees, timed
from bench.bench_bearings import LAWS as BEARINGS

TARGET = 20.0      # OpenSeesPy / engine, every law (issue 23)
TOLERANCE = 1e-12  # engine vs native FMU, relative to each output's peak

#: registry keys without a bench_bearings example: (label, parameters)
EXTRA = {"sliding": ("flat slider (mu 0.05, 1 mm stick)",
                     {"bearing.model": 3, "bearing.friction_coefficient": 0.05,
                      "bearing.damping": 0.0})}


def law_cases():
    """[(key, label, parameter set, OpenSees bearing)] for every registered law, in code
    order; a law without an example here gets label and None."""
    from isofmu.fmu import laws
    from isofmu.fmu.structure_interface import DEFAULTS
    from isofmu.interop.opensees import LINEAR, bearing_materials
    out = []
    for law in laws.LAWS.values():
        label, extra = BEARINGS.get(law.key) or EXTRA.get(law.key) or (law.name, None)
        if extra is None:
            out.append((law.key, label, None, None))
            continue
        p = dict(DEFAULTS, **extra)
        if law.rigid_stick:
            p["bearing.stick_stiffness"] = p["bearing.friction_coefficient"] * \
                laws.weight(p) / 1e-3
        out.append((law.key, label, p,
                    LINEAR if law.family == laws.LINEAR else bearing_materials(p, law.key)))
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    from isofmu import paths
    from isofmu.engine.batch import BatchRunner, why_not
    from isofmu.engine.runner import FmuRunner
    from isofmu.fmu.structure_interface import OUTPUT_NAMES
    from isofmu.inputs import motion
    from isofmu.inputs.records import read_csv
    from isofmu.packaging.build import ensure_built
    from isofmu.packaging.fmus import NATIVE

    if why_not() is not None:
        sys.exit(f"bench_laws: {why_not()}")
    rec = read_csv(paths.ELCENTRO)
    a = rec.accel * 3.4155 / np.max(np.abs(rec.accel))
    dt, n = rec.dt, len(a) - 1
    line = motion.step_inputs(motion._sampler(motion.Record(rec.time, a, dt, "El Centro")),
                              np.arange(n) * dt, "linear")
    cases = [c for c in law_cases() if c[2] is not None]
    peer = opensees([dict(_job([p], [a], dt, [False], args.repeat), bearing=b)
                     for _, _, p, b in cases])
    engine = BatchRunner()
    rows = []
    with FmuRunner(ensure_built(NATIVE), "bench") as fmu:
        fmu.peaks(line[:10], dt, OUTPUTS)
        for k, (key, label, p, _) in enumerate(cases):
            te = timed(lambda: engine.peaks(line, dt, OUTPUTS, params=p), args.repeat)
            tf = timed(lambda: fmu.peaks(line, dt, OUTPUTS, params=p), args.repeat)
            got = engine.run(line, dt, OUTPUT_NAMES, params=p)
            ref = fmu.run(line, dt, OUTPUT_NAMES, params=p)
            peak = np.max(np.abs(ref), axis=0)
            diff = float(np.max(np.abs(got - ref) / np.where(peak > 0, peak, 1.0)))
            rows.append((label, te, tf, peer[k] if peer else None, diff))

    print(f"El Centro NS, PGA 3.4155 m/s2, {n} steps of {dt} s, one run per law (peaks of "
          f"{len(OUTPUTS)} outputs); best of {args.repeat} (median) in ms; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (shared: times are noisy)\n")
    print(f"{'bearing law':36s} {'C engine':>15s} {'native FMU/fmpy':>16s} {'OpenSeesPy':>16s} "
          f"{'OpenSees/engine':>16s} {'target':>7s} {'engine-FMU /peak':>17s} "
          f"{'str. accel. engine / OpenSees':>30s}")
    met_all = True
    for label, te, tf, os_, diff in rows:
        os_text, ratio_text, verdict, acc = "-", "-", "-", f"{te[2][1]:.4f}"
        if os_:
            ratio = os_["best"] / te[0]
            met = ratio >= TARGET
            met_all &= met
            os_text = f"{os_['best'] * 1e3:7.2f} ({os_['median'] * 1e3:6.2f})"
            ratio_text, verdict = f"{ratio:.1f}x", "met" if met else "NOT met"
            acc += f" / {os_['peaks'][0][1]:.4f}"
        equal = "ok" if diff <= TOLERANCE else "FAIL"
        print(f"{label:36s} {te[0] * 1e3:6.3f} ({te[1] * 1e3:6.3f}) "
              f"{tf[0] * 1e3:7.2f} ({tf[1] * 1e3:6.2f}) {os_text:>16s} {ratio_text:>16s} "
              f"{verdict:>7s} {diff:12.1e} {equal:4s} {acc:>30s}")
    for key, label, p, _ in law_cases():
        if p is None:
            print(f"{label:36s} (registered law {key!r}: no example in bench_laws; add one)")
    if peer is None:
        print("OpenSeesPy is not installed: pip install -e '.[test]'")
    else:
        print(f"\nOpenSeesPy / engine >= {TARGET:g}x for every law: "
              f"{'met' if met_all else 'NOT met'}; engine = FMU to {TOLERANCE:g} of each "
              f"output's peak: {'met' if all(r[4] <= TOLERANCE for r in rows) else 'NOT met'}")
    print("the engine and the FMU: the exact integrator (Bouc-Wen: its Runge-Kutta substeps); "
          "OpenSeesPy: Newmark + Newton at the same step, so its peaks differ a little")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""IDA benchmark (issue 23): ``python -m bench.bench_ida`` times, in one run and side by side,
the shipped incremental dynamic analysis scenarios/ida_kanai_tajimi.toml (7 Kanai-Tajimi
records x 20 stripes of PSa(2.5 s, 5 %) x the four nonlinear bearing laws = 560 runs of 40 s,
2000 steps each) through isofmu's study (the driver, the C engine in chunks on every core,
the partial log, the fits; figures off: ``--figures none``) and the same 560 runs in a plain
OpenSeesPy loop on one core (its best practice, ``bench.bench_batch``'s child: model set up,
``analyze(N, dt)`` in one call, an envelope recorder, Newmark 1/2, 1/4 with Newton; OpenSees'
own materials of ``isofmu.interop.opensees.bearing_materials``). OpenSeesPy has no rigid stick:
its sliders take a stick stiffness of a 1 mm slip displacement (isofmu keeps its rigid stick),
so their peaks differ a little. ``--every K`` runs OpenSeesPy on every K-th stripe only and
extrapolates its time to 560 runs (said so in the output). Then the fragility of the
equipment's acceleration limit (the scenario's first limit state), median and dispersion per
law by both of Baker 2015's estimators, from isofmu's peaks and from OpenSeesPy's."""

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SCENARIO = ROOT / "scenarios" / "ida_kanai_tajimi.toml"


def fits_of(levels, edp, capacity):
    """(IDA closed form, stripes' maximum likelihood) of a (records, levels) peak array."""
    from isofmu.analysis import fragility
    from isofmu.studies.ida import first_exceedances
    first = first_exceedances(levels, edp, capacity)
    ida = None if np.isnan(first).any() else fragility.ida_fit(first)
    exceed = edp >= capacity
    msa = fragility.msa_fit(levels, np.full(len(levels), len(edp)), exceed.sum(axis=0))
    return ida, msa


def shown(fit):
    from isofmu.fmu.constants import GRAVITY as G
    return "        -" if fit is None else f"{fit.median / G:6.4f} g {fit.dispersion:5.3f}"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="isofmu's study, best of")
    parser.add_argument("--every", type=int, default=1,
                        help="OpenSeesPy on every K-th stripe only, its time extrapolated")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    from isofmu.fmu.laws import weight
    from isofmu.inputs.scenario import load
    from isofmu.interop.opensees import bearing_materials
    from isofmu.packaging.build import ensure_built
    from isofmu.packaging.fmus import STRUCTURE
    from isofmu.studies import driver
    from bench.bench_batch import _job, opensees
    imports = time.perf_counter() - t0

    scenario = load(SCENARIO, warn=lambda line: None)
    s = scenario.ida
    fmu = ensure_built(STRUCTURE)
    walls, runs = [], []
    for _ in range(args.repeat):
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            summary = driver.run(scenario, fmu, Path(tmp) / "ida",
                                 driver.Options(quiet=True, figures="none"))
            walls.append(time.perf_counter() - t)
            runs.append(summary["wall_time_s"])
    study = driver.study_of(scenario)(scenario, fmu, driver.Options(quiet=True))
    # the engine's peaks, again from the published summary's run (the study is deterministic)
    with tempfile.TemporaryDirectory() as tmp:
        r = study.compute(Path(tmp))
    ls = s.limit_states[0]
    cases = [c.name for c in scenario.cases]
    levels = np.asarray(s.levels)

    # OpenSeesPy: the same points, one job per law (stick stiffness for the sliders)
    keep = list(range(0, len(levels), args.every))
    jobs, laws = [], []
    for case in scenario.cases:
        p = dict(case.params)
        if p["bearing.model"] in (3, 4):
            p["bearing.stick_stiffness"] = p["bearing.friction_coefficient"] * weight(p) / 1e-3
        records = [rec.motion.accel * (level / im)
                   for rec, im in zip(scenario.suite, study.intensities)
                   for level in levels[keep]]
        dt = scenario.suite[0].step
        jobs.append(dict(_job([p] * len(records), records, dt, [False] * len(records), 1),
                         bearing=bearing_materials(p)))
        laws.append(case.name)
    t = time.perf_counter()
    peer = opensees(jobs)
    peer_wall = time.perf_counter() - t
    n_runs = len(study.points)
    first = scenario.suite[0]
    print(f"IDA {scenario.name}: {len(cases)} laws x {len(scenario.suite)} records x "
          f"{len(levels)} stripes of {s.describe()} = {n_runs} runs of "
          f"{first.stop_time:g} s ({int(round(first.stop_time / first.step))} steps); load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs\n")
    print(f"isofmu study (driver, C engine on {os.cpu_count()} threads, fits, CSVs, no "
          f"figures): {min(walls):.2f} s wall, best of {args.repeat} "
          f"(runs alone {min(runs):.2f} s; imports {imports:.2f} s once)")
    if peer is None:
        print("OpenSeesPy is not installed: pip install openseespy (the test extra)")
        return 0
    measured = sum(j["best"] for j in peer)
    done = sum(len(j["params"]) for j in jobs)
    total = measured * n_runs / done
    how = ("measured" if done == n_runs else
           f"extrapolated from {done} measured runs ({measured:.1f} s, every {args.every}th "
           "stripe)")
    print(f"OpenSeesPy loop (one core, the same runs): {total:.1f} s, {how}; child process "
          f"{peer_wall:.1f} s wall")
    print(f"isofmu / OpenSeesPy: {min(walls) / total:.3f} ({total / min(walls):.0f}x faster)\n")
    from isofmu.fmu.constants import GRAVITY as G
    print(f"fragility of '{ls.name}' (capacity {ls.capacity / G:.3f} g): median, dispersion")
    print(f"{'law':24s} {'isofmu IDA':>16s} {'isofmu stripes':>16s} "
          f"{'OpenSees IDA':>16s} {'OpenSees stripes':>16s}")
    j = scenario.outputs.index(ls.output)
    for k, case in enumerate(cases):
        ours = fits_of(levels, study.peaks_of(r.peaks, case, ls.output), ls.capacity)
        theirs = (None, None)
        if ls.output == "equipment.acceleration" and j >= 0:
            env = np.array(peer[k]["peaks"])[:, 0].reshape(len(scenario.suite), len(keep))
            theirs = fits_of(levels[keep], env, ls.capacity)
        print(f"{case:24s} {shown(ours[0]):>16s} {shown(ours[1]):>16s} "
              f"{shown(theirs[0]):>16s} {shown(theirs[1]):>16s}")
    print("\nisofmu: the exact integrator (Bouc-Wen: its Runge-Kutta substeps); OpenSeesPy: "
          "Newmark + Newton at the same step and a 1 mm stick for the sliders")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

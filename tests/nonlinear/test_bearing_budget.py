"""The work of one step is bounded, and a discard names the parameter that causes it (issue 20,
items 7 and 15). The budget (constants.py: MAX_EVENTS Taylor segments, MAX_SUBSTEPS substeps,
BW_BUDGET RK4 steps per substep on average) is answered with fmi2Discard and the reason, the
same words from the pythonfmu FMU, the native FMU and the C engine; where the parameters alone
decide it (a friction pendulum of R = 1e-12 m, m_s = 1e-300 kg) the set is refused at
initialisation (tests/kernel/test_conditioning.py)."""

import json
import subprocess
import sys
import time

import numpy as np
import pytest

from helpers import run_kernel
from isofmu.engine import native
from isofmu.engine.runner import FmuError, FmuRunner
from isofmu.fmu import model as fmu_model
from isofmu.fmu.constants import BW_BUDGET, BW_MAX_STEPS, MAX_EVENTS, MAX_SUBSTEPS
from isofmu.fmu.structure_interface import OUTPUT_NAMES
from reference import TABLE_22_2, foh_response, mck


def discard(path, p, a, h=0.02):
    """(step index, the FMU's words) of the first discarded step of a run of the record a."""
    with FmuRunner(path, "budget") as r:
        with pytest.raises(FmuError) as err:
            r.run(a, h, ["structure.acceleration"], params=p)
        assert err.value.function == "fmi2DoStep" and err.value.status == 2
        message = err.value.messages[-1][2]
    at = message.split("fmi2DoStep at t = ", 1)[1].split(": ", 1)
    return round(float(at[0]) / h), at[1]


def engine_discard(p, a, h=0.02):
    with pytest.raises(native.EngineError) as err:
        native.run(p, a, h, ["structure.acceleration"])
    return err.value


def everyone_discards(pythonfmu_path, native_fmu_path, p, a, h=0.02):
    """The step and the words, the same from the three: returns the words."""
    step, words = discard(native_fmu_path, p, a, h)
    assert discard(pythonfmu_path, p, a, h) == (step, words)
    err = engine_discard(p, a, h)
    if err.status == 3:  # a step failed
        assert err.step == step and str(err).split(": ", 1)[1] == words
    else:  # the step size, at the first step (model_select)
        assert err.status == 2 and step == 0 and str(err) == words
    return words


def test_a_bilinear_bearing_that_never_yields_is_the_linear_one(elcentro_scaled):
    """F_y = 1e300 N: the element stays elastic, k_1 in all. Failed before: the step size's
    probe started from a yielding state (F_p = 9e299 N) and overflowed, so the first step was
    discarded as "communication step size 0.02 is unusable". Now every output equals scipy's
    expm of eq. 22.11 with k_b = k_1 to 1e-9 of its peak."""
    _, a = elcentro_scaled
    a = a[:501]
    k_1 = 2.546e7
    p = dict(TABLE_22_2, **{"bearing.model": 2, "bearing.stiffness": k_1,
                            "bearing.yield_force": 1e300, "bearing.damping": 0.0})
    y = run_kernel(p, a, 0.02)
    x, v, acc = foh_response(*mck(dict(p, **{"bearing.stiffness": k_1})), a, 0.02)
    for got, want in ((y[:, :3], x), (y[:, 3:6], v), (y[:, 6:9], acc)):
        assert np.max(np.abs(got - want)) <= 1e-9 * np.max(np.abs(want))
    assert np.all(y[:, OUTPUT_NAMES.index("bearing.dissipated_energy")] == 0.0)
    engine = native.run(p, np.column_stack([a[:-1], np.diff(a) / 0.02]), 0.02,
                        list(OUTPUT_NAMES)).history
    assert np.array_equal(engine, y)  # the twins, bit for bit


CHATTER = {"bilinear F_y = 1e-300 N": ({"bearing.model": 2, "bearing.yield_force": 1e-300},
                                       ["bearing.yield_force = 1e-300",
                                        "an elastic range F_p/k_p = 3.927729772191673e-307 m"]),
           "pendulum mu = 1e-300": ({"bearing.model": 4, "bearing.friction_coefficient": 1e-300,
                                     "bearing.stick_stiffness": 1e9},
                                    ["bearing.friction_coefficient = 1e-300"])}


@pytest.mark.parametrize("case", sorted(CHATTER))
def test_chatter_is_discarded_naming_the_elements_strength(pythonfmu_path, native_fmu_path,
                                                           elcentro_scaled, case):
    """An element far too weak to follow the motion changes state at every ulp of it: after
    MAX_EVENTS Taylor segments in one step the step is discarded. Failed before: the discard
    said "the state after the step is not finite (... an input too large for the model)" with
    an input of 1.8 m/s2."""
    p, words = CHATTER[case]
    got = everyone_discards(pythonfmu_path, native_fmu_path, p, elcentro_scaled[1][:200])
    assert got.startswith(f"the {'bilinear' if p['bearing.model'] == 2 else 'friction pendulum'}"
                          f" bearing changed state more than {MAX_EVENTS} times in one step "
                          "(chatter: "), got
    assert all(w in got for w in words) and "input too large" not in got, got


@pytest.mark.parametrize("n", [1.0, 2.0])
def test_a_bouc_wen_bearing_past_its_budget_is_discarded_at_once(pythonfmu_path,
                                                                 native_fmu_path,
                                                                 elcentro_scaled, n):
    """F_y = 1e-3 N: z_max = 3.9e-10 m, so every RK4 substep halves to the depth limit. Failed
    before: 3 s per native step (and, n = 2, the pythonfmu FMU raised OverflowError in
    |z/D_y|^n: fmi2Fatal). Now the first step's probe exceeds BW_BUDGET RK4 steps per substep:
    the step size is refused with the reason, naming F_y, in well under a second."""
    p = {"bearing.model": 5, "bearing.yield_force": 1e-3, "bearing.bouc_wen_n": n}
    start = time.perf_counter()
    got = everyone_discards(pythonfmu_path, native_fmu_path, p, elcentro_scaled[1][:50])
    assert time.perf_counter() - start < 20.0  # (three engines and two FMU loads)
    assert got.startswith("communication step size 0.02 is unusable: the Bouc-Wen bearing "
                          f"needed more than {BW_BUDGET * 6} RK4 substeps in one step (its "
                          "bound z_max = 3.9277297721916733e-10 m is small for the motion; "
                          "bearing.yield_force = 0.001)"), got
    start = time.perf_counter()
    engine_discard(p, elcentro_scaled[1][:50])
    assert time.perf_counter() - start < 1.0


def test_a_bouc_wen_step_past_its_budget_later_in_a_run(native_fmu_path, pythonfmu_path,
                                                       elcentro_scaled):
    """A bound small enough to pass the probe (F_y = 100 N: z_max = 3.9e-5 m) but not the
    record at 20 times its PGA: the step where the budget runs out is discarded, the state
    kept, the same step in all three."""
    p = {"bearing.model": 5, "bearing.yield_force": 100.0}
    assert fmu_model.Model(p).select(0.02) is None
    got = everyone_discards(pythonfmu_path, native_fmu_path, p, 20 * elcentro_scaled[1][:200])
    assert got.startswith("the Bouc-Wen bearing needed more than") and \
        "bearing.yield_force = 100.0); the step is discarded and the state kept" in got, got


def test_a_step_size_past_the_substep_budget_is_refused_with_the_count(pythonfmu_path,
                                                                      native_fmu_path):
    """A step of 1000 s needs 69 000 substeps of 1/rho: refused when selected, saying how many
    it needs, of what, and the budget (MAX_SUBSTEPS)."""
    p = {"bearing.model": 2, "bearing.stiffness": 2.546e7, "bearing.yield_force": 2e5}
    got = everyone_discards(pythonfmu_path, native_fmu_path, p, np.zeros(2), h=1000.0)
    assert got.startswith("communication step size 1000.0 is unusable: it needs ") and \
        f"event-detection substeps of at most 1/rho (rho = " in got and \
        f"the stiffest mode's), more than {MAX_SUBSTEPS}; the step is discarded" in got, got


def test_a_subnormal_step_with_a_rigid_stick_ends():
    """Found by tests/fuzz/fuzz_engine.c (tests/fuzz/regressions/fuzz_engine/
    sliding_subnormal_step_hang): a sliding bearing at h = 2.6e-322 s, where the event
    location's tolerance (1e-12 h) underflows to 0: the bisection then split two adjacent
    doubles for ever (the C engine hung, so did the Python kernel). It stops at their spacing
    now: both run the 20 steps, and give the closed form of t << every period, stuck bearing
    (base at rest on the ground, its absolute acceleration a_g; the superstructure's relative
    velocity -a_g t). The values are subnormal (a few significant bits), where C's long
    double sums and Python's fsum round apart: the two agree to those bits, not bit for bit.
    Run in a subprocess: before the fix it never returned."""
    code = (
        "import json\n"
        "import numpy as np\n"
        "from isofmu.engine import native\n"
        "from isofmu.fmu import model\n"
        "names = list(model.kernel.OUTPUT_NAMES)\n"
        "p, h, a = {'bearing.model': 3}, 2.6e-322, np.full(20, 1.5)\n"
        "c = native.run(p, a, h, names).final\n"
        "m = model.Model(p)\n"
        "assert m.select(h) is None\n"
        "py = [0.0] * len(names)\n"
        "for u in a: assert m.step(py, 0, float(u), 0.0)\n"
        "print(json.dumps([list(map(float, c)), py]))\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0, run.stderr[-2000:]
    c, py = np.array(json.loads(run.stdout.splitlines()[-1]))  # (after any build output)
    out = {n: k for k, n in enumerate(OUTPUT_NAMES)}
    t = 20 * 2.6e-322
    for got in (c, py):
        assert np.all(np.isfinite(got))
        for name in ("base.displacement", "base.velocity", "bearing.slip_state",
                     "bearing.dissipated_energy"):
            assert got[out[name]] == 0.0, name
        assert got[out["base.acceleration"]] == 1.5
        assert abs(got[out["structure.velocity"]] + 1.5 * t) <= 0.03 * 1.5 * t
    normal = np.abs(py) >= 2.3e-308  # (the bearing's force, the base's acceleration)
    assert np.array_equal(c[normal], py[normal])
    assert np.all(np.abs(c - py) <= 0.03 * np.abs(py) + 2e-321)  # 400 subnormal spacings


def test_the_total_rk4_budget_bounds_a_step_of_many_substeps(pythonfmu_path, native_fmu_path):
    """Found by the C engine's fuzzer: a 2 kg structure on a Bouc-Wen bearing of F_y = 1.2e-226 N
    (z_max = 4.6e-234 m) needs 13 641 nominal substeps a step; 1024 RK4 steps each let one
    engine step run 14 million RK4 steps (7.2 s) before the discard. Now a step takes at most
    BW_MAX_STEPS RK4 steps in all: the same discard, naming F_y, in all three, in well under 3 s."""
    p = {"bearing.model": 5, "bearing.stiffness": 2.546e7, "bearing.post_yield_ratio": 0.1,
         "bearing.yield_force": 1.18e-226, "structure.mass": 2.0, "bearing.bouc_wen_a": 6.9e-188}
    start = time.perf_counter()
    err = engine_discard(p, np.zeros(3))
    assert time.perf_counter() - start < 3.0  # before: 7.2 s here (it is ~0.15 s)
    assert f"needed more than {BW_MAX_STEPS} RK4 substeps in one step" in str(err)
    assert "bearing.yield_force = 1.18e-226" in str(err)
    words = everyone_discards(pythonfmu_path, native_fmu_path, p, np.zeros(3))
    assert f"needed more than {BW_MAX_STEPS} RK4" in words

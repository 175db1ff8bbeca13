"""Robustness: kernel properties (hypothesis), soak, abuse of the FMI interface, FMU state across
processes, and broken scenario and record files.

Numbers behind the bounds (2-core machine, pythonfmu 0.7.0, CPython 3.11):

* the kernel's exact map agrees with scipy's expm to 1e-10 of its largest entry for masses and
  stiffnesses within a factor 3 of Table 22.2 (the domain below); its own error grows with the
  number of squarings, about eps * ||h A||: 8.6e-10 at a corner of a factor 10 (h = 10 s) and
  4e-7 for mass ratios of 1e4, where scipy is still within 5e-11 of a 50-digit mpmath expm;
* undamped energy drifts by less than 1e-9 over 1000 steps of up to 0.1 s (2.3e-10 the worst
  case a search found; ~2e-11 for Table 22.2 at 0.02 s); longer steps amplify round-off
  (kappa below: ||h A|| for the exact map, the condition of M + beta h^2 K for Newmark),
  up to 1e-8 per 1000 steps at h = 10 s;
* pythonfmu 0.7.0 keeps about 1.1 kB per instantiation (a dozen small Python objects: one list,
  the class's MRO, is visible to the garbage collector; the resources path it inserts into
  sys.path, which the FMU now removes again, is one of the others). One leaked slave instance
  would cost 43 kB.
"""

import contextlib
import gc
import io
import math
import os
import subprocess
import sys
import warnings

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Real, fmi2ValueReference
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from conftest import ELCENTRO
from isofmu import cli
from isofmu.fmu import kernel
from isofmu.fmu import structure_interface as interface
from isofmu.records import ACCELERATION_UNITS, RecordError, read_record
from isofmu.runner import FmuRunner
from isofmu.scenario import ScenarioError, load

EPS = np.finfo(float).eps
OUTS = list(interface.OUTPUT_NAMES)
RNG = np.random.default_rng(11)
ACCEL = (RNG.normal(size=60) * 2.0).tolist()
LONG_ACCEL = RNG.normal(size=160) * 2.0 + 0.5
PAGE = os.sysconf("SC_PAGE_SIZE")

FAST = settings(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow])


def rss():
    """Resident set size of this process in bytes (/proc/self/statm, second field)."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE


# ==============================================================================================
# Kernel properties
# ==============================================================================================

STIFF_MASS = (("equipment.stiffness", "equipment.mass", "equipment.damping"),
              ("structure.stiffness", "structure.mass", "structure.damping"),
              ("bearing.stiffness", "base.mass", "bearing.damping"))
FACTOR = 100.0  # masses and stiffnesses within this factor of Table 22.2 (log-uniform)


@st.composite
def physical_parameters(draw, damped=True):
    """A valid parameter set around Table 22.2: every mass and stiffness within a factor 100,
    damping ratios 0-30 % (or none), isolated or fixed base."""
    p = dict(interface.DEFAULTS)
    for k, m, c in STIFF_MASS:
        for name in (k, m):
            p[name] = interface.DEFAULTS[name] * FACTOR ** draw(st.floats(-1.0, 1.0))
    for k, m, c in STIFF_MASS:
        zeta = draw(st.floats(0.0, 0.3)) if damped else 0.0
        p[c] = 2.0 * zeta * math.sqrt(p[k] * p[m])
    p["fixed_base"] = draw(st.booleans())
    return p


STEP = st.floats(-5.0, 1.0).map(lambda e: 10.0 ** e)  # 1e-5 s .. 10 s, log-uniform


def state_space(p):
    a, b = kernel._state_space(p)
    return np.array(a), np.array(b)


def initial_state(seed, p):
    z = np.random.default_rng(seed).normal(size=6) * [0.05, 0.05, 0.05, 0.5, 0.5, 0.5]
    if p["fixed_base"]:
        z[2] = z[5] = 0.0  # the base does not move (eq. 22.14)
    return z


def energy(p, z):
    """1/2 v^T M v + 1/2 x^T K x of the state z = (x, v) (six entries)."""
    m, k, _ = kernel.matrices(p)
    n = len(m)
    x, v = np.asarray(z[:n]), np.asarray(z[3:3 + n])
    return 0.5 * v @ (np.array(m) * v) + 0.5 * x @ np.array(k) @ x


def kappa(p, h):
    """Round-off amplification of one step's map in energy coordinates: ||h A||_inf for the
    exact map (its scaling and squaring takes ~log2 of it squarings) or the condition
    1 + beta h^2 omega_max^2 of M + gamma h C + beta h^2 K for Newmark, times
    omega_max / omega_min (the change to energy coordinates weighs x by omega)."""
    m, k, _ = kernel.matrices(p)
    w2 = np.sort(np.linalg.eigvals(np.linalg.solve(np.diag(m), k)).real)
    spread = math.sqrt(w2[-1] / w2[0])
    if p["integrator"] == interface.EXACT:
        a, _ = state_space(p)
        return max(1.0, h * np.abs(a).sum(axis=1).max()) * spread
    return (1.0 + p["newmark_beta"] * h * h * w2[-1]) * spread


def energy_coordinates(p, phi):
    """Phi in coordinates y = (L^T x, M^1/2 v), K = L L^T, where |y|^2 / 2 is the energy."""
    m, k, _ = kernel.matrices(p)
    n = len(m)
    idx = list(range(n)) + [3 + i for i in range(n)]
    d = np.zeros((2 * n, 2 * n))
    d[:n, :n] = np.linalg.cholesky(np.array(k)).T
    d[n:, n:] = np.diag(np.sqrt(m))
    return d @ np.array(phi)[np.ix_(idx, idx)] @ np.linalg.inv(d)


@settings(FAST, max_examples=200)
@given(p=physical_parameters(), h=STEP)
def test_exact_map_equals_scipy_expm(p, h):
    phi, gamma = kernel.exact_map(p, h)
    a, b = state_space(p)
    aug = np.zeros((7, 7))
    aug[:6, :6], aug[:6, 6] = a * h, b * h
    ref = expm(aug)[:6]
    got = np.column_stack([np.array(phi), np.array(gamma)])
    assert np.max(np.abs(got - ref)) <= 1e-9 * np.max(np.abs(ref))


@settings(FAST, max_examples=100)
@given(p=physical_parameters(damped=False), h=STEP, integrator=st.sampled_from([1, 2]),
       seed=st.integers(0, 2**32 - 1))
def test_undamped_free_vibration_conserves_energy(p, h, integrator, seed):
    """Exact map and average-acceleration Newmark (gamma 1/2, beta 1/4) conserve the energy of
    the undamped system: to 1e-9 over 1000 steps of up to 0.1 s (a search for the worst case
    found 2.3e-10); for longer steps each step may change it by round-off, which grows with
    the step (kappa). Over masses and stiffnesses within a factor 100 of Table 22.2 the worst
    cases found drifted 8.3 n eps kappa (hypothesis) and 8.0 (300 random draws); the bound
    allows 32, while a wrong integrator drifts by O(h^2) or O(1)."""
    p = dict(p, integrator=integrator)
    step = kernel.Kernel(p).stepper(h)
    buf = [0.0] * kernel.N_OUTPUTS
    buf[:6] = initial_state(seed, p).tolist()
    e0 = energy(p, buf[:6])
    n = 1000
    tol = 1e-9 if h <= 0.1 else max(1e-9, 32 * n * EPS * kappa(p, h))
    for i in range(1, n + 1):
        step(buf, 0, 0.0)
        if i % 100 == 0:
            drift = abs(energy(p, buf[:6]) - e0) / e0
            assert drift <= tol, (i, drift, tol)


@settings(FAST, max_examples=100)
@given(p=physical_parameters(), h=STEP, integrator=st.sampled_from([1, 2]),
       seed=st.integers(0, 2**32 - 1))
def test_damped_response_stays_bounded(p, h, integrator, seed):
    """With damping (or without) the energy cannot grow: in energy coordinates the one-step
    map has a 2-norm of at most 1 (so every later state is bounded by the initial energy), up
    to the map's round-off, and the stepper's states, run for 300 steps, never exceed the
    initial energy by more than that round-off."""
    p = dict(p, integrator=integrator)
    phi, _ = kernel.substep_map(p, h)
    per_step = 8 * EPS * kappa(p, h)  # the worst case found: 2.2 eps kappa per step
    # the norm can exceed 1 by round-off in its least-damped direction: 11 eps kappa found
    assert np.linalg.norm(energy_coordinates(p, phi), 2) <= 1.0 + max(1e-12, 64 * EPS *
                                                                      kappa(p, h))
    step = kernel.Kernel(p).stepper(h)
    buf = [0.0] * kernel.N_OUTPUTS
    buf[:6] = initial_state(seed, p).tolist()
    e0 = energy(p, buf[:6])
    n = 300
    bound = e0 * (1.0 + max(1e-9, n * per_step))
    for _ in range(n):
        step(buf, 0, 0.0)
        assert all(math.isfinite(x) for x in buf)
        assert energy(p, buf[:6]) <= bound


@settings(FAST, max_examples=150)
@given(p=physical_parameters(), h=STEP, gamma=st.floats(0.5, 1.0),
       beta_over=st.floats(0.0, 0.5), substeps=st.integers(1, 4))
def test_newmark_family_is_unconditionally_stable(p, h, gamma, beta_over, substeps):
    """Every Newmark parameter pair the FMU accepts (2 beta >= gamma >= 1/2) has a spectral
    radius of at most 1 for any step. (Its energy is not monotone for gamma > 1/2: at
    omega h = 1000 a transient can reach (omega h)^2 times the initial energy before it
    decays, so only the average-acceleration method is held to the energy bound above.)"""
    p = dict(p, integrator=2, newmark_gamma=gamma, newmark_beta=gamma / 2 + beta_over,
             substeps=substeps)
    phi, _ = kernel.substep_map(p, h)  # one internal step of h / substeps
    rho = max(abs(np.linalg.eigvals(energy_coordinates(p, phi))))
    assert rho <= 1.0 + 1e-9


# ==============================================================================================
# FMU fixtures and helpers
# ==============================================================================================

@pytest.fixture(scope="module")
def reference(fmu_path, unzipped):
    """Outputs of a plain 60-step run in a fresh instance: what every later instance must give."""
    with FmuRunner(fmu_path, "reference", unzipped) as r:
        return r.run(ACCEL, 0.02, OUTS)


def fresh_instance_works(fmu_path, unzipped, reference):
    with FmuRunner(fmu_path, "after", unzipped) as r:
        assert np.array_equal(r.run(ACCEL, 0.02, OUTS), reference)


def logged(r, *words):
    return any(all(w in m for w in words) for _, _, m in r.messages)


def outputs(r):
    return np.array(r.fmu.getReal([r.vr(o) for o in OUTS]))


def steps(r, accel, t0=0.0, h=0.02):
    vin = [r.vr("ground_acceleration")]
    for i, u in enumerate(accel):
        r.fmu.setReal(vin, [float(u)])
        assert r.do_step_status(t0 + i * h, h) == 0
    return outputs(r)


# ==============================================================================================
# Abuse
# ==============================================================================================

@pytest.mark.parametrize("integrator", [1, 2])
def test_absurd_amplitudes_are_finite_and_linear(fmu_path, unzipped, integrator):
    params = {"integrator": integrator, "substeps": 2}
    with FmuRunner(fmu_path, "amplitude", unzipped) as r:
        unit = r.run(ACCEL, 0.02, OUTS, params=params)
        big = r.run(np.array(ACCEL) * 1e6, 0.02, OUTS, params=params)
        binary = r.run(np.array(ACCEL) * 2.0**20, 0.02, OUTS, params=params)
    assert np.all(np.isfinite(big)) and np.max(np.abs(big)) > 1e5
    scale = np.max(np.abs(unit), axis=0)  # per output, so every column is checked
    assert np.all(np.abs(big - 1e6 * unit) <= 1e-12 * 1e6 * scale)
    # a power of two scales every rounding with it: bit-exact linearity
    assert np.array_equal(binary, 2.0**20 * unit)


DISCARDED_STEPS = [
    (0.0, {}, "communication step size 0.0 must be positive and finite"),
    (-0.02, {}, "communication step size -0.02 must be positive and finite"),
    (-1.0, {}, "communication step size -1.0 must be positive and finite"),
    (math.nan, {}, "communication step size nan must be positive and finite"),
    (math.inf, {}, "communication step size inf must be positive and finite"),
    (1.7e308, {}, "communication step size 1.7e+308 is unusable: its discrete map cannot"),
    (1e300, {"integrator": 2}, "communication step size 1e+300 is unusable: its discrete map "
                               "is not finite"),
]


@pytest.mark.parametrize("h,params,message", DISCARDED_STEPS,
                         ids=["zero", "negative", "minus-one", "nan", "inf", "huge-exact",
                              "huge-newmark"])
def test_unusable_step_size_is_discarded_and_the_run_goes_on(fmu_path, unzipped, h, params,
                                                             message):
    """fmi2Discard with a log line, nothing changes, and the master can go on with a good
    step exactly as if the bad call had not happened."""
    with FmuRunner(fmu_path, "uninterrupted", unzipped) as r:
        r.initialize(params)
        expected = steps(r, ACCEL[:10])
    with FmuRunner(fmu_path, "bad-step", unzipped) as r:
        r.initialize(params)
        before = steps(r, ACCEL[:5])
        r.fmu.setReal([r.vr("ground_acceleration")], [ACCEL[5]])
        assert r.do_step_status(0.1, h) == 2  # fmi2Discard
        assert logged(r, "fmi2DoStep at t = 0.1", message), r.messages
        assert np.array_equal(outputs(r), before)
        assert np.array_equal(steps(r, ACCEL[5:10], t0=0.1), expected)


def test_parameters_without_a_finite_map_discard_the_step(fmu_path, unzipped, reference):
    """newmark_beta = 1e308 passes the parameter check (2 beta >= gamma >= 1/2), but
    beta h^2 K overflows: the step is discarded with a log line (it used to return NaN
    outputs with fmi2OK)."""
    r = FmuRunner(fmu_path, "beta", unzipped)
    r.initialize({"integrator": 2, "newmark_beta": 1e308})
    r.fmu.setReal([r.vr("ground_acceleration")], [1.0])
    assert r.do_step_status(0.0, 0.02) == 2
    assert logged(r, "communication step size 0.02 is unusable: its discrete map is not finite")
    assert np.all(outputs(r) == 0.0)
    r.close()
    fresh_instance_works(fmu_path, unzipped, reference)


@pytest.mark.parametrize("when", ["instantiated", "initialisation", "terminated"])
@pytest.mark.parametrize("h", [0.02, -1.0])
def test_do_step_outside_the_step_state_is_discarded(fmu_path, unzipped, reference, when, h):
    r = FmuRunner(fmu_path, "early", unzipped)
    try:
        if when != "instantiated":
            r.fmu.setupExperiment(startTime=0.0)
            r.fmu.enterInitializationMode()
        if when == "terminated":
            r.fmu.exitInitializationMode()
            steps(r, ACCEL[:3])
            r.fmu.terminate()
        assert r.do_step_status(0.0, h) == 2
        state = {"instantiated": "instantiated", "terminated": "terminated"}.get(
            when, "initialisation")
        assert logged(r, f"called in the {state} state"), r.messages
    finally:
        r.fmu.freeInstance()
    fresh_instance_works(fmu_path, unzipped, reference)


# (what, call(r) raising FMICallException, words of the log line)
REFUSED_CALLS = [
    ("getReal unknown", lambda r: r.fmu.getReal([10_000]),
     ("fmi2GetReal", "[10000]", "not Real variables")),
    ("setReal unknown", lambda r: r.fmu.setReal([10_000], [1.0]),
     ("fmi2SetReal", "[10000]", "not Real variables")),
    ("getInteger unknown", lambda r: r.fmu.getInteger([10_000]),
     ("fmi2GetInteger", "[10000]", "not Integer variables")),
    ("setInteger unknown", lambda r: r.fmu.setInteger([10_000], [1]),
     ("fmi2SetInteger", "[10000]", "not Integer variables")),
    ("getBoolean unknown", lambda r: r.fmu.getBoolean([10_000]),
     ("fmi2GetBoolean", "[10000]", "not Boolean variables")),
    ("setBoolean unknown", lambda r: r.fmu.setBoolean([10_000], [True]),
     ("fmi2SetBoolean", "[10000]", "not Boolean variables")),
    ("getString", lambda r: r.fmu.getString([r.vr("ground_acceleration")]),
     ("fmi2GetString", "not String variables")),
    ("setString", lambda r: r.fmu.setString([r.vr("ground_acceleration")], ["1"]),
     ("fmi2SetString", "not String variables")),
    ("getInteger of a Real", lambda r: r.fmu.getInteger([r.vr("structure.acceleration")]),
     ("fmi2GetInteger", "not Integer variables")),
    ("getReal of a Boolean", lambda r: r.fmu.getReal([r.vr("fixed_base")]),
     ("fmi2GetReal", "not Real variables")),
    ("getReal mixed", lambda r: r.fmu.getReal([r.vr("structure.acceleration"), 10_000]),
     ("fmi2GetReal", "[10000]", "not Real variables")),
    ("setInteger on the Real input", lambda r: r.fmu.setInteger(
        [r.vr("ground_acceleration")], [1]), ("fmi2SetInteger", "not Integer variables")),
    ("setBoolean on a Real parameter", lambda r: r.fmu.setBoolean(
        [r.vr("equipment.mass")], [True]), ("fmi2SetBoolean", "not Boolean variables")),
    ("enterInitializationMode again", lambda r: r.fmu.enterInitializationMode(),
     ("fmi2EnterInitializationMode", "called in the step state")),
    ("exitInitializationMode again", lambda r: r.fmu.exitInitializationMode(),
     ("fmi2ExitInitializationMode", "called in the step state")),
]


@pytest.mark.parametrize("call,words", [c[1:] for c in REFUSED_CALLS],
                         ids=[c[0] for c in REFUSED_CALLS])
def test_refused_call_is_fatal_with_a_log_line_and_the_process_goes_on(fmu_path, unzipped,
                                                                       reference, call, words):
    """pythonfmu 0.7.0 reports a refusal (an exception) as fmi2Fatal, the closest it gets to
    FMI's fmi2Error; the host frees the instance and the next one works normally."""
    r = FmuRunner(fmu_path, "abuse", unzipped)
    r.initialize()
    steps(r, ACCEL[:3])
    with pytest.raises(FMICallException) as err:
        call(r)
    assert err.value.status == 4
    assert logged(r, *words), r.messages
    r.fmu.freeInstance()
    fresh_instance_works(fmu_path, unzipped, reference)


def test_setting_a_real_on_an_integer_parameter_is_refused(fmu_path, unzipped, reference):
    r = FmuRunner(fmu_path, "abuse", unzipped)
    r.fmu.setupExperiment(startTime=0.0)
    r.fmu.enterInitializationMode()
    with pytest.raises(FMICallException) as err:
        r.fmu.setReal([r.vr("integrator")], [2.0])
    assert err.value.status == 4
    assert logged(r, "fmi2SetReal", f"[{r.vr('integrator')}]", "not Real variables")
    r.fmu.freeInstance()
    fresh_instance_works(fmu_path, unzipped, reference)


def test_raw_get_and_set_of_an_unknown_value_reference(fmu_path, unzipped, reference):
    """The raw C calls (no fmpy check): the status comes back as fmi2Fatal, no crash."""
    r = FmuRunner(fmu_path, "raw", unzipped)
    r.initialize()
    vr = (fmi2ValueReference * 1)(10_000)
    value = (fmi2Real * 1)(1.0)
    assert r._raw["fmi2GetReal"](r.fmu.component, vr, 1, value) == 4
    assert logged(r, "fmi2GetReal", "[10000]")
    r.fmu.freeInstance()
    r = FmuRunner(fmu_path, "raw", unzipped)
    r.initialize()
    assert r._raw["fmi2SetReal"](r.fmu.component, vr, 1, value) == 4
    assert logged(r, "fmi2SetReal", "[10000]")
    r.fmu.freeInstance()
    fresh_instance_works(fmu_path, unzipped, reference)


def test_a_state_that_is_not_one_is_refused(fmu_path, unzipped, reference):
    r = FmuRunner(fmu_path, "state", unzipped)
    r.initialize()
    state = r.fmu.deSerializeFMUstate(b"\xff not json at all")
    with pytest.raises(FMICallException) as err:
        r.fmu.setFMUstate(state)
    assert err.value.status == 4
    assert logged(r, "fmi2SetFMUstate: not a state of this FMU", "cannot be decoded")
    r.fmu.freeInstance()
    fresh_instance_works(fmu_path, unzipped, reference)


# ==============================================================================================
# State across processes
# ==============================================================================================

CHILD = r"""
import sys
import numpy as np
from isofmu.runner import FmuRunner
fmu, unzipped, blob, inputs, out = sys.argv[1:6]
outs = sys.argv[6].split(",")
accel = np.load(inputs)
with FmuRunner(fmu, "resumed", unzipped) as r:
    r.initialize()  # defaults: the state brings every value back, parameters included
    state = r.fmu.deSerializeFMUstate(open(blob, "rb").read())
    r.fmu.setFMUstate(state)
    r.fmu.freeFMUstate(state)
    vin, vrs = [r.vr("ground_acceleration")], [r.vr(o) for o in outs]
    rows = []
    for i, u in enumerate(accel):
        r.fmu.setReal(vin, [float(u)])
        r.fmu.doStep(2.0 + i * 0.02, 0.02)
        rows.append(r.fmu.getReal(vrs))
np.save(out, np.array(rows))
"""


@pytest.mark.parametrize("params", [{}, {"integrator": 2, "substeps": 3, "fixed_base": True}],
                         ids=["exact", "newmark-fixed-base"])
def test_serialized_state_continues_bit_identically_in_a_fresh_process(fmu_path, unzipped,
                                                                       tmp_path, params):
    accel = LONG_ACCEL
    with FmuRunner(fmu_path, "uninterrupted", unzipped) as r:
        expected = r.run(accel, 0.02, OUTS, params=params)[101:]  # after steps 100..159
    with FmuRunner(fmu_path, "first-half", unzipped) as r:
        r.initialize(params)
        steps(r, accel[:100])
        state = r.fmu.getFMUstate()
        (tmp_path / "state.bin").write_bytes(r.fmu.serializeFMUstate(state))
        r.fmu.freeFMUstate(state)
    np.save(tmp_path / "inputs.npy", accel[100:])
    subprocess.run([sys.executable, "-c", CHILD, str(fmu_path), str(unzipped),
                    str(tmp_path / "state.bin"), str(tmp_path / "inputs.npy"),
                    str(tmp_path / "out.npy"), ",".join(OUTS)], check=True, cwd=tmp_path,
                   timeout=120)
    got = np.load(tmp_path / "out.npy")
    assert got.shape == expected.shape and np.array_equal(got, expected)
    assert np.any(got != 0.0)


# ==============================================================================================
# Soak
# ==============================================================================================

@pytest.mark.slow
def test_1000_instantiate_run_free_cycles_keep_memory_flat(fmu_path, unzipped):
    """pythonfmu 0.7.0 keeps ~1.1 kB (about 12 small Python objects) per instantiation, which
    shows as 1.1-2.3 kB of resident memory per cycle (allocator granularity and fragmentation).
    The bounds, 8 kB and 20 memory blocks per cycle, are above that and far below what one
    leaked slave instance costs (43 kB and hundreds of blocks just instantiated)."""
    accel = np.loadtxt(ELCENTRO, delimiter=",", skiprows=1)[:50, 1]

    def cycle(i):
        with FmuRunner(fmu_path, f"soak{i}", unzipped) as r:
            return r.run(accel, 0.02, ["structure.acceleration", "base.displacement"],
                         params={"fixed_base": bool(i % 2)})

    first = [cycle(0), cycle(1)]
    for i in range(2, 100):  # warm-up: caches, allocator arenas
        cycle(i)
    gc.collect()
    rss0, blocks0, objects0, path0 = (rss(), sys.getallocatedblocks(), len(gc.get_objects()),
                                      list(sys.path))
    n = 1000
    for i in range(n):
        out = cycle(i)
        if i % 100 < 2:
            assert np.array_equal(out, first[i % 2]), i
    gc.collect()
    per_cycle = (rss() - rss0) / n
    blocks = (sys.getallocatedblocks() - blocks0) / n
    objects = (len(gc.get_objects()) - objects0) / n
    print(f"\nsoak: per instantiate/run/free cycle {per_cycle:.0f} B resident, {blocks:.1f} "
          f"Python memory blocks, {objects:.3f} garbage-collected objects")
    assert per_cycle <= 8192, per_cycle
    assert blocks <= 20, blocks         # ~12: the small objects pythonfmu keeps
    assert objects <= 1.1, objects      # the one MRO list pythonfmu keeps per instantiation
    assert sys.path == path0            # the FMU drops the path pythonfmu adds each time


@pytest.mark.slow
def test_a_million_steps_with_flat_memory(fmu_path, unzipped):
    """10^6 steps through the raw FMI calls, outputs read every 1000 steps: resident memory
    stays flat after the first 10^5 steps, and the state equals the kernel's own recurrence
    run on the host (the same code, so bit-identical)."""
    n, every = 10**6, 1000
    accel = (np.sin(np.arange(every) * 0.05) * 3.0).tolist()
    with FmuRunner(fmu_path, "million", unzipped) as r:
        r.initialize()
        set_real, get_real, do_step = (r._raw[k] for k in
                                       ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep"))
        comp = r.fmu.component
        in_vr = (fmi2ValueReference * 1)(r.vr("ground_acceleration"))
        out_vrs = (fmi2ValueReference * len(OUTS))(*[r.vr(o) for o in OUTS])
        value, buf = (fmi2Real * 1)(), (fmi2Real * len(OUTS))()
        samples, warm = [], None
        for i in range(n):
            value[0] = accel[i % every]
            set_real(comp, in_vr, 1, value)
            if do_step(comp, i * 0.02, 0.02, 1):
                pytest.fail(f"fmi2DoStep failed at step {i}: {r.messages}")
            if i % every == every - 1:
                assert get_real(comp, out_vrs, len(OUTS), buf) == 0
                samples.append(list(buf))
                if i + 1 == n // 10:
                    gc.collect()
                    warm = rss()
        gc.collect()
        growth = rss() - warm
    print(f"\nmillion steps: resident memory grew {growth} B from step 1e5 to 1e6")
    assert growth <= 256 * 1024, growth
    samples = np.array(samples)
    assert np.all(np.isfinite(samples))
    host = kernel.Kernel({}).stepper(0.02)
    state = [0.0] * kernel.N_OUTPUTS
    for i in range(n):
        host(state, 0, accel[i % every])
    assert np.array_equal(samples[-1], state)


# ==============================================================================================
# Scenario and record parsers
# ==============================================================================================

AT2 = ("PEER NGA STRONG MOTION DATABASE RECORD\nrobustness test\n"
       "ACCELERATION TIME SERIES IN UNITS OF G\nNPTS=   12, DT=   0.0100 SEC\n"
       "  0.0100000E+00  0.2000000E-01 -0.3000000E-01  0.1000000E-01  0.0000000E+00\n"
       " -0.1000000E-01  0.5000000E-02  0.2000000E-01 -0.2000000E-01  0.1000000E-01\n"
       "  0.3000000E-02 -0.1000000E-02\n")
CSV = "time_s,accel_m_s2\n" + "".join(f"{0.01 * i:.2f},{0.1 * math.sin(i):.6f}\n"
                                      for i in range(12))
COLUMN = "# ground acceleration\n" + "".join(f"{0.1 * math.cos(i):.6f}\n" for i in range(12))
RECORDS = {"csv": CSV, "at2": AT2, "column": COLUMN}

SCENARIOS = [
    """[scenario]
name = "record"
description = "a short record"
[model]
equipment.frequency_ratio = 0.2
structure.damping_ratio = 0.02
"bearing.stiffness" = 2.0e6
[ground_motion]
record = "rec.csv"
scale_to_pga = 3.0
start = 0.01
end = 0.1
pad_zeros = true
[simulation]
stop_time = 0.2
step = 0.01
integrator = "newmark"
substeps = 2
outputs = ["structure.acceleration", "base.displacement"]
[[case]]
name = "isolated"
[[case]]
name = "fixed"
fixed_base = true
[[expect]]
case = "fixed"
output = "structure.acceleration"
stat = "rms"
min = 0.0
max = 100.0
after = 0.05
why = "robustness"
""",
    """[ground_motion]
type = "white_noise"
rms = 0.7
duration = 2.0
dt = 0.01
seed = 3
envelope = { rise = 0.5, strong = 1.0, decay = 0.3 }
scale = 2.0
[simulation]
stop_time = 1.0
""",
    """[ground_motion]
type = "kanai_tajimi"
s0 = 0.01
omega_g = 15.0
zeta_g = 0.6
duration = 2.0
dt = 0.01
seed = 1
""",
    """[model]
integrator = 2
newmark_gamma = 0.6
newmark_beta = 0.35
[ground_motion]
type = "harmonic"
amplitude = 1.0
frequency = 2.46
duration = 2.0
dt = 0.01
ramp = 0.5
phase = 0.1
[[expect]]
output = "base.acceleration"
stat = "steady_amplitude"
max = 10.0
""",
    """[ground_motion]
type = "sine_sweep"
amplitude = 1.5
start_frequency = 1.0
end_frequency = 20.0
duration = 2.0
dt = 0.005
method = "linear"
""",
    """[ground_motion]
record = "rec.at2"
[simulation]
step = 0.01
""",
    """[ground_motion]
record = "rec.txt"
format = "column"
dt = 0.02
units = "g"
""",
    """[frequency_response]
frequencies = { from = 0.5, to = 70.0, count = 5, spacing = "log" }
amplitude = 1.0
settle = 5.0
measure = 2.0
points_per_period = 20
max_step = 0.05
[simulation]
outputs = ["base.acceleration"]
[[expect]]
output = "base.acceleration"
stat = "transmissibility_max_error"
max = 0.1
""",
]
# values a mutation writes in place of another: wrong types, huge, tiny, negative, non-finite
VALUES = ["0", "-1", "-0.0", "1e308", "-1e308", "1e-308", "5e-324", "1e300", "1e-300", "nan",
          "inf", "-inf", '"x"', '""', "true", "[]", "{}", '[1, "a"]', "[[1]]", "{ a = 1 }",
          "1979-05-27", "1e20", "1e9", "2147483648", "9" * 30, "-9" * 1, "1" + "0" * 400, "2.0",
          '"\\u0000"', '"a\\nb"', '"newmark"', "1.0", "2"]
# characters a mutation inserts: TOML syntax, control characters, line separators
CHARS = list("[]{}=\"'#.,\\\n\t\x00 0123456789e-+") + ["\u2028", "\x85", "é"]


@st.composite
def mutated(draw, text):
    lines = text.splitlines()
    for _ in range(draw(st.integers(1, 4))):
        if not lines:
            break
        i = draw(st.integers(0, len(lines) - 1))
        op = draw(st.sampled_from(["delete char", "delete line", "swap values", "set value",
                                   "duplicate line", "truncate", "insert char"]))
        line = lines[i]
        if op == "delete char" and line:
            j = draw(st.integers(0, len(line) - 1))
            lines[i] = line[:j] + line[j + 1:]
        elif op == "delete line":
            del lines[i]
        elif op == "swap values":
            j = draw(st.integers(0, len(lines) - 1))
            if "=" in line and "=" in lines[j]:
                (ka, va), (kb, vb) = line.split("=", 1), lines[j].split("=", 1)
                lines[i], lines[j] = f"{ka}={vb}", f"{kb}={va}"
        elif op == "set value" and "=" in line:
            lines[i] = line.split("=", 1)[0] + "= " + draw(st.sampled_from(VALUES))
        elif op == "duplicate line":
            lines.insert(i, lines[draw(st.integers(0, len(lines) - 1))])
        elif op == "truncate":
            lines = lines[:i] + ([line[:draw(st.integers(0, len(line)))]] if line else [])
        elif op == "insert char":
            j = draw(st.integers(0, len(line)))
            lines[i] = line[:j] + draw(st.sampled_from(CHARS)) + line[j:]
    return "\n".join(lines) + "\n"


@st.composite
def broken_scenario(draw):
    return draw(mutated(draw(st.sampled_from(SCENARIOS))))


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    """A folder with the records the scenarios name."""
    d = tmp_path_factory.mktemp("robust")
    (d / "rec.csv").write_text(CSV)
    (d / "rec.at2").write_text(AT2)
    (d / "rec.txt").write_text(COLUMN)
    return d


def check_one_line(err, path):
    text = str(err)
    assert "\n" not in text and "\r" not in text and text.isprintable(), repr(text)
    assert text.startswith(str(path)), text


def load_or_error(path):
    """load(path): a Scenario, or the one-line error; never another exception or a warning."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            return load(path)
        except (ScenarioError, RecordError) as err:
            check_one_line(err, path)
            return err
        finally:
            assert not caught, [str(w.message) for w in caught]


def test_every_base_scenario_is_valid(workdir):
    """The mutations start from valid files (so the errors are the mutations' doing)."""
    for i, text in enumerate(SCENARIOS):
        (workdir / f"base{i}.toml").write_text(text)
        assert not isinstance(load_or_error(workdir / f"base{i}.toml"), Exception), i


@settings(FAST, max_examples=1000)
@given(text=broken_scenario())
def test_broken_scenario_loads_or_gives_one_line(workdir, text):
    path = workdir / "broken.toml"
    path.write_text(text, encoding="utf-8")
    load_or_error(path)


def run_cli(path, out, fmu):
    """isofmu run through cli.main: (exit code, stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["run", str(path), "--quiet", "--out", str(out), "--fmu", str(fmu)])
    return code, err.getvalue()


@settings(FAST, max_examples=60)
@given(text=broken_scenario())
def test_broken_scenario_through_the_cli_exits_2_with_one_line(workdir, fmu_path, text):
    path = workdir / "cli.toml"
    path.write_text(text, encoding="utf-8")
    if not isinstance(load_or_error(path), Exception):
        return  # a mutation that left a valid scenario: running it is the scenario tests' job
    out = workdir / "cli-out"
    code, err = run_cli(path, out, fmu_path)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"isofmu: error: {path}")
    assert not out.exists()


GOOD = '[ground_motion]\nrecord = "rec.csv"\n'
HARMONIC = ('[ground_motion]\ntype = "harmonic"\namplitude = 1.0\nfrequency = 2.0\n'
            'duration = {duration}\ndt = {dt}\n')
# each of these raised a traceback (or ran and wrote results before failing) before the fix
REGRESSIONS = [
    ("samples-memory", HARMONIC.format(duration=1e9, dt=1e-3),
     "[ground_motion] duration = 1000000000.0: needs 1e+12 samples"),
    ("samples-max-size", HARMONIC.format(duration=1e290, dt=1e-10), "needs 1e+300 samples"),
    ("samples-overflow", HARMONIC.format(duration=1e308, dt=1e-300), "needs inf samples"),
    ("steps-overflow", GOOD + "pad_zeros = true\n[simulation]\nstop_time = 1e308\n"
     "step = 1e-300\n", "[simulation] stop_time = 1e+308: needs inf steps"),
    ("integrator-list", GOOD + "[model]\nintegrator = [1, 2]\n",
     "[model] integrator = [1, 2]: must be"),
    ("integrator-float", GOOD + "[model]\nintegrator = 1.0\n",
     "[model] integrator = 1.0: must be"),
    ("substeps-int32", GOOD + "[simulation]\nsubsteps = 2147483648\n",
     "[simulation] substeps = 2147483648: must be <= 2147483647"),
    ("big-integer", HARMONIC.format(duration=2.0, dt="1" + "0" * 400),
     "dt = 1000000000000000000000"),
    ("kanai-tajimi-overflow", '[ground_motion]\ntype = "kanai_tajimi"\ns0 = 0.01\n'
     'omega_g = 1e200\nzeta_g = 0.6\nduration = 1.0\ndt = 0.01\n',
     "the kanai_tajimi motion cannot be generated"),
    ("scale-overflow", HARMONIC.format(duration=2.0, dt=0.01).replace(
        "amplitude = 1.0", "amplitude = 100.0") + "scale = 1e308\n",
     "[ground_motion] scale = 1e+308: the ground acceleration is not finite after scaling"),
    ("noise-overflow", '[ground_motion]\ntype = "white_noise"\nrms = 1e308\nduration = 2.0\n'
     'dt = 0.01\n', "[ground_motion]: the ground acceleration is not finite (the values "
     "overflow)"),
    ("newline-in-key", GOOD + '[model]\n"equipment.mass\\nx" = 1.0\n',
     '[model]: unknown key "equipment.mass\\nx"'),
    ("line-separator-in-output", GOOD + '[simulation]\noutputs = ["a\\u2028b"]\n',
     'unknown output "a\\u2028b"'),
    ("nul-in-record-name", '[ground_motion]\nrecord = "rec\\u0000.csv"\n', "cannot be read"),
    ("deep-nesting", "x = " + "[" * 2000 + "]" * 2000 + "\n", "nested too deeply"),
    ("record-in-g-overflows", '[ground_motion]\nrecord = "huge.txt"\ndt = 0.01\nunits = "g"\n',
     "sample 2 overflows when converted from g to m/s2"),
    ("record-duration-overflows", '[ground_motion]\nrecord = "long.txt"\ndt = 1e308\n'
     'units = "m/s2"\n', "the duration is not finite"),
    ("steady-amplitude-of-a-record", GOOD + '[[expect]]\noutput = "base.acceleration"\n'
     'stat = "steady_amplitude"\nmax = 1.0\n', "needs a harmonic [ground_motion]"),
    ("transmissibility-of-a-time-history", GOOD + '[[expect]]\noutput = "base.acceleration"\n'
     'stat = "transmissibility_max_error"\nmax = 1.0\n', "needs a [frequency_response]"),
    ("peak-in-a-frequency-response", '[frequency_response]\nfrequencies = [1.0]\n'
     '[simulation]\noutputs = ["base.peak_acceleration"]\n',
     "base.peak_acceleration has no steady-state amplitude"),
    ("peak-stat-in-a-frequency-response", '[frequency_response]\nfrequencies = [1.0]\n'
     'settle = 1.0\nmeasure = 1.0\n[[expect]]\noutput = "base.acceleration"\nmax = 1.0\n',
     "supports 'transmissibility_max_error' only"),
    ("frequency-response-steps", '[frequency_response]\nfrequencies = [1e300]\n',
     "the run at 1e+300 rad/s needs"),
]


def test_a_very_stiff_kanai_tajimi_filter_still_gives_a_finite_motion(workdir):
    """omega_g = 1e20 once made the filter's matrix exponential return inf - inf; with the
    kernel's balancing it is computed, and the motion is finite."""
    path = workdir / "kt.toml"
    path.write_text('[ground_motion]\ntype = "kanai_tajimi"\ns0 = 0.01\nomega_g = 1e20\n'
                    'zeta_g = 0.6\nduration = 1.0\ndt = 0.01\n')
    scenario = load_or_error(path)
    assert not isinstance(scenario, Exception), scenario
    assert np.all(np.isfinite(scenario.motion.accel))


@pytest.mark.parametrize("text,message", [r[1:] for r in REGRESSIONS],
                         ids=[r[0] for r in REGRESSIONS])
def test_broken_scenario_regressions(workdir, fmu_path, text, message):
    (workdir / "huge.txt").write_text("0.0\n1e308\n0.0\n")
    (workdir / "long.txt").write_text("0.0\n1.0\n0.0\n")
    path = workdir / "regression.toml"
    path.write_text(text, encoding="utf-8")
    err = load_or_error(path)
    assert isinstance(err, ScenarioError) and message in str(err), err
    out = workdir / "regression-out"
    code, stderr = run_cli(path, out, fmu_path)
    assert code == 2 and stderr.count("\n") == 1 and message in stderr, stderr
    assert not out.exists()


@st.composite
def broken_record(draw):
    kind = draw(st.sampled_from(sorted(RECORDS)))
    text = RECORDS[kind]
    if draw(st.booleans()):
        text = draw(mutated(text))
    else:  # truncated anywhere, or with a token replaced
        cut = draw(st.integers(0, len(text)))
        text = text[:cut]
        tokens = text.replace(",", " , ").split(" ")
        if tokens and draw(st.booleans()):
            i = draw(st.integers(0, len(tokens) - 1))
            tokens[i] = draw(st.sampled_from(["nan", "inf", "-inf", "1e400", "", "abc", "1e308",
                                              "-0", "0x10", "1_0", "١", "NPTS=", "DT="]))
        text = " ".join(tokens).replace(" , ", ",")
    dt = draw(st.one_of(st.just(0.01), st.floats(allow_nan=True, allow_infinity=True),
                        st.integers(-10, 10**400), st.none(), st.booleans()))
    units = draw(st.sampled_from(sorted(ACCELERATION_UNITS) + ["furlongs", "", None]))
    return kind, text, dt, units


@settings(FAST, max_examples=800)
@given(record=broken_record())
def test_broken_record_reads_or_gives_one_line(workdir, record):
    kind, text, dt, units = record
    path = workdir / f"broken.{ {'csv': 'csv', 'at2': 'at2', 'column': 'txt'}[kind] }"
    path.write_text(text, encoding="utf-8")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            rec = read_record(path, None, dt=dt, units=units)
        except RecordError as err:
            check_one_line(err, path)
        else:
            assert len(rec.time) >= 2 and len(rec.time) == len(rec.accel)
            assert rec.dt > 0 and math.isfinite(rec.dt)
            assert np.all(np.isfinite(rec.accel)) and np.all(np.isfinite(rec.time))
    assert not caught, [str(w.message) for w in caught]


@settings(FAST, max_examples=100)
@given(data=st.binary(max_size=300), fmt=st.sampled_from(["csv", "at2", "column"]))
def test_binary_garbage_is_a_record_error(workdir, data, fmt):
    path = workdir / "garbage.bin"
    path.write_bytes(data)
    try:
        read_record(path, fmt, dt=0.01, units="m/s2")
    except RecordError as err:
        check_one_line(err, path)


def test_errors_survive_pickling():
    """Sweep workers send errors back pickled; RecordError's three-argument __init__ broke
    that."""
    import pickle
    err = pickle.loads(pickle.dumps(RecordError("r.csv", 3, "bad\nvalue")))
    assert isinstance(err, RecordError) and str(err) == "r.csv:3: bad\\nvalue"
    err = pickle.loads(pickle.dumps(ScenarioError("s.toml: [model]: bad")))
    assert isinstance(err, ScenarioError) and str(err) == "s.toml: [model]: bad"

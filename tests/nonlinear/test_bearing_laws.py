"""The bearing laws in the kernel (fmu_src/bearings.py) against closed forms and limits, their
energy balance, their properties under hypothesis, and the FMUs' handling of them (state,
validation; the FMU tests run on both FMUs, and the native FMU's runs equal the pythonfmu
FMU's through fmpy).

Closed forms and limits: a rigid block on Coulomb friction under harmonic base motion (Den
Hartog's steady two-stop slip: slip starts where |a_g| = mu g, stops where the relative
velocity returns to zero, sticks until the next half period); mu = 0 is a free base (scipy
expm of eq. 22.11 with k_b = c_b = 0); a bilinear law with post-yield ratio 1 is the linear
bearing. Energy: input = kinetic + strain + viscous + dissipated, each integrated from the
kernel's outputs (Simpson) at a fine step, the dissipated part the bearing's own output."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import simpson
from scipy.optimize import brentq

from bearing_reference import G
from helpers import (FAST, LAW_EXAMPLES, law_example, logged, registered_laws, run_kernel,
                     simulate, step_run)
from isofmu.fmu import laws
from isofmu.fmu import kernel
from isofmu.fmu import model as fmu_model
from isofmu.fmu.structure_interface import OUTPUT_NAMES
from isofmu.engine.runner import FmuError, FmuRunner
from reference import TABLE_22_2, foh_response, mck

# the FMU tests of this module run on both FMUs (conftest.any_fmu)
from helpers import fmu_path_of_any as fmu_path  # noqa: E402,F401

COL = {name: i for i, name in enumerate(OUTPUT_NAMES)}
LEAD_RUBBER, SLIDER, PENDULUM, BOUC_WEN = (LAW_EXAMPLES[c] for c in (2, 3, 4, 5))


def test_every_law_has_test_parameters():
    """The generic tests below run over every registered law, with helpers.LAW_EXAMPLES."""
    assert sorted(LAW_EXAMPLES) == sorted(laws.LAWS)
    assert all(LAW_EXAMPLES[c]["bearing.model"] == c for c in laws.LAWS)


# -- closed forms and limits -----------------------------------------------------------------

def test_rigid_block_on_coulomb_friction_follows_den_hartogs_two_stop_slip():
    """A block (the base mat; the structure and equipment of 1e-9 of its mass, unattached)
    under a_g = A sin(w t), A = 1.2 mu g: per half period one slip from t_1 (A sin(w t_1) = mu g)
    to t_2 (relative velocity (A/w)(cos w t - cos w t_1) - mu g (t - t_1) back at 0), a stop,
    and the same slip back: x_b between -D and 0."""
    mu, w = 0.1, 2.0 * math.pi
    amp = 1.2 * mu * G
    th1 = math.asin(mu * G / amp)
    th2 = brentq(lambda th: math.cos(th) - math.cos(th1) + (mu * G / amp) * (th - th1),
                 th1 + 1e-6, th1 + math.pi)
    t1, t2 = th1 / w, th2 / w
    slip = ((amp / w**2) * (math.sin(th2) - math.sin(th1)) - (amp / w) * math.cos(th1) * (t2 - t1)
            + mu * G * (t2 - t1) ** 2 / 2.0)
    assert abs(amp * math.sin(th2)) < mu * G  # it sticks at t_2: two stops per period
    p = {"equipment.mass": 1e-6, "structure.mass": 1e-6, "base.mass": 1000.0,
         "equipment.stiffness": 0.0, "structure.stiffness": 0.0, "equipment.damping": 0.0,
         "structure.damping": 0.0, "bearing.damping": 0.0, "bearing.model": 3,
         "bearing.friction_coefficient": mu}
    dt = 1e-3
    t = np.arange(0.0, 3.0 + dt / 2, dt)
    y = run_kernel(p, amp * np.sin(w * t), dt)
    x, state = y[:, COL["base.displacement"]], y[:, COL["bearing.slip_state"]]
    assert abs(x.min() / slip - 1.0) < 1e-3  # (slip < 0: the block lags the ground)
    assert x.max() < 1e-3 * abs(slip)  # ... and returns to where it started
    first = t[np.flatnonzero(state)[0]]  # the first sample after the slip began
    assert 0.0 <= first - t1 < dt + 1e-3 * t1
    stop = t[np.flatnonzero(state)[0] + np.argmax(state[np.flatnonzero(state)[0]:] == 0)]
    assert 0.0 <= stop - t2 < dt + 1e-3 * t2
    # friction's work: mu m g |slip| per slip, six slips in three periods
    energy = y[-1, COL["bearing.dissipated_energy"]]
    assert abs(energy / (6 * mu * (1000.0 + 2e-6) * G * abs(slip)) - 1.0) < 1e-3


def test_no_friction_is_a_free_base(elcentro_scaled):
    """mu = 0: no bearing force; the response is eq. 22.11's with k_b = c_b = 0 (scipy expm of
    the first-order hold) to 1e-9. A small mu departs from it by no more than friction's
    impulse allows: |sum m_i (v_i - v_i,free)| <= mu W t."""
    _, a = elcentro_scaled
    a = a[:500]
    free = dict(TABLE_22_2, **{"bearing.stiffness": 0.0, "bearing.damping": 0.0})
    x, v, acc = foh_response(*mck(free), a, 0.02)
    y = run_kernel({**free, **SLIDER, "bearing.friction_coefficient": 0.0}, a, 0.02)
    # (a free base translates with the ground's inertia: absolute accelerations stay near 0,
    # compared on the ground's scale)
    for got, ref, scale in ((y[:, :3], x, np.max(np.abs(x))), (y[:, 3:6], v, np.max(np.abs(v))),
                            (y[:, 6:9], acc, np.max(np.abs(a)))):
        assert np.max(np.abs(got - ref)) <= 1e-9 * scale
    mass = np.array([free["equipment.mass"], free["structure.mass"], free["base.mass"]])
    t = np.arange(len(a)) * 0.02
    for mu in (1e-6, 1e-4):
        y = run_kernel({**free, **SLIDER, "bearing.friction_coefficient": mu}, a, 0.02)
        departure = np.abs((y[:, 3:6] - v) @ mass)
        assert np.all(departure <= mu * mass.sum() * G * t * (1 + 1e-9) + 1e-9)
        assert np.max(departure) > 0.1 * mu * mass.sum() * G * t[-1]  # friction does act


def test_bilinear_with_post_yield_ratio_one_is_the_linear_bearing(elcentro_scaled):
    _, a = elcentro_scaled
    linear = run_kernel(TABLE_22_2, a, 0.02)
    bilinear = run_kernel(dict(TABLE_22_2, **{"bearing.model": 2, "bearing.post_yield_ratio": 1.0,
                                              "bearing.yield_force": 1e3}), a, 0.02)
    shared = COL["base.peak_displacement"] + 1
    peak = np.max(np.abs(linear[:, :shared]), axis=0)
    assert np.all(np.max(np.abs(bilinear[:, :shared] - linear[:, :shared]), axis=0)
                  <= 1e-12 * peak)
    assert np.all(bilinear[:, COL["bearing.dissipated_energy"]] == 0.0)


# -- energy balance --------------------------------------------------------------------------

def _stored(code, p, y):
    """The energy the bearing stores at the end of the run, from the law's textbook definition
    (not the kernel's): its linear spring and its hysteretic element."""
    x_b = y[-1, 2]
    f_b = y[-1, COL["bearing.force"]] - p["bearing.damping"] * y[-1, 5]
    W = (p["equipment.mass"] + p["structure.mass"] + p["base.mass"]) * G
    if code == 2:  # alpha k_1 spring, and the EPP element's (1 - alpha) k_1 spring
        alpha, k_1 = p["bearing.post_yield_ratio"], p["bearing.stiffness"]
        f_epp = f_b - alpha * k_1 * x_b
        return 0.5 * alpha * k_1 * x_b ** 2 + 0.5 * f_epp ** 2 / ((1 - alpha) * k_1)
    if code in (3, 4):  # the pendulum's W/R, the stick spring (none if rigid)
        k_lin = W / p["bearing.radius"] if code == 4 else 0.0
        k_p = p.get("bearing.stick_stiffness", 0.0)
        f_epp = f_b - k_lin * x_b
        return 0.5 * k_lin * x_b ** 2 + (0.5 * f_epp ** 2 / k_p if k_p > 0 else 0.0)
    if code == 5:  # alpha k_1 spring, and (1 - alpha) k_1 z^2 / (2 A) of Wen's element
        alpha, k_1 = p["bearing.post_yield_ratio"], p["bearing.stiffness"]
        z = x_b - y[-1, COL["bearing.plastic_displacement"]]
        return (0.5 * alpha * k_1 * x_b ** 2
                + 0.5 * (1 - alpha) * k_1 * z ** 2 / p.get("bearing.bouc_wen_a", 1.0))
    raise AssertionError(f"law {code}: give its stored energy here")


#: per law: the parameters over its example, and the step m-fold below the record's, so that
#: Simpson's rule resolves the kinks at stick and slip (the rigid slider's acceleration jumps)
ENERGY_CASES = {2: ({}, 4), 3: ({}, 32), 4: ({"bearing.stick_stiffness": 2e8}, 16), 5: ({}, 8)}


@pytest.mark.parametrize("code", registered_laws())
def test_energy_balance_over_el_centro(elcentro_scaled, code):
    """Input energy -int a_g (M r . v) dt = kinetic + strain + viscous + dissipated, to 1e-6 of
    the input, for every registered nonlinear law."""
    _, a = elcentro_scaled
    extra, m = ENERGY_CASES[code]
    p = dict(TABLE_22_2, **LAW_EXAMPLES[code], **extra)
    y = run_kernel(p, a, 0.02, m)
    t = np.arange(len(y)) * 0.02 / m
    ag = np.interp(t, np.arange(len(a)) * 0.02, a)
    x, v = y[:, :3], y[:, 3:6]
    mass = np.array([p["equipment.mass"], p["structure.mass"], p["base.mass"]])
    k_e, k_s, c_e, c_s = (p[n] for n in ("equipment.stiffness", "structure.stiffness",
                                         "equipment.damping", "structure.damping"))
    c_b = p["bearing.damping"]
    xe, xs, xb = x[-1]
    e_in = -simpson(ag * (v @ mass), x=t)
    kinetic = 0.5 * (v[-1] ** 2 @ mass)
    strain = 0.5 * k_e * (xe - xs) ** 2 + 0.5 * k_s * (xs - xb) ** 2 + _stored(code, p, y)
    viscous = simpson(c_e * (v[:, 0] - v[:, 1]) ** 2 + c_s * (v[:, 1] - v[:, 2]) ** 2
                      + c_b * v[:, 2] ** 2, x=t)
    dissipated = y[-1, COL["bearing.dissipated_energy"]]
    assert dissipated > 0.3 * e_in  # the bearing does dissipate
    assert abs(e_in - kinetic - strain - viscous - dissipated) <= 1e-6 * e_in


# -- properties ------------------------------------------------------------------------------

LAW = st.sampled_from([LEAD_RUBBER, SLIDER, PENDULUM,
                       dict(SLIDER, **{"bearing.stick_stiffness": 5e7}),
                       dict(PENDULUM, **{"bearing.stick_stiffness": 3e8})])


@settings(FAST, max_examples=15)
@given(law=LAW, mu=st.floats(1e-3, 0.2), m=st.integers(2, 7), seed=st.integers(0, 2**16),
       pga=st.floats(0.5, 8.0))
def test_the_exact_integrator_does_not_depend_on_the_step(law, mu, m, seed, pga):
    """Stick-slip at any step size: at the record's samples, the response with steps dt/m
    equals the one with steps dt (events are located inside the steps, not at their ends) to
    1e-7 of the peak, and is finite."""
    rng = np.random.default_rng(seed)
    a = np.cumsum(rng.normal(size=120))
    a = pga * a / np.max(np.abs(a))
    p = dict(TABLE_22_2, **law)
    if "bearing.friction_coefficient" in law:
        p["bearing.friction_coefficient"] = mu
    coarse = run_kernel(p, a, 0.02)
    fine = run_kernel(p, a, 0.02, m)[::m]
    assert np.all(np.isfinite(fine))
    names = ["base.displacement", "base.velocity", "bearing.force", "structure.acceleration",
             "bearing.dissipated_energy"]
    for name in names:
        ref = np.max(np.abs(coarse[:, COL[name]])) + 1e-300
        assert np.max(np.abs(fine[:, COL[name]] - coarse[:, COL[name]])) <= 1e-7 * ref, name


@settings(FAST, max_examples=30)
@given(law=LAW, h=st.floats(1e-3, 0.5), u=st.floats(-50.0, 50.0))
def test_no_nan_at_any_step_size_and_input(law, h, u):
    k = fmu_model.Model(dict(TABLE_22_2, **law))
    assert k.select(h) is None
    buf = [0.0] * len(OUTPUT_NAMES)
    for n in range(20):
        assert k.step(buf, 0, u * (-1) ** n, 0.0)
    assert all(math.isfinite(x) for x in buf)
    assert buf[COL["bearing.slip_state"]] in (-1.0, 0.0, 1.0)


# -- the FMU: state, validation, the native FMU ----------------------------------------------

@pytest.mark.parametrize("integrator", [1, 2])
@pytest.mark.parametrize("code", registered_laws())
def test_fmu_state_round_trips_continue_bit_identically(fmu_path, code, integrator):
    """Every registered nonlinear law, both integrators: a state got, serialized and set again
    continues bit for bit (the bearing's history lives in the outputs)."""
    rng = np.random.default_rng(3)
    accel = rng.normal(size=300) * 3.0
    with FmuRunner(fmu_path) as r:
        r.initialize(law_example(code, integrator))
        step_run(r, accel[:150])
        state = r.fmu.getFMUstate()
        blob = r.fmu.serializeFMUstate(state)
        first = step_run(r, accel[150:], t0=3.0)
        r.fmu.setFMUstate(state)
        again = step_run(r, accel[150:], t0=3.0)
        r.fmu.setFMUstate(r.fmu.deSerializeFMUstate(blob))
        third = step_run(r, accel[150:], t0=3.0)
    assert np.array_equal(first, again) and np.array_equal(first, third)
    assert np.any(first[:, COL["bearing.slip_state"]] != 0.0)  # it did yield / slide


@pytest.mark.parametrize("params,words", [
    ({"bearing.model": 6}, ["bearing.model = 6", "one of 1 (linear)", "5 (Bouc-Wen)"]),
    ({"bearing.model": 2, "bearing.yield_force": 0.0}, ["bearing.yield_force = 0.0", "positive"]),
    ({"bearing.model": 2, "bearing.post_yield_ratio": 1.5},
     ["bearing.post_yield_ratio = 1.5", "in [0, 1]"]),
    ({"bearing.model": 3, "bearing.friction_coefficient": -0.1},
     ["bearing.friction_coefficient = -0.1", ">= 0"]),
    ({"bearing.model": 4, "bearing.radius": 0.0}, ["bearing.radius = 0.0", "positive"]),
    ({"bearing.model": 3, "bearing.stick_stiffness": -1.0},
     ["bearing.stick_stiffness = -1.0", "non-negative"]),
    ({"bearing.model": 3, "integrator": 2}, ["bearing.stick_stiffness = 0.0", "integrator 2"]),
    ({"bearing.model": 2, "bearing.stiffness": 0.0}, ["bearing.stiffness = 0.0", "positive"]),
    ({"bearing.model": 5, "bearing.bouc_wen_n": 0.5}, ["bearing.bouc_wen_n = 0.5", "in [1, 20]"]),
    ({"bearing.model": 5, "bearing.bouc_wen_a": -1.0}, ["bearing.bouc_wen_a = -1.0", "positive"]),
    ({"bearing.model": 5, "bearing.bouc_wen_gamma": -0.5},
     ["bearing.bouc_wen_gamma = -0.5", "> -beta = -0.5", "beta + gamma > 0"]),
    # issue 20: beta + gamma > 0 alone let z grow without bound (dissipating -8.6e8 J)
    ({"bearing.model": 5, "bearing.bouc_wen_beta": -10.0, "bearing.bouc_wen_gamma": 10.5},
     ["bearing.bouc_wen_gamma = 10.5", "<= beta = -10.0", "beta >= |gamma|"]),
    ({"bearing.model": 5, "bearing.bouc_wen_beta": 0.3, "bearing.bouc_wen_gamma": 0.6},
     ["bearing.bouc_wen_gamma = 0.6", "<= beta = 0.3", "negative energy"]),
])
def test_bad_bearing_parameters_fail_initialisation_with_one_line(fmu_path, params, words):
    with FmuRunner(fmu_path) as r:
        with pytest.raises(FmuError) as err:
            r.initialize(params)
        assert err.value.function == "fmi2ExitInitializationMode"
        assert logged(r, *words)
    message = str(pytest.raises(kernel.ParameterError, fmu_model.Model, params).value)
    assert "\n" not in message and all(w in message for w in words), message


def _violation(code, check):
    """A parameter set of the law's example that fails ``check`` and none before it: the value
    at an open bound or past a closed one, NaN for a finiteness check; (params, message)."""
    p = dict(law_example(code, 2 if check.when else 1))
    for name, _, value in check.when:  # the check's conditions hold
        if name != "integrator":
            p[name] = value if name == check.name else p.get(name, 0.05)
    full = {v.name: v.start for v in laws_parameters()}
    full.update(TABLE_22_2)
    full.update(p)
    if check.bound:
        value = -full[check.bound] - 1.0
    elif check.upper:
        value = full[check.upper] + 1.0
    elif check.low is not None:
        value = check.low if check.open_low else check.low - 1.0
    elif check.high is not None:
        value = check.high + 1.0
    else:
        value = math.nan
    if check.when:
        value = full[check.name]  # the condition itself is the failure (a rigid stick)
    p[check.name] = value
    low = -full[check.bound] if check.bound else None
    high = full[check.upper] if check.upper else None
    text = "a finite number" if value != value else \
        check.text.replace("{bound}", repr(low)).replace("{upper}", repr(high))
    return p, f"parameter {check.name} = {value!r} is invalid: it must be {text}"


def laws_parameters():
    from isofmu.fmu.structure_interface import PARAMETERS
    return PARAMETERS


@pytest.mark.parametrize("code,index", [(c, i) for c in laws.LAWS
                                        for i in range(len(laws.LAWS[c].checks))])
def test_every_check_of_every_law_refuses_with_its_message(fmu_path, code, index):
    """Each registered law's checks (data in fmu_src/laws.py, interpreted by laws.validate and
    by the C twin from the generated law table): a value that fails one fails initialisation
    of both FMUs and the Python model with that check's one line."""
    p, message = _violation(code, laws.LAWS[code].checks[index])
    assert str(pytest.raises(kernel.ParameterError, fmu_model.Model, p).value) == message
    with FmuRunner(fmu_path) as r:
        with pytest.raises(FmuError) as err:
            r.initialize(p)
        assert err.value.function == "fmi2ExitInitializationMode"
        assert logged(r, message)


def test_a_linear_bearing_ignores_the_other_laws_parameters(fmu_path):
    """Law 1 is eq. 22.11 whatever the nonlinear laws' parameters say (and bit-identical)."""
    accel = np.random.default_rng(5).normal(size=50)
    with FmuRunner(fmu_path) as r:
        plain = r.run(accel, 0.02, OUTPUT_NAMES)
    with FmuRunner(fmu_path) as r:
        other = r.run(accel, 0.02, OUTPUT_NAMES, params={"bearing.friction_coefficient": 0.3,
                                                         "bearing.yield_force": 1.0})
    assert np.array_equal(plain, other)


@pytest.mark.parametrize("integrator", [1, 2])
@pytest.mark.parametrize("code", registered_laws())
def test_the_native_fmu_equals_the_pythonfmu_fmu_through_fmpy(pythonfmu_path, native_fmu_path,
                                                              elcentro_scaled, code, integrator):
    """Each law under El Centro, both integrators (Newmark with a finite stick for the sliding
    laws), driven by fmpy's simulate_fmu: the C port (fmu_src/native/bearings.c) runs the
    Python law's algorithm operation for operation, so every output agrees to 1e-12 of its
    peak (it is bit-identical here; the bound leaves room for another libm's pow)."""
    t, a = elcentro_scaled
    params = law_example(code, integrator)
    names = list(OUTPUT_NAMES)
    py = simulate(pythonfmu_path, t[:1001], a[:1001], 0.02, outputs=names, **params)
    nat = simulate(native_fmu_path, t[:1001], a[:1001], 0.02, outputs=names, **params)
    assert np.any(py["bearing.slip_state"] != 0.0)  # it yielded / slid
    for name in names:
        peak = np.max(np.abs(py[name]))
        assert np.max(np.abs(nat[name] - py[name])) <= 1e-12 * max(peak, 1e-300), name

"""The Bouc-Wen bearing law (bearing.model 5, fmu_src/laws.py's BoucWen) against
independent references: scipy's DOP853 on the same equations written here from their textbook
form (eq. 22.11 with the bearing force alpha k_1 x_b + (1 - alpha) k_1 z + c_b v_b and Wen's
z' = v_b (A - |z/D_y|^n (gamma + beta sgn(v_b z)))), the energy balance, the bound |z| <= z_max,
and its properties (no NaN, state round trips; the OpenSees comparison is in
test_bearings_opensees.py, the native twin in tests/kernel/test_native_kernel.py)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import simpson, solve_ivp

from helpers import FAST, run_kernel
from isofmu.fmu import model as fmu_model
from isofmu.fmu.structure_interface import OUTPUT_NAMES
from reference import TABLE_22_2, mck

COL = {name: i for i, name in enumerate(OUTPUT_NAMES)}
#: the lead-rubber bearing of scenarios/elcentro_bearings.toml as a smooth law
BOUC_WEN = {"bearing.model": 5, "bearing.stiffness": 2.546e7, "bearing.post_yield_ratio": 0.1,
            "bearing.yield_force": 2.196e5, "bearing.damping": 0.0}
SHAPES = {"n=1, beta=gamma": {},
          "n=2.5, beta>gamma, damped": {"bearing.bouc_wen_n": 2.5, "bearing.bouc_wen_beta": 0.7,
                                         "bearing.bouc_wen_gamma": 0.3,
                                         "bearing.damping": 2.0e4},
          # (was gamma > beta = 0.3, gamma 0.6: outside the admissible range since issue 20)
          "A=0.8, gamma<0": {"bearing.bouc_wen_a": 0.8, "bearing.bouc_wen_beta": 0.6,
                             "bearing.bouc_wen_gamma": -0.2}}


def scipy_reference(p, samples, dt):
    """DOP853 (rtol 1e-11) of M x'' + C x' + K_lin x + e_b (1 - alpha) k_1 z = -M 1 a_g with
    Wen's z' and the record linear between samples: x, v, z at the samples."""
    alpha, k_1 = p["bearing.post_yield_ratio"], p["bearing.stiffness"]
    a, beta = p.get("bearing.bouc_wen_a", 1.0), p.get("bearing.bouc_wen_beta", 0.5)
    gamma, n = p.get("bearing.bouc_wen_gamma", 0.5), p.get("bearing.bouc_wen_n", 1.0)
    d_y = p["bearing.yield_force"] / k_1
    M, K, C = mck(dict(p, **{"bearing.stiffness": alpha * k_1}))
    minv = 1.0 / np.diag(M)
    t_rec = np.arange(len(samples)) * dt

    def rhs(t, y):
        x, v, z = y[:3], y[3:6], y[6]
        force = K @ x + C @ v
        force[2] += (1.0 - alpha) * k_1 * z
        ag = np.interp(t, t_rec, samples)
        dz = v[2] * (a - abs(z / d_y) ** n * (gamma + beta * np.sign(v[2] * z)))
        return np.concatenate([v, -minv * force - ag, [dz]])

    sol = solve_ivp(rhs, (0.0, t_rec[-1]), np.zeros(7), method="DOP853", t_eval=t_rec,
                    rtol=1e-11, atol=1e-14, max_step=dt / 2)
    assert sol.success
    return sol.y.T


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_the_exact_integrator_equals_scipy_dop853_on_el_centro(elcentro_scaled, shape):
    """The first 12 s of El Centro (its strong motion): displacements, velocities and z
    (from x_b - x_p) to 1e-5 of their peaks; the bearing force to 1e-5 of its peak."""
    _, a = elcentro_scaled
    a = a[:601]
    p = {**TABLE_22_2, **BOUC_WEN, **SHAPES[shape]}
    y = run_kernel(p, a, 0.02)
    ref = scipy_reference(p, a, 0.02)
    z = y[:, COL["base.displacement"]] - y[:, COL["bearing.plastic_displacement"]]
    got = np.column_stack([y[:, :6], z])
    peak = np.max(np.abs(ref), axis=0)
    assert np.all(np.max(np.abs(got - ref), axis=0) <= 1e-5 * peak), \
        np.max(np.abs(got - ref), axis=0) / peak
    alpha, k_1 = p["bearing.post_yield_ratio"], p["bearing.stiffness"]
    force = (alpha * k_1 * ref[:, 2] + (1 - alpha) * k_1 * ref[:, 6]
             + p["bearing.damping"] * ref[:, 5])
    assert np.max(np.abs(y[:, COL["bearing.force"]] - force)) <= 1e-5 * np.max(np.abs(force))
    beta, gamma = p.get("bearing.bouc_wen_beta", 0.5), p.get("bearing.bouc_wen_gamma", 0.5)
    a_bw, n_bw = p.get("bearing.bouc_wen_a", 1.0), p.get("bearing.bouc_wen_n", 1.0)
    z_max = (p["bearing.yield_force"] / k_1) * (a_bw / (beta + gamma)) ** (1 / n_bw)
    assert np.max(np.abs(ref[:, 6])) > 0.8 * z_max  # it does yield


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_energy_balance_over_el_centro(elcentro_scaled, shape):
    """Input -int a_g (M 1 . v) dt = kinetic + strain (springs, and the element's
    (1 - alpha) k_1 z^2 / (2 A)) + viscous + dissipated, to 1e-6 of the input (steps of dt/8,
    Simpson)."""
    _, a = elcentro_scaled
    p = {**TABLE_22_2, **BOUC_WEN, **SHAPES[shape]}
    m = 8
    y = run_kernel(p, a, 0.02, m)
    t = np.arange(len(y)) * 0.02 / m
    ag = np.interp(t, np.arange(len(a)) * 0.02, a)
    x, v = y[:, :3], y[:, 3:6]
    mass = np.array([p["equipment.mass"], p["structure.mass"], p["base.mass"]])
    alpha, k_1 = p["bearing.post_yield_ratio"], p["bearing.stiffness"]
    a_bw = p.get("bearing.bouc_wen_a", 1.0)
    k_e, k_s = p["equipment.stiffness"], p["structure.stiffness"]
    xe, xs, xb = x[-1]
    z = xb - y[-1, COL["bearing.plastic_displacement"]]
    e_in = -simpson(ag * (v @ mass), x=t)
    kinetic = 0.5 * (v[-1] ** 2 @ mass)
    strain = (0.5 * k_e * (xe - xs) ** 2 + 0.5 * k_s * (xs - xb) ** 2
              + 0.5 * alpha * k_1 * xb ** 2 + 0.5 * (1 - alpha) * k_1 * z ** 2 / a_bw)
    viscous = simpson(p["equipment.damping"] * (v[:, 0] - v[:, 1]) ** 2
                      + p["structure.damping"] * (v[:, 1] - v[:, 2]) ** 2
                      + p["bearing.damping"] * v[:, 2] ** 2, x=t)
    dissipated = y[-1, COL["bearing.dissipated_energy"]]
    assert dissipated > 0.3 * e_in
    assert abs(e_in - kinetic - strain - viscous - dissipated) <= 1e-6 * e_in


def test_newmark_converges_to_the_exact_integrator(elcentro_scaled):
    """Newmark-beta with the backward-Euler z (OpenSees' BoucWen update) at dt/16 is within
    2e-3 of the exact integrator's peaks, and closer than at dt (first-order in z)."""
    _, a = elcentro_scaled
    a = a[:601]
    p = dict(TABLE_22_2, **BOUC_WEN)
    exact = np.max(np.abs(run_kernel(p, a, 0.02)), axis=0)
    errors = []
    for m in (1, 16):
        newmark = np.max(np.abs(run_kernel(dict(p, integrator=2), a, 0.02, m)), axis=0)
        errors.append(max(abs(newmark[COL[n]] / exact[COL[n]] - 1) for n in
                          ("structure.acceleration", "base.displacement", "bearing.force")))
    assert errors[1] <= 2e-3 and errors[1] < errors[0] / 4, errors


LAWS = st.sampled_from([BOUC_WEN, dict(BOUC_WEN, **SHAPES["n=2.5, beta>gamma, damped"]),
                        dict(BOUC_WEN, **SHAPES["A=0.8, gamma<0"]),
                        dict(BOUC_WEN, **{"bearing.bouc_wen_n": 20.0})])


@settings(FAST, max_examples=12)
@given(law=LAWS, integrator=st.sampled_from([1, 2]), h=st.floats(1e-3, 0.2),
       pga=st.floats(0.5, 15.0), seed=st.integers(0, 2**16))
def test_no_nan_and_z_stays_within_its_bound(law, integrator, h, pga, seed):
    """Any step size and input: finite outputs, |z| <= z_max (the slip state within [-1, 1],
    to 1e-6), the dissipated energy never decreasing."""
    rng = np.random.default_rng(seed)
    a = np.cumsum(rng.normal(size=40))
    a = pga * a / np.max(np.abs(a))
    p = dict(TABLE_22_2, integrator=integrator, **law)
    k = fmu_model.Model(p)
    assert k.select(h) is None
    buf = [0.0] * len(OUTPUT_NAMES)
    energy = []
    for u in a:
        assert k.step(buf, 0, float(u), 0.0)
        assert np.all(np.isfinite(buf))
        assert abs(buf[COL["bearing.slip_state"]]) <= 1.0 + 1e-6
        energy.append(buf[COL["bearing.dissipated_energy"]])
    # (every admissible law: gamma > beta, which dissipated a negative energy while unloading,
    # is refused since issue 20)
    assert np.all(np.diff(energy) >= -1e-9 * max(energy[-1], 1e-300))

"""Kernel properties (hypothesis): the exact map against scipy's expm, energy conservation of
the undamped system, boundedness of the damped response and the stability of the Newmark
family, over parameter sets around Table 22.2 and steps of 1e-5 s to 10 s.

Numbers behind the bounds (2-core machine, pythonfmu 0.7.0, CPython 3.11):

* the kernel's exact map agrees with scipy's expm to 1e-10 of its largest entry for masses and
  stiffnesses within a factor 3 of Table 22.2 (the domain below); its own error grows with the
  number of squarings, about eps * ||h A||: 8.6e-10 at a corner of a factor 10 (h = 10 s) and
  4e-7 for mass ratios of 1e4, where scipy is still within 5e-11 of a 50-digit mpmath expm;
* undamped energy drifts by less than 1e-9 over 1000 steps of up to 0.1 s (2.3e-10 the worst
  case a search found; ~2e-11 for Table 22.2 at 0.02 s); longer steps amplify round-off
  (kappa below: ||h A|| for the exact map, the condition of M + beta h^2 K for Newmark),
  up to 1e-8 per 1000 steps at h = 10 s.
"""

import math

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.linalg import expm

from helpers import FAST, GROUPS
from isofmu.fmu import kernel
from isofmu.fmu import model as fmu_model
from isofmu.fmu import structure_interface as interface

EPS = np.finfo(float).eps

STIFF_MASS = tuple(GROUPS.values())  # (stiffness, mass, damping) of each pair
FACTOR = 100.0  # masses and stiffnesses within this factor of Table 22.2 (log-uniform)


@st.composite
def physical_parameters(draw, damped=True):
    """A valid parameter set around Table 22.2: every mass and stiffness within a factor 100,
    damping ratios 0-30 % (or none), isolated or fixed base; within the conditioning bound
    (issue 20: a corner of the factor 100, a 30 kg equipment on 8e8 N/m over a 0.025 rad/s
    isolation, is 4.3e8 times as stiff as its slowest mode, and refused)."""
    p = dict(interface.DEFAULTS)
    for k, m, c in STIFF_MASS:
        for name in (k, m):
            p[name] = interface.DEFAULTS[name] * FACTOR ** draw(st.floats(-1.0, 1.0))
    for k, m, c in STIFF_MASS:
        zeta = draw(st.floats(0.0, 0.3)) if damped else 0.0
        p[c] = 2.0 * zeta * math.sqrt(p[k] * p[m])
    p["fixed_base"] = draw(st.booleans())
    try:
        fmu_model.validate(p)
    except kernel.ParameterError:
        assume(False)
    return p


STEP = st.floats(-5.0, 1.0).map(lambda e: 10.0 ** e)  # 1e-5 s .. 10 s, log-uniform


def state_space(p):
    a, b = kernel.state_space(p)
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
    phi, gamma, _ = kernel.exact_map(p, h)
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
    step = fmu_model.Model(p).stepper(h)
    buf = [0.0] * kernel.N_OUTPUTS
    buf[:6] = initial_state(seed, p).tolist()
    e0 = energy(p, buf[:6])
    n = 1000
    tol = 1e-9 if h <= 0.1 else max(1e-9, 32 * n * EPS * kappa(p, h))
    for i in range(1, n + 1):
        step(buf, 0, 0.0, 0.0)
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
    phi, _, _ = kernel.substep_map(p, h)
    per_step = 8 * EPS * kappa(p, h)  # the worst case found: 2.2 eps kappa per step
    # the norm can exceed 1 by round-off in its least-damped direction: 11 eps kappa found
    assert np.linalg.norm(energy_coordinates(p, phi), 2) <= 1.0 + max(1e-12, 64 * EPS *
                                                                      kappa(p, h))
    step = fmu_model.Model(p).stepper(h)
    buf = [0.0] * kernel.N_OUTPUTS
    buf[:6] = initial_state(seed, p).tolist()
    e0 = energy(p, buf[:6])
    n = 300
    bound = e0 * (1.0 + max(1e-9, n * per_step))
    for _ in range(n):
        step(buf, 0, 0.0, 0.0)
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
    phi, _, _ = kernel.substep_map(p, h)  # one internal step of h / substeps
    rho = max(abs(np.linalg.eigvals(energy_coordinates(p, phi))))
    assert rho <= 1.0 + 1e-9

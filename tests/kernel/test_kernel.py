"""The FMU's pure-Python kernel against numpy/scipy, without any FMU."""

import math

import numpy as np
import pytest
from scipy.linalg import eigh, expm

from isofmu.fmu import kernel
from isofmu.fmu import structure_interface as interface
from reference import TABLE_22_2, mck, newmark_held_response, state_space, zoh_response


def params(**overrides):
    p = dict(interface.DEFAULTS)
    p.update(overrides)
    return p


def test_defaults_are_table_22_2():
    for name, value in TABLE_22_2.items():
        assert interface.DEFAULTS[name] == value


@pytest.mark.parametrize("seed", range(5))
def test_expm_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(7, 7)) * 10.0 ** rng.uniform(-2, 2)
    ref = expm(a)
    got = np.array(kernel.expm(a.tolist()))
    assert np.max(np.abs(got - ref)) <= 1e-11 * np.max(np.abs(ref))


@pytest.mark.parametrize("fixed_base", [False, True])
def test_natural_frequencies_match_eigh(fixed_base):
    M, K, _ = mck(fixed_base=fixed_base)
    ref = np.sqrt(eigh(K, M, eigvals_only=True))
    got = kernel.natural_frequencies(params(fixed_base=fixed_base))
    n = len(ref)
    assert np.allclose(got[:n], ref, rtol=1e-12, atol=0)
    assert got[n:] == [0.0] * (3 - n)


@pytest.mark.parametrize("h", [1e-5, 0.02, 0.5, 10.0])
@pytest.mark.parametrize("fixed_base", [False, True])
def test_exact_map_is_the_zoh_discretisation(h, fixed_base):
    M, K, C = mck(fixed_base=fixed_base)
    rng = np.random.default_rng(1)
    accel = rng.normal(size=40)
    x, v, _ = zoh_response(M, K, C, accel, h)
    phi, gam, _ = kernel.exact_map(params(fixed_base=fixed_base), h)
    z = np.zeros(6)
    n = len(M)
    idx = list(range(n)) + [3 + i for i in range(n)]
    for i, u in enumerate(accel):
        z = np.array(phi) @ z + np.array(gam) * u
        ref = np.concatenate([x[i + 1], v[i + 1]])
        assert np.max(np.abs(z[idx] - ref)) <= 1e-9 * np.max(np.abs(np.concatenate([x, v])))
    if fixed_base:
        assert z[2] == 0.0 and z[5] == 0.0


@pytest.mark.parametrize("gamma,beta", [(0.5, 0.25), (0.6, 0.3025)])
def test_newmark_map_matches_textbook_loop(gamma, beta):
    M, K, C = mck()
    accel = np.sin(np.arange(30) * 0.3)
    x, v, _ = newmark_held_response(M, K, C, accel, 0.02, gamma, beta)
    phi, gam, _ = kernel.newmark_map(params(newmark_gamma=gamma, newmark_beta=beta), 0.02)
    z = np.zeros(6)
    for u in accel:
        z = np.array(phi) @ z + np.array(gam) * u
    ref = np.concatenate([x[-1], v[-1]])
    assert np.max(np.abs(z - ref)) <= 1e-9 * np.max(np.abs(ref))


def test_stepper_writes_outputs_and_peaks():
    """The closure stepper equals the matrix form and tracks peaks of every substep."""
    p = params(substeps=4)
    k = kernel.Kernel(p)
    step = k.stepper(0.02)
    buf = [0.0] * kernel.N_OUTPUTS
    M, K, C = mck()
    accel = np.cos(np.arange(50) * 0.2) * 3.0
    x, v, a = zoh_response(M, K, C, np.repeat(accel, 4), 0.005)  # the substeps, exactly
    for u in accel:
        step(buf, 0, float(u), 0.0)
    scale = np.max(np.abs(a))
    assert np.allclose(buf[6:9], a[-1], atol=1e-9 * scale, rtol=0)
    assert np.allclose(buf[11:14], np.max(np.abs(a), axis=0), atol=1e-9 * scale, rtol=0)
    assert math.isclose(buf[14], np.max(np.abs(x[:, 2])), rel_tol=1e-9)
    # base shear and bearing force: spring + dashpot forces, and the inertia identities
    shear = K[1, 1] - K[0, 0]  # k_s
    assert math.isclose(buf[9], shear * (x[-1, 1] - x[-1, 2]) + TABLE_22_2["structure.damping"]
                        * (v[-1, 1] - v[-1, 2]), rel_tol=1e-9)
    m_e, m_s, m_b = np.diag(M)
    assert math.isclose(buf[9], -(m_s * buf[7] + m_e * buf[6]), rel_tol=1e-9)
    assert math.isclose(buf[10], -(m_e * buf[6] + m_s * buf[7] + m_b * buf[8]), rel_tol=1e-9)


def test_step_cache_uses_relative_tolerance():
    k = kernel.Kernel({})
    first = k.stepper(0.02)
    jittered = 0.02 * (1 + 3e-16) + (0.3 + 0.02 - 0.3 - 0.02)  # (n+1)h - nh style jitter
    assert k.stepper(41 * 0.02 - 40 * 0.02) is first
    assert k.stepper(jittered) is first
    assert k.stepper(0.02 * (1 + 1e-6)) is not first
    assert k.stepper(0.02) is first  # still cached


BAD = [
    ("equipment.mass", 0.0, "positive"), ("structure.mass", -1.0, "positive"),
    ("base.mass", math.nan, "finite"), ("equipment.stiffness", -5.0, "non-negative"),
    ("bearing.damping", -1e-3, "non-negative"), ("structure.stiffness", math.inf, "finite"),
    ("substeps", 0, ">= 1"), ("integrator", 3, "1 (exact) or 2"),
]


@pytest.mark.parametrize("name,value,words", BAD)
def test_validation_names_parameter_and_value(name, value, words):
    with pytest.raises(kernel.ParameterError) as err:
        kernel.validate(params(**{name: value}))
    assert f"{name} = {value!r}" in str(err.value) and words in str(err.value)


@pytest.mark.parametrize("gamma,beta,name", [(0.4, 0.25, "newmark_gamma"),
                                              (0.5, 0.2, "newmark_beta"),
                                              (0.8, 0.3, "newmark_beta")])
def test_newmark_stability_condition(gamma, beta, name):
    with pytest.raises(kernel.ParameterError, match=name):
        kernel.validate(params(integrator=2, newmark_gamma=gamma, newmark_beta=beta))
    kernel.validate(params(integrator=1, newmark_gamma=gamma, newmark_beta=beta))  # unused


def test_undamped_and_unrestrained_systems_discretise():
    """Zero damping and a zero bearing stiffness (a free rigid-body mode) are valid."""
    p = params(**{"equipment.damping": 0.0, "structure.damping": 0.0,
                  "bearing.damping": 0.0, "bearing.stiffness": 0.0})
    assert kernel.natural_frequencies(p)[0] == pytest.approx(0.0, abs=1e-6)
    phi, gam, _ = kernel.exact_map(p, 0.02)
    M, K, C = mck(p)
    A, B = state_space(M, K, C)
    aug = np.zeros((7, 7))
    aug[:6, :6], aug[:6, 6] = A * 0.02, B * 0.02
    assert np.allclose(phi, expm(aug)[:6, :6], rtol=0, atol=1e-12)

"""The equivalent linear bearing (ASCE 7-16 ch. 17, AASHTO, Naeim & Kelly): the law's k_eff,
beta_eff and T_eff at an amplitude D (fmu_src/bearings.py ``effective_properties``) against the
textbooks' closed forms written out here, against the loop the kernel itself traces in a
harmonic cycle, and as the k_b of ``isofmu modal``/``isofmu design`` and of a run's modal table
against scipy's eigenvalues of eq. 22.11 with k_b = k_eff; the command line's refusals.

Closed forms (W = (m_e + m_s + m_b) g, M = W/g, D the amplitude):
* friction pendulum (Zayas; Naeim & Kelly eq. 7.x): k_eff = W/R + mu W/D,
  T_eff = 2 pi sqrt(1 / (g (1/R + mu/D))), beta_eff = (2/pi) mu / (mu + D/R);
* flat slider: k_eff = mu W/D, beta_eff = 2/pi (a rigid-plastic rectangle);
* bilinear (k_1, alpha, F_y): k_2 = alpha k_1, D_y = F_y/k_1, and Q, the force where the
  post-yield branch F = k_2 x + Q crosses x = 0: through the yield point (D_y, F_y),
  Q = F_y - k_2 D_y = (1 - alpha) F_y; k_eff = k_2 + Q/D, and the parallelogram's area
  4 Q (D - D_y) gives beta_eff = 2 Q (D - D_y) / (pi D (k_2 D + Q)); below D_y: k_1, 0;
* a dashpot c_b dissipates pi c_b w D^2 per cycle at w = sqrt(k_eff/M): c_b / (2 sqrt(k_eff M)).
"""

import json
import math
import re

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq
from scipy.linalg import eigh

from bearing_reference import G
from helpers import ELCENTRO, isofmu_run, write_scenario
from isofmu import cli
from isofmu.fmu import model as fmu_model
from isofmu.fmu.laws import effective_properties
from isofmu.fmu.structure_interface import OUTPUT_NAMES
from reference import TABLE_22_2, mck

COL = {name: i for i, name in enumerate(OUTPUT_NAMES)}
#: the moving masses of Table 22.2 (kg) and the weight the bearings carry (N)
MASS = 3000.0 + 3.0e5 + 1.0e5
W = MASS * G
LEAD_RUBBER = {"bearing.model": 2, "bearing.stiffness": 2.546e7, "bearing.post_yield_ratio": 0.1,
               "bearing.yield_force": 2.196e5, "bearing.damping": 0.0}
PENDULUM = {"bearing.model": 4, "bearing.friction_coefficient": 0.05, "bearing.radius": 1.5523,
            "bearing.damping": 0.0}
SLIDER = {"bearing.model": 3, "bearing.friction_coefficient": 0.08, "bearing.damping": 0.0}


def params(**law):
    from isofmu.analysis.model import parameters
    return parameters(dict(TABLE_22_2, **law))


# -- closed forms ----------------------------------------------------------------------------

@pytest.mark.parametrize("mu,radius,d", [(0.05, 1.5523, 0.0842), (0.03, 2.24, 0.25),
                                         (0.12, 0.99, 0.02), (0.0, 3.0, 0.1)])
def test_friction_pendulum_is_the_textbook_equivalent_linear_bearing(mu, radius, d):
    e = effective_properties(params(**dict(PENDULUM, **{"bearing.friction_coefficient": mu,
                                                        "bearing.radius": radius})), d)
    assert math.isclose(e["effective_stiffness"], W / radius + mu * W / d, rel_tol=1e-12)
    assert math.isclose(e["effective_period"],
                        2 * math.pi * math.sqrt(1 / (G * (1 / radius + mu / d))), rel_tol=1e-12)
    assert math.isclose(e["effective_damping"], 2 / math.pi * mu / (mu + d / radius),
                        rel_tol=1e-12, abs_tol=1e-15)
    assert e["viscous_damping"] == 0.0 and e["yield_displacement"] == 0.0


@pytest.mark.parametrize("stick", [0.0, 4e8])
def test_flat_slider_is_a_rigid_plastic_rectangle(stick):
    p = params(**dict(SLIDER, **{"bearing.stick_stiffness": stick}))
    mu, d = 0.08, 0.12
    d_y = mu * W / stick if stick else 0.0  # a finite stick stiffness: slip at mu W / k_stick
    e = effective_properties(p, d)
    assert math.isclose(e["effective_stiffness"], mu * W / d, rel_tol=1e-12)
    assert math.isclose(e["effective_period"], 2 * math.pi * math.sqrt(d / (mu * G)),
                        rel_tol=1e-12)
    # the area mu W (4 D - 4 D_y) over 2 pi (mu W / D) D^2
    assert math.isclose(e["hysteretic_damping"], 2 / math.pi * (d - d_y) / d, rel_tol=1e-12)
    if stick:  # elastic below D_y: the stick spring alone, no loop
        small = effective_properties(p, 0.5 * d_y)
        assert small["effective_stiffness"] == pytest.approx(stick, rel=1e-12)
        assert small["effective_damping"] == 0.0


@pytest.mark.parametrize("alpha,f_y,d", [(0.1, 2.196e5, 0.0663), (0.15, 1.5e5, 0.3),
                                         (0.0, 1.0e5, 0.05), (0.1, 2.196e5, 0.005)])
def test_bilinear_bearing_is_the_textbook_equivalent_linear_bearing(alpha, f_y, d):
    k_1 = 2.546e7
    p = params(**dict(LEAD_RUBBER, **{"bearing.post_yield_ratio": alpha,
                                      "bearing.yield_force": f_y}))
    e = effective_properties(p, d)
    k_2, d_y = alpha * k_1, f_y / k_1
    q = f_y - k_2 * d_y  # the post-yield branch through (D_y, F_y) at x = 0
    assert math.isclose(q, (1 - alpha) * f_y, rel_tol=1e-12)
    assert math.isclose(e["characteristic_strength"], q, rel_tol=1e-12)
    assert math.isclose(e["yield_displacement"], d_y, rel_tol=1e-12)
    if d > d_y:
        assert math.isclose(e["effective_stiffness"], k_2 + q / d, rel_tol=1e-12)
        assert math.isclose(e["loop_energy"], 4 * q * (d - d_y), rel_tol=1e-12)
        assert math.isclose(e["effective_damping"],
                            2 * q * (d - d_y) / (math.pi * d * (k_2 * d + q)), rel_tol=1e-12)
    else:  # 5 mm < D_y = 8.6 mm: still elastic
        assert math.isclose(e["effective_stiffness"], k_1, rel_tol=1e-12)
        assert e["effective_damping"] == 0.0
    assert math.isclose(e["effective_period"],
                        2 * math.pi * math.sqrt(MASS / e["effective_stiffness"]), rel_tol=1e-12)


def test_the_dashpot_adds_its_cycle_energy_at_the_effective_frequency():
    c_b, d = 5.046e4, 0.1
    e = effective_properties(params(**dict(PENDULUM, **{"bearing.damping": c_b})), d)
    k = W / 1.5523 + 0.05 * W / d
    w = math.sqrt(k / MASS)
    assert math.isclose(e["viscous_damping"], math.pi * c_b * w * d**2 / (2 * math.pi * k * d**2),
                        rel_tol=1e-12)
    assert math.isclose(e["effective_damping"],
                        2 / math.pi * 0.05 / (0.05 + d / 1.5523) + e["viscous_damping"],
                        rel_tol=1e-12)
    # the linear law: k_b at any amplitude, c_b's ratio of Table 22.2 (5 % of the base's own
    # critical damping, so a smaller ratio against the whole moving mass)
    lin = effective_properties(params(), 0.3)
    assert lin["effective_stiffness"] == 2.546e6 and lin["hysteretic_damping"] == 0.0
    assert math.isclose(lin["viscous_damping"], 5.046e4 / (2 * math.sqrt(2.546e6 * MASS)),
                        rel_tol=1e-12)


@pytest.mark.parametrize("d", [0.0, -0.1, math.nan, math.inf])
def test_an_amplitude_must_be_positive(d):
    with pytest.raises(ValueError, match="positive finite"):
        effective_properties(params(**PENDULUM), d)


# -- the loop the kernel traces --------------------------------------------------------------

def harmonic_cycle(law, amplitude, omega, base_mass, spring, h=2e-4, periods=6):
    """The kernel's exact integrator on a base-mat block (structure and equipment of 1e-6 kg,
    unattached) started at v = D w and driven by a_g = D (w^2 - k/m_b) sin(w t), which gives
    x_b = D sin(w t) on the law's linear spring k alone: the block is heavy (bilinear: its EPP
    force is 1e-4 of the inertia) or driven at 10 Hz, 80 times mu g (the sliders), so the
    displacement is all but imposed (rate-independent laws: the frequency does not matter).
    Returns x_b, F_b and the dissipated energy over the last full cycle, from one maximum of
    x_b to the next."""
    p = params(**dict(law, **{"equipment.mass": 1e-6, "structure.mass": 1e-6,
                              "base.mass": base_mass, "equipment.stiffness": 0.0,
                              "structure.stiffness": 0.0, "equipment.damping": 0.0,
                              "structure.damping": 0.0}))
    k = fmu_model.Model(p)
    assert k.select(h) is None
    buf = [0.0] * len(OUTPUT_NAMES)
    buf[3] = buf[4] = buf[5] = amplitude * omega
    if law["bearing.model"] != 2:  # a rigid-stick slider moving at v > 0 is sliding, not stuck
        buf[COL["bearing.slip_state"]] = 1.0
    n = int(round(periods * 2 * math.pi / omega / h))
    rows = [list(buf)]
    for i in range(n):
        a0 = amplitude * (omega**2 - spring / base_mass) * math.sin(omega * i * h)
        a1 = amplitude * (omega**2 - spring / base_mass) * math.sin(omega * (i + 1) * h)
        assert k.step(buf, 0, a0, (a1 - a0) / h)
        rows.append(list(buf))
    y = np.array(rows)
    x = y[:, COL["base.displacement"]]
    maxima = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    i, j = maxima[-2], maxima[-1]
    return (p, x[i:j + 1], y[i:j + 1, COL["bearing.force"]],
            y[i:j + 1, COL["bearing.dissipated_energy"]])


@pytest.mark.parametrize("name,law,amplitude,base_mass,spring", [
    ("lead-rubber", LEAD_RUBBER, 0.08, 1e9, 0.1 * 2.546e7),
    ("lead-rubber, small amplitude", LEAD_RUBBER, 0.02, 1e9, 0.1 * 2.546e7),
    ("friction pendulum", PENDULUM, 0.1, 1e5, (1e5 + 2e-6) * G / 1.5523),
    ("flat slider", SLIDER, 0.08, 1e5, 0.0),
    ("Bouc-Wen", dict(LEAD_RUBBER, **{"bearing.model": 5, "bearing.bouc_wen_n": 2.0}), 0.08,
     1e9, 0.1 * 2.546e7),
])
def test_the_function_is_the_loop_the_kernel_traces(name, law, amplitude, base_mass, spring):
    """Over one cycle of the harmonic loop (c_b = 0), from a maximum x_1 of x_b through the
    minimum x_2 to the next maximum x_3 (the sliders' cycles close only nearly: the pendulum's
    free swing dies out by friction), the EPP element yields or slips over each half-cycle's
    span less 2 D_y, so at D = (x_1 + x_3 - 2 x_2)/4 the kernel's dissipated energy (to 3e-5:
    the true reversals lie between the 0.2 ms samples; measured 1e-10 to 8e-6) and numpy's
    trapezoid of its F_b over x_b less the textbook spring's k (x_3^2 - x_1^2)/2 (to 2e-4: the
    rule cuts the loop's corners; measured 4e-6 to 3e-5) equal E_loop = 4 Q (D - D_y); ASCE
    7's test-based k_eff = (F+ - F-)/(D+ - D-) of the cycle is F(D)/D at D = (D+ - D-)/2
    (1e-4; measured up to 3e-5), and its beta_eff the function's (3e-4; measured up to 9e-5)."""
    p, x, f, energy = harmonic_cycle(law, amplitude, 20 * math.pi, base_mass, spring)
    d = (x.max() - x.min()) / 2
    assert d > 0.8 * amplitude  # it did move (the sliders lag the drive a little)
    d_mean = (x[0] + x[-1] - 2 * x.min()) / 4
    e_loop = effective_properties(p, d_mean)["loop_energy"]
    assert energy[-1] - energy[0] == pytest.approx(e_loop, rel=3e-5)
    area = np.trapezoid(f, x) - spring * (x[-1] ** 2 - x[0] ** 2) / 2
    assert area == pytest.approx(e_loop, rel=2e-4)
    e = effective_properties(p, d)
    k_test = (f.max() - f.min()) / (x.max() - x.min())  # ASCE 7-16 eq. 17.8-1
    assert k_test == pytest.approx(e["effective_stiffness"], rel=1e-4)
    beta_test = 2 / math.pi * area / (k_test * (x.max() - x.min()) ** 2)  # eq. 17.8-2
    assert beta_test == pytest.approx(e["effective_damping"], rel=3e-4)


# -- isofmu modal and isofmu design ----------------------------------------------------------

def modal_rows(out):
    """(omega, T) of each mode row ``isofmu modal`` prints."""
    return [(float(m.group(2)), float(m.group(4))) for m in (
        re.match(r"\s+(\d+)\s+(\S+)\s+(\S+)\s+(\S+)\s+\(", line) for line in out.splitlines())
        if m]


def eigen_frequencies(k_b):
    """scipy's generalized eigenvalues of eq. 22.11 (Table 22.2) with the bearing k_b."""
    M, K, _ = mck(dict(TABLE_22_2, **{"bearing.stiffness": k_b}))
    return np.sqrt(eigh(K, M, eigvals_only=True))


def law_args(law):
    return [a for name, value in law.items() for a in ("--param", f"{name}={value}")]


@pytest.mark.parametrize("name,law,d,k_eff", [
    ("friction pendulum", PENDULUM, 0.0842, W / 1.5523 + 0.05 * W / 0.0842),
    ("flat slider", SLIDER, 0.15, 0.08 * W / 0.15),
    ("lead-rubber", LEAD_RUBBER, 0.0663, 0.1 * 2.546e7 + 0.9 * 2.196e5 / 0.0663),
])
def test_modal_and_design_use_the_effective_stiffness_at_the_displacement(name, law, d, k_eff,
                                                                           capsys):
    assert cli.main(["modal", *law_args(law), "--displacement", str(d)]) == 0
    out = capsys.readouterr().out
    first = out.splitlines()[0]
    assert f"linearised at D = {d:g} m: k_b = {k_eff:.6g} N/m" in first
    t_eff = 2 * math.pi * math.sqrt(MASS / k_eff)
    assert f"T_eff = {t_eff:.4f} s" in first and "ASCE 7-16" in first
    rows = modal_rows(out)
    assert len(rows) == 3
    for (w, _), ref in zip(rows, eigen_frequencies(k_eff)):
        assert w == pytest.approx(ref, abs=5e-5)  # printed to 4 decimals
    assert f"w_b = {math.sqrt(k_eff / 1e5):.4f} rad/s" in out
    assert cli.main(["design", *law_args(law), "--displacement", str(d)]) == 0
    out = capsys.readouterr().out
    assert "natural frequencies (eq. 22.12): " + ", ".join(
        f"{w:.4f}" for w in eigen_frequencies(k_eff)) in out
    critical = math.sqrt((k_eff / 3.303e7) / (2 * (1 + (1e5 + 3000.0) / 3e5)))  # eq. 22.26
    assert f"critical ratio (eq. 22.26) = {critical:.4f}" in out


def test_a_bilinear_bearing_without_a_displacement_uses_its_initial_stiffness(capsys):
    assert cli.main(["modal", *law_args(LEAD_RUBBER)]) == 0
    out = capsys.readouterr().out
    assert out.startswith("note: bilinear bearing without --displacement: k_b = 2.546e+07 N/m")
    assert "the initial stiffness k_1" in out and "D_y = F_y/k_1 = 0.008625 m" in out
    for (w, _), ref in zip(modal_rows(out), eigen_frequencies(2.546e7)):
        assert w == pytest.approx(ref, abs=5e-5)
    # the linear bearing takes a displacement and says it does not need one
    assert cli.main(["modal", "--displacement", "0.2"]) == 0
    out = capsys.readouterr().out
    assert "note: --displacement 0.2 m is not used" in out
    assert modal_rows(out)[0][0] == pytest.approx(eigen_frequencies(2.546e6)[0], abs=5e-5)


def bouc_wen_reference_cycle(p, d):
    """scipy DOP853 (rtol 1e-12) of Wen's dz/dx = A - |z/D_y|^n (gamma + beta sgn(dx z)) on
    the steady cycle -d..d (brentq: the branch d -> -d from z ends at -z): (z at d, the
    cycle's integral of z dx, |z| at x = 0 on its descending branch)."""
    a, beta = p["bearing.bouc_wen_a"], p["bearing.bouc_wen_beta"]
    gamma, n = p["bearing.bouc_wen_gamma"], p["bearing.bouc_wen_n"]
    d_y = p["bearing.yield_force"] / p["bearing.stiffness"]

    def leg(z0, x0, x1):
        sign = np.sign(x1 - x0)

        def rhs(x, z):
            return [a - abs(z[0] / d_y) ** n * (gamma + beta * np.sign(sign * z[0]))]

        sol = solve_ivp(rhs, (x0, x1), [z0], method="DOP853", rtol=1e-12, atol=1e-16,
                        dense_output=True)
        return sol

    z_bound = d_y * (a / (beta + gamma)) ** (1 / n)
    z = brentq(lambda z: leg(z, d, -d).y[0, -1] + z, 0.0, z_bound * (1 + 1e-6), xtol=1e-16,
               rtol=1e-14)
    down = leg(z, d, -d)
    up = leg(down.y[0, -1], -d, d)
    xs = np.linspace(-d, d, 20001)
    area = np.trapezoid(up.sol(xs)[0] - down.sol(xs)[0], xs)
    return z, area, abs(down.sol(0.0)[0])


@pytest.mark.parametrize("shape", [{}, {"bearing.bouc_wen_n": 2.0},
                                   {"bearing.bouc_wen_n": 1.5, "bearing.bouc_wen_a": 0.8,
                                    "bearing.bouc_wen_beta": 0.6, "bearing.bouc_wen_gamma": 0.3}])
@pytest.mark.parametrize("d", [0.004, 0.03, 0.1])
def test_bouc_wen_at_an_amplitude_is_its_steady_cycle(shape, d):
    """Bouc-Wen's equivalent linear bearing at D is its steady cycle's: k_eff = F(D)/D with
    F = alpha k_1 x + (1 - alpha) k_1 z, E_loop = (1 - alpha) k_1 times the loop's z dx, Q its
    force at x = 0; against scipy's DOP853 of the same equation, to 1e-6."""
    p = params(**dict(LEAD_RUBBER, **{"bearing.model": 5}, **shape))
    z_d, area, z_0 = bouc_wen_reference_cycle(p, d)
    k_1, alpha = p["bearing.stiffness"], p["bearing.post_yield_ratio"]
    e = effective_properties(p, d)
    k_eff = (alpha * k_1 * d + (1 - alpha) * k_1 * z_d) / d
    assert e["effective_stiffness"] == pytest.approx(k_eff, rel=1e-6)
    assert e["loop_energy"] == pytest.approx((1 - alpha) * k_1 * area, rel=1e-6)
    assert e["characteristic_strength"] == pytest.approx((1 - alpha) * k_1 * z_0, rel=1e-6)
    assert e["hysteretic_damping"] == pytest.approx(
        (1 - alpha) * k_1 * area / (2 * math.pi * k_eff * d * d), rel=1e-6)


def test_bouc_wen_has_its_initial_tangent_or_its_cycle_at_the_displacement(capsys):
    """Bouc-Wen (law 5) without a displacement: its initial tangent alpha k_1 + (1 - alpha) A k_1
    (dF/dx at z = 0); with one, its steady cycle's k_eff, the modes numpy's eigenvalues with
    k_b = k_eff."""
    law = dict(LEAD_RUBBER, **{"bearing.model": 5, "bearing.bouc_wen_a": 0.8})
    assert cli.main(["modal", *law_args(law)]) == 0
    out = capsys.readouterr().out
    k_0 = 0.1 * 2.546e7 + 0.9 * 0.8 * 2.546e7
    assert out.startswith(f"note: Bouc-Wen bearing without --displacement: k_b = {k_0:.6g} N/m")
    assert "--displacement D" not in out
    for (w, _), ref in zip(modal_rows(out), eigen_frequencies(k_0)):
        assert w == pytest.approx(ref, abs=5e-5)
    assert cli.main(["modal", *law_args(law), "--displacement", "0.1"]) == 0
    out = capsys.readouterr().out
    z_d, _, _ = bouc_wen_reference_cycle(params(**law), 0.1)
    k_eff = (0.1 * 2.546e7 * 0.1 + 0.9 * 2.546e7 * z_d) / 0.1
    assert "Bouc-Wen bearing linearised at D = 0.1 m" in out, out
    for (w, _), ref in zip(modal_rows(out), eigen_frequencies(k_eff)):
        assert w == pytest.approx(ref, abs=5e-5)


def test_a_scenario_case_takes_the_displacement(capsys):
    from helpers import SCENARIOS
    scenario = str(SCENARIOS / "elcentro_bearings.toml")
    assert cli.main(["modal", scenario, "--case", "friction pendulum",
                     "--displacement", "0.1"]) == 0
    k_eff = W / 1.5523 + 0.05 * W / 0.1
    assert modal_rows(capsys.readouterr().out)[0][0] == pytest.approx(
        eigen_frequencies(k_eff)[0], abs=5e-5)


@pytest.mark.parametrize("command", ["modal", "design"])
@pytest.mark.parametrize("args,words", [
    (law_args(PENDULUM), "--displacement D (m) is needed: bearing.model = 4 (friction "
                         "pendulum) has no elastic stiffness"),
    (law_args(SLIDER), "--displacement D (m) is needed: bearing.model = 3 (sliding)"),
    (law_args(PENDULUM) + ["--displacement", "-0.1"], "--displacement -0.1: must be a positive"),
    (law_args(LEAD_RUBBER) + ["--displacement", "0"], "--displacement 0.0: must be a positive"),
    (law_args(PENDULUM) + ["--displacement", "nan"], "--displacement nan: must be a positive"),
    (law_args(PENDULUM) + ["--displacement", "inf"], "--displacement inf: must be a positive"),
    (law_args(dict(SLIDER, **{"bearing.friction_coefficient": 0.0})) + ["--displacement", "0.1"],
     "no stiffness at any amplitude"),
])
def test_bad_or_missing_displacements_are_one_line_and_exit_2(command, args, words, capsys):
    assert cli.main([command, *args]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and words in captured.err, captured.err
    assert "Traceback" not in captured.err and captured.out == ""


def test_a_bad_displacement_value_is_argparses_one_line(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["modal", "--displacement", "ten"])
    assert exit_.value.code == 2
    assert "--displacement: invalid float value: 'ten'" in capsys.readouterr().err


# -- a run's modal table ----------------------------------------------------------------------

RUN = f"""
[scenario]
name = "eqlin"
[ground_motion]
record = "{ELCENTRO}"
scale_to_pga = 3.4155
[simulation]
stop_time = {{stop}}
outputs = {{outputs}}
"""


def test_a_runs_modal_table_uses_the_loops_effective_stiffness(tmp_path):
    """The lead-rubber case of elcentro_bearings over its first 6 s: its modal table's
    frequencies are scipy's eigenvalues with k_b = (|F+| + |F-|)/(|D+| + |D-|) of the case CSV
    (ASCE 7-16 eq. 17.8-1), and the table says so; the law's ideal bearing at the same D (the
    summary's ideal_*) is the closed form; the elastomeric case keeps Table 22.2's k_b."""
    text = RUN.format(stop=6.0, outputs='["base.displacement", "bearing.force", '
                                        '"bearing.dissipated_energy"]')
    text += '[[case]]\nname = "elastomeric"\n[[case]]\nname = "lead-rubber"\n' + "".join(
        f'"{k}" = {v}\n' for k, v in LEAD_RUBBER.items())
    out = tmp_path / "out"
    assert isofmu_run(write_scenario(tmp_path, text), "--out", out, "--quiet") == 0
    summary = json.loads((out / "summary.json").read_text())
    data = np.genfromtxt(out / "lead-rubber.csv", delimiter=",", names=True)
    x, f = data["basedisplacement_m"], data["bearingforce_N"]
    k_eff = (abs(f.max()) + abs(f.min())) / (abs(x.max()) + abs(x.min()))
    modal = summary["cases"]["lead-rubber"]["modal"]
    assert modal["bearing"]["stiffness_N_m"] == pytest.approx(k_eff, rel=1e-12)
    assert "17.8-1" in modal["bearing"]["basis"] and modal["bearing"]["law"] == "bilinear"
    assert np.allclose(modal["frequencies_rad_s"], eigen_frequencies(k_eff), rtol=1e-9)
    d = (abs(x.max()) + abs(x.min())) / 2
    assert modal["bearing"]["displacement_m"] == pytest.approx(d, rel=1e-12)
    eq = summary["cases"]["lead-rubber"]["equivalent_linear"]
    q, k_2, d_y = 0.9 * 2.196e5, 0.1 * 2.546e7, 2.196e5 / 2.546e7
    assert eq["ideal_effective_stiffness_N_m"] == pytest.approx(k_2 + q / d, rel=1e-12)
    assert eq["ideal_effective_damping"] == pytest.approx(
        2 * q * (d - d_y) / (math.pi * d * (k_2 * d + q)), rel=1e-12)
    # the record's loop and the law's agree on k_eff but for sampling the peaks at 0.02 s
    assert eq["effective_stiffness_N_m"] == pytest.approx(eq["ideal_effective_stiffness_N_m"],
                                                          rel=2e-3)
    elastomeric = summary["cases"]["elastomeric"]["modal"]
    assert elastomeric["bearing"]["stiffness_N_m"] == 2.546e6
    assert np.allclose(elastomeric["frequencies_rad_s"], eigen_frequencies(2.546e6), rtol=1e-9)
    report = (out / "report.html").read_text()
    assert ("The bilinear bearing is nonlinear; these modes use the effective stiffness k_eff "
            "of the run") in report


def test_a_run_linearises_without_the_loop_outputs_and_a_stuck_slider_is_a_fixed_base(tmp_path):
    """The equivalent linear bearing does not depend on the scenario listing the loop's
    outputs (no hysteresis plot then), for Bouc-Wen too; a friction pendulum that never slips (mu g above the
    PGA) has no loop: its modes are the fixed base's (eq. 22.14), and the run does not fail."""
    text = RUN.format(stop=2.0, outputs='["structure.acceleration"]')
    text += '[[case]]\nname = "pendulum"\n' + "".join(
        f'"{k}" = {v}\n' for k, v in PENDULUM.items())
    text += '[[case]]\nname = "bouc-wen"\n' + "".join(
        f'"{k}" = {v}\n' for k, v in dict(LEAD_RUBBER, **{"bearing.model": 5}).items())
    text += '[[case]]\nname = "stuck"\n' + "".join(
        f'"{k}" = {v}\n' for k, v in dict(PENDULUM, **{"bearing.friction_coefficient": 1.0})
        .items())
    out = tmp_path / "out"
    assert isofmu_run(write_scenario(tmp_path, text), "--out", out, "--quiet", "--figures",
                      "all") == 0
    summary = json.loads((out / "summary.json").read_text())
    assert not (out / "hysteresis.png").exists()
    pendulum = summary["cases"]["pendulum"]
    k_eff = pendulum["equivalent_linear"]["effective_stiffness_N_m"]
    assert np.allclose(pendulum["modal"]["frequencies_rad_s"], eigen_frequencies(k_eff),
                       rtol=1e-9)
    # Bouc-Wen: the loop's k_eff too, and beside it its steady cycle's at D = (D+ - D-)/2
    # (scipy's, independently)
    bouc_wen = summary["cases"]["bouc-wen"]
    eq = bouc_wen["equivalent_linear"]
    k_eff = eq["effective_stiffness_N_m"]
    d = (eq["max_displacement_m"] - eq["min_displacement_m"]) / 2
    law = params(**dict(LEAD_RUBBER, **{"bearing.model": 5}))
    z_d, _, _ = bouc_wen_reference_cycle(law, d)
    assert eq["ideal_effective_stiffness_N_m"] == pytest.approx(
        (0.1 * 2.546e7 * d + 0.9 * 2.546e7 * z_d) / d, rel=1e-6)
    assert np.allclose(bouc_wen["modal"]["frequencies_rad_s"], eigen_frequencies(k_eff),
                       rtol=1e-9)
    stuck = summary["cases"]["stuck"]
    assert "did not move" in stuck["equivalent_linear"]["note"]
    M, K, _ = mck(TABLE_22_2, fixed_base=True)
    assert np.allclose(stuck["modal"]["frequencies_rad_s"],
                       np.sqrt(eigh(K, M, eigvals_only=True)), rtol=1e-9)
    assert "never slipped" in stuck["modal"]["bearing"]["basis"]
    assert stuck["modal"]["bearing"]["stiffness_N_m"] is None
    report = (out / "report.html").read_text()
    assert "<h3>stuck: fixed base, 2 modes</h3>" in report
    assert "these modes use no bearing stiffness: the bearing never slipped" in report


@pytest.mark.parametrize("command", ["modal", "design"])
def test_a_diverging_bouc_wen_set_is_not_blamed_on_friction(command, capsys):
    """Before: beta = -10, gamma = 10.5 (beta + gamma > 0, accepted) said "Bouc-Wen with
    friction coefficient 0.05 has no stiffness" -- friction is not a Bouc-Wen parameter. Now
    the law refuses the set as outside its admissible range (beta >= |gamma|, issue 20 item 4),
    naming both of its parameters."""
    law = dict(LEAD_RUBBER, **{"bearing.model": 5, "bearing.bouc_wen_beta": -10.0,
                               "bearing.bouc_wen_gamma": 10.5})
    assert cli.main([command, *law_args(law), "--displacement", "0.1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert "friction" not in err, err
    assert "bearing.bouc_wen_gamma = 10.5: must be <= beta = -10.0" in err, err


def test_the_headline_damping_is_the_design_value_and_forces_are_taken_at_the_peaks():
    """Issue 20 (17). A bilinear bearing (k_1 = 2.546e7 N/m, alpha = 0.1, F_y = 2.196e5 N,
    c_b = 1e6 N s/m) driven 0 -> +0.1 -> -0.1 -> 0 m in steps of 0.025 m, 0.05 s each
    (v_b = +-0.5 m/s between the reversals, 0 at them). By hand: D_y = F_y/k_1 = 8.6253e-3 m,
    Q = (1 - alpha) F_y = 1.9764e5 N, the loop's corners F(+-0.1) = +-(alpha k_1 0.1 + Q)
    = +-4.5224e5 N; the dashpot adds c_b v_b = 5e5 N mid-stroke, so the record's extreme force
    (alpha k_1 0.075 + Q + 5e5 = 8.8860e5 N) is not F+. k_eff = 2 * 4.5224e5 / 0.2 =
    4.5224e6 N/m; the design beta at D = 0.1 m: 4 Q (D - D_y) / (2 pi k_eff D^2) =
    4 * 1.9764e5 * 0.0913747 / (2 pi * 4.5224e6 * 0.01) = 0.25422. Before: k_eff took the
    extreme forces (8.9e6 N/m) and the headline was the peak cycle's energy over
    (pi/2) k_eff (2 D)^2 (0 here: no energy recorded)."""
    from isofmu.analysis.linearisation import equivalent_linear
    law = dict(LEAD_RUBBER, **{"bearing.damping": 1.0e6})
    k1, alpha, fy, cb = 2.546e7, 0.1, 2.196e5, 1.0e6
    x = np.array([0, .025, .05, .075, .1, .075, .05, .025, 0, -.025, -.05, -.075, -.1,
                  -.075, -.05, -.025, 0])
    v = np.array([0.5] * 4 + [0] + [-0.5] * 7 + [0] + [0.5] * 4)
    v[0] = 0.0
    # the EPP element of the bilinear law by hand: k_p = (1 - alpha) k_1, F_p = Q
    k_p, q = (1 - alpha) * k1, (1 - alpha) * fy
    f_p, hyst = 0.0, []
    for i, xi in enumerate(x):
        if i:
            f_p = min(q, max(-q, f_p + k_p * (xi - x[i - 1])))
        hyst.append(alpha * k1 * xi + f_p)
    force = np.array(hyst) + cb * v
    assert force.max() == pytest.approx(alpha * k1 * 0.075 + q + 5e5)
    energy = np.zeros_like(x)  # (not what this test checks)
    eq = equivalent_linear(params(**law), x, force, energy, v)
    assert eq["force_at_max_N"] == pytest.approx(4.5224e5, rel=1e-12)
    assert eq["force_at_min_N"] == pytest.approx(-4.5224e5, rel=1e-12)
    assert eq["effective_stiffness_N_m"] == pytest.approx(4.5224e6, rel=1e-12)
    beta = 4 * 1.9764e5 * (0.1 - 2.196e5 / 2.546e7) / (2 * math.pi * 4.5224e6 * 0.01)
    assert beta == pytest.approx(0.25422, abs=1e-5)
    assert eq["effective_damping"] == pytest.approx(beta, rel=1e-12)
    assert eq["ideal_effective_damping"] == eq["effective_damping"]
    assert eq["peak_cycle_damping"] == 0.0  # no energy recorded: named, not the headline
    assert "not a code value" in eq["definition"]


def test_the_run_table_and_report_give_the_design_damping_first(tmp_path, capsys):
    """Issue 20 (17): the terminal table and report.html give beta_eff = the law's loop at
    D = (|D+| + |D-|)/2 (eq. 17.8-2, by hand from Q, D_y, k_2 of LEAD_RUBBER) and name the
    record's peak-cycle ratio as what it is. Before: neither said anything of beta_eff but
    summary.json, whose effective_damping was the peak-cycle ratio."""
    text = RUN.format(stop=6.0, outputs='["base.displacement"]')
    text += '[[case]]\nname = "lead-rubber"\n' + "".join(
        f'"{k}" = {v}\n' for k, v in LEAD_RUBBER.items())
    out = tmp_path / "out"
    assert isofmu_run(write_scenario(tmp_path, text), "--out", out) == 0
    shown = capsys.readouterr().out
    eq = json.loads((out / "summary.json").read_text())["cases"]["lead-rubber"][
        "equivalent_linear"]
    d = (abs(eq["max_displacement_m"]) + abs(eq["min_displacement_m"])) / 2
    q, k_2, d_y = 0.9 * 2.196e5, 0.1 * 2.546e7, 2.196e5 / 2.546e7
    beta = 2 * q * (d - d_y) / (math.pi * d * (k_2 * d + q))  # 4Q(D-D_y)/(2 pi k_eff D^2)
    assert eq["effective_damping"] == pytest.approx(beta, rel=1e-12)
    assert eq["peak_cycle_damping"] < beta
    line = next(x for x in shown.splitlines() if x.startswith("lead-rubber: equivalent linear"))
    assert f"beta_eff = {beta:.3f} (the law's loop at D" in line, line
    assert f"the record's cycle through the peak over its (|D+| + |D-|)^2: " \
           f"{eq['peak_cycle_damping']:.3f})" in line, line
    report = (out / "report.html").read_text()
    assert "<h2>Equivalent linear bearing (ASCE 7-16 ch. 17)</h2>" in report
    assert f'<td class="n">{beta:.3f}</td><td class="n">{eq["peak_cycle_damping"]:.3f}</td>' \
        in report
    assert "β_eff (design, at D)" in report and "not a code value" in report

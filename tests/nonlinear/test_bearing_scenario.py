"""scenarios/elcentro_bearings.toml through ``isofmu run``: its bounds (OpenSeesPy +-0.5 %),
the hysteresis plot, and the ASCE 7 ch. 17 equivalent linear properties in summary.json
recomputed from the case CSVs and the laws' textbook loops."""

import json
import math

import numpy as np

from bearing_reference import G
from helpers import SCENARIOS, isofmu_run


def _arriving(x, f, sign):
    """sign * max(sign * f) over the samples of the branch of x that rises (sign +1) or falls
    (-1) to x's extreme: walked back from the extreme while x keeps moving towards it."""
    i = int(np.argmax(sign * x))
    j = i
    while j > 0 and sign * x[j - 1] <= sign * x[j]:
        j -= 1
    return sign * float(np.max(sign * f[j:i + 1]))


def test_bearing_scenario_meets_its_bounds_and_reports_equivalent_linear_properties(tmp_path):
    assert isofmu_run(SCENARIOS / "elcentro_bearings.toml", "--out", tmp_path, "--quiet",
                      "--check", "--figures", "all") == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert (tmp_path / "hysteresis.png").stat().st_size > 20_000
    assert "equivalent_linear" not in summary["cases"]["elastomeric"]
    W = 403000.0 * G
    for case, q_d, d_y, k_2 in (("lead-rubber", 0.9 * 2.196e5, 2.196e5 / 2.546e7, 2.546e6),
                                ("friction pendulum", 0.05 * W, 0.0, W / 1.5523)):
        eq = summary["cases"][case]["equivalent_linear"]
        data = np.genfromtxt(tmp_path / f"{case.replace(' ', '_')}.csv", delimiter=",",
                             names=True)
        x = data["basedisplacement_m"]
        f = data["bearingforce_N"]
        span = abs(x.max()) + abs(x.min())
        # ASCE 7-16 eq. 17.8-1 with F+- at D+- (c_b = 0 here): the largest force on the branch
        # arriving at each peak (a slider sticks at the sampled peak itself)
        k_eff = (abs(_arriving(x, f, +1)) + abs(_arriving(x, f, -1))) / span
        assert math.isclose(eq["effective_stiffness_N_m"], k_eff, rel_tol=1e-12)
        assert math.isclose(eq["characteristic_strength_N"], q_d, rel_tol=1e-9)
        assert math.isclose(eq["yield_displacement_m"], d_y, rel_tol=1e-9, abs_tol=1e-15)
        ideal = 4.0 * q_d * (span / 2 - d_y)  # the bilinear loop's area at D
        assert math.isclose(eq["ideal_loop_energy_J"], ideal, rel_tol=1e-9)
        # the law's own equivalent linear bearing at D = span/2: secant k_2 + Q_d/D
        k_law = k_2 + q_d / (span / 2)
        assert math.isclose(eq["ideal_effective_stiffness_N_m"], k_law, rel_tol=1e-9)
        assert math.isclose(eq["ideal_effective_damping"],
                            2 / math.pi * ideal / (k_law * span**2), rel_tol=1e-9)
        # the cycle through the peak dissipates less than the ideal loop of its amplitude
        assert 0.2 * ideal < eq["peak_cycle_energy_J"] < 1.0001 * ideal
        assert 0.05 < eq["peak_cycle_damping"] < 0.64  # (2/pi: a rigid-plastic loop's bound)
        # the headline beta_eff is the design value at D: eq. 17.8-2 of the law's loop
        assert math.isclose(eq["effective_damping"], 2 / math.pi * ideal / (k_law * span**2),
                            rel_tol=1e-9)
        assert eq["residual_displacement_m"] == x[-1]


def test_the_pendulums_bounds_are_a_near_rigid_opensees_reference():
    """Issue 20 (18): the friction pendulum's bounds were +-0.5 % around OpenSees with a 0.01 mm
    stick (ElasticPP slip displacement 1e-5 m: 1.25155 m/s2), not a converged reference of the
    FMU's rigid stick. Recomputed here: OpenSeesPy's ElasticPP with a 1e-7 m slip, Newmark at
    0.0004 s recorded every 0.02 s (the scenario's comment: 0.0001 s, which agrees to 4e-5);
    each bound is the reference -+0.5 % to 2e-4."""
    import tomllib
    from bearing_reference import opensees_bearing_response
    from helpers import ELCENTRO
    from isofmu.analysis.model import parameters
    data = np.genfromtxt(ELCENTRO, delimiter=",", names=True)
    a = data["accel_m_s2"] * 3.4155 / 3.417  # the scenario's scale_to_pga, El Centro's PGA
    p = parameters({"bearing.model": 4, "bearing.friction_coefficient": 0.05,
                    "bearing.radius": 1.5523, "bearing.damping": 0.0, "integrator": 2})
    W = (p["equipment.mass"] + p["structure.mass"] + p["base.mass"]) * G
    p["bearing.stick_stiffness"] = 0.05 * W / 1e-7
    _, x, acc, _ = opensees_bearing_response(p, None, list(a), 0.02, 0.0004, 50)
    ref = {"equipment.acceleration": np.abs(acc[:, 0]).max(),
           "structure.acceleration": np.abs(acc[:, 1]).max(),
           "base.displacement": np.abs(x[:, 2]).max()}
    expects = [e for e in tomllib.loads((SCENARIOS / "elcentro_bearings.toml").read_text())
               ["expect"] if e["case"] == "friction pendulum" and "min" in e]
    assert sorted(e["output"] for e in expects) == sorted(ref)
    for e in expects:
        r = ref[e["output"]]
        assert math.isclose(e["min"], 0.995 * r, rel_tol=2e-4), (e, r)
        assert math.isclose(e["max"], 1.005 * r, rel_tol=2e-4), (e, r)

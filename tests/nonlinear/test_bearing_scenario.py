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
                      "--check") == 0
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

"""The bearings' hysteresis in ``isofmu run``: force-displacement loops of the isolated cases
(one PNG) and, for each nonlinear bearing, the equivalent linear properties at the peak base
displacement as ASCE 7 chapter 17 defines them (summary.json ``equivalent_linear``).

ASCE 7-16 eqs. 17.8-1 and 17.8-2, with the maximum positive and negative displacements D+ and
D- of the record and the extreme bearing forces F+ and F- (the loop's corners; at the instant of
a displacement peak a sliding bearing is stuck and its force is anywhere within +-mu W):

    k_eff = (|F+| + |F-|) / (|D+| + |D-|),   beta_eff = (2/pi) E_loop / (k_eff (|D+| + |D-|)^2)

E_loop is the energy the bearing dissipates by yielding or friction over the full cycle that
contains the peak displacement (its ``bearing.dissipated_energy`` from the reversal before the
peak to the reversal after the next one); the ideal loop of the law at D = (|D+| + |D-|)/2,
4 Q_d (D - D_y), is reported beside it, Q_d the characteristic strength (the force at zero
displacement) and D_y the yield displacement. The bearing's viscous c_b is not in E_loop.
"""

import math

import numpy as np

from .fmu.bearings import GRAVITY, element, is_nonlinear, weight
from .fmu.structure_interface import BEARING_LAWS

#: the outputs the loops are drawn from; a scenario lists them in [simulation] outputs
NEEDED = ("base.displacement", "bearing.force", "bearing.dissipated_energy")


def _reversals(x):
    """Indices where x turns (local extrema of the sampled displacement, plateaus skipped)."""
    d = np.sign(np.diff(x))
    idx = np.flatnonzero(d)
    turns = idx[1:][d[idx[1:]] != d[idx[:-1]]]  # the first sample after which d changed sign
    return turns


def equivalent_linear(params, x, force, energy):
    """ASCE 7 ch. 17 equivalent linear properties of one bearing time history (see the module
    docstring), with the residual displacement (the last value of x)."""
    i_pos, i_neg = int(np.argmax(x)), int(np.argmin(x))
    d_pos, d_neg = float(x[i_pos]), float(x[i_neg])
    # the loop's corners: at a displacement peak a sliding bearing is stuck (v_b = 0) and its
    # force anywhere in +-mu W of the loop, so F+- are the extreme forces of the record
    f_pos, f_neg = float(np.max(force)), float(np.min(force))
    span = abs(d_pos) + abs(d_neg)
    k_eff = (abs(f_pos) + abs(f_neg)) / span
    i_peak = i_pos if abs(d_pos) >= abs(d_neg) else i_neg
    turns = _reversals(x)
    before = turns[turns < i_peak]
    after = turns[turns > i_peak]
    start = int(before[-1]) if len(before) else 0
    end = int(after[1]) if len(after) > 1 else len(x) - 1
    e_loop = float(energy[end] - energy[start])
    _, k_p, f_p = element(params)
    d = span / 2.0
    d_y = f_p / k_p if 0.0 < k_p < math.inf else 0.0  # where the yielding element yields
    q_d = f_p  # the loop's force at x = 0 on its post-yield branches
    e_ideal = 4.0 * q_d * max(d - d_y, 0.0)
    beta = 2.0 / math.pi * e_loop / (k_eff * span ** 2)
    return {
        "law": BEARING_LAWS[params["bearing.model"]],
        "max_displacement_m": d_pos, "min_displacement_m": d_neg,
        "force_at_max_N": f_pos, "force_at_min_N": f_neg,
        "effective_stiffness_N_m": k_eff,
        "effective_period_s": 2.0 * math.pi * math.sqrt(weight(params) / GRAVITY / k_eff),
        "loop_energy_J": e_loop,
        "loop_window_s_index": [start, end],
        "ideal_loop_energy_J": e_ideal,
        "effective_damping": beta,
        "ideal_effective_damping": 2.0 / math.pi * e_ideal / (k_eff * span ** 2),
        "characteristic_strength_N": q_d, "yield_displacement_m": d_y,
        "residual_displacement_m": float(x[-1]),
        "dissipated_energy_J": float(energy[-1]),
        "definition": "ASCE 7-16 eqs. 17.8-1, 17.8-2: k_eff = (|F+| + |F-|)/(|D+| + |D-|), "
                      "beta_eff = (2/pi) E_loop/(k_eff (|D+| + |D-|)^2); E_loop the energy "
                      "dissipated by yielding/friction over the cycle containing the peak "
                      "displacement (viscous c_b excluded)"}


def write(scenario, out_dir, result, summary):
    """The equivalent linear properties of every nonlinear case into summary.json and the
    force-displacement plot of every isolated case; nothing if the outputs are not recorded."""
    if not all(o in scenario.outputs for o in NEEDED):
        return []
    isolated = [c for c in scenario.cases if not c.params["fixed_base"]]
    for case in isolated:
        s = result.series[case.name]
        if is_nonlinear(case.params):
            entry = equivalent_linear(case.params, s["base.displacement"], s["bearing.force"],
                                      s["bearing.dissipated_energy"])
            window = entry.pop("loop_window_s_index")
            entry["loop_window_s"] = [float(result.times[i]) for i in window]
            summary["cases"][case.name]["equivalent_linear"] = entry
    if not isolated:
        return []
    return plot(scenario, out_dir, result, isolated)


def plot(scenario, out_dir, result, cases):
    """Bearing force against base displacement, one loop per isolated case (SVG and PNG)."""
    from . import figures
    plt = figures._plt()
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    styles = ("-", "--", "-.", ":")
    for i, case in enumerate(cases):
        s = result.series[case.name]
        law = BEARING_LAWS[case.params["bearing.model"]]
        ax.plot(s["base.displacement"], s["bearing.force"] / 1e3, lw=0.8,
                ls=styles[i % len(styles)],
                label=case.name if law in case.name else f"{case.name} ({law})")
    ax.set_title(f"{figures.plain(scenario.description or scenario.name)}\n"
                 "Bearing force vs base displacement (hysteresis loops)")
    ax.set_xlabel("Base-mat displacement relative to the ground x_b [m]")
    ax.set_ylabel("Bearing force F_b [kN]")
    ax.legend(loc="upper left", framealpha=0.9)
    return figures.save(fig, out_dir, "hysteresis")

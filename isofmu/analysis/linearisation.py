"""A nonlinear bearing as an equivalent linear one: for each nonlinear bearing of a run, the
equivalent linear properties at the peak base
displacement as ASCE 7 chapter 17 defines them (summary.json ``equivalent_linear``); and the
linear bearing that modal analysis and the design guideline (eq. 22.12, 22.13, 22.26) use for
a nonlinear law (``Linearisation``: ``isofmu modal``, ``isofmu design``, a run's modal table).

ASCE 7-16 eq. 17.8-1 with the maximum positive and negative displacements D+ and D- of the
record and the bearing forces F+ and F- at them (the loop's corners: the hysteretic force
F_b - c_b v_b as the bearing arrives at D+-, the largest on the branch that reaches it -- a
sliding bearing sticks at the sampled reversal, its force then anywhere in +-mu W; the record's
extreme forces are not F+- once c_b > 0, the dashpot's c_b v_b peaking mid-stroke):

    k_eff = (|F+| + |F-|) / (|D+| + |D-|)

The damping (``effective_damping``, the design value) is the code-consistent one at
D = (|D+| + |D-|)/2: the law's own loop there (``laws.effective_properties``: 4 Q_d (D - D_y),
Q_d the characteristic strength, D_y the yield displacement; Bouc-Wen its steady cycle), eq.
17.8-2 with it: beta = E_loop / (2 pi k_eff,law D^2); the ``ideal_*`` entries are that
bearing. Eqs. 17.8-1/2 are prototype-test formulas at one amplitude; a record has no one
cycle. What the record's own cycle through the peak gives is kept beside it under its own name
(``peak_cycle_damping``: the energy dissipated by yielding or friction from the reversal before
the peak to the reversal after the next one, over (pi/2) k_eff (|D+| + |D-|)^2 of the whole
record, so lower -- 0.17 against 0.31 for the lead-rubber case under El Centro). The bearing's
viscous c_b is in neither (``viscous_damping``).
"""

import math
from dataclasses import dataclass

import numpy as np

from ..fmu import laws
from ..fmu.laws import effective_period, effective_properties, is_nonlinear, viscous_damping

#: the outputs the loops are drawn from; a scenario lists them in [simulation] outputs
NEEDED = ("base.displacement", "bearing.force", "bearing.dissipated_energy")
#: the output that takes the dashpot's c_b v_b out of the loop's forces (recorded by every run)
VELOCITY = "base.velocity"


def _reversals(x):
    """Indices where x turns (local extrema of the sampled displacement, plateaus skipped)."""
    d = np.sign(np.diff(x))
    idx = np.flatnonzero(d)
    turns = idx[1:][d[idx[1:]] != d[idx[:-1]]]  # the first sample after which d changed sign
    return turns


def _arrival_force(x, force, i_peak, turns, sign):
    """The largest (sign +1) or smallest (-1) force on the branch of x that arrives at the
    peak at index i_peak: from the reversal before it to the peak."""
    before = turns[turns < i_peak]
    start = int(before[-1]) if len(before) else 0
    return float(sign * np.max(sign * force[start:i_peak + 1]))


def equivalent_linear(params, x, force, energy, velocity=None):
    """ASCE 7 ch. 17 equivalent linear properties of one bearing time history (see the module
    docstring), with the residual displacement (the last value of x); None if the bearing
    never moved (a sliding bearing that stayed stuck): there is no loop. ``velocity`` (v_b)
    takes the dashpot's c_b v_b out of the forces (without it: taken as 0)."""
    x, force = np.asarray(x, float), np.asarray(force, float)
    i_pos, i_neg = int(np.argmax(x)), int(np.argmin(x))
    d_pos, d_neg = float(x[i_pos]), float(x[i_neg])
    span = abs(d_pos) + abs(d_neg)
    if span == 0.0:
        return None
    hysteretic = force if velocity is None else (
        force - params["bearing.damping"] * np.asarray(velocity, float))
    turns = _reversals(x)
    f_pos = _arrival_force(x, hysteretic, i_pos, turns, +1)
    f_neg = _arrival_force(x, hysteretic, i_neg, turns, -1)
    k_eff = (abs(f_pos) + abs(f_neg)) / span
    i_peak = i_pos if abs(d_pos) >= abs(d_neg) else i_neg
    before = turns[turns < i_peak]
    after = turns[turns > i_peak]
    start = int(before[-1]) if len(before) else 0
    end = int(after[1]) if len(after) > 1 else len(x) - 1
    e_cycle = float(energy[end] - energy[start])
    ideal = effective_properties(params, span / 2.0)  # the law's own loop at that amplitude
    return {
        "law": laws.law_of(params).name,
        "max_displacement_m": d_pos, "min_displacement_m": d_neg,
        "force_at_max_N": f_pos, "force_at_min_N": f_neg,
        "effective_stiffness_N_m": k_eff,
        "effective_period_s": effective_period(params, k_eff),
        "effective_damping": ideal["hysteretic_damping"],
        "peak_cycle_energy_J": e_cycle,
        "peak_cycle_window_s_index": [start, end],
        "peak_cycle_damping": 2.0 / math.pi * e_cycle / (k_eff * span ** 2),
        "ideal_effective_stiffness_N_m": ideal["effective_stiffness"],
        "ideal_loop_energy_J": ideal["loop_energy"],
        "ideal_effective_damping": ideal["hysteretic_damping"],
        "ideal_effective_period_s": ideal["effective_period"],
        "characteristic_strength_N": ideal["characteristic_strength"],
        "yield_displacement_m": ideal["yield_displacement"],
        "residual_displacement_m": float(x[-1]),
        "dissipated_energy_J": float(energy[-1]),
        "definition": "ASCE 7-16 eq. 17.8-1: k_eff = (|F+| + |F-|)/(|D+| + |D-|), F+- the "
                      "bearing's force without c_b v_b as it arrives at D+-; effective_damping "
                      "(the design value): eq. 17.8-2 for the law's own loop at D = "
                      "(|D+| + |D-|)/2, E_loop/(2 pi k_eff D^2) with the loop 4 Q_d (D - D_y) "
                      "and the secant F(D)/D (ideal_*; Bouc-Wen: its steady cycle -D..D "
                      "integrated); peak_cycle_damping: not a code value, the energy dissipated "
                      "by yielding/friction over the record's cycle containing the peak "
                      "displacement, (2/pi) E_cycle/(k_eff (|D+| + |D-|)^2); viscous c_b in "
                      "neither"}


def loop_of(params, series):
    """equivalent_linear of a case's series (which hold NEEDED: the run always records them,
    ``engineering.needed_outputs``), or None if the bearing never moved."""
    return equivalent_linear(params, series["base.displacement"], series["bearing.force"],
                             series["bearing.dissipated_energy"], series.get(VELOCITY))


class LinearisationError(ValueError):
    """A nonlinear law without an elastic stiffness, and no amplitude to linearise it at."""


@dataclass
class Linearisation:
    """The linear bearing (k_b of eq. 22.11) that modal analysis and the design guideline use
    for a parameter set, and which stiffness that is."""
    law: str
    stiffness: float            # N/m: the k_b of eq. 22.11 the modes are computed with
    basis: str                  # which stiffness it is, for people
    displacement: float = None  # m: the bearing amplitude D it belongs to
    damping: float = None       # beta_eff at D: the loop's (eq. 17.8-2) + c_b's (viscous_damping)
    period: float = None        # s: T_eff = 2 pi sqrt(W / (g k_eff)), superstructure rigid
    viscous_damping: float = None  # c_b's part of damping (laws.viscous_damping)
    held: bool = False          # a sliding bearing that never slipped: the base is held

    def parameters(self, p):
        """p with this linear bearing in place of the law (a held base: the fixed base)."""
        if self.held:
            return dict(p, **{"bearing.model": laws.Linear.code, "fixed_base": True})
        return dict(p, **{"bearing.model": laws.Linear.code, "bearing.stiffness": self.stiffness})

    def json(self):
        return {"law": self.law, "stiffness_N_m": None if self.held else self.stiffness,
                "basis": self.basis, "displacement_m": self.displacement,
                "effective_damping": self.damping, "viscous_damping": self.viscous_damping,
                "effective_period_s": self.period}


def at_displacement(p, d=None):
    """The Linearisation of ``isofmu modal``/``design`` for the parameter set p: the law's
    secant k_eff = F(d)/d at a bearing amplitude d (m; ``laws.effective_properties``).
    Without d the linear law is k_b, the bilinear and Bouc-Wen laws their initial stiffness
    (small amplitudes, below yield); a sliding law has no elastic stiffness:
    LinearisationError."""
    law = laws.law_of(p)
    initial = law.initial_stiffness(p)
    if law.family == laws.LINEAR:
        return Linearisation(law.name, *initial)
    if d is None and initial is not None:  # the initial tangent k_lin + k_p
        d_y = p["bearing.yield_force"] / p["bearing.stiffness"]
        k, which = initial
        return Linearisation(law.name, k, f"the initial stiffness {which} (pre-yield: valid "
                             f"for amplitudes below the yield displacement D_y = F_y/k_1 = "
                             f"{d_y:.4g} m)")
    if d is None:
        raise LinearisationError(f"bearing.model = {p['bearing.model']} ({law.name}) has no "
                                 "elastic stiffness of its own (it sticks until the friction force "
                                 "mu W is reached, then slips): its equivalent linear "
                                 "stiffness k_eff = F(D)/D needs the bearing displacement "
                                 "amplitude D")
    e = effective_properties(p, d)
    if not e["effective_stiffness"] > 0.0:
        # the law's own parameters name the cause (issue 20: a diverging Bouc-Wen set was
        # blamed on the friction coefficient, which Bouc-Wen does not read)
        if "bearing.friction_coefficient" in law.parameters:
            raise LinearisationError(f"bearing.model = {p['bearing.model']} ({law.name}) with "
                                     "friction coefficient "
                                     f"{p['bearing.friction_coefficient']!r} has no stiffness "
                                     "at any amplitude: the base is free")
        given = ", ".join(f"{n.split('.', 1)[1]} = {p[n]!r}" for n in law.parameters)
        raise LinearisationError(f"bearing.model = {p['bearing.model']} ({law.name}) with "
                                 f"{given} has no positive secant stiffness at D = {d!r} m "
                                 f"(F(D)/D = {e['effective_stiffness']:.4g} N/m): its "
                                 "steady cycle at that amplitude is not a bearing's loop")
    elastic = "" if e["characteristic_strength"] == 0.0 or e["loop_energy"] > 0.0 else (
        f"; elastic, D <= D_y = {e['yield_displacement']:.4g} m")
    return Linearisation(law.name, e["effective_stiffness"],
                         f"the effective stiffness k_eff = F(D)/D, the secant of the law's loop "
                         f"at D (ASCE 7-16 ch. 17 equivalent linear bearing{elastic})", d,
                         e["effective_damping"], e["effective_period"], e["viscous_damping"])


def of_run(p, series):
    """The Linearisation of a run's modal table: for a nonlinear law the loop's k_eff at the
    case's peak base displacement (ASCE 7-16 eq. 17.8-1, ``equivalent_linear``)."""
    if not is_nonlinear(p):
        return at_displacement(p)
    entry = loop_of(p, series)
    law = laws.law_of(p).name
    if entry is None:  # never moved: still elastic (bilinear), stuck (sliding)
        k_lin, k_p, _ = laws.law_of(p).element(p)
        if math.isinf(k_p):
            return Linearisation(law, math.inf, "no bearing stiffness: the bearing never "
                                 "slipped (rigid stick) and the base mat moved with the "
                                 "ground, so the modes are the fixed base's (eq. 22.14)", held=True)
        return Linearisation(law, k_lin + k_p, "the initial stiffness: the bearing never "
                             "left its elastic range")
    span = abs(entry["max_displacement_m"]) + abs(entry["min_displacement_m"])
    viscous = viscous_damping(p, entry["effective_stiffness_N_m"])
    return Linearisation(law, entry["effective_stiffness_N_m"],
                         "the effective stiffness k_eff of the run's loop at its peak base "
                         "displacement, ASCE 7-16 eq. 17.8-1: (|F+| + |F-|)/(|D+| + |D-|), "
                         "D = (|D+| + |D-|)/2", span / 2.0, entry["effective_damping"] + viscous,
                         entry["effective_period_s"], viscous)

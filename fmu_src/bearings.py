"""Hysteretic and sliding bearing laws, and the steppers that integrate the structure on them.

Standard library only (ships inside the FMU). The bearing force F_b(x_b, v_b, history) replaces
k_b x_b + c_b v_b in the base row of eq. 22.11:

    m_b x_b'' + c_s (v_b - v_s) + k_s (x_b - x_s) + F_b = -m_b a_g

Laws 2-4 are one material each (OpenSees' element/material split): a linear spring k_lin and
the bearing's dashpot c_b in parallel with one elastic-perfectly-plastic (EPP) element of
stiffness k_p and strength F_p, whose force is F_p = k_p (x_b - x_p) while elastic (|F| < F_p)
and +-F_p while yielding or sliding (x_p, the plastic offset, then follows x_b):

* bilinear (lead-rubber, kinematic hardening): k_lin = alpha k_1, k_p = (1 - alpha) k_1,
  F_p = (1 - alpha) F_y: the elastic range 2 F_y travels with the loop;
* flat sliding (Coulomb, Table 22.1's mu): k_lin = 0, F_p = mu W, W = (m_e + m_s + m_b) g;
* friction pendulum: k_lin = W / R, F_p = mu W.

The EPP's stick stiffness k_p of the sliding laws is ``bearing.stick_stiffness``; 0 means a rigid
stick (true stick-slip: while stuck v_b = 0 and the base moves with the ground, the friction
force being whatever equilibrium asks, |F| <= mu W).

Exact integrator (integrator 1): between events the system is linear time-invariant with a
constant extra force on the base (elastic: -k_p x_p; yielding/sliding: +-F_p; rigid stick: the
base rows removed), so each segment is the exact exponential of the augmented state
w = (z, a_g, r, F0): the same matrix exponential as the linear model (kernel.expm), cached per
substep for each mode. The step is cut into substeps no longer than 1 / rho (rho the balanced
norm of the stiffest mode's state matrix, i.e. under a sixth of the fastest period); the event
functions (|F| = F_p: yield or slip; v_b = 0: unload or stop) are checked at each substep end,
and when one has changed sign the substep is redone with the Taylor polynomial of the
trajectory (degree 30, exact to round-off at rho tau <= 1), the event located by bisection on
that polynomial to 1e-12 of the communication step, the mode switched there and the rest of
the substep integrated in the new mode. What is approximated: an event pair (a crossing and
its return) within one substep is missed; at an event the state is projected to the event
surface (v_b = 0 set exactly at a stop, F = +-F_p at yield), an error of the location
tolerance's order. Dissipated energy F_p |dx_p| is summed exactly per segment.

Newmark-beta (integrator 2): the textbook recurrence with the EPP force by return mapping and
Newton iterations on the end-of-step equilibrium (consistent tangent: k_p elastic, 0 plastic),
as OpenSees' Newmark + Newton with the same materials. A rigid stick has no stiffness for it:
refused at validation.

Bouc-Wen (law 5, ``BoucWen``) is smooth, so not piecewise linear: the spring alpha k_1 and c_b in
parallel with (1 - alpha) k_1 z, Wen's hysteretic displacement z. The exact integrator takes
classical RK4 substeps (bouc_wen_stepper: within 1e-5 of every peak on El Centro); Newmark-beta
the backward-Euler z of OpenSees' BoucWen with its consistent tangent.
"""

import math

from .kernel import (N_OUTPUTS, ParameterError, _balance, _finite, _state_space, expm, matrices,
                     output_rows)
from .structure_interface import (BEARING_LAWS, BILINEAR, BOUC_WEN, LINEAR, NEWMARK,
                                  OUTPUT_NAMES, PENDULUM, SLIDING)

#: standard gravity (m/s2), for the weight W = (m_e + m_s + m_b) g the sliding bearings carry
GRAVITY = 9.80665
#: the Taylor degree of a segment's trajectory (rho tau <= 1: remainder below 1 / 31!)
_DEGREE = 30
#: event location: bisection down to this fraction of the communication step
_EVENT_TOL = 1e-12
#: events in one substep beyond this count mean chatter: the step is discarded
_MAX_EVENTS = 200
#: event-detection substeps in one communication step at most (a step size this long for the
#: stiffest mode is refused rather than run for minutes)
MAX_SUBSTEPS = 1_000_000

_I_XP = OUTPUT_NAMES.index("bearing.plastic_displacement")
_I_MODE = OUTPUT_NAMES.index("bearing.slip_state")
_I_ENERGY = OUTPUT_NAMES.index("bearing.dissipated_energy")
#: where _write puts what follows the state, by name (the table's order is not assumed)
_WRITTEN = tuple(OUTPUT_NAMES.index(name) for name in (
    "equipment.acceleration", "structure.acceleration", "base.acceleration",
    "structure.base_shear", "bearing.force", "structure.drift", "equipment.deformation",
    "equipment.peak_acceleration", "structure.peak_acceleration", "base.peak_acceleration",
    "base.peak_displacement", "structure.peak_drift", "equipment.peak_deformation",
    "bearing.plastic_displacement", "bearing.slip_state", "bearing.dissipated_energy"))
#: the running peaks, read in this order (_WRITTEN's)
_PEAKS = _WRITTEN[7:13]
_XB, _VB = 2, 5  # base displacement and velocity in the state


def weight(p):
    """W = (m_e + m_s + m_b) g: the weight the bearings carry (N)."""
    return (p["equipment.mass"] + p["structure.mass"] + p["base.mass"]) * GRAVITY


def is_nonlinear(p):
    """Whether the parameters ask for a nonlinear bearing (a fixed base has no bearing)."""
    return p["bearing.model"] != LINEAR and not p["fixed_base"]


def element(p):
    """(k_lin, k_p, F_p) of the law: the linear spring and the EPP element (k_p = inf: rigid).
    Bouc-Wen's: the bilinear law of its initial tangent and its strength (1 - alpha) k_1 z_max."""
    model, k_1 = p["bearing.model"], p["bearing.stiffness"]
    if model == BOUC_WEN:
        bw = BoucWen(p)
        return bw.k_lin, bw.k_h * bw.a, bw.k_h * bw.z_max
    if model == BILINEAR:
        alpha = p["bearing.post_yield_ratio"]
        return alpha * k_1, (1.0 - alpha) * k_1, (1.0 - alpha) * p["bearing.yield_force"]
    stick = p["bearing.stick_stiffness"] or math.inf
    k_lin = weight(p) / p["bearing.radius"] if model == PENDULUM else 0.0
    return k_lin, stick, p["bearing.friction_coefficient"] * weight(p)


def validate(p):
    """Raise ParameterError for the first bearing parameter the chosen law cannot run with
    (the generic checks, finite and non-negative stiffnesses, are kernel.validate's)."""
    model = p["bearing.model"]
    if isinstance(model, bool) or model not in BEARING_LAWS:
        laws = ", ".join(f"{k} ({v})" for k, v in BEARING_LAWS.items())
        raise ParameterError("bearing.model", model, f"one of {laws}")
    if model == LINEAR:
        return
    checks = {BILINEAR: (("bearing.yield_force", "positive", lambda x: x > 0.0),
                         ("bearing.post_yield_ratio", "in [0, 1]", lambda x: 0.0 <= x <= 1.0)),
              BOUC_WEN: (("bearing.yield_force", "positive", lambda x: x > 0.0),
                         ("bearing.post_yield_ratio", "in [0, 1]", lambda x: 0.0 <= x <= 1.0),
                         ("bearing.bouc_wen_a", "positive", lambda x: x > 0.0),
                         ("bearing.bouc_wen_n", "in [1, 20]", lambda x: 1.0 <= x <= 20.0),
                         ("bearing.bouc_wen_beta", "finite", lambda x: True),
                         ("bearing.bouc_wen_gamma", "finite", lambda x: True)),
              SLIDING: (("bearing.friction_coefficient", ">= 0", lambda x: x >= 0.0),),
              PENDULUM: (("bearing.friction_coefficient", ">= 0", lambda x: x >= 0.0),
                         ("bearing.radius", "positive", lambda x: x > 0.0))}[model]
    for name, requirement, ok in checks:
        x = p[name]
        if not _finite(x):
            raise ParameterError(name, x, "a finite number")
        if not ok(x):
            raise ParameterError(name, x, requirement)
    if model in (BILINEAR, BOUC_WEN) and not p["bearing.stiffness"] > 0.0:
        raise ParameterError("bearing.stiffness", p["bearing.stiffness"],
                             f"positive for the {BEARING_LAWS[model]} law (its initial "
                             "stiffness k_1)")
    if model == BOUC_WEN and not p["bearing.bouc_wen_beta"] + p["bearing.bouc_wen_gamma"] > 0.0:
        raise ParameterError("bearing.bouc_wen_gamma", p["bearing.bouc_wen_gamma"],
                             f"> -beta = {-p['bearing.bouc_wen_beta']!r} (beta + gamma > 0 "
                             "bounds the hysteretic displacement z)")
    if (model in (SLIDING, PENDULUM) and p["integrator"] == NEWMARK
            and p["bearing.stick_stiffness"] == 0.0 and p["bearing.friction_coefficient"] > 0):
        raise ParameterError("bearing.stick_stiffness", 0.0,
                             "positive with integrator 2 (Newmark-beta has no tangent for a "
                             "rigid stick; the exact integrator 1 takes 0)")


def _write(buf, off, z, values):
    """Write the state z and the other outputs (in _WRITTEN's order) into buf at off: True, or
    False and nothing written if one is not finite."""
    out = buf[off:off + N_OUTPUTS]
    out[:6] = z
    for i, x in zip(_WRITTEN, values):
        out[i] = float(x)
    if not all(x - x == 0.0 for x in out):
        return False
    buf[off:off + N_OUTPUTS] = out
    return True


def _outputs_of(p, k_lin):
    """What every nonlinear stepper needs to write its outputs: the rows of the accelerations
    of equipment and structure and of the base shear (none involves the bearing), k_s, c_s,
    m_b."""
    rows, _ = output_rows(dict(p, **{"bearing.stiffness": k_lin, "fixed_base": False}))
    return rows[0], rows[1], rows[3], p["structure.stiffness"], p["structure.damping"], \
        p["base.mass"]


def _track(out, z, f_b, peaks):
    """The accelerations (e, s, b) at state z with bearing force f_b, and the running peaks
    (in _PEAKS' order) updated with them."""
    acc_e, acc_s, _, k_s, c_s, m_b = out
    ae = sum(x * y for x, y in zip(acc_e, z))
    as_ = sum(x * y for x, y in zip(acc_s, z))
    ab = -(k_s * (z[_XB] - z[1]) + c_s * (z[_VB] - z[4]) + f_b) / m_b
    pe, ps, pb, pd, pr, pm = peaks
    return (ae, as_, ab), (max(pe, abs(ae)), max(ps, abs(as_)), max(pb, abs(ab)),
                           max(pd, abs(z[_XB])), max(pr, abs(z[1] - z[_XB])),
                           max(pm, abs(z[0] - z[1])))


def _finish(buf, off, out, z, acc, f_b, peaks, x_p, state, energy):
    """Write the step's outputs (the linear stepper's contract: True, or False and nothing
    written)."""
    shear = sum(x * y for x, y in zip(out[2], z))
    return _write(buf, off, z, acc + (shear, f_b, z[1] - z[_XB], z[0] - z[1]) + peaks
                  + (x_p, state, energy))


# ----------------------------------------------------------------------------------------------
# Small helpers on lists
# ----------------------------------------------------------------------------------------------

def _matvec(a, w):
    return [sum(x * y for x, y in zip(row, w)) for row in a]


def _horner(coeffs, t):
    s = 0.0
    for c in reversed(coeffs):
        s = s * t + c
    return s


# ----------------------------------------------------------------------------------------------
# The material: modes and the augmented state matrices of each
# ----------------------------------------------------------------------------------------------

class Material:
    """The EPP element and linear spring of one law on the structure of one parameter set.

    Modes: 0 elastic (finite k_p) or stuck (rigid), +-1 yielding/sliding in that direction.
    ``aug[stick]`` is the 9 x 9 matrix of w' = Aug w for w = (z, a_g, r, F0): F0 the constant
    part of the EPP force (elastic: -k_p x_p, the k_p x_b part is in the stiffness; slipping:
    +-F_p; rigid stick: unused, the base rows are zero so x_b stays put and v_b = 0).
    """

    def __init__(self, p):
        self.k_lin, self.k_p, self.f_p = element(p)
        self.rigid = math.isinf(self.k_p)
        self.c_b = p["bearing.damping"]
        self.m_b = p["base.mass"]
        self.k_s, self.c_s = p["structure.stiffness"], p["structure.damping"]
        #: no strength: the element never sticks (mu = 0, alpha = 1): always "slipping" at 0
        self.free = self.f_p == 0.0
        self.aug = {True: self._aug(p, stick=True), False: self._aug(p, stick=False)}
        rho = 0.0
        for a in self.aug.values():
            bal, _ = _balance([row[:6] for row in a[:6]])
            rho = max(rho, max(sum(abs(x) for x in col) for col in zip(*bal)))
        self.rho = rho

    def _aug(self, p, stick):
        q = dict(p, **{"bearing.stiffness": self.k_lin, "fixed_base": False})
        m, k, c = matrices(q)
        if stick and not self.rigid:
            k[2][2] += self.k_p
        a = [[0.0] * 9 for _ in range(9)]
        for i in range(3):
            a[i][3 + i] = 1.0
            if stick and self.rigid and i == 2:
                continue  # stuck: v_b' = 0
            for j in range(3):
                a[3 + i][j] = -k[i][j] / m[i]
                a[3 + i][3 + j] = -c[i][j] / m[i]
            a[3 + i][6] = -1.0
        if not (stick and self.rigid):
            a[5][8] = -1.0 / m[2]  # the constant force F0 acts on the base
        a[6][7] = 1.0  # a_g' = r
        return a

    def constant(self, mode, x_p):
        """F0 of the mode: the EPP force's part the stiffness does not carry."""
        if mode:
            return mode * self.f_p
        return 0.0 if self.rigid else -self.k_p * x_p

    def stick_force(self, w):
        """The EPP force equilibrium asks for while the base is held (rigid stick): the base
        row with x_b'' = 0 (v_b = 0)."""
        return (-self.m_b * w[6] + self.k_s * (w[1] - w[2]) + self.c_s * (w[4] - w[5])
                - self.k_lin * w[2] - self.c_b * w[5])

    def epp_force(self, mode, w, x_p):
        if self.free:
            return 0.0
        if mode:
            return mode * self.f_p
        if self.rigid:
            return self.stick_force(w)
        return self.k_p * (w[_XB] - x_p)

    def events(self, mode):
        """Event functions g(w) (linear in w, valid while all are >= 0) of the mode, as rows."""
        if mode:
            row = [0.0] * 9
            row[_VB] = float(mode)
            return [row]
        if self.rigid:  # F_p -+ F_req >= 0
            f = [0.0, self.k_s, -self.k_s - self.k_lin, 0.0, self.c_s, -self.c_s - self.c_b,
                 -self.m_b, 0.0, 0.0]
        else:  # F_p -+ (k_p x_b + F0) >= 0
            f = [0.0] * 9
            f[_XB], f[8] = self.k_p, 1.0
        return [[-s * x for x in f] for s in (1.0, -1.0)]

    def offset(self, mode):
        """The constant term of each event function (F_p for the force bounds)."""
        return [0.0] if mode else [self.f_p, self.f_p]

    def switch(self, mode, w, x_p):
        """The mode after an event of ``mode`` at w (a mode's event has just turned negative),
        with the state projected onto the event surface: (mode, w, x_p)."""
        w = list(w)
        if mode:  # v_b has reached zero: stop, or reverse
            if self.rigid:
                w[_VB] = 0.0
                f = self.stick_force(w)
                if abs(f) <= self.f_p:
                    return 0, w, w[_XB]
                return (1 if f > 0.0 else -1), w, w[_XB]
            return 0, w, w[_XB] - mode * self.f_p / self.k_p  # unload elastically from +-F_p
        f = self.stick_force(w) if self.rigid else self.k_p * (w[_XB] - x_p)
        s = 1 if f > 0.0 else -1
        return s, w, (w[_XB] if self.rigid else w[_XB] - s * self.f_p / self.k_p)


# ----------------------------------------------------------------------------------------------
# Exact (event-driven) stepper
# ----------------------------------------------------------------------------------------------

def _taylor(aug, w, tau_max):
    """Coefficients d_k (k = 0.._DEGREE) of w(tau) = sum d_k tau^k = expm(tau Aug) w."""
    d = [list(w)]
    floor = 1e-20 * max(abs(x) for x in w)
    for k in range(1, _DEGREE + 1):
        nxt = [x / k for x in _matvec(aug, d[-1])]
        d.append(nxt)
        if max(abs(x) for x in nxt) * tau_max ** k <= floor:
            break  # the remaining terms are below round-off
    return d


def _at(d, tau):
    return [_horner([dk[i] for dk in d], tau) for i in range(len(d[0]))]


def _first_event(d, rows, offsets, tau_end, tol):
    """The earliest located event in (0, tau_end] of the trajectory d: (tau, index) or None.
    A function that is negative at tau_end has crossed (each is >= 0 at the start, or 0 there
    on entering the mode); bisection keeps g(lo) >= 0 > g(hi) and returns hi."""
    best = None
    for idx, (row, c0) in enumerate(zip(rows, offsets)):
        coeffs = [sum(x * y for x, y in zip(row, dk)) for dk in d]
        coeffs[0] += c0
        if _horner(coeffs, tau_end) >= 0.0:
            continue
        lo, hi = 0.0, tau_end if best is None else best[0]
        if best is not None and _horner(coeffs, hi) >= 0.0:
            continue  # crosses only after the event already found
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            if _horner(coeffs, mid) >= 0.0:
                lo = mid
            else:
                hi = mid
        best = (hi, idx)
    return best


def _valid(rows, offsets, w):
    return all(sum(x * y for x, y in zip(row, w)) + c0 >= 0.0 for row, c0 in zip(rows, offsets))


def exact_stepper(p, h):
    """step(buf, off, ag, r) for a nonlinear bearing, the exact event-driven integrator (see
    the module docstring); the linear stepper's contract (True, or False and nothing written)."""
    mat = Material(p)
    # event-detection substeps of at most 1/rho inside each of the user's substeps (the peaks
    # are tracked at the user's substeps, as for the linear law)
    per = max(1, math.ceil(mat.rho * h / p["substeps"]))
    if per * p["substeps"] > MAX_SUBSTEPS:
        raise ValueError(f"it needs more than {MAX_SUBSTEPS} event-detection substeps")
    n = p["substeps"] * per
    hs = h / n
    maps = {}
    for stick, a in mat.aug.items():
        e = expm([[x * hs for x in row] for row in a])
        maps[stick] = [row for row in e[:6]]
    out = _outputs_of(p, mat.k_lin)
    k_lin, c_b = mat.k_lin, mat.c_b
    f_p, free, tol = mat.f_p, mat.free, _EVENT_TOL * h
    ev = {m: (mat.events(m), mat.offset(m)) for m in (-1, 0, 1)}

    def advance(z, mode, x_p, a0, r, tau, energy):
        """One substep from state z in mode: (z, mode, x_p, energy) or None (chatter)."""
        if free:  # no strength: the element carries nothing, no events, no dissipation
            zn = _matvec(maps[False], list(z) + [a0, r, 0.0])
            return zn, 0, zn[_XB], energy
        w = list(z) + [a0, r, mat.constant(mode, x_p)]
        zn = _matvec(maps[mode == 0], w)
        rows, offs = ev[mode]
        wn = zn + [a0 + r * tau, r, w[8]]
        if _valid(rows, offs, wn):
            if mode:
                energy += f_p * mode * (zn[_XB] - z[_XB])
                x_p = zn[_XB] - (0.0 if mat.rigid else mode * f_p / mat.k_p)
            return zn, mode, x_p, energy
        remaining = tau
        for _ in range(_MAX_EVENTS):
            d = _taylor(mat.aug[mode == 0], w, remaining)
            found = _first_event(d, rows, offs, remaining, tol)
            t = remaining if found is None else found[0]
            wt = _at(d, t)
            if mode:
                energy += f_p * mode * (wt[_XB] - w[_XB])
            if found is None:
                if mode:
                    x_p = wt[_XB] - (0.0 if mat.rigid else mode * f_p / mat.k_p)
                return wt[:6], mode, x_p, energy
            mode, wt, x_p = mat.switch(mode, wt, x_p)
            wt[8] = mat.constant(mode, x_p)
            rows, offs = ev[mode]
            w, remaining = wt, remaining - t
            if remaining <= 0.0:
                return w[:6], mode, x_p, energy
        return None

    ends = tuple(h * (j + 1) / n for j in range(n - 1)) + (h,)
    tracked = frozenset(j for j in range(n) if (j + 1) % per == 0)

    def step(buf, off, ag, r):
        z = buf[off:off + 6]
        peaks = tuple(buf[off + i] for i in _PEAKS)
        x_p, energy = buf[off + _I_XP], buf[off + _I_ENERGY]
        m = buf[off + _I_MODE]
        mode = 1 if m > 0.5 else (-1 if m < -0.5 else 0)
        if free:
            mode = 0
        elif mode == 0 and mat.rigid:
            z[_VB] = 0.0  # stuck means v_b = 0
        start = 0.0
        for j, tau in enumerate(ends):
            got = advance(z, mode, x_p, ag + r * start, r, tau - start, energy)
            if got is None:
                return False
            z, mode, x_p, energy = got
            start = tau
            if j not in tracked:
                continue
            a = ag + r * tau
            w = list(z) + [a, r, mat.constant(mode, x_p)]
            f_b = k_lin * z[_XB] + c_b * z[_VB] + mat.epp_force(mode, w, x_p)
            acc, peaks = _track(out, z, f_b, peaks)
        return _finish(buf, off, out, z, acc, f_b, peaks, x_p, mode, energy)

    return step


# ----------------------------------------------------------------------------------------------
# Newmark-beta with Newton iterations
# ----------------------------------------------------------------------------------------------

def _solve3(a, b):
    """Solve the 3 x 3 system a x = b (Cramer's rule is fine for a symmetric positive
    definite effective stiffness)."""
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = a
    det = (a00 * (a11 * a22 - a12 * a21) - a01 * (a10 * a22 - a12 * a20)
           + a02 * (a10 * a21 - a11 * a20))
    b0, b1, b2 = b
    x0 = (b0 * (a11 * a22 - a12 * a21) - a01 * (b1 * a22 - a12 * b2)
          + a02 * (b1 * a21 - a11 * b2)) / det
    x1 = (a00 * (b1 * a22 - a12 * b2) - b0 * (a10 * a22 - a12 * a20)
          + a02 * (a10 * b2 - b1 * a20)) / det
    x2 = (a00 * (a11 * b2 - b1 * a21) - a01 * (a10 * b2 - b1 * a20)
          + b0 * (a10 * a21 - a11 * a20)) / det
    return [x0, x1, x2]


def _epp_material(p):
    """(k_lin, update, commit) of the EPP laws for Newmark: update(x_b, x_b0, x_p) -> (force,
    tangent, x_p) by return mapping from the committed x_p; commit(...) -> (dissipated
    energy F_p |dx_p|, slip state)."""
    k_lin, k_p, f_p = element(p)
    inert = f_p == 0.0 or k_p == 0.0

    def update(x_b, x_b0, x_p):
        if inert:
            return 0.0, 0.0, x_p
        trial = k_p * (x_b - x_p)
        if trial > f_p:
            return f_p, 0.0, x_b - f_p / k_p
        if trial < -f_p:
            return -f_p, 0.0, x_b + f_p / k_p
        return trial, k_p, x_p

    def commit(x_b, x_b0, x_p, xp1, f):
        if xp1 != x_p:
            return abs(f) * abs(xp1 - x_p), (1 if xp1 > x_p else -1)
        return 0.0, 0

    return k_lin, update, commit


def newmark_stepper(p, h):
    """step(buf, off, ag, r) for a nonlinear bearing by Newmark-beta with Newton iterations
    (the EPP element's return mapping, its consistent tangent; Bouc-Wen: BoucWen.update);
    equilibrium at t_n gives the starting acceleration, the load at t_{n+1} is
    -M r (a_n + r h), as the linear Newmark."""
    if p["bearing.model"] == BOUC_WEN:
        bw = BoucWen(p)
        k_lin, update, commit = bw.k_lin, bw.update, bw.commit
    else:
        k_lin, update, commit = _epp_material(p)
    q = dict(p, **{"bearing.stiffness": k_lin, "fixed_base": False})
    m, k, c = matrices(q)
    out = _outputs_of(p, k_lin)
    g, be = p["newmark_gamma"], p["newmark_beta"]
    n = p["substeps"]
    hs = h / n
    c0, c1 = 1.0 / (be * hs * hs), g / (be * hs)
    keff = [[(m[i] if i == j else 0.0) * c0 + c[i][j] * c1 + k[i][j] for j in range(3)]
            for i in range(3)]
    c_b = p["bearing.damping"]
    ends = tuple(h * (j + 1) / n for j in range(n - 1)) + (h,)

    def step(buf, off, ag, r):
        x, v = buf[off:off + 3], buf[off + 3:off + 6]
        peaks = tuple(buf[off + i] for i in _PEAKS)
        x_p, energy = buf[off + _I_XP], buf[off + _I_ENERGY]
        mode = 0
        start = 0.0
        for tau in ends:
            a_start, a_end = ag + r * start, ag + r * tau
            f_n = update(x[2], x[2], x_p)[0]
            acc = [(-m[i] * a_start - sum(c[i][j] * v[j] + k[i][j] * x[j] for j in range(3))
                    - (f_n if i == 2 else 0.0)) / m[i] for i in range(3)]
            xt = [x[i] + hs * v[i] + (0.5 - be) * hs * hs * acc[i] for i in range(3)]
            vt = [v[i] + (1.0 - g) * hs * acc[i] for i in range(3)]
            x1 = list(x)
            for _ in range(50):
                a1 = [c0 * (x1[i] - xt[i]) for i in range(3)]
                v1 = [vt[i] + g * hs * a1[i] for i in range(3)]
                f, kt, xp1 = update(x1[2], x[2], x_p)
                res = [m[i] * (a1[i] + a_end) + sum(c[i][j] * v1[j] + k[i][j] * x1[j]
                                                    for j in range(3)) + (f if i == 2 else 0.0)
                       for i in range(3)]
                jac = [row[:] for row in keff]
                jac[2][2] += kt
                dx = _solve3(jac, [-x for x in res])
                x1 = [x1[i] + dx[i] for i in range(3)]
                if max(abs(d) for d in dx) <= 1e-14 * (1.0 + max(abs(y) for y in x1)):
                    break
            a1 = [c0 * (x1[i] - xt[i]) for i in range(3)]
            v1 = [vt[i] + g * hs * a1[i] for i in range(3)]
            f, _, xp1 = update(x1[2], x[2], x_p)
            de, mode = commit(x1[2], x[2], x_p, xp1, f)
            energy += de
            x, v, x_p = x1, v1, xp1
            start = tau
            z = x + v
            f_b = k_lin * x[2] + c_b * v[2] + f
            acc, peaks = _track(out, z, f_b, peaks)
        return _finish(buf, off, out, z, acc, f_b, peaks, x_p, mode, energy)

    return step


# ----------------------------------------------------------------------------------------------
# Bouc-Wen (smooth hysteresis)
# ----------------------------------------------------------------------------------------------

class BoucWen:
    """The Bouc-Wen law (5): F_b = alpha k_1 x_b + (1 - alpha) k_1 z + c_b v_b with the
    hysteretic displacement z' = v_b (A - |z / D_y|^n (gamma + beta sgn(v_b z))), D_y = F_y / k_1
    (OpenSees' BoucWen with z its strain, beta and gamma divided by D_y^n). |z| stays below
    z_max = D_y (A / (beta + gamma))^(1/n) while loading. The bearing's outputs: x_p = x_b - z,
    slip state z / z_max, dissipated energy the integral of (1 - alpha) k_1 z (v_b - z'/A),
    the loop's work less the energy (1 - alpha) k_1 z^2 / (2 A) the element stores."""

    #: Newton iterations of the Newmark update at most, and their tolerance (of z_max)
    ITERATIONS, TOL = 50, 1e-15
    #: an RK4 substep that moves z by more than SPLIT z_max, or across a reversal (v_b = 0) or
    #: z = 0 (where z' has a kink: RK4 would drop to second order there), or is longer than
    #: RATE over z's stiffness near its bound, is halved, down to 2^-DEPTH of it
    SPLIT, DEPTH, RATE = 0.05, 12, 0.5
    #: RK4 substeps per 1 / rho (RK4's phase error per substep ~ (rho tau)^5 / 120)
    RHO_STEPS = 4

    def __init__(self, p):
        k_1, alpha = p["bearing.stiffness"], p["bearing.post_yield_ratio"]
        self.k_lin, self.k_h = alpha * k_1, (1.0 - alpha) * k_1
        self.d_y = p["bearing.yield_force"] / k_1
        self.a, self.beta = p["bearing.bouc_wen_a"], p["bearing.bouc_wen_beta"]
        self.gamma, self.n = p["bearing.bouc_wen_gamma"], p["bearing.bouc_wen_n"]
        self.z_max = self.d_y * (self.a / (self.beta + self.gamma)) ** (1.0 / self.n)

    def _phi(self, z, dx):
        """(Phi, dPhi/dz) of Wen's z' = v_b Phi for the direction of dx (OpenSeesPy's signum:
        -1 at 0). bouc_wen_stepper's rhs writes Phi out inline (its hot loop)."""
        psi = self.gamma + self.beta * (1.0 if dx * z > 0.0 else -1.0)
        u = abs(z) / self.d_y
        phi = self.a - u ** self.n * psi
        if z == 0.0:
            return phi, 0.0
        return phi, -self.n * u ** (self.n - 1.0) * psi / self.d_y * (1.0 if z > 0.0 else -1.0)

    def update(self, x_b, x_b0, x_p):
        """Newmark: z at x_b by backward Euler from the committed z0 = x_b0 - x_p (as OpenSees'
        BoucWen), the root of g(z) = z - z0 - dx Phi(z) between z0 and +-z_max (g changes sign
        there: Phi >= 0 for |z| <= z_max, Phi = 0 at the bound), by Newton steps kept inside
        the bracket by bisection: (force, tangent dF/dx_b, x_b - z)."""
        z0, dx = x_b0 - x_p, x_b - x_b0
        lo, hi = (z0, max(z0, self.z_max)) if dx > 0.0 else (min(z0, -self.z_max), z0)
        z = z0
        for _ in range(self.ITERATIONS):
            phi, dphi = self._phi(z, dx)
            g = z - z0 - dx * phi
            if g > 0.0:
                hi = z
            elif g < 0.0:
                lo = z
            else:
                break
            slope = 1.0 - dx * dphi
            nxt = z - g / slope if slope > 0.0 else 0.5 * (lo + hi)
            if not lo < nxt < hi:
                nxt = 0.5 * (lo + hi)
            done = abs(nxt - z) <= self.TOL * self.z_max
            z = nxt
            if done:
                break
        phi, dphi = self._phi(z, dx)
        slope = 1.0 - dx * dphi
        tangent = self.k_h * phi / slope if slope > 0.0 else 0.0
        return self.k_h * z, tangent, x_b - z

    def commit(self, x_b, x_b0, x_p, xp1, f):
        """(dissipated energy over the step: the rate (1 - alpha) k_1 z (v_b - z'/A) at the
        step's end, as backward Euler takes z'; slip state z / z_max)."""
        z0, z1 = x_b0 - x_p, x_b - xp1
        return self.k_h * z1 * ((x_b - x_b0) - (z1 - z0) / self.a), z1 / self.z_max


def bouc_wen_stepper(p, h):
    """step(buf, off, ag, r) for the Bouc-Wen law, exact integrator (1): classical RK4 on the
    state (x, v, z, dissipated energy) with a_g the line, at substeps no longer than 1 / rho
    (rho: the balanced norm of the state matrix at the initial tangent, as the EPP laws), each
    halved while it moves z by more than BoucWen.SPLIT of z_max. Not exact: RK4's error is
    below 1e-6 of every peak on El Centro (measured against 16 times the substeps in the
    tests), and OpenSees' BoucWen agrees to 0.5 %."""
    bw = BoucWen(p)
    q = dict(p, **{"bearing.stiffness": bw.k_lin, "fixed_base": False})
    m, k, c = matrices(q)
    tangent = dict(q, **{"bearing.stiffness": bw.k_lin + bw.k_h * bw.a})
    bal, _ = _balance(_state_space(tangent)[0])
    rho = max(sum(abs(x) for x in col) for col in zip(*bal))
    per = max(1, math.ceil(bw.RHO_STEPS * rho * h / p["substeps"]))
    if per * p["substeps"] > MAX_SUBSTEPS:
        raise ValueError(f"it needs more than {MAX_SUBSTEPS} event-detection substeps")
    n = p["substeps"] * per
    out = _outputs_of(p, bw.k_lin)
    k_lin, k_h, c_b, a_bw = bw.k_lin, bw.k_h, p["bearing.damping"], bw.a
    split = bw.SPLIT * bw.z_max
    #: z' = v_b Phi(z) is stiff near the bound: |dz'/dz| reaches n |v_b| A / z_max there
    stiff = bw.RATE * bw.z_max / (bw.n * bw.a)

    (k0, k1, k2), (c0, c1, c2), (m0, m1, m2) = k, c, m
    bw_a, bw_n, bw_beta, bw_gamma, d_y = bw.a, bw.n, bw.beta, bw.gamma, bw.d_y

    def rhs(y, ag):
        """y' (the sums unrolled, in the order of sum() over j: the C twin's)."""
        x0, x1, x2, v0, v1, v2, z = y[0], y[1], y[2], y[3], y[4], y[5], y[6]
        f0 = (k0[0] * x0 + c0[0] * v0) + (k0[1] * x1 + c0[1] * v1) + (k0[2] * x2 + c0[2] * v2)
        f1 = (k1[0] * x0 + c1[0] * v0) + (k1[1] * x1 + c1[1] * v1) + (k1[2] * x2 + c1[2] * v2)
        f2 = (k2[0] * x0 + c2[0] * v0) + (k2[1] * x1 + c2[1] * v1) + (k2[2] * x2 + c2[2] * v2)
        f2 += k_h * z
        s = 1.0 if v2 * z > 0.0 else -1.0  # BoucWen._phi, inline
        dz = v2 * (bw_a - (abs(z) / d_y) ** bw_n * (bw_gamma + bw_beta * s))
        return [v0, v1, v2, -f0 / m0 - ag, -f1 / m1 - ag, -f2 / m2 - ag, dz,
                k_h * z * (v2 - dz / a_bw)]

    def rk4(y, a0, r, hs):
        k1 = rhs(y, a0)
        k2 = rhs([x + 0.5 * hs * d for x, d in zip(y, k1)], a0 + r * (0.5 * hs))
        k3 = rhs([x + 0.5 * hs * d for x, d in zip(y, k2)], a0 + r * (0.5 * hs))
        k4 = rhs([x + hs * d for x, d in zip(y, k3)], a0 + r * hs)
        return [x + hs / 6.0 * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
                for x, d1, d2, d3, d4 in zip(y, k1, k2, k3, k4)]

    def advance(y, a0, r, hs, depth):
        y1 = rk4(y, a0, r, hs)
        if depth < bw.DEPTH and (abs(y1[6] - y[6]) > split or y1[5] * y[5] < 0.0
                                 or y1[6] * y[6] < 0.0
                                 or hs * max(abs(y[5]), abs(y1[5])) > stiff):
            half = 0.5 * hs
            y1 = advance(advance(y, a0, r, half, depth + 1), a0 + r * half, r, half, depth + 1)
        return y1

    ends = tuple(h * (j + 1) / n for j in range(n - 1)) + (h,)
    tracked = frozenset(j for j in range(n) if (j + 1) % per == 0)

    def step(buf, off, ag, r):
        peaks = tuple(buf[off + i] for i in _PEAKS)
        y = buf[off:off + 6] + [buf[off + _XB] - buf[off + _I_XP], buf[off + _I_ENERGY]]
        start = 0.0
        for j, tau in enumerate(ends):
            y = advance(y, ag + r * start, r, tau - start, 0)
            start = tau
            if j not in tracked:
                continue
            f_b = k_lin * y[_XB] + c_b * y[_VB] + k_h * y[6]
            acc, peaks = _track(out, y, f_b, peaks)
        z = y[:6]
        return _finish(buf, off, out, z, acc, f_b, peaks, z[_XB] - y[6], y[6] / bw.z_max, y[7])

    return step


def stepper(p, h):
    """The nonlinear stepper of the parameters' integrator for communication step h."""
    if p["integrator"] == NEWMARK:
        return newmark_stepper(p, h)
    return bouc_wen_stepper(p, h) if p["bearing.model"] == BOUC_WEN else exact_stepper(p, h)


# ----------------------------------------------------------------------------------------------
# Equivalent linear properties (ASCE 7-16 ch. 17, AASHTO Guide Spec. for Seismic Isolation
# Design, Naeim & Kelly ch. 2): the secant of the loop's tip and the loop's area at amplitude D
# ----------------------------------------------------------------------------------------------

def effective_properties(p, d):
    """The equivalent linear bearing of the law at a bearing displacement amplitude d > 0 (m),
    for a cycle -d..+d: a dict of

    * ``effective_stiffness`` k_eff = F(d)/d (N/m), the secant to the loop's tip: F(d) =
      k_lin d + F_p once d exceeds the EPP element's yield displacement D_y = F_p/k_p (the
      bilinear law: k_2 + Q/d with k_2 = alpha k_1, Q = (1 - alpha) F_y), k_lin + k_p below it;
    * ``loop_energy`` E_loop = 4 F_p (d - D_y) (J), the area of the EPP element's loop (the
      linear spring stores and returns; 0 in the elastic range);
    * ``hysteretic_damping`` E_loop / (2 pi k_eff d^2), ASCE 7-16 eq. 17.8-2 for that loop;
    * ``viscous_damping`` c_b / (2 sqrt(k_eff M)): the dashpot's pi c_b w d^2 per cycle at the
      effective frequency w = sqrt(k_eff / M) over the same 2 pi k_eff d^2;
    * ``effective_damping``, their sum;
    * ``effective_period`` 2 pi sqrt(W / (g k_eff)) (s) (ASCE 7-16 eq. 17.5-2: the bearings
      carry W, the superstructure taken rigid; inf for k_eff = 0);
    * ``characteristic_strength`` Q = F_p (N), the loop's force at zero displacement;
      ``yield_displacement`` D_y (m); ``force`` F(d) (N); and ``k_lin``, ``k_p`` (inf: rigid).

    The linear law (model 1) is k_b at every amplitude, with its c_b. d must be positive and
    finite (ValueError otherwise: the secant of a zero amplitude is the tangent, not this).
    Bouc-Wen (model 5) has no closed form: its steady displacement-controlled cycle -d..+d is
    integrated (``bouc_wen_cycle``): F(d) = alpha k_1 d + (1 - alpha) k_1 z(d), E_loop the
    loop's area, Q its force at x = 0, D_y = F_y / k_1."""
    if not (d > 0.0 and d - d == 0.0):
        raise ValueError(f"the displacement amplitude must be a positive finite number of "
                         f"metres, not {d!r}")
    if p["bearing.model"] == BOUC_WEN:
        bw = BoucWen(p)
        z_d, e_loop, z_0 = bouc_wen_cycle(bw, d)
        return _effective(p, bw.k_lin * d + bw.k_h * z_d, d, e_loop, bw.k_h * z_0, bw.d_y,
                          bw.k_lin, bw.k_h * bw.a)
    if p["bearing.model"] == LINEAR:
        k_lin, k_p, f_p = p["bearing.stiffness"], 0.0, 0.0
    else:
        k_lin, k_p, f_p = element(p)
    # the EPP element yields (slips) at D_y = F_p / k_p: 0 for a rigid stick or no strength
    d_y = f_p / k_p if f_p > 0.0 and 0.0 < k_p < math.inf else 0.0
    if f_p == 0.0 or k_p == 0.0:
        force = k_lin * d  # the element carries nothing
    elif d > d_y:
        force = k_lin * d + f_p
    else:
        force = (k_lin + k_p) * d
    e_loop = 4.0 * f_p * (d - d_y) if f_p > 0.0 and k_p > 0.0 and d > d_y else 0.0
    return _effective(p, force, d, e_loop, f_p, d_y, k_lin, k_p)


def _effective(p, force, d, e_loop, strength, d_y, k_lin, k_p):
    """effective_properties' dict from the loop's tip force F(d) and its area E_loop."""
    k_eff = force / d
    if k_eff > 0.0:
        beta_h = e_loop / (2.0 * math.pi * k_eff * d * d)
        beta_v = viscous_damping(p, k_eff)
        period = effective_period(p, k_eff)
    else:  # no stiffness at all (flat sliding without friction): no period, no ratio
        beta_h = beta_v = math.nan
        period = math.inf
    return {"effective_stiffness": k_eff, "force": force, "loop_energy": e_loop,
            "hysteretic_damping": beta_h, "viscous_damping": beta_v,
            "effective_damping": beta_h + beta_v, "effective_period": period,
            "characteristic_strength": strength, "yield_displacement": d_y,
            "k_lin": k_lin, "k_p": k_p}


def bouc_wen_cycle(bw, d, steps=2000):
    """The Bouc-Wen element's steady displacement-controlled cycle -d..+d, in RK4 steps of
    d / steps on dz/dx = A - |z/D_y|^n (gamma + beta sgn(dx z)) (rate-independent: the loop in
    x is the law's): (z at +d, the cycle's area (1 - alpha) k_1 times the integral of z dx by
    the trapezoidal rule, |z| where its descending branch crosses x = 0). Steady and
    symmetric: the branch d -> -d from z* ends at -z*; z* by the secant method from the
    virgin curve's z(d) (cycling instead shakes down slowly below yield: ten cycles and more)."""
    def slope(z, sign):
        return bw._phi(z, sign)[0]

    def leg(z, sign, count):
        """count RK4 steps of sign d / steps: the z values, the start's included."""
        hx = sign * d / steps
        zs = [z]
        for _ in range(count):
            k1 = slope(z, sign)
            k2 = slope(z + 0.5 * hx * k1, sign)
            k3 = slope(z + 0.5 * hx * k2, sign)
            k4 = slope(z + hx * k3, sign)
            z = z + hx / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            zs.append(z)
        return zs

    def mismatch(z):  # 0 for the steady cycle's z at +d
        return leg(z, -1.0, 2 * steps)[-1] + z

    z_a = leg(0.0, 1.0, steps)[-1]
    g_a = mismatch(z_a)
    z_b = z_a - g_a  # one shake-down half cycle: -(the end of the branch)
    g_b = mismatch(z_b)
    for _ in range(30):
        if g_b == g_a or abs(g_b) <= 1e-15 * bw.z_max:
            break
        z_a, g_a, z_b = z_b, g_b, z_b - g_b * (z_b - z_a) / (g_b - g_a)
        g_b = mismatch(z_b)
    down = leg(z_b, -1.0, 2 * steps)
    up = leg(down[-1], 1.0, 2 * steps)
    hx = d / steps
    area = hx * (math.fsum(up) - 0.5 * (up[0] + up[-1])) \
        - hx * (math.fsum(down) - 0.5 * (down[0] + down[-1]))
    return z_b, bw.k_h * area, abs(down[steps])


def effective_period(p, k_eff):
    """T_eff = 2 pi sqrt(W / (g k_eff)) (s): the bearings carrying W on k_eff, the
    superstructure rigid (ASCE 7-16 eq. 17.5-2)."""
    return 2.0 * math.pi * math.sqrt(weight(p) / GRAVITY / k_eff)


def viscous_damping(p, k_eff):
    """The damping ratio c_b adds to an equivalent linear bearing k_eff: its energy per cycle
    pi c_b w D^2 at w = sqrt(k_eff / M), M = W / g, over 2 pi k_eff D^2, c_b / (2 sqrt(k_eff M))
    (independent of D)."""
    return p["bearing.damping"] / (2.0 * math.sqrt(k_eff * weight(p) / GRAVITY))

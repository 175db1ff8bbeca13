"""The steppers that integrate the structure on a nonlinear bearing law, per family of
``laws`` (the laws themselves, their materials and parameters, are declared there).

Standard library only (ships inside the FMU). The bearing force F_b(x_b, v_b, history) replaces
k_b x_b + c_b v_b in the base row of eq. 22.11:

    m_b x_b'' + c_s (v_b - v_s) + k_s (x_b - x_s) + F_b = -m_b a_g

A law of the ``epp`` family (bilinear, sliding, friction pendulum) is a linear spring k_lin and
the dashpot c_b in parallel with one elastic-perfectly-plastic element (k_p, F_p) (OpenSees'
element/material split, ``laws.Law.element``); a rigid stick (k_p infinite: sliding laws with
``bearing.stick_stiffness`` 0) holds v_b = 0 while stuck (true stick-slip: the base moves with
the ground, the friction force being whatever equilibrium asks, |F| <= mu W).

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

A law of the ``smooth`` family (Bouc-Wen, ``laws.BoucWenMaterial``) is not piecewise linear:
the spring k_lin and c_b in parallel with k_h z, Wen's hysteretic displacement z. The exact
integrator takes classical RK4 substeps (``smooth_stepper``: within 1e-5 of every peak on El
Centro); Newmark-beta the backward-Euler z of OpenSees' BoucWen with its consistent tangent.
"""

import math

from .constants import (BW_BUDGET, BW_CROSS_DEPTH, BW_DEPTH, BW_MAX_STEPS, BW_RATE, BW_RHO_STEPS, BW_SPLIT, EVENT_TOL,
                        MAX_EVENTS, MAX_SUBSTEPS, NEWTON_ITERATIONS, NEWTON_TOL, TAYLOR_DEGREE)
from .kernel import N_OUTPUTS, matrices, output_rows, state_space
from .laws import SMOOTH, law_of
from .linalg import balanced_norm, expm, horner, matvec, solve3
from .structure_interface import AT_REST, NEWMARK, OUTPUT_NAMES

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


class StepBudget(ValueError):
    """A step size whose substeps exceed the budget of one step (constants.MAX_SUBSTEPS): the
    message says how many it needs and why."""


def bw_budget(n):
    """RK4 steps one communication step of n nominal substeps may take (the halvings):
    constants.BW_BUDGET a substep, BW_MAX_STEPS in all."""
    return min(BW_BUDGET * n, BW_MAX_STEPS)


def _substeps(per_rho, rho, h, substeps, kind):
    """Substeps of at most 1/(per_rho rho) per user substep of a step h (1 for a NaN or zero
    rate, as the C twin's ceil), or StepBudget when a step needs more than MAX_SUBSTEPS."""
    x = per_rho * rho * h / substeps
    if not x > 0.0:
        return 1
    if x > MAX_SUBSTEPS or math.ceil(x) * substeps > MAX_SUBSTEPS:
        need = x * substeps if x > MAX_SUBSTEPS else float(math.ceil(x) * substeps)
        raise StepBudget(f"it needs {need:.3g} {kind} (rho = {rho:.3g} rad/s, the stiffest "
                         f"mode's), more than {MAX_SUBSTEPS}")
    return math.ceil(x)


def _chatter(p, mat):
    """Why an EPP law's step is discarded after MAX_EVENTS events: the element's strength or
    elastic range too small for the motion, with the law's parameters of it."""
    law = law_of(p)
    size = (f"a strength F_p = {mat.f_p!r} N" if mat.rigid or not mat.k_p > 0.0 else
            f"an elastic range F_p/k_p = {mat.f_p / mat.k_p!r} m")
    names = ", ".join(f"{n} = {p[n]!r}" for n in law.strength_parameters)
    return (f"the {law.name} bearing changed state more than {MAX_EVENTS} times in one step "
            f"(chatter: {size} is too small to follow; {names})")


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
        self.k_lin, self.k_p, self.f_p = law_of(p).element(p)
        self.rigid = math.isinf(self.k_p)
        self.c_b = p["bearing.damping"]
        self.m_b = p["base.mass"]
        self.k_s, self.c_s = p["structure.stiffness"], p["structure.damping"]
        #: no strength: the element never sticks (mu = 0, alpha = 1): always "slipping" at 0
        self.free = self.f_p == 0.0
        self.aug = {True: self._aug(p, stick=True), False: self._aug(p, stick=False)}
        rho = 0.0
        for a in self.aug.values():
            rho = max(rho, balanced_norm([row[:6] for row in a[:6]]))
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
    """Coefficients d_k (k = 0..TAYLOR_DEGREE) of w(tau) = sum d_k tau^k = expm(tau Aug) w."""
    d = [list(w)]
    floor = 1e-20 * max(abs(x) for x in w)
    for k in range(1, TAYLOR_DEGREE + 1):
        nxt = [x / k for x in matvec(aug, d[-1])]
        d.append(nxt)
        if max(abs(x) for x in nxt) * tau_max ** k <= floor:
            break  # the remaining terms are below round-off
    return d


def _at(d, tau):
    return [horner([dk[i] for dk in d], tau) for i in range(len(d[0]))]


def _first_event(d, rows, offsets, tau_end, tol):
    """The earliest located event in (0, tau_end] of the trajectory d: (tau, index) or None.
    A function that is negative at tau_end has crossed (each is >= 0 at the start, or 0 there
    on entering the mode); bisection keeps g(lo) >= 0 > g(hi) and returns hi."""
    best = None
    for idx, (row, c0) in enumerate(zip(rows, offsets)):
        coeffs = [sum(x * y for x, y in zip(row, dk)) for dk in d]
        coeffs[0] += c0
        if horner(coeffs, tau_end) >= 0.0:
            continue
        lo, hi = 0.0, tau_end if best is None else best[0]
        if best is not None and horner(coeffs, hi) >= 0.0:
            continue  # crosses only after the event already found
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            if not lo < mid < hi:  # adjacent doubles (a tolerance below their spacing)
                break
            if horner(coeffs, mid) >= 0.0:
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
    per = _substeps(1, mat.rho, h, p["substeps"], "event-detection substeps of at most 1/rho")
    n = p["substeps"] * per
    hs = h / n
    maps = {}
    for stick, a in mat.aug.items():
        e = expm([[x * hs for x in row] for row in a])
        maps[stick] = [row for row in e[:6]]
    out = _outputs_of(p, mat.k_lin)
    k_lin, c_b = mat.k_lin, mat.c_b
    f_p, free, tol = mat.f_p, mat.free, EVENT_TOL * h
    ev = {m: (mat.events(m), mat.offset(m)) for m in (-1, 0, 1)}
    chatter = _chatter(p, mat)
    segments = [0]  # Taylor segments (located events) of the step so far: MAX_EVENTS at most

    def advance(z, mode, x_p, a0, r, tau, energy):
        """One substep from state z in mode: (z, mode, x_p, energy) or None (chatter)."""
        if free:  # no strength: the element carries nothing, no events, no dissipation
            zn = matvec(maps[False], list(z) + [a0, r, 0.0])
            return zn, 0, zn[_XB], energy
        w = list(z) + [a0, r, mat.constant(mode, x_p)]
        zn = matvec(maps[mode == 0], w)
        rows, offs = ev[mode]
        wn = zn + [a0 + r * tau, r, w[8]]
        if _valid(rows, offs, wn):
            if mode:
                energy += f_p * mode * (zn[_XB] - z[_XB])
                x_p = zn[_XB] - (0.0 if mat.rigid else mode * f_p / mat.k_p)
            return zn, mode, x_p, energy
        remaining = tau
        while segments[0] < MAX_EVENTS:
            segments[0] += 1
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
        segments[0] = 0
        for j, tau in enumerate(ends):
            got = advance(z, mode, x_p, ag + r * start, r, tau - start, energy)
            if got is None:
                step.why = chatter
                return False
            z, mode, x_p, energy = got
            start = tau
            if j not in tracked:
                continue
            a = ag + r * tau
            w = list(z) + [a, r, mat.constant(mode, x_p)]
            f_b = k_lin * z[_XB] + c_b * z[_VB] + mat.epp_force(mode, w, x_p)
            acc, peaks = _track(out, z, f_b, peaks)
        step.why = None
        return _finish(buf, off, out, z, acc, f_b, peaks, x_p, mode, energy)

    step.why = None  # why the last step was discarded, if not for an output not finite
    step.first = step  # (no acceleration to start from)
    return step


# ----------------------------------------------------------------------------------------------
# Newmark-beta with Newton iterations
# ----------------------------------------------------------------------------------------------

def newmark_stepper(p, h):
    """step(buf, off, ag, r) for a nonlinear bearing by Newmark-beta with Newton iterations
    (the law's material: trial and commit, laws.Epp or laws.BoucWenMaterial);
    equilibrium at t_n gives the starting acceleration, the load at t_{n+1} is
    -M r (a_n + r h), as the linear Newmark."""
    mat = law_of(p).material(p)
    k_lin, update, commit = mat.k_lin, mat.trial, mat.commit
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

    def step(buf, off, ag, r, at_rest=False):
        """``at_rest``: the step from the start time with newmark_start 2, its first substep
        from a_n = 0 (OpenSees'), as ``step.first``."""
        x, v = buf[off:off + 3], buf[off + 3:off + 6]
        peaks = tuple(buf[off + i] for i in _PEAKS)
        x_p, energy = buf[off + _I_XP], buf[off + _I_ENERGY]
        mode = 0
        start = 0.0
        for tau in ends:
            a_start, a_end = ag + r * start, ag + r * tau
            f_n = update(x[2], x[2], x_p)[0]
            acc = [0.0, 0.0, 0.0] if at_rest else \
                [(-m[i] * a_start - sum(c[i][j] * v[j] + k[i][j] * x[j] for j in range(3))
                  - (f_n if i == 2 else 0.0)) / m[i] for i in range(3)]
            at_rest = False
            xt = [x[i] + hs * v[i] + (0.5 - be) * hs * hs * acc[i] for i in range(3)]
            vt = [v[i] + (1.0 - g) * hs * acc[i] for i in range(3)]
            x1 = list(x)
            for _ in range(NEWTON_ITERATIONS):
                a1 = [c0 * (x1[i] - xt[i]) for i in range(3)]
                v1 = [vt[i] + g * hs * a1[i] for i in range(3)]
                f, kt, xp1 = update(x1[2], x[2], x_p)
                res = [m[i] * (a1[i] + a_end) + sum(c[i][j] * v1[j] + k[i][j] * x1[j]
                                                    for j in range(3)) + (f if i == 2 else 0.0)
                       for i in range(3)]
                jac = [row[:] for row in keff]
                jac[2][2] += kt
                dx = solve3(jac, [-x for x in res])
                x1 = [x1[i] + dx[i] for i in range(3)]
                if max(abs(d) for d in dx) <= NEWTON_TOL * (1.0 + max(abs(y) for y in x1)):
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

    def first(buf, off, ag, r):
        return step(buf, off, ag, r, True)

    step.first = first if p["newmark_start"] == AT_REST else step
    return step


# ----------------------------------------------------------------------------------------------
# Bouc-Wen (smooth hysteresis)
# ----------------------------------------------------------------------------------------------

def smooth_stepper(p, h):
    """step(buf, off, ag, r) for a smooth law (Bouc-Wen), exact integrator (1): classical RK4
    on the state (x, v, z, dissipated energy) with a_g the line, at substeps no longer than
    1 / rho (rho: the balanced norm of the state matrix at the initial tangent, as the EPP
    laws), each halved while it moves z by more than BW_SPLIT of z_max (the material's z_max,
    A = Phi(0) and sharpness n set the refinement) or is too long for z's stiffness, down to
    2^-BW_DEPTH, and while it crosses v_b = 0 or z = 0 down to 2^-BW_CROSS_DEPTH. Not exact:
    RK4's error is below 4e-6 of every history's peak on El Centro (3.4e-6 against 16 times
    the substeps), within 1e-5 of scipy's DOP853 (the tests), and OpenSees' BoucWen agrees to
    0.5 %."""
    bw = law_of(p).material(p)
    q = dict(p, **{"bearing.stiffness": bw.k_lin, "fixed_base": False})
    m, k, c = matrices(q)
    tangent = dict(q, **{"bearing.stiffness": bw.k_lin + bw.k_h * bw.a})
    rho = balanced_norm(state_space(tangent)[0])
    per = _substeps(BW_RHO_STEPS, rho, h, p["substeps"],
                    f"RK4 substeps of at most 1/({BW_RHO_STEPS} rho)")
    n = p["substeps"] * per
    out = _outputs_of(p, bw.k_lin)
    k_lin, k_h, c_b, a_bw = bw.k_lin, bw.k_h, p["bearing.damping"], bw.a
    split = BW_SPLIT * bw.z_max
    #: z' = v_b Phi(z) is stiff near the bound: |dz'/dz| reaches n |v_b| A / z_max there
    stiff = BW_RATE * bw.z_max / (bw.n * bw.a)

    (k0, k1, k2), (c0, c1, c2), (m0, m1, m2) = k, c, m
    phi = bw.phi
    #: reciprocals multiplied, not divided by, in every rhs (the C twin's b->inv_m, inv_a)
    r0, r1, r2, r_a = 1.0 / m0, 1.0 / m1, 1.0 / m2, 1.0 / a_bw
    budget = bw_budget(n)
    spent = [0]
    over = (f"the Bouc-Wen bearing needed more than {budget} RK4 substeps in one step (its bound "
            f"z_max = {bw.z_max!r} m is small for the motion; bearing.yield_force = "
            f"{p['bearing.yield_force']!r})")

    def rhs(y, ag):
        """y' (the sums unrolled, in the order of sum() over j: the C twin's)."""
        x0, x1, x2, v0, v1, v2, z = y[0], y[1], y[2], y[3], y[4], y[5], y[6]
        f0 = (k0[0] * x0 + c0[0] * v0) + (k0[1] * x1 + c0[1] * v1) + (k0[2] * x2 + c0[2] * v2)
        f1 = (k1[0] * x0 + c1[0] * v0) + (k1[1] * x1 + c1[1] * v1) + (k1[2] * x2 + c1[2] * v2)
        f2 = (k2[0] * x0 + c2[0] * v0) + (k2[1] * x1 + c2[1] * v1) + (k2[2] * x2 + c2[2] * v2)
        f2 += k_h * z
        dz = v2 * phi(z, v2)
        return [v0, v1, v2, -f0 * r0 - ag, -f1 * r1 - ag, -f2 * r2 - ag, dz,
                k_h * z * (v2 - dz * r_a)]

    def rk4(y, k1, a0, r, hs):
        """One RK4 step from y whose slope there, k1 = rhs(y, a0), is given (a halved step's
        first half starts where the whole one did: its k1 is not computed again)."""
        k2 = rhs([x + 0.5 * hs * d for x, d in zip(y, k1)], a0 + r * (0.5 * hs))
        k3 = rhs([x + 0.5 * hs * d for x, d in zip(y, k2)], a0 + r * (0.5 * hs))
        k4 = rhs([x + hs * d for x, d in zip(y, k3)], a0 + r * hs)
        return [x + hs / 6.0 * (d1 + 2.0 * d2 + 2.0 * d3 + d4)
                for x, d1, d2, d3, d4 in zip(y, k1, k2, k3, k4)]

    def advance(y, k1, a0, r, hs, depth):
        spent[0] += 1
        if spent[0] > budget:
            raise _OverBudget
        y1 = rk4(y, k1, a0, r, hs)
        if depth < BW_DEPTH and (abs(y1[6] - y[6]) > split
                                 or hs * max(abs(y[5]), abs(y1[5])) > stiff) \
                or depth < BW_CROSS_DEPTH and (y1[5] * y[5] < 0.0 or y1[6] * y[6] < 0.0):
            half = 0.5 * hs
            mid = advance(y, k1, a0, r, half, depth + 1)
            y1 = advance(mid, rhs(mid, a0 + r * half), a0 + r * half, r, half, depth + 1)
        return y1

    ends = tuple(h * (j + 1) / n for j in range(n - 1)) + (h,)
    tracked = frozenset(j for j in range(n) if (j + 1) % per == 0)

    def step(buf, off, ag, r):
        peaks = tuple(buf[off + i] for i in _PEAKS)
        y = buf[off:off + 6] + [buf[off + _XB] - buf[off + _I_XP], buf[off + _I_ENERGY]]
        start = 0.0
        spent[0] = 0
        for j, tau in enumerate(ends):
            try:
                y = advance(y, rhs(y, ag + r * start), ag + r * start, r, tau - start, 0)
            except _OverBudget:
                step.why = over
                return False
            start = tau
            if j not in tracked:
                continue
            f_b = k_lin * y[_XB] + c_b * y[_VB] + k_h * y[6]
            acc, peaks = _track(out, y, f_b, peaks)
        z = y[:6]
        step.why = None
        return _finish(buf, off, out, z, acc, f_b, peaks, z[_XB] - y[6], y[6] / bw.z_max, y[7])

    step.why = None
    step.first = step
    return step


class _OverBudget(Exception):
    """A Bouc-Wen step past its RK4 budget (leaves the halvings at once)."""


def stepper(p, h):
    """The nonlinear stepper of the parameters' integrator for communication step h: Newmark
    with the law's material, else the family's exact integrator (events, or RK4)."""
    if p["integrator"] == NEWMARK:
        return newmark_stepper(p, h)
    return smooth_stepper(p, h) if law_of(p).family == SMOOTH else exact_stepper(p, h)

"""Physics of the isolated structure-equipment system (Vibration and Shock Handbook, 2005, sec.
22.3).

Standard library only: this module runs inside the FMU, in whatever CPython the host embeds
(numpy inside an FMU can crash a C host when the interpreter unloads). The host-side tools import
the same module (``isofmu.fmu.kernel``), so the matrices and the discretisation exist once; the
parameters and outputs are declared in ``structure_interface``.

Model (eq. 22.11), displacements relative to the ground, x = (x_e, x_s, x_b):

    M x'' + C x' + K x = -M r a_g,   r = (1, 1, 1)

State z = (x_e, x_s, x_b, v_e, v_s, v_b). Over a communication step the ground acceleration is
a line, a_g(t_n + tau) = a_n + r tau (first-order hold: a recorded accelerogram interpolated
linearly between samples, as structural codes and the Handbook's Newmark-beta treat it; r = 0 is
the zero-order hold of a master that sends no slope), so one step is the affine map
z' = Phi z + Ga a_n + Gr r. Both integrators reduce to such a map:

* exact: expm(h [[A, B, 0], [0, 0, 1], [0, 0, 0]]) of the augmented state (z, a_g, r) (balancing,
  scaling and squaring, Taylor core): the exact response to the piecewise-linear input;
* Newmark-beta: the textbook recurrence (gamma = 1/2, beta = 1/4 by default), equilibrium at
  both ends of the step with the input's values there.

The fixed-base variant (eq. 22.14) keeps the six-entry state with x_b = v_b = 0 identically.
"""

import math

from .constants import CONDITION_BOUND, CONDITION_PERIOD
from .laws import ParameterError, finite
from .linalg import eigvals_symmetric, expm, solve  # noqa: F401 (expm: the kernel's)
from .structure_interface import (AT_REST, DEFAULTS, EXACT, INTEGRATORS, MASSES, NEWMARK,
                                  NEWMARK_STARTS, OUTPUT_NAMES, PHYSICAL, RUNNING_PEAKS)

N_OUTPUTS = len(OUTPUT_NAMES)
N_STATE = 6
#: the outputs in the table's three blocks: the state z, the rows y = Y z + D a_g of
#: ``output_rows`` (in that order), the running peaks (``make_stepper`` tracks them in that order)
STATE_NAMES = OUTPUT_NAMES[:N_STATE]
PEAK_NAMES = tuple(RUNNING_PEAKS.values())
FIRST_PEAK = OUTPUT_NAMES.index(PEAK_NAMES[0])
ROW_NAMES = OUTPUT_NAMES[N_STATE:FIRST_PEAK]
#: after the peaks, the nonlinear bearing's own outputs (fmu_src/bearings.py writes them; the
#: linear stepper leaves them at 0)
END_LINEAR = FIRST_PEAK + len(PEAK_NAMES)
BEARING_NAMES = OUTPUT_NAMES[END_LINEAR:]


def validate(p):
    """Raise ParameterError for the first parameter of the structure and the integrator the
    model cannot run with (the bearing law's own are checked by ``laws.validate``: both are
    ``model.validate``)."""
    for name in PHYSICAL:
        x = p[name]
        if not finite(x):
            raise ParameterError(name, x, "a finite number")
        if name in MASSES:
            if x <= 0.0:
                raise ParameterError(name, x, "positive")
        elif x < 0.0:
            raise ParameterError(name, x, "non-negative")
    if p["integrator"] not in INTEGRATORS:
        raise ParameterError("integrator", p["integrator"], "1 (exact) or 2 (Newmark-beta)")
    if p["newmark_start"] not in NEWMARK_STARTS:
        raise ParameterError("newmark_start", p["newmark_start"],
                             "1 (equilibrium) or 2 (at rest, OpenSees')")
    if isinstance(p["substeps"], bool) or not isinstance(p["substeps"], int) or p["substeps"] < 1:
        raise ParameterError("substeps", p["substeps"], "an integer >= 1")
    g, b = p["newmark_gamma"], p["newmark_beta"]
    if not finite(g):
        raise ParameterError("newmark_gamma", g, "a finite number")
    if not finite(b):
        raise ParameterError("newmark_beta", b, "a finite number")
    if p["integrator"] == NEWMARK:
        if g < 0.5:
            raise ParameterError("newmark_gamma", g, ">= 1/2 (unconditional stability: "
                                 "2 beta >= gamma >= 1/2)")
        if 2.0 * b < g:
            raise ParameterError("newmark_beta", b, f">= gamma/2 = {g / 2!r} (unconditional "
                                 "stability: 2 beta >= gamma >= 1/2)")


#: the degrees of freedom of eq. 22.11, each with its mass and the springs and dashpots of its
#: row of K and C (None: the bearing's, the law's stiffness parameters)
DOFS = (("equipment", "equipment.mass", ("equipment.stiffness",), ("equipment.damping",)),
        ("superstructure", "structure.mass", ("structure.stiffness", "equipment.stiffness"),
         ("structure.damping", "equipment.damping")),
        ("base mat", "base.mass", ("structure.stiffness", None),
         ("structure.damping", "bearing.damping")))


def validate_conditioning(p, k_b, bearing):
    """Raise ParameterError where the parameter set is beyond the conditioning bound of double
    precision (constants.CONDITION_BOUND): its fastest mode more than that many times as stiff
    as omega_1 (eq. 22.12), kappa = max((omega_n / omega_1)^2, max_i c_ii / (m_i omega_1)), with
    the bearing's stiffness k_b (the law's initial one) and omega_1 at least 2 pi /
    CONDITION_PERIOD. A light or stiff part is quasi-static there: its accelerations are
    differences of spring forces that nearly cancel (and its exact map's slow part a 1e-15 of
    the scaled generator's). The message names the parameter of the fastest degree of freedom
    (the largest K_ii / (m_i omega_1^2) or c_ii / (m_i omega_1)) furthest from Table 22.2
    (|log10| of its ratio to the default; ``bearing``: the law's parameters of k_b). Every
    max is written out as the C twin's (NaN compares false in both)."""
    q = dict(p, **{"bearing.stiffness": k_b})
    m, k, c = matrices(q)
    n = len(m)
    w = natural_frequencies(q)  # (products only: inf, not OverflowError, past the range)
    bad = any(x != x for x in w)  # NaN: the eigenvalues overflowed (their order is then moot)
    floor = 2.0 * math.pi / CONDITION_PERIOD
    w_ref = w[0] if w[0] > floor and not bad else floor
    w_n = w[0]
    for x in w[1:]:
        if x > w_n:
            w_n = x
    w_n = w_n / w_ref
    kappa = w_n * w_n
    ratio = []
    for i in range(n):
        stiff, damped = k[i][i] / m[i] / (w_ref * w_ref), c[i][i] / m[i] / w_ref
        ratio.append(damped if damped > stiff else stiff)
        if damped > kappa:
            kappa = damped
    if bad or not kappa - kappa == 0.0:
        kappa = math.inf
    if kappa <= CONDITION_BOUND:
        return
    dof = 0
    for i in range(1, n):
        if ratio[i] > ratio[dof]:
            dof = i
    where, mass, springs, dashpots = DOFS[dof]
    candidates = [mass]
    for name in springs + dashpots:
        for x in (bearing if name is None else (name,)):
            if p[x] > 0.0 and x not in candidates:
                candidates.append(x)
    blame, worst = mass, -1.0
    for name in candidates:
        ref = DEFAULTS[name] if DEFAULTS[name] > 0.0 else DEFAULTS["bearing.stiffness"]
        off = abs(math.log10(p[name]) - math.log10(ref))
        if off > worst:
            blame, worst = name, off
    raise ParameterError(blame, p[blame], (
        f"such that its fastest mode (the {where}'s) is at most {CONDITION_BOUND:.0e} times as "
        f"stiff as omega_1 = {w_ref:.4g} rad/s (here {kappa:.3g} times: its accelerations lose "
        "up to 1e-14 of that to round-off; take it as rigid)"))


# ----------------------------------------------------------------------------------------------
# Matrices (eq. 22.11; fixed base eq. 22.14)
# ----------------------------------------------------------------------------------------------

def _chain(k_e, k_s, k_b, fixed_base):
    """Stiffness (or damping) matrix of the three-mass chain; the base row is dropped if fixed."""
    if fixed_base:
        return [[k_e, -k_e], [-k_e, k_s + k_e]]
    return [[k_e, -k_e, 0.0], [-k_e, k_s + k_e, -k_s], [0.0, -k_s, k_s + k_b]]


def matrices(p):
    """(M diagonal as a list, K, C) in DoF order (e, s[, b]); 2 DoF for a fixed base."""
    fb = bool(p["fixed_base"])
    m = [p["equipment.mass"], p["structure.mass"]] + ([] if fb else [p["base.mass"]])
    k = _chain(p["equipment.stiffness"], p["structure.stiffness"], p["bearing.stiffness"], fb)
    c = _chain(p["equipment.damping"], p["structure.damping"], p["bearing.damping"], fb)
    return m, k, c


def natural_frequencies(p):
    """Undamped natural frequencies (rad/s, ascending) of K phi = w^2 M phi (eq. 22.12).

    Three values; a fixed base has two and reports 0 for the third.
    """
    m, k, _ = matrices(p)
    inv_sqrt = [1.0 / math.sqrt(mi) for mi in m]
    sym = [[k[i][j] * inv_sqrt[i] * inv_sqrt[j] for j in range(len(m))] for i in range(len(m))]
    w = [math.sqrt(max(lam, 0.0)) for lam in eigvals_symmetric(sym)]
    return w + [0.0] * (3 - len(w))


def calculated_parameters(p):
    """Values of the calculated parameters, in the interface table's order."""
    m_e, m_s, m_b = p["equipment.mass"], p["structure.mass"], p["base.mass"]
    k_e, k_s, k_b = p["equipment.stiffness"], p["structure.stiffness"], p["bearing.stiffness"]
    w_e, w_s, w_b = math.sqrt(k_e / m_e), math.sqrt(k_s / m_s), math.sqrt(k_b / m_b)
    critical = (math.sqrt((k_b / k_s) / (2.0 * (1.0 + (m_b + m_e) / m_s)))  # eq. 22.26
                if k_s > 0.0 else math.inf)
    ratio = w_e / w_s if w_s > 0.0 else math.inf
    return natural_frequencies(p) + [
        math.sqrt(k_b / (m_e + m_s + m_b)),  # eq. 22.13
        w_e, w_s, w_b, critical, ratio]


# ----------------------------------------------------------------------------------------------
# Discretisation: one (sub)step of length h under a held ground acceleration -> (Phi, Gamma)
# ----------------------------------------------------------------------------------------------

def state_space(p):
    """(A, B) of z' = A z + B a_g on the six-entry state; fixed base: rows/cols of b are zero."""
    m, k, c = matrices(p)
    n = len(m)
    a = [[0.0] * N_STATE for _ in range(N_STATE)]
    b = [0.0] * N_STATE
    for i in range(n):
        a[i][3 + i] = 1.0
        for j in range(n):
            a[3 + i][j] = -k[i][j] / m[i]
            a[3 + i][3 + j] = -c[i][j] / m[i]
        b[3 + i] = -1.0
    return a, b


def exact_generator(p, h):
    """h [[A, B, 0], [0, 0, 1], [0, 0, 0]]: the generator of the augmented state (z, a_g, r)
    over a step h, whose exponential exact_map splits into (Phi, Ga, Gr) (rows 0-5; columns
    0-5, 6 and 7)."""
    a, b = state_space(p)
    n = N_STATE
    aug = [[x * h for x in row] + [bi * h, 0.0] for row, bi in zip(a, b)]
    aug += [[0.0] * (n + 1) + [h], [0.0] * (n + 2)]
    return aug


def exact_map(p, h):
    """Exact affine map over h for a first-order-hold input a_g(t_n + tau) = a_n + r tau:
    z' = Phi z + Ga a_n + Gr r, from expm(h [[A, B, 0], [0, 0, 1], [0, 0, 0]]) (the augmented
    state (z, a_g, r); exact for any h, no discretisation error). A held input is r = 0."""
    e = expm(exact_generator(p, h))
    n = N_STATE
    return ([row[:n] for row in e[:n]], [row[n] for row in e[:n]],
            [row[n + 1] for row in e[:n]])


def newmark_map(p, h, at_rest=False):
    """Affine map z' = Phi z + Ga a_n + Gr r of one textbook Newmark-beta step of length h
    (the Handbook's method, sec. 22.3.4) for the input a_g(t_n + tau) = a_n + r tau;
    ``at_rest``: the step OpenSees starts with, from a_n = 0 (newmark_start 2).

    Per step: a_n = M^-1 (f_n - C v_n - K x_n) with f = -M r_1 a_g (equilibrium at t_n; for a
    continuous input the same as the previous step's end), then the end-of-step equilibrium with
    the load at t_{n+1}, (M + gamma h C + beta h^2 K) a_{n+1} = f_{n+1} - C v~ - K x~, f_{n+1} =
    -M r_1 (a_n + r h), with the predictors x~ = x_n + h v_n + (1/2 - beta) h^2 a_n,
    v~ = v_n + (1 - gamma) h a_n. A held input (r = 0) loads both ends with a_n.
    """
    m, k, c = matrices(p)
    n = len(m)
    g, be = p["newmark_gamma"], p["newmark_beta"]
    s = [[(m[i] if i == j else 0.0) + g * h * c[i][j] + be * h * h * k[i][j] for j in range(n)]
         for i in range(n)]
    s_inv = solve(s, [[float(i == j) for j in range(n)] for i in range(n)])

    def step(x, v, ag, slope):
        f0 = [-m[i] * ag for i in range(n)]
        f1 = [-m[i] * (ag + slope * h) for i in range(n)]
        a0 = [0.0] * n if at_rest else \
            [(f0[i] - sum(c[i][j] * v[j] + k[i][j] * x[j] for j in range(n))) / m[i]
             for i in range(n)]
        xp = [x[i] + h * v[i] + (0.5 - be) * h * h * a0[i] for i in range(n)]
        vp = [v[i] + (1.0 - g) * h * a0[i] for i in range(n)]
        rhs = [f1[i] - sum(c[i][j] * vp[j] + k[i][j] * xp[j] for j in range(n))
               for i in range(n)]
        a1 = [sum(s_inv[i][j] * rhs[j] for j in range(n)) for i in range(n)]
        return ([xp[i] + be * h * h * a1[i] for i in range(n)],
                [vp[i] + g * h * a1[i] for i in range(n)])

    def embed(x, v):  # DoF vectors -> six-entry state (base entries 0 when fixed)
        pad = [0.0] * (3 - n)
        return x + pad + v + pad

    zero = [0.0] * n
    phi = [[0.0] * N_STATE for _ in range(N_STATE)]
    for jj, j in zip(list(range(n)) + [3 + i for i in range(n)], range(2 * n)):
        unit = [0.0] * (2 * n)
        unit[j] = 1.0
        for i, x in enumerate(embed(*step(unit[:n], unit[n:], 0.0, 0.0))):
            phi[i][jj] = x
    return phi, embed(*step(zero, zero, 1.0, 0.0)), embed(*step(zero, zero, 0.0, 1.0))


def output_rows(p):
    """Rows y = Y z + D a_g of the outputs ROW_NAMES, with a_g the ground acceleration at the
    same instant (it enters the fixed-base base acceleration only):

    * absolute accelerations (e, s, b) -(M^-1 (C v + K x)) (eq. 22.11);
    * base shear V = k_s (x_s - x_b) + c_s (v_s - v_b) and bearing force k_b x_b + c_b v_b;
    * storey drift x_s - x_b and equipment deformation x_e - x_s, the relative displacements
      across the structure's and the mounting's springs (the base shear is k_s and c_s times the
      drift's displacement and velocity; -m_e a_e = k_e and c_e times the deformation's).

    A fixed base (eq. 22.14) has x_b = v_b = 0: its base columns are 0, the bearing row too."""
    m, k, c = matrices(p)
    n = len(m)
    rows = []
    for i in range(3):
        row = [0.0] * N_STATE
        if i < n:
            for j in range(n):
                row[j] = -k[i][j] / m[i]
                row[3 + j] = -c[i][j] / m[i]
        rows.append(row)
    fb = bool(p["fixed_base"])
    drift = [0.0, 1.0, 0.0 if fb else -1.0]           # x_s - x_b
    deformation = [1.0, -1.0, 0.0]                    # x_e - x_s
    k_s, c_s = p["structure.stiffness"], p["structure.damping"]
    shear = [k_s * d for d in drift] + [c_s * d for d in drift]
    bearing = [0.0] * N_STATE if fb else \
        [0.0, 0.0, p["bearing.stiffness"], 0.0, 0.0, p["bearing.damping"]]
    rows += [shear, bearing, drift + [0.0] * 3, deformation + [0.0] * 3]
    direct = [0.0] * len(rows)
    direct[2] = 1.0 if fb else 0.0
    return rows, direct


def substep_map(p, h):
    """(Phi, Ga, Gr) of one internal substep for a communication step h."""
    hs = h / p["substeps"]
    return exact_map(p, hs) if p["integrator"] == EXACT else newmark_map(p, hs)


def linear_stepper(p, h, rows, direct):
    """make_stepper of the parameters' substep map for a step h, its attribute ``first`` the
    stepper of the step from the start time: the same one, but with newmark_start 2 (OpenSees'
    start) the first substep from a_n = 0 (newmark_map's at_rest), then the others."""
    n = p["substeps"]
    step = make_stepper(*substep_map(p, h), rows, direct, n, h)
    step.first = step
    if p["integrator"] == NEWMARK and p["newmark_start"] == AT_REST:
        hs = h / n
        start = make_stepper(*newmark_map(p, hs, at_rest=True), rows, direct, 1, hs)
        rest = make_stepper(*substep_map(p, h), rows, direct, n - 1, h - hs) if n > 1 else None

        def first(buf, off, ag, r):
            """The first substep from rest, then the others; nothing written on failure."""
            out = buf[off:off + N_OUTPUTS]
            if not start(out, 0, ag, r) or (rest is not None and
                                            not rest(out, 0, ag + r * hs, r)):
                return False
            buf[off:off + N_OUTPUTS] = out
            return True

        step.first = first
    return step


# ----------------------------------------------------------------------------------------------
# The stepper: straight-line arithmetic on closure constants (do_step runs millions of times)
# ----------------------------------------------------------------------------------------------

def make_stepper(phi, ga, gr, rows, direct, substeps, h):
    """Return step(buf, off, ag, r) advancing the outputs stored at buf[off:off+N_OUTPUTS]
    over a communication step h whose input is a_g(t_n + tau) = ag + r tau. It returns True,
    or False without writing anything when an output is not finite (NaN or +-inf).

    buf[off:off+6] is the state (x_e, x_s, x_b, v_e, v_s, v_b); the step writes all outputs,
    updating the running peaks (PEAK_NAMES: |a_e|, |a_s|, |a_b|, |x_b|, |drift|,
    |deformation|) at every substep (whose loads follow the line). Coefficients live in closure
    cells so the hot path does no indexing, no loops over matrices and no work that depends
    only on h.
    """
    (p00, p01, p02, p03, p04, p05), (p10, p11, p12, p13, p14, p15), \
        (p20, p21, p22, p23, p24, p25), (p30, p31, p32, p33, p34, p35), \
        (p40, p41, p42, p43, p44, p45), (p50, p51, p52, p53, p54, p55) = phi
    g0, g1, g2, g3, g4, g5 = ga
    q0, q1, q2, q3, q4, q5 = gr
    (e0, e1, e2, e3, e4, e5), (s0, s1, s2, s3, s4, s5), (b0, b1, b2, b3, b4, b5), \
        (v0, v1, v2, v3, v4, v5), (f0, f1, f2, f3, f4, f5), (d0, d1, d2, d3, d4, d5), \
        (m0, m1, m2, m3, m4, m5) = rows
    # eq. 22.11's chain couples neighbours only, so these coefficients are 0 for every parameter
    # set (and the base columns are 0 for a fixed base): the hot path skips them, which pays for
    # the drift and deformation rows. Rows with other non-zeros are refused, not mis-evaluated.
    if any((e2, e5, b0, b3, v0, v3, f0, f1, f3, f4, d0, d3, d4, d5, m2, m3, m4, m5)):
        raise RuntimeError("make_stepper: an output row has a non-zero coefficient outside "
                           "eq. 22.11's neighbour pattern; extend the stepper")
    db = direct[2]
    # the time of each substep's end within the step (the last one is h itself)
    ends = tuple(h * (j + 1) / substeps for j in range(substeps - 1)) + (h,)
    first_peak, end = FIRST_PEAK, END_LINEAR

    def step(buf, off, ag, r):
        xe, xs, xb, ve, vs, vb = buf[off:off + 6]
        pe, ps, pb, px, pd, pm = buf[off + first_peak:off + end]
        a = ag  # the ground acceleration at the substep's start
        for tau in ends:
            xe, xs, xb, ve, vs, vb = (
                p00 * xe + p01 * xs + p02 * xb + p03 * ve + p04 * vs + p05 * vb + g0 * a + q0 * r,
                p10 * xe + p11 * xs + p12 * xb + p13 * ve + p14 * vs + p15 * vb + g1 * a + q1 * r,
                p20 * xe + p21 * xs + p22 * xb + p23 * ve + p24 * vs + p25 * vb + g2 * a + q2 * r,
                p30 * xe + p31 * xs + p32 * xb + p33 * ve + p34 * vs + p35 * vb + g3 * a + q3 * r,
                p40 * xe + p41 * xs + p42 * xb + p43 * ve + p44 * vs + p45 * vb + g4 * a + q4 * r,
                p50 * xe + p51 * xs + p52 * xb + p53 * ve + p54 * vs + p55 * vb + g5 * a + q5 * r)
            a = ag + r * tau  # ... and at its end
            ae = e0 * xe + e1 * xs + e3 * ve + e4 * vs
            as_ = s0 * xe + s1 * xs + s2 * xb + s3 * ve + s4 * vs + s5 * vb
            ab = b1 * xs + b2 * xb + b4 * vs + b5 * vb + db * a
            drift = d1 * xs + d2 * xb
            deform = m0 * xe + m1 * xs
            if ae > pe or -ae > pe:
                pe = ae if ae > 0.0 else -ae
            if as_ > ps or -as_ > ps:
                ps = as_ if as_ > 0.0 else -as_
            if ab > pb or -ab > pb:
                pb = ab if ab > 0.0 else -ab
            if xb > px or -xb > px:
                px = xb if xb > 0.0 else -xb
            if drift > pd or -drift > pd:
                pd = drift if drift > 0.0 else -drift
            if deform > pm or -deform > pm:
                pm = deform if deform > 0.0 else -deform
        shear = v1 * xs + v2 * xb + v4 * vs + v5 * vb
        bearing = f2 * xb + f5 * vb
        x = xe + xs + xb + ve + vs + vb + ae + as_ + ab + shear + bearing + drift + deform
        if x - x != 0.0:  # an output is NaN or +-inf (the others and the peaks follow them):
            return False  # nothing written
        buf[off:off + end] = (xe, xs, xb, ve, vs, vb, ae, as_, ab, shear, bearing, drift,
                              deform, pe, ps, pb, px, pd, pm)
        return True

    return step

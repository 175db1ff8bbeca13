"""The bearing laws, each declared once: the registry every consumer asks (the interface table
for ``bearing.model``'s codes, description and the law parameters' limits; the steppers of
``bearings``; the C twin's law codes and check table, which isofmu.packaging.build writes into
interface.h; modal analysis and design through ``effective_properties``; OpenSeesPy through
``opensees``). Standard library only (ships inside the FMU).

The bearing force F_b(x_b, v_b, history) replaces k_b x_b + c_b v_b in the base row of
eq. 22.11 (m_b x_b'' + c_s (v_b - v_s) + k_s (x_b - x_s) + F_b = -m_b a_g). A law belongs to one
family, which decides how it is integrated (``bearings``):

* ``linear``: k_b x_b + c_b v_b, the LTI model of eq. 22.11 (the kernel's exact maps);
* ``epp``: piecewise linear, OpenSees' element/material split: a linear spring k_lin and the
  dashpot c_b in parallel with one elastic-perfectly-plastic (EPP) element of stiffness k_p and
  strength F_p (force k_p (x_b - x_p) while elastic, +-F_p while yielding or sliding, x_p the
  plastic offset); a law of this family says only ``element(p)`` = (k_lin, k_p, F_p) and the
  steppers locate its events (yield/slip |F| = F_p, unload/stop v_b = 0) exactly;
* ``smooth``: a hysteretic variable z with z' = v_b Phi(z, sgn v_b): F_b = k_lin x_b + k_h z +
  c_b v_b; the law gives Phi and dPhi/dz (``material(p).phi``), z's bound and scale.

For Newmark-beta every law's ``material(p)`` is OpenSees' UniaxialMaterial in functional form:
``trial(x_b, x_b0, x_p)`` -> (force, tangent, trial x_p) from the committed state (setTrial,
getStress, getTangent), ``commit(...)`` -> (dissipated energy over the step, slip state); a
revert is not writing the step (the committed state lives in the FMU's outputs).

A new law of a known family is one class here (code, name, parameters and their checks as
data, ``element`` or ``material``, ``opensees``) and one entry in fmu_src/native/laws.c.
"""

import math
from typing import NamedTuple

from .constants import BW_ITERATIONS, BW_TOL, GRAVITY

LINEAR, EPP, SMOOTH = "linear", "epp", "smooth"


class ParameterError(ValueError):
    """A parameter value the model cannot run with; the message names parameter and value."""

    def __init__(self, name, value, requirement):
        super().__init__(f"parameter {name} = {value!r} is invalid: it must be {requirement}")
        self.name = name
        self.value = value


def finite(x):
    """A real number (not a bool) that is neither NaN nor infinite."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


class Check(NamedTuple):
    """One requirement on a parameter, as data (the C twin's check table is written from it).

    Holds when low <= x (low < x if ``open_low``) and x <= high; ``bound`` names a parameter
    whose negative is the lower bound instead (``{bound}`` in ``text`` shows its value),
    ``upper`` one whose value is the upper bound (``{upper}``); the check applies only where
    every condition of ``when`` ((name, "==" or ">", value), ...) holds; ``finite``: "a finite
    number" is required first."""
    name: str
    text: str
    low: float = None
    high: float = None
    open_low: bool = False
    finite: bool = True
    bound: str = None
    when: tuple = ()
    upper: str = None

    def lower(self, p):
        return -p[self.bound] if self.bound else self.low

    def higher(self, p):
        return p[self.upper] if self.upper else self.high

    def applies(self, p):
        return all(p[n] == v if op == "==" else p[n] > v for n, op, v in self.when)

    def failure(self, p):
        """(value, requirement) if the check fails for the parameter set p, else None."""
        if not self.applies(p):
            return None
        x = p[self.name]
        if self.finite and not finite(x):
            return x, "a finite number"
        low, high = self.lower(p), self.higher(p)
        ok = ((low is None or (x > low if self.open_low else x >= low)) and
              (high is None or x <= high))
        if ok:
            return None
        return x, self.text.replace("{bound}", repr(low)).replace("{upper}", repr(high))


def positive(name, text="positive", **kw):
    return Check(name, text, low=0.0, open_low=True, **kw)


def weight(p):
    """W = (m_e + m_s + m_b) g: the weight the bearings carry (N)."""
    return (p["equipment.mass"] + p["structure.mass"] + p["base.mass"]) * GRAVITY


def effective_period(p, k_eff):
    """T_eff = 2 pi sqrt(W / (g k_eff)) (s): the bearings carrying W on k_eff, the
    superstructure rigid (ASCE 7-16 eq. 17.5-2)."""
    return 2.0 * math.pi * math.sqrt(weight(p) / GRAVITY / k_eff)


def viscous_damping(p, k_eff):
    """The damping ratio c_b adds to an equivalent linear bearing k_eff: its energy per cycle
    pi c_b w D^2 at w = sqrt(k_eff / M), M = W / g, over 2 pi k_eff D^2, c_b / (2 sqrt(k_eff M))
    (independent of D)."""
    return p["bearing.damping"] / (2.0 * math.sqrt(k_eff * weight(p) / GRAVITY))


# ----------------------------------------------------------------------------------------------
# The families' materials (one parameter set each)
# ----------------------------------------------------------------------------------------------

class Epp(NamedTuple):
    """The EPP element and linear spring of an ``epp`` law (k_p = inf: a rigid stick)."""
    k_lin: float
    k_p: float
    f_p: float

    def trial(self, x_b, x_b0, x_p):
        """Newmark: (force, tangent dF/dx_b, x_p) at x_b by return mapping from the committed
        x_p: the consistent tangent k_p while elastic, 0 while yielding or sliding."""
        k_p, f_p = self.k_p, self.f_p
        if f_p == 0.0 or k_p == 0.0:
            return 0.0, 0.0, x_p
        trial = k_p * (x_b - x_p)
        if trial > f_p:
            return f_p, 0.0, x_b - f_p / k_p
        if trial < -f_p:
            return -f_p, 0.0, x_b + f_p / k_p
        return trial, k_p, x_p

    def commit(self, x_b, x_b0, x_p, xp1, f):
        """(dissipated energy F_p |dx_p| over the step, slip state +-1 or 0)."""
        if xp1 != x_p:
            return abs(f) * abs(xp1 - x_p), (1 if xp1 > x_p else -1)
        return 0.0, 0


class BoucWenMaterial:
    """Bouc-Wen (law 5) on one parameter set: F_b = alpha k_1 x_b + (1 - alpha) k_1 z + c_b v_b
    with the hysteretic displacement z' = v_b (A - |z / D_y|^n (gamma + beta sgn(v_b z))),
    D_y = F_y / k_1 (OpenSees' BoucWen with z its strain, beta and gamma divided by D_y^n).
    |z| stays below z_max = D_y (A / (beta + gamma))^(1/n) while loading. The bearing's outputs:
    x_p = x_b - z, slip state z / z_max, dissipated energy the integral of (1 - alpha) k_1 z
    (v_b - z'/A), the loop's work less the energy (1 - alpha) k_1 z^2 / (2 A) the element
    stores."""

    def __init__(self, p):
        k_1, alpha = p["bearing.stiffness"], p["bearing.post_yield_ratio"]
        self.k_lin, self.k_h = alpha * k_1, (1.0 - alpha) * k_1
        self.d_y = p["bearing.yield_force"] / k_1
        self.a, self.beta = p["bearing.bouc_wen_a"], p["bearing.bouc_wen_beta"]
        self.gamma, self.n = p["bearing.bouc_wen_gamma"], p["bearing.bouc_wen_n"]
        self.z_max = self.d_y * (self.a / (self.beta + self.gamma)) ** (1.0 / self.n)

    def phi(self, z, dx):
        """Phi of Wen's z' = v_b Phi for the direction of dx (OpenSeesPy's signum: -1 at 0):
        A - |z / D_y|^n (gamma + beta sgn(dx z)). Written once: the RK4 of
        bearings.smooth_stepper, the Newmark update and the cycle all call it. A power past
        the largest double is inf, as C's pow (Python's would raise OverflowError)."""
        psi = self.gamma + self.beta * (1.0 if dx * z > 0.0 else -1.0)
        u = abs(z) / self.d_y
        if self.n == 1.0:  # the usual n without pow (slow): u, u * u (as the C twin)
            return self.a - u * psi
        if self.n == 2.0:
            return self.a - u * u * psi
        try:
            return self.a - u ** self.n * psi
        except OverflowError:
            return self.a - math.inf * psi

    def dphi(self, z, dx):
        """dPhi/dz (the Newmark update's Newton slope); 0 at z = 0."""
        if z == 0.0:
            return 0.0
        psi = self.gamma + self.beta * (1.0 if dx * z > 0.0 else -1.0)
        u = abs(z) / self.d_y
        try:
            power = u ** (self.n - 1.0)
        except OverflowError:
            power = math.inf
        return -self.n * power * psi / self.d_y * (1.0 if z > 0.0 else -1.0)

    def trial(self, x_b, x_b0, x_p):
        """Newmark: z at x_b by backward Euler from the committed z0 = x_b0 - x_p (as OpenSees'
        BoucWen), the root of g(z) = z - z0 - dx Phi(z) between z0 and +-z_max (g changes sign
        there: Phi >= 0 for |z| <= z_max, Phi = 0 at the bound), by Newton steps kept inside
        the bracket by bisection: (force, tangent dF/dx_b, x_b - z)."""
        z0, dx = x_b0 - x_p, x_b - x_b0
        lo, hi = (z0, max(z0, self.z_max)) if dx > 0.0 else (min(z0, -self.z_max), z0)
        z = z0
        for _ in range(BW_ITERATIONS):
            phi, dphi = self.phi(z, dx), self.dphi(z, dx)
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
            done = abs(nxt - z) <= BW_TOL * self.z_max
            z = nxt
            if done:
                break
        phi, dphi = self.phi(z, dx), self.dphi(z, dx)
        slope = 1.0 - dx * dphi
        tangent = self.k_h * phi / slope if slope > 0.0 else 0.0
        return self.k_h * z, tangent, x_b - z

    def commit(self, x_b, x_b0, x_p, xp1, f):
        """(dissipated energy over the step: the rate (1 - alpha) k_1 z (v_b - z'/A) at the
        step's end, as backward Euler takes z'; slip state z / z_max)."""
        z0, z1 = x_b0 - x_p, x_b - xp1
        return self.k_h * z1 * ((x_b - x_b0) - (z1 - z0) / self.a), z1 / self.z_max

    def cycle(self, d, steps=2000):
        """The element's steady displacement-controlled cycle -d..+d, in RK4 steps of d / steps
        on dz/dx = Phi(z, sgn dx) (rate-independent: the loop in x is the law's): (z at +d, the
        cycle's area (1 - alpha) k_1 times the integral of z dx by the trapezoidal rule, |z|
        where its descending branch crosses x = 0). Steady and symmetric: the branch d -> -d
        from z* ends at -z*; z* by the secant method from the virgin curve's z(d) (cycling
        instead shakes down slowly below yield: ten cycles and more)."""
        slope = self.phi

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
            if g_b == g_a or abs(g_b) <= 1e-15 * self.z_max:
                break
            z_a, g_a, z_b = z_b, g_b, z_b - g_b * (z_b - z_a) / (g_b - g_a)
            g_b = mismatch(z_b)
        down = leg(z_b, -1.0, 2 * steps)
        up = leg(down[-1], 1.0, 2 * steps)
        hx = d / steps
        area = hx * (math.fsum(up) - 0.5 * (up[0] + up[-1])) \
            - hx * (math.fsum(down) - 0.5 * (down[0] + down[-1]))
        return z_b, self.k_h * area, abs(down[steps])


# ----------------------------------------------------------------------------------------------
# The laws
# ----------------------------------------------------------------------------------------------

#: the bearing properties ASCE 7-16 §17.2.8.4's property modification factors act on: key ->
#: what it is (a law scales those it has: ``Law.properties``)
PROPERTIES = {
    "characteristic_strength": "Q_d, the loop's force at zero displacement ((1 - alpha) F_y; "
                               "mu W of a sliding bearing: its friction)",
    "post_yield_stiffness": "k_d, the stiffness past yield (alpha k_1; W/R of a pendulum; k_b "
                            "of the linear bearing)",
    "damping": "c_b, the bearing's dashpot",
}


class Law:
    """One bearing law: its code (``bearing.model``), names, family, the parameters it reads
    beyond k_b and c_b with their checks (data), and its physics as methods."""
    code = key = name = summary = family = None
    parameters = ()   # the law parameters it reads (beyond bearing.stiffness, bearing.damping)
    checks = ()       # in the order they are checked (the first failing one is reported)
    #: the Newmark-beta refusal of a rigid stick: no tangent (the sliding laws)
    rigid_stick = False
    #: the parameters of its initial stiffness (``initial_stiffness_of``), which a refusal
    #: beyond the conditioning bound may name (kernel.validate_conditioning)
    stiffness_parameters = ("bearing.stiffness",)
    #: the parameters of its element's strength F_p (a chatter message names them)
    strength_parameters = ()

    def initial_stiffness_of(self, p):
        """The stiffness the base carries at small amplitudes: the element's k_lin + k_p (a
        rigid stick, k_p infinite, holds the base: it adds no mode of its own)."""
        k_lin, k_p, _ = self.element(p)
        return k_lin + (k_p if k_p < math.inf else 0.0)

    def element(self, p):
        """(k_lin, k_p, F_p): the linear spring and the EPP element (k_p = inf: rigid). A
        smooth law's: the bilinear law of its initial tangent and its strength."""
        raise NotImplementedError

    def material(self, p):
        """The law's material for Newmark-beta (trial/commit) on the parameter set p."""
        return Epp(*self.element(p))

    def initial_stiffness(self, p):
        """(k, what it is) of the law at small amplitudes, or None (no elastic stiffness of its
        own: a sliding law sticks, then slips)."""
        return None

    def effective_properties(self, p, d):
        """See the module function ``effective_properties``: an ``epp`` law's from its
        element (the loop 4 F_p (d - D_y), the secant k_lin + F_p/d past D_y)."""
        k_lin, k_p, f_p = self.element(p)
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

    def opensees(self, p):
        """The law as OpenSees' own uniaxial materials, chosen from its textbook definition (not
        from our kernel): [(type, its arguments after the tag)], each its own zeroLength
        element in parallel (isofmu.interop.opensees.build's ``bearing``)."""
        raise NotImplementedError

    #: the PROPERTIES the law's parameters hold, which ``modified`` scales
    properties = ("damping",)

    def modified(self, p, factors):
        """The parameters that change when the bearing's properties are multiplied by
        ``factors`` ({property: lambda}, PROPERTIES; ASCE 7-16 §17.2.8.4's property
        modification factors): {name: new value}."""
        out = {}
        if "damping" in factors:
            out["bearing.damping"] = factors["damping"] * p["bearing.damping"]
        return out


class Linear(Law):
    code, key, name, family = 1, "linear", "linear", LINEAR
    summary = "linear elastomeric, k_b x_b + c_b v_b (eq. 22.11)"

    def element(self, p):
        return p["bearing.stiffness"], 0.0, 0.0

    def initial_stiffness(self, p):
        return p["bearing.stiffness"], ("the bearing.stiffness k_b of the linear elastomeric "
                                        "bearing of eq. 22.11 (any amplitude)")

    def opensees(self, p):
        return [("Elastic", p["bearing.stiffness"], p["bearing.damping"])]

    properties = ("post_yield_stiffness", "damping")

    def modified(self, p, factors):
        out = super().modified(p, factors)
        if "post_yield_stiffness" in factors:
            out["bearing.stiffness"] = factors["post_yield_stiffness"] * p["bearing.stiffness"]
        return out


_YIELD = (positive("bearing.yield_force"),
          Check("bearing.post_yield_ratio", "in [0, 1]", low=0.0, high=1.0))


def _hardening_modified(p, factors):
    """Q_d = (1 - alpha) F_y and k_d = alpha k_1 scaled with the yield displacement
    D_y = F_y / k_1 kept: k_1 = k_d + Q_d / D_y, alpha = k_d / k_1, F_y = k_1 D_y."""
    alpha, k_1, f_y = (p["bearing.post_yield_ratio"], p["bearing.stiffness"],
                       p["bearing.yield_force"])
    d_y = f_y / k_1
    q_d = factors.get("characteristic_strength", 1.0) * (1.0 - alpha) * f_y
    k_d = factors.get("post_yield_stiffness", 1.0) * alpha * k_1
    k_1 = k_d + q_d / d_y
    return {"bearing.stiffness": k_1, "bearing.post_yield_ratio": k_d / k_1,
            "bearing.yield_force": k_1 * d_y}


def _k1_positive(name):
    return positive("bearing.stiffness", f"positive for the {name} law (its initial stiffness "
                    "k_1)", finite=False)


class Bilinear(Law):
    code, key, name, family = 2, "bilinear", "bilinear", EPP
    summary = ("bilinear hysteretic (lead-rubber: initial stiffness bearing.stiffness, yield "
               "force, post-yield ratio, kinematic hardening) + c_b v_b")
    parameters = ("bearing.yield_force", "bearing.post_yield_ratio")
    checks = _YIELD + (_k1_positive("bilinear"),)
    strength_parameters = ("bearing.yield_force", "bearing.post_yield_ratio")

    def element(self, p):
        """k_lin = alpha k_1, k_p = (1 - alpha) k_1, F_p = (1 - alpha) F_y: the elastic range
        2 F_y travels with the loop (kinematic hardening)."""
        alpha, k_1 = p["bearing.post_yield_ratio"], p["bearing.stiffness"]
        return alpha * k_1, (1.0 - alpha) * k_1, (1.0 - alpha) * p["bearing.yield_force"]

    def initial_stiffness(self, p):
        k_lin, k_p, _ = self.element(p)
        return k_lin + k_p, "k_1 = bearing.stiffness"

    def opensees(self, p):
        """Steel01(F_y, k_1, alpha) (bilinear, kinematic hardening) and an Elastic(0, c_b)
        dashpot."""
        return [("Steel01", p["bearing.yield_force"], p["bearing.stiffness"],
                 p["bearing.post_yield_ratio"]), ("Elastic", 0.0, p["bearing.damping"])]

    properties = ("characteristic_strength", "post_yield_stiffness", "damping")

    def modified(self, p, factors):
        return dict(super().modified(p, factors), **_hardening_modified(p, factors))


_STICK = positive("bearing.stick_stiffness", "positive with integrator 2 (Newmark-beta has no "
                  "tangent for a rigid stick; the exact integrator 1 takes 0)", finite=False,
                  when=(("integrator", "==", 2), ("bearing.stick_stiffness", "==", 0.0),
                        ("bearing.friction_coefficient", ">", 0.0)))


class Sliding(Law):
    code, key, name, family = 3, "sliding", "sliding", EPP
    summary = (f"flat sliding (Coulomb friction mu W, W = (m_e + m_s + m_b) {GRAVITY} m/s2, "
               "stick-slip) + c_b v_b")
    parameters = ("bearing.friction_coefficient", "bearing.stick_stiffness")
    checks = (Check("bearing.friction_coefficient", ">= 0", low=0.0), _STICK)
    rigid_stick = True
    stiffness_parameters = ("bearing.stick_stiffness",)
    strength_parameters = ("bearing.friction_coefficient",)

    def restoring(self, p):
        return 0.0

    def element(self, p):
        """k_lin: the restoring stiffness (0 on a flat surface), k_p the stick stiffness
        (bearing.stick_stiffness, 0: rigid), F_p = mu W (Table 22.1's mu)."""
        stick = p["bearing.stick_stiffness"] or math.inf
        return self.restoring(p), stick, p["bearing.friction_coefficient"] * weight(p)

    def opensees(self, p):
        """ElasticPP(k_stick, mu W / k_stick) and Elastic(restoring, c_b) (OpenSees has no
        rigid stick: a finite stick stiffness is needed)."""
        k = p["bearing.stick_stiffness"]
        return [("ElasticPP", k, p["bearing.friction_coefficient"] * weight(p) / k),
                ("Elastic", self.restoring(p), p["bearing.damping"])]

    properties = ("characteristic_strength", "damping")

    def modified(self, p, factors):
        """Q_d = mu W: its factor multiplies the friction coefficient."""
        out = super().modified(p, factors)
        if "characteristic_strength" in factors:
            out["bearing.friction_coefficient"] = (factors["characteristic_strength"] *
                                                   p["bearing.friction_coefficient"])
        return out


class Pendulum(Sliding):
    code, key, name = 4, "pendulum", "friction pendulum"
    summary = "friction pendulum (3 plus the restoring stiffness W/R)"
    parameters = Sliding.parameters + ("bearing.radius",)
    checks = (Check("bearing.friction_coefficient", ">= 0", low=0.0),
              positive("bearing.radius"), _STICK)
    stiffness_parameters = ("bearing.radius", "bearing.stick_stiffness")

    def restoring(self, p):
        return weight(p) / p["bearing.radius"]

    properties = ("characteristic_strength", "post_yield_stiffness", "damping")

    def modified(self, p, factors):
        """k_d = W / R: its factor divides the radius (Q_d = mu W as the flat slider's)."""
        out = super().modified(p, factors)
        if "post_yield_stiffness" in factors:
            out["bearing.radius"] = p["bearing.radius"] / factors["post_yield_stiffness"]
        return out


class BoucWen(Law):
    code, key, name, family = 5, "bouc-wen", "Bouc-Wen", SMOOTH
    summary = ("smooth Bouc-Wen hysteresis (alpha k_1 x_b + (1 - alpha) k_1 z, the hysteretic "
               "displacement z of the bearing.bouc_wen_* parameters, yield displacement "
               "F_y / k_1) + c_b v_b")
    parameters = ("bearing.yield_force", "bearing.post_yield_ratio", "bearing.bouc_wen_a",
                  "bearing.bouc_wen_beta", "bearing.bouc_wen_gamma", "bearing.bouc_wen_n")
    checks = _YIELD + (
        positive("bearing.bouc_wen_a"),
        Check("bearing.bouc_wen_n", "in [1, 20]", low=1.0, high=20.0),
        Check("bearing.bouc_wen_beta", "finite"),
        Check("bearing.bouc_wen_gamma", "finite"),
        _k1_positive("Bouc-Wen"),
        Check("bearing.bouc_wen_gamma", "> -beta = {bound} (beta + gamma > 0 bounds the "
              "hysteretic displacement z)", open_low=True, finite=False,
              bound="bearing.bouc_wen_beta"),
        # the dissipation rate k_h z (v_b - z'/A) = k_h z v_b |z/D_y|^n psi / A, psi = gamma +
        # beta sgn(v_b z), is >= 0 in loading (v_b z > 0) iff beta + gamma >= 0 and in
        # unloading iff gamma - beta <= 0; with beta < 0 (so gamma - beta > beta + gamma) the
        # unloading Phi = A - |z/D_y|^n (gamma - beta) is negative below z_max: |z| grows
        # without bound. gamma <= beta with beta + gamma > 0 gives beta > 0: both hold
        Check("bearing.bouc_wen_gamma", "<= beta = {upper} (beta >= |gamma|: else |z| grows "
              "while unloading (beta < 0) or unloading dissipates negative energy (gamma > "
              "beta); Erlicher & Point 2004)", finite=False, upper="bearing.bouc_wen_beta"))

    def material(self, p):
        return BoucWenMaterial(p)

    def element(self, p):
        """The bilinear law of its initial tangent k_lin + k_h A and its strength k_h z_max."""
        bw = BoucWenMaterial(p)
        return bw.k_lin, bw.k_h * bw.a, bw.k_h * bw.z_max

    def initial_stiffness(self, p):
        k_lin, k_p, _ = self.element(p)
        return k_lin + k_p, "alpha k_1 + (1 - alpha) A k_1, the tangent at z = 0"

    def effective_properties(self, p, d):
        """No closed form: its steady displacement-controlled cycle -d..+d is integrated
        (``BoucWenMaterial.cycle``): F(d) = alpha k_1 d + (1 - alpha) k_1 z(d), E_loop the
        loop's area, Q its force at x = 0, D_y = F_y / k_1."""
        bw = BoucWenMaterial(p)
        z_d, e_loop, z_0 = bw.cycle(d)
        return _effective(p, bw.k_lin * d + bw.k_h * z_d, d, e_loop, bw.k_h * z_0, bw.d_y,
                          bw.k_lin, bw.k_h * bw.a)

    def opensees(self, p):
        """BoucWen(alpha, k_1, n, gamma / D_y^n, beta / D_y^n, A, 0, 0, 0) (OpenSees' z is a
        displacement, ours is scaled by D_y = F_y / k_1; no degradation; its local Newton to
        1e-14 m) and Elastic(0, c_b)."""
        n, d_y = p["bearing.bouc_wen_n"], p["bearing.yield_force"] / p["bearing.stiffness"]
        return [("BoucWen", p["bearing.post_yield_ratio"], p["bearing.stiffness"], n,
                 p["bearing.bouc_wen_gamma"] / d_y ** n, p["bearing.bouc_wen_beta"] / d_y ** n,
                 p["bearing.bouc_wen_a"], 0.0, 0.0, 0.0, 1e-14, 100),
                ("Elastic", 0.0, p["bearing.damping"])]

    properties = ("characteristic_strength", "post_yield_stiffness", "damping")

    def modified(self, p, factors):
        """As the bilinear law's: Q_d ~ (1 - alpha) F_y and k_d = alpha k_1 with D_y kept (A,
        beta, gamma, n unchanged: z's loop keeps its shape)."""
        return dict(super().modified(p, factors), **_hardening_modified(p, factors))


#: the registry: code -> law, in code order
LAWS = {law.code: law for law in (Linear(), Bilinear(), Sliding(), Pendulum(), BoucWen())}
NAMES = {code: law.name for code, law in LAWS.items()}
BY_KEY = {law.key: law for law in LAWS.values()}


def law_of(p):
    return LAWS[p["bearing.model"]]


def is_nonlinear(p):
    """Whether the parameters ask for a nonlinear bearing (a fixed base has no bearing)."""
    return LAWS[p["bearing.model"]].family != LINEAR and not p["fixed_base"]


def used_by(name):
    """The codes of the laws that read the parameter ``name``."""
    return [law.code for law in LAWS.values() if name in law.parameters]


def declared_limits(name):
    """{"min": .., "max": ..} of a law parameter for the interface table: the bounds of its
    unconditional checks (FMI's min and max are inclusive; a strict bound is declared as its
    value)."""
    out = {}
    for law in LAWS.values():
        for c in law.checks:
            if c.name == name and not c.when and not c.bound and not c.upper:
                if c.low is not None:
                    out["min"] = c.low
                if c.high is not None:
                    out["max"] = c.high
    return out


def model_description():
    """The text of bearing.model in the interface table."""
    return "bearing law: " + "; ".join(f"{law.code} {law.summary}" for law in LAWS.values())


def validate(p):
    """Raise ParameterError for the first bearing parameter the chosen law cannot run with
    (the generic checks, finite and non-negative stiffnesses, are kernel.validate's)."""
    model = p["bearing.model"]
    if isinstance(model, bool) or model not in LAWS:
        laws = ", ".join(f"{k} ({v})" for k, v in NAMES.items())
        raise ParameterError("bearing.model", model, f"one of {laws}")
    for check in LAWS[model].checks:
        failed = check.failure(p)
        if failed is not None:
            raise ParameterError(check.name, *failed)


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
    Bouc-Wen (model 5) has no closed form: its steady cycle is integrated."""
    if not (d > 0.0 and d - d == 0.0):
        raise ValueError(f"the displacement amplitude must be a positive finite number of "
                         f"metres, not {d!r}")
    return law_of(p).effective_properties(p, d)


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

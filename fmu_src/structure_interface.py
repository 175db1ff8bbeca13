"""Interface of the IsolatedStructureEquipment FMU: every variable once, in value-reference order.

Vibration and Shock Handbook (2005), sec. 22.3: equipment on a superstructure on a base mat on
elastomeric bearings, driven by the ground acceleration (eq. 22.11). The defaults are Table 22.2
in SI units. The kernel takes its parameter defaults and output order from here; the build
writes the model description and documentation from it; the host tools validate scenario keys
against it. Standard library only (ships inside the FMU).
"""

from . import laws
from .variables import BOOLEAN, INTEGER, calculated, input_, output, parameter

MODEL_NAME = "IsolatedStructureEquipment"
DESCRIPTION = ("Base-isolated structure carrying equipment (Vibration and Shock Handbook 2005, "
               "sec. 22.3, eq. 22.11): ground acceleration in, relative displacements and "
               "absolute accelerations out")
#: the Handbook's illustrative example: the El Centro record, 0 to 53.76 s at its 0.02 s
DEFAULT_EXPERIMENT = {"startTime": 0.0, "stopTime": 53.76, "stepSize": 0.02}

EXACT, NEWMARK = 1, 2
INTEGRATORS = {EXACT: "exact", NEWMARK: "newmark"}
#: how Newmark-beta starts: from equilibrium (the textbook's a_0), or at rest (OpenSees')
EQUILIBRIUM, AT_REST = 1, 2
NEWMARK_STARTS = {EQUILIBRIUM: "equilibrium", AT_REST: "at rest (OpenSees)"}

_MASS = ("kg", "Mass")
_STIFFNESS = ("N/m", "TranslationalSpringConstant")
_DAMPING = ("N.s/m", "TranslationalDampingConstant")
_LENGTH, _VELOCITY, _ACCELERATION = ("m", "Length"), ("m/s", "Velocity"), ("m/s2", "Acceleration")
_FORCE, _FREQUENCY, _RATIO = ("N", "Force"), ("rad/s", "AngularFrequency"), ("1", None)

#: masses and stiffnesses: what the natural frequencies depend on
_MASS_STIFFNESS = ("equipment.mass", "equipment.stiffness", "structure.mass",
                   "structure.stiffness", "base.mass", "bearing.stiffness")


def _physical(name, start, units, description):
    unit, quantity = units
    return parameter(name, start, description, unit, quantity, min=0.0)


def _law_parameter(name, start, description, unit, quantity, **limits):
    """A bearing law's parameter: its limits are the registry's checks (laws.declared_limits),
    and its description says which laws read it."""
    codes = laws.used_by(name)
    limits = dict(laws.declared_limits(name), **limits)
    which = (f"law {codes[0]}" if len(codes) == 1 else
             "laws " + ", ".join(str(c) for c in codes))
    return parameter(name, start, f"{description} ({which})", unit, quantity, **limits)


VARIABLES = (
    input_("ground_acceleration", *_ACCELERATION,
           "a_g(t_n): ground acceleration at the start of the communication step"),
    input_("ground_acceleration_slope", "m/s3", "Jerk",
           "r: slope of the ground acceleration over the coming communication step, "
           "a_g(t_n + tau) = a_g(t_n) + r tau (first-order hold, exact for a linearly "
           "interpolated record); 0, the default: a_g held constant (zero-order hold)"),
    # -- Table 22.2 ----------------------------------------------------------------------------
    _physical("equipment.mass", 3000.0, _MASS, "m_e: mass of the equipment (Table 22.2)"),
    _physical("equipment.stiffness", 8.258e6, _STIFFNESS,
              "k_e: stiffness of the equipment mounting"),
    _physical("equipment.damping", 1.574e4, _DAMPING, "c_e: damping of the equipment mounting"),
    _physical("structure.mass", 300000.0, _MASS, "m_s: mass of the superstructure"),
    _physical("structure.stiffness", 3.3030e7, _STIFFNESS,
              "k_s: lateral stiffness of the superstructure"),
    _physical("structure.damping", 3.1479e5, _DAMPING, "c_s: damping of the superstructure"),
    _physical("base.mass", 100000.0, _MASS, "m_b: mass of the base mat"),
    _physical("bearing.stiffness", 2.546e6, _STIFFNESS,
              "k_b: lateral stiffness of the elastomeric bearings"),
    _physical("bearing.damping", 5.046e4, _DAMPING, "c_b: damping of the elastomeric bearings"),
    # -- the model variant and the numerical method ---------------------------------------------
    parameter("fixed_base", False, "true: fixed-base structure (eq. 22.14), base mat rigidly on "
              "the ground; false: base-isolated on the bearings (eq. 22.11)", type=BOOLEAN),
    parameter("integrator", EXACT, "1: exact discrete map under the held input (matrix "
              "exponential); 2: Newmark-beta (the Handbook's method)", type=INTEGER,
              min=EXACT, max=NEWMARK),
    parameter("newmark_gamma", 0.5, "gamma of the Newmark-beta method (1/2: no numerical "
              "damping)", *_RATIO),
    parameter("newmark_beta", 0.25, "beta of the Newmark-beta method (1/4: average "
              "acceleration)", *_RATIO),
    parameter("newmark_start", EQUILIBRIUM, "the acceleration Newmark-beta (integrator 2) "
              "starts from: 1, equilibrium at every step (the textbook's a_0 = M^-1 (f_0 - C v_0 "
              "- K x_0)); 2, OpenSees': a_0 = 0 in the step from the start time (the "
              "acceleration at rest, whatever a_g(t_0) is), then as 1: OpenSeesPy's numbers "
              "where the record does not start at 0", type=INTEGER, min=EQUILIBRIUM,
              max=AT_REST),
    parameter("substeps", 1, "internal steps per communication step (peaks are tracked at "
              "each)", type=INTEGER, min=1, max=10_000),
    # -- the bearing law (fmu_src/laws.py; beyond sec. 22.3, Table 22.1's mu) ------------------
    # the linear elastomeric bearing of eq. 22.11 is the default
    parameter("bearing.model", laws.Linear.code, laws.model_description(), type=INTEGER,
              min=min(laws.LAWS), max=max(laws.LAWS)),
    _law_parameter("bearing.yield_force", 2.0e5, "F_y: yield force of the bilinear and "
                   "Bouc-Wen bearings", *_FORCE),
    _law_parameter("bearing.post_yield_ratio", 0.1, "alpha: post-yield stiffness over the "
                   "initial stiffness (1: the linear bearing)", *_RATIO),
    _law_parameter("bearing.friction_coefficient", 0.05, "mu: friction coefficient of the "
                   "sliding surface (Table 22.1)", *_RATIO),
    _law_parameter("bearing.radius", 1.6, "R: radius of the friction pendulum's concave "
                   "surface (restoring stiffness W/R, period 2 pi sqrt(R/g))", *_LENGTH),
    _law_parameter("bearing.stick_stiffness", 0.0, "k_p: stiffness of the sliding bearings "
                   "while stuck (as OpenSees' ElasticPP); 0: rigid stick, the base moves with "
                   "the ground (exact integrator only)", *_STIFFNESS, min=0.0),
    _law_parameter("bearing.bouc_wen_a", 1.0, "A of the Bouc-Wen law: z' = v_b (A - |z/D_y|^n "
                   "(gamma + beta sgn(v_b z))), D_y = F_y / k_1; the initial tangent is "
                   "(alpha + (1 - alpha) A) k_1", *_RATIO),
    _law_parameter("bearing.bouc_wen_beta", 0.5, "beta of the Bouc-Wen law, dimensionless (z "
                   "scaled by D_y; OpenSees' BoucWen beta is beta / D_y^n); beta + gamma > 0 "
                   "bounds |z| by D_y (A / (beta + gamma))^(1/n)", *_RATIO),
    _law_parameter("bearing.bouc_wen_gamma", 0.5, "gamma of the Bouc-Wen law, dimensionless "
                   "(OpenSees' BoucWen gamma is gamma / D_y^n); beta = gamma = 1/2: unloading "
                   "at the initial tangent", *_RATIO),
    _law_parameter("bearing.bouc_wen_n", 1.0, "n of the Bouc-Wen law: the sharpness of the "
                   "yield transition (large n: the bilinear law)", *_RATIO),
    # -- outputs, in the order the kernel's stepper writes them ---------------------------------
    output("equipment.displacement", *_LENGTH,
           "x_e: equipment displacement relative to the ground"),
    output("structure.displacement", *_LENGTH,
           "x_s: superstructure displacement relative to the ground"),
    output("base.displacement", *_LENGTH,
           "x_b: base-mat displacement relative to the ground (0 if fixed base)"),
    output("equipment.velocity", *_VELOCITY, "v_e: equipment velocity relative to the ground"),
    output("structure.velocity", *_VELOCITY,
           "v_s: superstructure velocity relative to the ground"),
    output("base.velocity", *_VELOCITY,
           "v_b: base-mat velocity relative to the ground (0 if fixed base)"),
    output("equipment.acceleration", *_ACCELERATION,
           "a_e = x_e'' + a_g: absolute equipment acceleration, -(M^-1 (C v + K x))_e"),
    output("structure.acceleration", *_ACCELERATION,
           "a_s = x_s'' + a_g: absolute superstructure acceleration"),
    output("base.acceleration", *_ACCELERATION,
           "a_b = x_b'' + a_g: absolute base acceleration (fixed base: the ground acceleration "
           "at the end of the step, a_g(t_n) + r h)"),
    output("structure.base_shear", *_FORCE,
           "V = k_s (x_s - x_b) + c_s (v_s - v_b) = -(m_s a_s + m_e a_e): force between "
           "superstructure and base mat"),
    output("bearing.force", *_FORCE,
           "F_b = k_b x_b + c_b v_b: force of the bearings into the foundation (0 if fixed "
           "base)"),
    output("structure.drift", *_LENGTH,
           "x_s - x_b: storey drift, the superstructure's deformation over the base mat (fixed "
           "base: x_s)"),
    output("equipment.deformation", *_LENGTH,
           "x_e - x_s: stretch of the equipment mounting (what its anchors carry: "
           "k_e (x_e - x_s) + c_e (v_e - v_s) = -m_e a_e, eq. 22.11 row 1)"),
    output("equipment.peak_acceleration", *_ACCELERATION,
           "max |a_e| over every communication point and internal substep so far"),
    output("structure.peak_acceleration", *_ACCELERATION,
           "max |a_s| over every communication point and internal substep so far"),
    output("base.peak_acceleration", *_ACCELERATION,
           "max |a_b| over every communication point and internal substep so far"),
    output("base.peak_displacement", *_LENGTH,
           "max |x_b| over every communication point and internal substep so far"),
    output("structure.peak_drift", *_LENGTH,
           "max |x_s - x_b| over every communication point and internal substep so far"),
    output("equipment.peak_deformation", *_LENGTH,
           "max |x_e - x_s| over every communication point and internal substep so far"),
    output("bearing.plastic_displacement", *_LENGTH,
           "x_p: plastic offset of the bearing's yielding element (law 2: the elastic-plastic "
           "part's force is (1 - alpha) k_1 (x_b - x_p); laws 3, 4: where the bearing last "
           "stuck, x_b - F/k_p; law 5: x_b - z; 0 for the linear law)"),
    output("bearing.slip_state", *_RATIO,
           "+1 / -1: the bearing yields or slides in the positive / negative direction; 0: "
           "elastic or stuck (always 0 for the linear law); law 5: z over its bound "
           "D_y (A / (beta + gamma))^(1/n), continuous in [-1, 1]"),
    output("bearing.dissipated_energy", "J", "Energy",
           "energy dissipated by yielding or friction so far, the integral of F_p |dx_p| "
           "(law 5: of (1 - alpha) k_1 z (v_b - z'/A)); the viscous c_b v_b^2 excluded; 0 for "
           "the linear law)"),
    # -- calculated parameters, in the order kernel.calculated_parameters returns them ----------
    calculated("natural_frequency[1]", *_FREQUENCY, "omega_1: lowest undamped natural "
               "frequency, K phi = omega^2 M phi (eq. 22.12)", _MASS_STIFFNESS + ("fixed_base",),
               min=0.0),
    calculated("natural_frequency[2]", *_FREQUENCY, "omega_2: second undamped natural frequency",
               _MASS_STIFFNESS + ("fixed_base",), min=0.0),
    calculated("natural_frequency[3]", *_FREQUENCY, "omega_3: third undamped natural frequency "
               "(0 if fixed base: 2 degrees of freedom)", _MASS_STIFFNESS + ("fixed_base",),
               min=0.0),
    calculated("isolation_frequency_estimate", *_FREQUENCY,
               "sqrt(k_b / (m_e + m_s + m_b)): rigid-superstructure estimate of omega_1 "
               "(eq. 22.13)", ("equipment.mass", "structure.mass", "base.mass",
                               "bearing.stiffness"), min=0.0),
    calculated("equipment.frequency", *_FREQUENCY, "omega_e = sqrt(k_e / m_e)",
               ("equipment.mass", "equipment.stiffness"), min=0.0),
    calculated("structure.frequency", *_FREQUENCY, "omega_s = sqrt(k_s / m_s)",
               ("structure.mass", "structure.stiffness"), min=0.0),
    calculated("bearing.frequency", *_FREQUENCY, "omega_b = sqrt(k_b / m_b)",
               ("base.mass", "bearing.stiffness"), min=0.0),
    calculated("critical_frequency_ratio", *_RATIO,
               "sqrt((k_b/k_s) / (2 (1 + (m_b + m_e)/m_s))): largest omega_e/omega_s that keeps "
               "|1 - f_e^2| >= 1 at the isolated fundamental frequency (design guideline, "
               "eq. 22.26)", ("equipment.mass", "structure.mass", "structure.stiffness",
                              "base.mass", "bearing.stiffness")),
    calculated("equipment_frequency_ratio", *_RATIO, "omega_e / omega_s",
               ("equipment.mass", "equipment.stiffness", "structure.mass",
                "structure.stiffness")),
)

# -- views of the table (derived, not declared again) -------------------------------------------
PARAMETERS = tuple(v for v in VARIABLES if v.causality == "parameter")
OUTPUTS = tuple(v for v in VARIABLES if v.causality == "output")
CALCULATED = tuple(v for v in VARIABLES if v.causality == "calculatedParameter")
DEFAULTS = {v.name: v.start for v in PARAMETERS}
#: Table 22.2's physical parameters (masses, stiffnesses, dampings), in table order
PHYSICAL = tuple(v.name for v in PARAMETERS if v.unit in ("kg", "N/m", "N.s/m"))
MASSES = tuple(v.name for v in PARAMETERS if v.unit == "kg")
OUTPUT_NAMES = tuple(v.name for v in OUTPUTS)
#: the inputs in value-reference order: the ground acceleration, then its slope over the step
INPUT_NAMES = tuple(v.name for v in VARIABLES if v.causality == "input")
UNITS = {v.name: v.unit for v in VARIABLES if v.unit}
#: output -> the output holding its running maximum of |value| ("base.peak_displacement")
RUNNING_PEAKS = {n.replace(".peak_", "."): n for n in OUTPUT_NAMES if ".peak_" in n}

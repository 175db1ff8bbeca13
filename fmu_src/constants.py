"""The model's constants, declared once: standard gravity and the numerical settings of the
steppers. The native FMU's interface.h gets every name here as a #define (isofmu.packaging.build
writes it), so the C twin never types one again; the host tools take gravity from here too.
Standard library only (ships inside the FMU)."""

#: standard gravity (m/s2): the weight W = (m_e + m_s + m_b) g the bearings carry, and g as a
#: unit of acceleration
GRAVITY = 9.80665

#: the matrix exponential (linalg.expm) squares e^B up to this many times, and F = e^B - I
#: beyond (a stiff mode's slow part is below I's round-off there)
EXPM_SQUARINGS = 8

#: step sizes within this relative distance share one discrete map (fmpy's steps jitter in the
#: last bits: (n+1)h - nh), and the maps of this many step sizes are kept
RTOL_STEP = 1e-9
CACHE_SIZE = 8

#: the event-driven exact integrator of the piecewise-linear laws (fmu_src/bearings.py): the
#: Taylor degree of a segment's trajectory (rho tau <= 1: remainder below 1 / 31!), event
#: location by bisection down to EVENT_TOL of the communication step
TAYLOR_DEGREE = 30
EVENT_TOL = 1e-12
#: the budget of one communication step (issue 20: a friction pendulum of R = 1e-12 m took
#: 1.5 s per native step, a Bouc-Wen bearing of F_y = 1e-3 N 3 s), each answered with
#: fmi2Discard and the reason: MAX_EVENTS located events (Taylor segments; more are chatter:
#: an element too weak or too stiff to follow), MAX_SUBSTEPS event-detection or RK4 substeps
#: (a step size this long for the stiffest mode is refused when it is selected), and
#: BW_BUDGET RK4 steps per nominal substep on average (the halvings; El Centro at 4 times its
#: PGA with h = 0.2 s and n = 20 takes 260), and BW_MAX_STEPS RK4 steps in all (a stiff light
#: structure takes up to MAX_SUBSTEPS nominal substeps: 1024 each would be 2e7 RK4 steps, seconds
#: of one native step, which the C fuzzer found; 2**17 still leaves 6.5 a substep there). At the
#: budget a step costs about 0.2 s in the native FMU and the engine, 15 s in the pythonfmu FMU
MAX_EVENTS = 1000
MAX_SUBSTEPS = 20_000
BW_BUDGET = 1024
BW_MAX_STEPS = 2**17

#: Newmark-beta with Newton iterations on a nonlinear bearing: at most NEWTON_ITERATIONS, until
#: the largest displacement correction is below NEWTON_TOL (1 + the largest displacement)
NEWTON_ITERATIONS = 50
NEWTON_TOL = 1e-14

#: Bouc-Wen (law 5): Newton iterations of its backward-Euler update at most, and their
#: tolerance (of z_max); an RK4 substep that moves z by more than BW_SPLIT z_max, or across a
#: reversal (v_b = 0) or z = 0 (where z' has a kink: RK4 would drop to second order there), or
#: is longer than BW_RATE over z's stiffness near its bound, is halved, down to 2^-BW_DEPTH of
#: it, across a reversal or z = 0 only down to 2^-BW_CROSS_DEPTH (the kink's local error falls
#: as the substep's cube: at 2^-6 the histories of El Centro move by < 1e-7 of their peaks from
#: 2^-12's and stay 3.4e-6 from 16 times the substeps, for 14 % fewer RK4 steps); BW_RHO_STEPS
#: RK4 substeps per 1 / rho (RK4's phase error per substep ~ (rho tau)^5 / 120)
BW_ITERATIONS = 50
BW_TOL = 1e-15
BW_SPLIT = 0.05
BW_DEPTH = 12
BW_CROSS_DEPTH = 6
BW_RATE = 0.5
BW_RHO_STEPS = 4

#: the conditioning bound of a parameter set (kernel.validate_conditioning): its fastest mode at
#: most CONDITION_BOUND times as stiff as omega_1 ((omega_n / omega_1)^2, or a damping rate
#: c_ii / m_i over omega_1), omega_1 at least 2 pi / CONDITION_PERIOD (a mode slower than any
#: record is a drift, not a response). The accelerations of a light or stiff part are differences
#: of spring forces that nearly cancel: against a 90-digit reference they lose 5e-16 to 2.4e-14
#: times the ratio (measured on El Centro; at 8.4e7, 1.5e-7 of their peaks at most), so beyond
#: the bound more than 1e-6 (tests/kernel/test_conditioning.py)
CONDITION_BOUND = 1e8
CONDITION_PERIOD = 100.0

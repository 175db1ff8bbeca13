"""The model the pythonfmu FMU steps: a parameter set validated as a whole (the structure and
its integrator, ``kernel.validate``; the bearing law, ``laws.validate``; substeps within the
interface's declared maximum) with its steppers cached per communication step size -- the
linear law's LTI stepper (``kernel.make_stepper``) or a nonlinear law's (``bearings.stepper``).
The native twin is fmu_src/native/model.c. Standard library only (ships inside the FMU)."""

import math

from . import bearings, kernel, laws
from .constants import CACHE_SIZE, RTOL_STEP
from .laws import ParameterError
from .structure_interface import DEFAULTS, PARAMETERS

#: substeps' max, declared in the interface table: a step takes that many substeps, and
#: 2**31 - 1 of them never ends
MAX_SUBSTEPS = next(v.max for v in PARAMETERS if v.name == "substeps")
_SLIP = kernel.OUTPUT_NAMES.index("bearing.slip_state")


def validate(p):
    """Raise ParameterError for the first parameter the model cannot run with: the substeps
    cap first (as the native FMU), then the structure's and the integrator's, then the law's,
    then the set's conditioning in double precision (with the law's initial stiffness)."""
    n = p["substeps"]
    if isinstance(n, int) and not isinstance(n, bool) and n > MAX_SUBSTEPS:
        raise ParameterError("substeps", n, f"an integer from 1 to {MAX_SUBSTEPS}")
    kernel.validate(p)
    laws.validate(p)
    law = laws.law_of(p)
    kernel.validate_conditioning(p, law.initial_stiffness_of(p), law.stiffness_parameters)


class Model:
    """A validated parameter set with its discretisations cached per communication step size.

    The current step size lives here only: ``h`` (NaN until ``select``), its tolerance ``h_tol``
    and its ``step``. Step sizes are compared with a relative tolerance (fmpy's steps jitter in
    the last bits: (n+1)h - nh), so a jittered step reuses the map of its nominal size.
    """

    RTOL_STEP = RTOL_STEP
    CACHE_SIZE = CACHE_SIZE

    def __init__(self, params):
        p = dict(DEFAULTS)
        p.update(params)
        validate(p)
        self.params = p
        self._nonlinear = laws.is_nonlinear(p)
        self._rows, self._direct = kernel.output_rows(p)
        self._cache = []  # [(h, stepper)], most recent first
        #: the stepper of the current step size, and of the step from the start time
        self.h, self.h_tol, self.step, self.first = math.nan, 0.0, None, None

    def stepper(self, h):
        """The stepper of step size h (cached), without making it current."""
        return self._cached(h)[1]

    def _cached(self, h):
        """(nominal h, stepper) from the cache, or made and cached."""
        for i, (hc, st) in enumerate(self._cache):
            if abs(h - hc) <= self.RTOL_STEP * hc:
                if i:
                    self._cache.insert(0, self._cache.pop(i))
                return hc, st
        if self._nonlinear:  # a hysteretic or sliding bearing (fmu_src/bearings.py)
            st = bearings.stepper(self.params, h)
        else:  # the linear law: the exact LTI map, straight-line arithmetic
            st = kernel.linear_stepper(self.params, h, self._rows, self._direct)
        self._cache.insert(0, (h, st))
        del self._cache[self.CACHE_SIZE:]
        return h, st

    def select(self, h):
        """Make h the current step size. Returns None, or why h cannot be used (then the
        current step size stays as it was)."""
        if not (h > 0.0 and math.isfinite(h)):
            return f"communication step size {h!r} must be positive and finite"
        try:
            hc, st = self._cached(h)
            # every coefficient of the map reaches the probe; a nonlinear bearing in its
            # elastic (stuck) state there, unloaded (x_p = x_b), so that the probe tests the
            # map, not a yielding state of its own (issue 20: F_y = 1e300 overflowed)
            probe = [1.0] * kernel.N_OUTPUTS
            probe[_SLIP] = 0.0
            finite = st(probe, 0, 1.0, 1.0) and all(x - x == 0.0 for x in probe)
            why = None if finite else (getattr(st, "why", None) or
                                       "its discrete map is not finite")
        except bearings.StepBudget as err:  # a step this long takes too many substeps
            why = str(err)
        except (ArithmeticError, ValueError) as err:  # e.g. h * A overflows
            why = f"its discrete map cannot be computed ({type(err).__name__}: {err})"
        if why is not None:
            return f"communication step size {h!r} is unusable: {why}; the step is discarded"
        self.h, self.h_tol, self.step, self.first = hc, self.RTOL_STEP * hc, st, st.first
        return None

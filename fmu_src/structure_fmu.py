"""The IsolatedStructureEquipment FMU: the runtime bound to the model (thin: physics lives in
``model``, ``kernel``, ``laws`` and ``bearings``, the interface in ``structure_interface``, the
FMI plumbing in ``runtime``)."""

import math

from . import kernel, model, runtime
from .laws import ParameterError
from .structure_interface import VARIABLES
from .variables import value_reference

_INPUT = value_reference(VARIABLES, "ground_acceleration")
_SLOPE = value_reference(VARIABLES, "ground_acceleration_slope")
_OUTPUTS = value_reference(VARIABLES, kernel.OUTPUT_NAMES[0])  # contiguous, in kernel order
_CALCULATED = value_reference(VARIABLES, "natural_frequency[1]")


def _kernel(params):
    """model.Model of the parameters (validated: model.validate)."""
    try:
        return model.Model(params)
    except ParameterError as err:
        raise runtime.ModelError(str(err)) from None


class _NoKernel:
    """Stands in for the kernel before initialisation: no step size matches its NaN."""

    h, h_tol = math.nan, 0.0


class IsolatedStructureEquipment(runtime.Slave):
    """Three lumped masses (equipment, superstructure, base mat) on elastomeric bearings, driven
    by the ground acceleration (Vibration and Shock Handbook 2005, sec. 22.3, eq. 22.11)."""

    VARIABLES = VARIABLES

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._kernel = _NoKernel  # the model.Model, built when initialisation ends

    def refresh(self):
        try:
            values = kernel.calculated_parameters(self.parameters())
        except (ValueError, ZeroDivisionError, TypeError, OverflowError):
            values = [math.nan] * (len(VARIABLES) - _CALCULATED)  # invalid parameters, reported
        self._v[_CALCULATED:] = values

    def initialize(self):
        self._kernel = _kernel(self.parameters())

    def step(self, current_time, step_size):
        v = self._v
        u, r = v[_INPUT], v[_SLOPE]
        if u - u != 0.0 or r - r != 0.0:  # NaN or +-inf (inf - inf is NaN)
            name, x = ("ground_acceleration", u) if u - u != 0.0 else \
                ("ground_acceleration_slope", r)
            return f"input {name} = {x!r} is not finite; the step is discarded"
        k = self._kernel
        d = step_size - k.h
        if not (d <= k.h_tol and -d <= k.h_tol):  # also NaN: no stepper yet, or NaN h
            why = k.select(step_size)
            if why is not None:
                return why
        # the step from the start time may start otherwise (newmark_start 2: OpenSees')
        step = k.first if current_time == self.start_time else k.step
        if step(v, _OUTPUTS, u, r):
            return True
        why = getattr(k.step, "why", None)  # a nonlinear bearing's own reason (its budget)
        if why:
            return f"{why}; the step is discarded and the state kept"
        return (f"the state after the step is not finite (ground_acceleration = {u!r}, "
                f"ground_acceleration_slope = {r!r}: an input too large for the model); the "
                "step is discarded and the state kept")

    def restore(self, state, parameters_changed):
        if self._state & (runtime.INSTANTIATED | runtime.INITIALIZATION):
            self._kernel = _NoKernel
        elif parameters_changed or self._kernel is _NoKernel:
            self._kernel = _kernel(self.parameters())

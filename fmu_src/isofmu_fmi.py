"""FMI 2.0 co-simulation glue for the isolated structure-equipment model (thin: physics lives in
``isofmu_kernel``). Standard library and pythonfmu only; loaded once per process by the entry
module ``isofmu_slave``.

Every variable's value lives in one list, ``self._v``, indexed by value reference, so
``get_real``/``set_real`` are a list lookup and the kernel's stepper writes all outputs with one
slice assignment.

pythonfmu 0.7.0's C++ wrapper mishandles references on its error path: when a method raises,
``handle_py_exception`` releases the class, the instance and its log list, and the destructor
releases them again. ``_fail`` adds one unowned reference to each before any exception leaves
an FMI entry point, so a failed instance can be freed and the next one created safely.
"""

import ctypes
import json
import math
import sys

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Boolean, Integer, Real

import isofmu_kernel as _kernel



_py_incref = ctypes.pythonapi.Py_IncRef
_py_incref.argtypes = [ctypes.py_object]
_py_incref.restype = None


class FmuFailure(RuntimeError):
    """Raised out of an FMI entry point: pythonfmu reports it as fmi2Fatal."""

_PARAMETER = (Fmi2Causality.parameter, Fmi2Variability.fixed)
_OUTPUT = (Fmi2Causality.output, Fmi2Variability.continuous)
_CALCULATED = (Fmi2Causality.calculatedParameter, Fmi2Variability.fixed)

# Interface of the numerical-method parameters (the physical ones come from the kernel table).
_METHOD_PARAMETERS = (
    (Boolean, "fixed_base", "true: fixed-base structure (eq. 22.14), base mat rigidly on the "
     "ground; false: base-isolated on the bearings (eq. 22.11)"),
    (Integer, "integrator", "1: exact discrete map under the held input (matrix exponential); "
     "2: Newmark-beta (the Handbook's method)"),
    (Real, "newmark_gamma", "gamma of the Newmark-beta method (1/2: no numerical damping)"),
    (Real, "newmark_beta", "beta of the Newmark-beta method (1/4: average acceleration)"),
    (Integer, "substeps", "internal steps per communication step (peaks are tracked at each)"),
)
_INIT, _STEP, _TERMINATED = "initialisation", "step", "terminated"
_NO_STEP = math.nan  # the step size while there is no stepper: no step size matches it


def _drop_repeated_resources_path(resources):
    """pythonfmu 0.7.0 inserts the resources folder at the front of ``sys.path`` at every
    instantiation and never removes it, so a host that instantiates the FMU repeatedly grows
    ``sys.path`` (and slows every later import) without bound. Keep one entry."""
    path = sys.path
    if resources and path and path[0] == resources and path.count(resources) > 1:
        del path[0]


def _entry_point(method):
    """Wrap an FMI entry point that is not on the per-step path: any exception leaves through
    ``_fail`` (log line + the unowned references the wrapper's error path consumes)."""
    name = method.__name__

    def guarded(self, *args):
        try:
            return method(self, *args)
        except FmuFailure:
            raise
        except BaseException as err:
            raise self._fail(f"{name}: unexpected {type(err).__name__}: {err}") from err

    guarded.__name__ = name
    guarded.__doc__ = method.__doc__
    return guarded


class IsolatedStructureEquipment(Fmi2Slave):
    """Three lumped masses (equipment, superstructure, base mat) on elastomeric bearings, driven
    by the ground acceleration (Vibration and Shock Handbook 2005, sec. 22.3, eq. 22.11)."""

    author = "isofmu developers"
    description = ("Base-isolated structure carrying equipment (Vibration and Shock Handbook "
                   "2005, sec. 22.3, eq. 22.11): ground acceleration in, relative displacements "
                   "and absolute accelerations out")
    version = "0.1.0"
    license = "MIT"
    copyright = "isofmu developers"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=53.76, step_size=0.02)
    kernel = _kernel

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _drop_repeated_resources_path(kwargs.get("resources"))
        k = self.kernel
        self._v = []
        self._real_vrs, self._int_vrs, self._bool_vrs = set(), set(), set()
        self._param_vrs = {}  # vr -> parameter name

        self.vr_input = self._add(Real, "ground_acceleration", 0.0,
                                  Fmi2Causality.input, Fmi2Variability.continuous,
                                  "a_g: ground acceleration (held over each communication step)")
        for name, default, _unit, text in k.PHYSICAL_PARAMETERS:
            self._param_vrs[self._add(Real, name, default, *_PARAMETER, text)] = name
        for cls, name, text in _METHOD_PARAMETERS:
            self._param_vrs[self._add(cls, name, k.DEFAULTS[name], *_PARAMETER, text)] = name
        self.out_offset = len(self._v)  # outputs are contiguous, in the kernel's order
        for name, _unit, text in k.OUTPUTS:
            self._add(Real, name, 0.0, *_OUTPUT, text)
        self.calc_offset = len(self._v)
        for name, _unit, text, _deps in k.CALCULATED:
            self._add(Real, name, math.nan, *_CALCULATED, text)
        self._input_vrs = [self.vr_input]

        self._mode = _INIT
        self._calculated_stale = True
        self._model = None  # the kernel.Kernel, built when initialisation ends
        self._h = _NO_STEP  # step size of the current stepper (NaN: none, so doStep checks)
        self._h_tol = 0.0
        self._step = None

    def _add(self, cls, name, start, causality, variability, description):
        vr = len(self._v)
        self._v.append(start)
        {Real: self._real_vrs, Integer: self._int_vrs, Boolean: self._bool_vrs}[cls].add(vr)
        values = self._v
        start_kw = ({"start": start} if causality in (Fmi2Causality.input, Fmi2Causality.parameter)
                    else {})
        self.register_variable(cls(name, causality=causality, variability=variability,
                                   description=description, getter=lambda: values[vr],
                                   **start_kw), nested=False)
        return vr

    # -- failures ------------------------------------------------------------------------------

    def _fail(self, message, status=Fmi2Status.error):
        """Log ``message`` and return the exception to raise out of an FMI entry point."""
        self.log(message, status)
        for obj in (type(self), self, self.log_queue):
            _py_incref(obj)  # consumed by the wrapper's double release on its error path
        return FmuFailure(message)

    # -- values --------------------------------------------------------------------------------

    def _params(self):
        return {name: self._v[vr] for vr, name in self._param_vrs.items()}

    def _refresh_calculated(self):
        try:
            values = self.kernel.calculated_parameters(self._params())
        except (ValueError, ZeroDivisionError, TypeError, OverflowError):
            values = [math.nan] * len(self.kernel.CALCULATED)  # invalid parameters, reported
        self._v[self.calc_offset:self.calc_offset + len(values)] = values
        self._calculated_stale = False

    def _check_types(self, function, vrs, allowed, kind):
        if not allowed.issuperset(vrs):
            bad = sorted(set(vrs) - allowed)
            raise self._fail(f"{function}: value reference(s) {bad} are not {kind} variables "
                             f"of this FMU")

    def _get(self, vrs, allowed, kind):
        try:
            if not allowed.issuperset(vrs):
                self._check_types(f"fmi2Get{kind}", vrs, allowed, kind)
            if self._calculated_stale:
                self._refresh_calculated()
            v = self._v
            return [v[vr] for vr in vrs]
        except FmuFailure:
            raise
        except BaseException as err:
            raise self._fail(f"fmi2Get{kind}: unexpected {type(err).__name__}: {err}") from err

    def get_real(self, vrs):
        return self._get(vrs, self._real_vrs, "Real")

    def get_integer(self, vrs):
        return self._get(vrs, self._int_vrs, "Integer")

    def get_boolean(self, vrs):
        return self._get(vrs, self._bool_vrs, "Boolean")

    @_entry_point
    def get_string(self, vrs):
        self._check_types("fmi2GetString", vrs, set(), "String")
        return []

    def _set(self, vrs, values, allowed, kind, convert):
        """Set inputs and parameters. FMI 2.0 prescribes fmi2Error for setting an output, a
        calculated parameter, or a fixed parameter after initialisation; pythonfmu can only
        report fmi2Fatal (an exception), which is what the host gets, with the log line."""
        self._check_types(f"fmi2Set{kind}", vrs, allowed, kind)
        for vr, value in zip(vrs, values):
            name = self._param_vrs.get(vr)
            if name is None and vr != self.vr_input:
                raise self._fail(f"fmi2Set{kind}: {self.vars[vr].name} is not an input or a "
                                 f"parameter and cannot be set (value {value!r})")
            if name is not None and self._mode != _INIT:
                raise self._fail(f"fmi2Set{kind}: parameter {name} is fixed after "
                                 f"initialisation (value {value!r} refused)")
        for vr, value in zip(vrs, values):
            self._v[vr] = convert(value)
        self._calculated_stale = True

    def set_real(self, vrs, values):
        if vrs == self._input_vrs:  # the per-step path: the one input
            self._v[self.vr_input] = values[0]
            return
        self._set_guarded(vrs, values, self._real_vrs, "Real", float)

    @_entry_point
    def _set_guarded(self, vrs, values, allowed, kind, convert):
        self._set(vrs, values, allowed, kind, convert)

    def set_integer(self, vrs, values):
        self._set_guarded(vrs, values, self._int_vrs, "Integer", int)

    def set_boolean(self, vrs, values):
        self._set_guarded(vrs, values, self._bool_vrs, "Boolean", bool)

    @_entry_point
    def set_string(self, vrs, values):
        self._check_types("fmi2SetString", vrs, set(), "String")

    # -- life cycle ----------------------------------------------------------------------------

    @_entry_point
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        pass  # the model does not depend on absolute time

    def _require_init(self, function):
        if self._mode != _INIT:
            raise self._fail(f"{function}: called in the {self._mode} state; only an instance "
                             f"that was just instantiated or reset can be initialised")

    @_entry_point
    def enter_initialization_mode(self):
        self._require_init("fmi2EnterInitializationMode")

    @_entry_point
    def exit_initialization_mode(self):
        self._require_init("fmi2ExitInitializationMode")
        try:
            self._model = self.kernel.Kernel(self._params())
        except self.kernel.ParameterError as err:
            raise self._fail(f"fmi2ExitInitializationMode: {err}") from None
        self._refresh_calculated()
        self._mode = _STEP

    def do_step(self, current_time, step_size):
        try:
            u = self._v[self.vr_input]
            if u - u != 0.0:  # NaN or +-inf (inf - inf is NaN)
                self.log(f"fmi2DoStep at t = {current_time!r}: input ground_acceleration = "
                         f"{u!r} is not finite; the step is discarded", Fmi2Status.discard)
                return False
            d = step_size - self._h
            if not (d <= self._h_tol and -d <= self._h_tol):  # also NaN: no stepper / NaN h
                if not self._set_step_size(current_time, step_size):
                    return False
            self._step(self._v, self.out_offset, u)
            return True
        except BaseException as err:
            raise self._fail(f"fmi2DoStep: unexpected {type(err).__name__}: {err}") from err

    def _set_step_size(self, current_time, h):
        if self._mode != _STEP:
            self.log(f"fmi2DoStep at t = {current_time!r}: called in the {self._mode} state; "
                     f"only an initialised FMU can step", Fmi2Status.discard)
            return False
        if not (h > 0.0 and math.isfinite(h)):
            self.log(f"fmi2DoStep at t = {current_time!r}: communication step size {h!r} must "
                     f"be positive and finite", Fmi2Status.discard)
            return False
        try:
            step = self._model.stepper(h)
            probe = [1.0] * self.kernel.N_OUTPUTS  # every coefficient of the map reaches it
            step(probe, 0, 1.0)
            why = None if all(x - x == 0.0 for x in probe) else "its discrete map is not finite"
        except (ArithmeticError, ValueError) as err:  # e.g. h * A overflows
            why = f"its discrete map cannot be computed ({type(err).__name__}: {err})"
        if why is not None:
            self.log(f"fmi2DoStep at t = {current_time!r}: communication step size {h!r} is "
                     f"unusable: {why}; the step is discarded", Fmi2Status.discard)
            return False
        self._step = step
        self._h = self._model.h
        self._h_tol = self._model.RTOL_STEP * self._h
        return True

    @_entry_point
    def terminate(self):
        self._mode = _TERMINATED
        self._h = _NO_STEP  # the next doStep goes through the state check and is discarded

    # -- FMU state: the value array is the whole state (the kernel is rebuilt from it) ---------

    @_entry_point
    def _get_fmu_state(self):
        return {"values": list(self._v), "mode": self._mode}

    @_entry_point
    def _set_fmu_state(self, state):
        if not (isinstance(state, dict) and isinstance(state.get("values"), list)
                and len(state["values"]) == len(self._v)
                and state.get("mode") in (_INIT, _STEP, _TERMINATED)):
            why = state.get("error", "unexpected content") if isinstance(state, dict) else state
            raise self._fail(f"fmi2SetFMUstate: not a state of this FMU ({why})")
        values = state["values"]
        params_changed = any(self._v[vr] != values[vr] for vr in self._param_vrs)
        self._v[:] = values
        self._mode = state["mode"]
        if params_changed or self._model is None:
            self._model = self.kernel.Kernel(self._params()) if self._mode != _INIT else None
        self._h, self._h_tol, self._step = _NO_STEP, 0.0, None  # the next doStep picks its map
        self._calculated_stale = True

    @staticmethod
    def _fmu_state_from_bytes(state):
        # never raises (no instance here to balance the wrapper's references): a state that
        # cannot be decoded is reported by _set_fmu_state
        try:
            return json.loads(state.decode("utf-8"))
        except (ValueError, UnicodeDecodeError) as err:
            return {"error": f"serialized state cannot be decoded: {err}"}

"""The FMI 2.0 co-simulation runtime on pythonfmu 0.7.0, shared by every FMU of this project.

A model is a subclass of ``Slave`` that names its interface table (``VARIABLES``) and fills in
four hooks: ``refresh`` (calculated values), ``initialize`` (end of initialisation), ``step``
(one communication step) and, if it has state beyond the value array, ``extra_state`` /
``restore``. Everything FMI is here, once (like Reference-FMUs' ``fmi2Functions.c`` beside each
``model.c``): the value array indexed by value reference, the state machine as allowed-state
masks, type and causality checks, the failure path, and FMU-state (de)serialisation.

Standard library and pythonfmu only. The build ships this file inside each FMU, in a package
whose name carries the FMU's build identity, so two FMUs (or two builds of one) in one host
interpreter never share a module.

pythonfmu 0.7.0's C++ wrapper mishandles references on its error path: when a method raises,
``handle_py_exception`` releases the class, the instance and its log list, and the destructor
releases them again. ``_fail`` adds one unowned reference to each before any exception leaves
an FMI entry point, so a failed instance can be freed and the next one created safely. The
wrapper turns every exception into fmi2Fatal (``do_step`` returning False is fmi2Discard), so
what FMI 2.0 classes as fmi2Error comes back as fmi2Fatal. Its one log line for it is
"Fatal py exception encountered: [<call>] PyObject_CallMethod" and the exception's repr, read
after it has flushed the log list: a queued message makes CPython drop the pending exception
there (``_PyType_Lookup`` clears it on the attribute look-ups of each message), which left
"unknown error". So a refusal queues nothing: its message is the exception's repr.
"""

import ctypes
import json
import sys

from pythonfmu import Fmi2Slave
from pythonfmu.enums import Fmi2Status

from .variables import BOOLEAN, INPUT, INTEGER, OUTPUT, PARAMETER, REAL

_py_incref = ctypes.pythonapi.Py_IncRef
_py_incref.argtypes = [ctypes.py_object]
_py_incref.restype = None

# -- the state machine (FMI 2.0.4, sec. 4.2.4), as masks --------------------------------------
INSTANTIATED, INITIALIZATION, STEP_COMPLETE, TERMINATED = 1, 2, 4, 8
ANY = INSTANTIATED | INITIALIZATION | STEP_COMPLETE | TERMINATED
STATE_NAMES = {INSTANTIATED: "instantiated", INITIALIZATION: "initialisation",
               STEP_COMPLETE: "step", TERMINATED: "terminated"}
#: where each call may be made (FMI 2.0 table 4.3, as the native FMU's masks): getters and the
#: FMU-state calls are accepted in every state (a master may read calculated parameters early);
#: fmi2Terminate ends a run that was initialised, once; inputs are not set after it
ALLOWED = {
    "fmi2SetupExperiment": INSTANTIATED,
    "fmi2EnterInitializationMode": INSTANTIATED,
    "fmi2ExitInitializationMode": INITIALIZATION,
    "fmi2DoStep": STEP_COMPLETE,
    "fmi2Terminate": STEP_COMPLETE,
    "set parameter": INSTANTIATED | INITIALIZATION,
    "set input": INSTANTIATED | INITIALIZATION | STEP_COMPLETE,
}
_NEXT = {"fmi2EnterInitializationMode": INITIALIZATION,
         "fmi2ExitInitializationMode": STEP_COMPLETE}

_CONVERT = {REAL: float, INTEGER: int, BOOLEAN: bool}
#: what a serialized FMU state may hold for each type: a Real is a float or an int that converts
#: to one, an Integer an int that fits fmi2Integer (32 bits), a Boolean a bool
_ACCEPTS = {REAL: lambda x: isinstance(x, float) or (
                isinstance(x, int) and not isinstance(x, bool) and -2**1023 < x < 2**1023),
            INTEGER: lambda x: isinstance(x, int) and not isinstance(x, bool) and
            -2**31 <= x < 2**31,
            BOOLEAN: lambda x: isinstance(x, bool)}


class FmuFailure(RuntimeError):
    """Raised out of an FMI entry point: pythonfmu reports it as fmi2Fatal, logging its repr,
    which is the message itself."""

    def __repr__(self):
        return str(self)


class ModelError(ValueError):
    """Raised by a model hook to refuse (initialisation, a state); the message is logged."""


def drop_repeated_resources_path(resources):
    """pythonfmu 0.7.0 inserts the resources folder at the front of ``sys.path`` at every
    instantiation and never removes it, so a host that instantiates the FMU repeatedly grows
    ``sys.path`` (and slows every later import) without bound. Keep one entry."""
    path = sys.path
    if resources and path and path[0] == resources and path.count(resources) > 1:
        del path[0]


def entry_point(method):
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


class Slave(Fmi2Slave):
    """FMI plumbing over an interface table; subclasses set VARIABLES and the hooks."""

    VARIABLES = ()

    def __init_subclass__(cls, **kwargs):
        """Derive the per-class lookup tables from VARIABLES once, not per instantiation."""
        super().__init_subclass__(**kwargs)
        table = cls.VARIABLES
        cls._START = [v.start for v in table]
        cls._VRS = {t: frozenset(vr for vr, v in enumerate(table) if v.type == t)
                    for t in (REAL, INTEGER, BOOLEAN)}
        cls._PARAMETERS = {vr: v.name for vr, v in enumerate(table) if v.causality == PARAMETER}
        inputs = [vr for vr, v in enumerate(table) if v.causality == INPUT and v.type == REAL]
        # the per-step fmi2SetReal calls: a leading run of the (contiguous) Real inputs, in
        # order, e.g. [0] (the value alone) or [0, 1] (value and slope)
        contiguous = inputs == list(range(inputs[0], inputs[0] + len(inputs))) if inputs else 0
        cls._FAST_VRS = [inputs[:n] for n in range(1, len(inputs) + 1)] if contiguous else []

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        drop_repeated_resources_path(kwargs.get("resources"))
        self._v = list(self._START)
        self._state = INSTANTIATED
        self._stale = True  # calculated values must be refreshed before the next get
        self.start_time = 0.0

    # -- hooks ---------------------------------------------------------------------------------

    def refresh(self):
        """Recompute calculated values into the value array (parameters changed)."""

    def initialize(self):
        """fmi2ExitInitializationMode: check the parameters and prepare; raise ModelError."""

    def step(self, current_time, step_size):
        """Advance one communication step: True, or why the step is discarded (a string)."""
        raise NotImplementedError

    def extra_state(self):
        """Model state beyond the value array, as a JSON-able dict."""
        return {}

    def restore(self, state, parameters_changed):
        """Adopt a state whose values are already in place; raise ModelError to refuse."""

    # -- failures ------------------------------------------------------------------------------

    def _fail(self, message):
        """The exception to raise out of an FMI entry point; the wrapper logs ``message`` (its
        repr) with fmi2Fatal. Nothing is queued (see the module docstring)."""
        for obj in (type(self), self, self.log_queue):
            _py_incref(obj)  # consumed by the wrapper's double release on its error path
        return FmuFailure(message)

    def _require(self, function, allowed=None):
        if not self._state & (ALLOWED[function] if allowed is None else allowed):
            raise self._fail(f"{function}: called in the {STATE_NAMES[self._state]} state")

    def parameters(self):
        """{name: value} of every parameter."""
        v = self._v
        return {name: v[vr] for vr, name in self._PARAMETERS.items()}

    # -- values --------------------------------------------------------------------------------

    def _check_vrs(self, function, vrs, kind):
        allowed = self._VRS.get(kind, frozenset())
        if not allowed.issuperset(vrs):
            bad = sorted(set(vrs) - allowed)
            raise self._fail(f"{function}: value reference(s) {bad} are not {kind} variables "
                             f"of this FMU")

    def _get(self, vrs, kind):
        try:
            if not self._VRS[kind].issuperset(vrs):
                self._check_vrs(f"fmi2Get{kind}", vrs, kind)
            if self._stale:
                self.refresh()
                self._stale = False
            v = self._v
            return [v[vr] for vr in vrs]
        except FmuFailure:
            raise
        except BaseException as err:
            raise self._fail(f"fmi2Get{kind}: unexpected {type(err).__name__}: {err}") from err

    def get_real(self, vrs):
        return self._get(vrs, REAL)

    def get_integer(self, vrs):
        return self._get(vrs, INTEGER)

    def get_boolean(self, vrs):
        return self._get(vrs, BOOLEAN)

    @entry_point
    def get_string(self, vrs):
        self._check_vrs("fmi2GetString", vrs, "String")
        return []

    @entry_point
    def _set(self, vrs, values, kind):
        """Set inputs and parameters. FMI 2.0 prescribes fmi2Error for setting an output, a
        calculated parameter, or a fixed parameter after initialisation; pythonfmu can only
        report fmi2Fatal (an exception), which is what the host gets, with the log line."""
        function = f"fmi2Set{kind}"
        self._check_vrs(function, vrs, kind)
        for vr, value in zip(vrs, values):
            var = self.VARIABLES[vr]
            if var.causality not in (INPUT, PARAMETER):
                raise self._fail(f"{function}: {var.name} is not an input or a parameter and "
                                 f"cannot be set (value {value!r})")
            if not self._state & ALLOWED["set " + var.causality]:
                if var.causality == INPUT:
                    self._require(function, ALLOWED["set input"])
                raise self._fail(f"{function}: parameter {var.name} is fixed after "
                                 f"initialisation (value {value!r} refused)")
        convert = _CONVERT[kind]
        for vr, value in zip(vrs, values):
            self._v[vr] = convert(value)
        self._stale = True

    def set_real(self, vrs, values):
        try:  # (free in CPython 3.11+: no set-up cost on the per-step path)
            if (vrs in self._FAST_VRS and len(values) == len(vrs)  # the per-step path: inputs
                    and self._state & ALLOWED["set input"]):
                self._v[vrs[0]:vrs[-1] + 1] = values
                return
        except BaseException as err:  # e.g. KeyboardInterrupt, MemoryError
            raise self._fail(f"fmi2SetReal: unexpected {type(err).__name__}: {err}") from err
        self._set(vrs, values, REAL)

    def set_integer(self, vrs, values):
        self._set(vrs, values, INTEGER)

    def set_boolean(self, vrs, values):
        self._set(vrs, values, BOOLEAN)

    @entry_point
    def set_string(self, vrs, values):
        self._check_vrs("fmi2SetString", vrs, "String")

    # -- life cycle ----------------------------------------------------------------------------

    @entry_point
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._require("fmi2SetupExperiment")
        if start_time - start_time != 0.0:  # NaN or +-inf
            raise self._fail(f"fmi2SetupExperiment: start time {start_time!r} is not finite")
        self.start_time = float(start_time)
        self._stale = True

    @entry_point
    def enter_initialization_mode(self):
        self._require("fmi2EnterInitializationMode")
        self._state = INITIALIZATION

    @entry_point
    def exit_initialization_mode(self):
        self._require("fmi2ExitInitializationMode")
        try:
            self.initialize()
        except ModelError as err:
            raise self._fail(f"fmi2ExitInitializationMode: {err}") from None
        self.refresh()  # still in initialisation: the outputs at the start time
        self._stale = False
        self._state = STEP_COMPLETE

    def do_step(self, current_time, step_size):
        try:
            if self._state == STEP_COMPLETE:
                why = self.step(current_time, step_size)
                if why is True:
                    return True
            else:
                why = (f"called in the {STATE_NAMES[self._state]} state; only an initialised "
                       "FMU can step")
            self.log(f"fmi2DoStep at t = {current_time!r}: {why}", Fmi2Status.discard)
            return False
        except BaseException as err:
            raise self._fail(f"fmi2DoStep: unexpected {type(err).__name__}: {err}") from err

    @entry_point
    def terminate(self):
        self._require("fmi2Terminate")
        self._state = TERMINATED

    # -- FMU state: the value array, the FMI state and the model's extra state -----------------

    @entry_point
    def _get_fmu_state(self):
        if self._stale:
            self.refresh()
            self._stale = False
        return {"values": list(self._v), "state": self._state, **self.extra_state()}

    @entry_point
    def _set_fmu_state(self, state):
        why = self._state_problem(state)
        if why is not None:
            raise self._fail(f"fmi2SetFMUstate: not a state of this FMU ({why})")
        values = state["values"]
        changed = any(self._v[vr] != values[vr] for vr in self._PARAMETERS)
        self._v[:] = [_CONVERT[var.type](x) for var, x in zip(self.VARIABLES, values)]
        self._state = state["state"]
        try:
            self.restore(state, changed)
        except ModelError as err:
            raise self._fail(f"fmi2SetFMUstate: not a state of this FMU ({err})") from None
        self._stale = True

    def _state_problem(self, state):
        if not isinstance(state, dict):
            return "unexpected content"
        if "error" in state:
            return state["error"]
        values = state.get("values")
        if not (isinstance(values, list) and len(values) == len(self.VARIABLES)):
            return f"expected {len(self.VARIABLES)} values"
        for var, x in zip(self.VARIABLES, values):
            if not _ACCEPTS[var.type](x):
                return f"{var.name} = {x!r} is not a {var.type}"
            if var.causality == OUTPUT and x - x != 0.0:  # a step never leaves one (it is
                return f"{var.name} = {x!r} is not finite"  # discarded instead)
        if state.get("state") not in STATE_NAMES:
            return f"unknown FMI state {state.get('state')!r}"
        return None

    @staticmethod
    def _fmu_state_from_bytes(state):
        # never raises (no instance here to balance the wrapper's references): a state that
        # cannot be decoded (also: nested too deep, RecursionError; too big, MemoryError; an
        # interrupt) is reported by _set_fmu_state
        try:
            return json.loads(state.decode("utf-8"))
        except BaseException as err:
            return {"error": f"serialized state cannot be decoded: {type(err).__name__}: {err}"}

    @staticmethod
    def _fmu_state_to_bytes(state):
        # never raises either (static: no instance to balance); what cannot be encoded becomes
        # a state that fmi2SetFMUstate refuses with the reason
        try:
            return json.dumps(state).encode("utf-8")
        except BaseException as err:
            return json.dumps({"error": f"the state could not be serialized: "
                                        f"{type(err).__name__}"}).encode("utf-8")

"""FMI 2.0 co-simulation glue of the GroundMotionSource FMU: plays the ground-acceleration record
shipped in the FMU's resources (``resources/records/elcentro_1940_ns.csv``, layout
``time_s,accel_m_s2``). Standard library and pythonfmu only; loaded once per process by the entry
module ``isofmu_gms_slave``.

Output semantics, chosen so that the source drops in front of IsolatedStructureEquipment (which
holds its input over each communication step): the output at a communication point t is

    ground_acceleration(t) = scale * a(t)

where a is the linear interpolation of the record, a(t_k) the sample itself when t is within
1e-9 sample intervals of a sample time t_k (so a master's accumulated time, a few ulp off the
grid, still hits the sample exactly), and 0 before the first and after the last sample. The
value at the start time is available in initialisation mode and after
fmi2ExitInitializationMode; after fmi2DoStep(t, h) the output is the value at t + h. A master
that sets the structure's input at t_n from this output at t_n and then steps both from t_n
(Jacobi, as libcosim and fmpy's SSP master do) thus feeds the structure the record value at t_n,
held over [t_n, t_n + h] -- exactly what ``isofmu run`` does.

pythonfmu 0.7.0's C++ wrapper releases the class, the instance and its log list twice when a
method raises; ``_fail`` adds one unowned reference to each before any exception leaves an FMI
entry point (the same countermeasure as ``isofmu_fmi``). Nothing is imported from ``isofmu_fmi``:
the two FMUs must not share modules.
"""

import ctypes
import json
import math
import os

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability
from pythonfmu.variables import Real

_py_incref = ctypes.pythonapi.Py_IncRef
_py_incref.argtypes = [ctypes.py_object]
_py_incref.restype = None

RECORD = ("records", "elcentro_1940_ns.csv")  # inside the FMU's resources folder
CSV_HEADER = "time_s,accel_m_s2"
SNAP = 1e-9        # in sample intervals: a time this close to a sample time is that sample
DT_RTOL = 1e-6     # a sample interval may differ from the nominal one by this much (rounding)

# value references (the order of registration)
VR_OUTPUT, VR_SCALE, VR_PGA, VR_END = range(4)
_INIT, _STEP, _TERMINATED = "initialisation", "step", "terminated"


class FmuFailure(RuntimeError):
    """Raised out of an FMI entry point: pythonfmu reports it as fmi2Fatal."""


class RecordError(ValueError):
    """The shipped record cannot be read; the message names the file and line."""


class Record:
    """A uniformly sampled record: samples ``a`` at t0 + k dt."""

    def __init__(self, path):
        self.path = path
        try:
            with open(path, encoding="utf-8-sig") as f:
                lines = f.read().splitlines()
        except (OSError, UnicodeDecodeError) as err:
            raise RecordError(f"{path}: cannot be read ({err})") from None
        if not lines or lines[0].strip().replace(" ", "") != CSV_HEADER:
            raise RecordError(f"{path}:1: expected the header {CSV_HEADER!r}")
        times, values = [], []
        for lineno, line in enumerate(lines[1:], start=2):
            if not line.strip():
                continue
            cells = line.split(",")
            try:
                if len(cells) != 2:
                    raise ValueError(f"expected 2 comma-separated values, found {len(cells)}")
                t, a = float(cells[0]), float(cells[1])
                if not (math.isfinite(t) and math.isfinite(a)):
                    raise ValueError("value is not finite")
            except ValueError as err:
                raise RecordError(f"{path}:{lineno}: {err} ({line.strip()!r})") from None
            times.append(t)
            values.append(a)
        if len(times) < 2:
            raise RecordError(f"{path}: holds {len(times)} sample(s); a record needs two")
        self.t0, n = times[0], len(times)
        self.dt = (times[-1] - times[0]) / (n - 1)
        if not self.dt > 0.0:
            raise RecordError(f"{path}: time does not increase")
        for k, t in enumerate(times):
            if abs(t - (self.t0 + k * self.dt)) > DT_RTOL * self.dt:
                raise RecordError(f"{path}:{k + 2}: time {t} is off the uniform grid "
                                  f"(dt = {self.dt:.6g} s)")
        self.a = values
        self.n = n
        self.t_end = times[-1]
        self.pga = max(abs(v) for v in values)

    def at(self, t):
        """The record at time t: the sample at a sample time (to SNAP), linear interpolation
        between samples, 0 outside the record."""
        x = (t - self.t0) / self.dt
        k = round(x)
        if abs(x - k) <= SNAP:
            return self.a[k] if 0 <= k < self.n else 0.0
        i = math.floor(x)
        if i < 0 or i >= self.n - 1:
            return 0.0
        a0 = self.a[i]
        return a0 + (x - i) * (self.a[i + 1] - a0)


_RECORDS = {}  # path -> Record or RecordError (a record is read once per process)


def load_record(path):
    if path not in _RECORDS:
        try:
            _RECORDS[path] = Record(path)
        except RecordError as err:
            _RECORDS[path] = err
    return _RECORDS[path]


def _entry_point(method):
    """Wrap an FMI entry point: any exception leaves through ``_fail``."""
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


class GroundMotionSource(Fmi2Slave):
    """Ground acceleration from the El Centro 1940 NS record shipped in the FMU, scaled."""

    author = "isofmu developers"
    description = ("Ground-motion source: plays the El Centro 1940 NS accelerogram shipped in its "
                   "resources (linear interpolation at each communication point, 0 after the "
                   "record's end), scaled by a factor")
    version = "0.1.0"
    license = "MIT"
    copyright = "isofmu developers"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=53.76, step_size=0.02)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._v = [0.0, 1.0, math.nan, math.nan]
        for vr, name, causality, variability, start, text in (
                (VR_OUTPUT, "ground_acceleration", Fmi2Causality.output,
                 Fmi2Variability.continuous, None,
                 "a_g(t) = scale * record(t): linear interpolation of the record at the "
                 "communication point, 0 after its end"),
                (VR_SCALE, "scale", Fmi2Causality.parameter, Fmi2Variability.fixed, 1.0,
                 "factor applied to the record's values"),
                (VR_PGA, "peak_ground_acceleration", Fmi2Causality.calculatedParameter,
                 Fmi2Variability.fixed, None, "|scale| times the record's peak ground "
                 "acceleration: the PGA of the output"),
                (VR_END, "record_end_time", Fmi2Causality.calculatedParameter,
                 Fmi2Variability.fixed, None, "time of the record's last sample; the output is "
                 "0 after it")):
            self._register(vr, name, causality, variability, start, text)
        resources = self.resources or ""
        self._record = load_record(os.path.join(resources, *RECORD))
        self._mode = _INIT
        self._start = 0.0
        self._stale = True

    def _register(self, vr, name, causality, variability, start, text):
        values = self._v
        kw = {} if start is None else {"start": start}
        var = Real(name, causality=causality, variability=variability, description=text,
                   getter=lambda: values[vr], **kw)
        self.register_variable(var, nested=False)
        assert var.value_reference == vr

    # -- failures ------------------------------------------------------------------------------

    def _fail(self, message, status=Fmi2Status.error):
        """Log ``message`` and return the exception to raise out of an FMI entry point."""
        self.log(message, status)
        for obj in (type(self), self, self.log_queue):
            _py_incref(obj)  # consumed by the wrapper's double release on its error path
        return FmuFailure(message)

    def _check_vrs(self, function, vrs, allowed, kind):
        bad = sorted(set(vrs) - allowed)
        if bad:
            raise self._fail(f"{function}: value reference(s) {bad} are not {kind} variables "
                             f"of this FMU")

    # -- values --------------------------------------------------------------------------------

    def _refresh(self):
        """Calculated parameters, and the output at the start time until the first step."""
        v, rec = self._v, self._record
        scale = v[VR_SCALE]
        if isinstance(rec, Record):
            v[VR_PGA], v[VR_END] = abs(scale) * rec.pga, rec.t_end
            if self._mode == _INIT:
                v[VR_OUTPUT] = scale * rec.at(self._start)
        else:
            v[VR_PGA] = v[VR_END] = math.nan
        self._stale = False

    @_entry_point
    def get_real(self, vrs):
        if self._stale:
            self._refresh()
        v = self._v
        if not all(0 <= vr < 4 for vr in vrs):
            self._check_vrs("fmi2GetReal", vrs, {0, 1, 2, 3}, "Real")
        return [v[vr] for vr in vrs]

    @_entry_point
    def set_real(self, vrs, values):
        self._check_vrs("fmi2SetReal", vrs, {0, 1, 2, 3}, "Real")
        for vr, value in zip(vrs, values):
            name = self.vars[vr].name
            if vr != VR_SCALE:
                raise self._fail(f"fmi2SetReal: {name} is not a parameter and cannot be set "
                                 f"(value {value!r})")
            if self._mode != _INIT:
                raise self._fail(f"fmi2SetReal: parameter {name} is fixed after "
                                 f"initialisation (value {value!r} refused)")
        for vr, value in zip(vrs, values):
            self._v[vr] = float(value)
        self._stale = True

    # no Integer, Boolean or String variables: only empty requests succeed
    @_entry_point
    def get_integer(self, vrs):
        self._check_vrs("fmi2GetInteger", vrs, set(), "Integer")
        return []

    @_entry_point
    def get_boolean(self, vrs):
        self._check_vrs("fmi2GetBoolean", vrs, set(), "Boolean")
        return []

    @_entry_point
    def get_string(self, vrs):
        self._check_vrs("fmi2GetString", vrs, set(), "String")
        return []

    @_entry_point
    def set_integer(self, vrs, values):
        self._check_vrs("fmi2SetInteger", vrs, set(), "Integer")

    @_entry_point
    def set_boolean(self, vrs, values):
        self._check_vrs("fmi2SetBoolean", vrs, set(), "Boolean")

    @_entry_point
    def set_string(self, vrs, values):
        self._check_vrs("fmi2SetString", vrs, set(), "String")

    # -- life cycle ----------------------------------------------------------------------------

    @_entry_point
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._start = float(start_time)
        self._stale = True

    @_entry_point
    def enter_initialization_mode(self):
        pass

    @_entry_point
    def exit_initialization_mode(self):
        if isinstance(self._record, RecordError):
            raise self._fail(f"fmi2ExitInitializationMode: the ground-motion record cannot be "
                             f"used: {self._record}")
        scale = self._v[VR_SCALE]
        if not math.isfinite(scale):
            raise self._fail(f"fmi2ExitInitializationMode: parameter scale = {scale!r} is "
                             f"invalid: it must be finite")
        if not math.isfinite(self._start):
            raise self._fail(f"fmi2ExitInitializationMode: start time {self._start!r} is not "
                             f"finite")
        self._refresh()  # the output at the start time
        self._mode = _STEP

    def do_step(self, current_time, step_size):
        try:
            t = current_time + step_size
            if self._mode != _STEP or not step_size > 0.0 or t - t != 0.0:
                why = (f"called in the {self._mode} state; only an initialised FMU can step"
                       if self._mode != _STEP else
                       f"communication step size {step_size!r} from {current_time!r} must be "
                       f"positive and finite")
                self.log(f"fmi2DoStep at t = {current_time!r}: {why}", Fmi2Status.discard)
                return False
            self._v[VR_OUTPUT] = self._v[VR_SCALE] * self._record.at(t)
            return True
        except BaseException as err:
            raise self._fail(f"fmi2DoStep: unexpected {type(err).__name__}: {err}") from err

    @_entry_point
    def terminate(self):
        self._mode = _TERMINATED

    # -- FMU state: the value array, the mode and the start time -------------------------------

    @_entry_point
    def _get_fmu_state(self):
        if self._stale:
            self._refresh()
        return {"values": list(self._v), "mode": self._mode, "start": self._start}

    @_entry_point
    def _set_fmu_state(self, state):
        if not (isinstance(state, dict) and isinstance(state.get("values"), list)
                and len(state["values"]) == len(self._v)
                and state.get("mode") in (_INIT, _STEP, _TERMINATED)
                and isinstance(state.get("start"), (int, float))):
            why = state.get("error", "unexpected content") if isinstance(state, dict) else state
            raise self._fail(f"fmi2SetFMUstate: not a state of this FMU ({why})")
        self._v[:] = [float(x) for x in state["values"]]
        self._mode = state["mode"]
        self._start = float(state["start"])
        self._stale = False

    @staticmethod
    def _fmu_state_from_bytes(state):
        # never raises (no instance here to balance the wrapper's references): a state that
        # cannot be decoded is reported by _set_fmu_state
        try:
            return json.loads(state.decode("utf-8"))
        except (ValueError, UnicodeDecodeError) as err:
            return {"error": f"serialized state cannot be decoded: {err}"}

"""A lean co-simulation master for many runs of one FMU (fmpy's efficient-loop pattern).

Instantiate once, ``reset()`` between runs, and step with one fmi2SetReal / fmi2DoStep /
fmi2GetReal per communication step on preallocated ctypes buffers. fmpy's ``simulate_fmu`` is the
general tool; this is for sweeps and benchmarks, where its per-run set-up dominates.
"""

import ctypes
import shutil

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real,
                       fmi2ValueReference)
from fmpy.fmi1 import calloc, free

from ..fmu.structure_interface import INPUT_NAMES, RUNNING_PEAKS
from .process import _PENDING, DeferredSigint, guard_exit, raise_if_interrupted

STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


#: how pythonfmu 0.7.0's wrapper begins its line for an exception (the FMU's message follows
#: on the next line: fmu_src/runtime.py)
_WRAPPER = "Fatal py exception encountered: "


def _ours(message):
    """The FMU's own words of a log message (one line)."""
    if message.startswith(_WRAPPER) and "\n" in message:
        message = message.split("\n", 1)[1]
    return " ".join(message.split())


class FmuError(RuntimeError):
    """An FMI call returned a status worse than warning; carries the FMU's log messages."""

    def __init__(self, function, status, messages):
        text = "; ".join(_ours(m) for _, _, m in messages[-3:]) or "no log message"
        super().__init__(f"{function} returned {STATUS[status] if 0 <= status < 6 else status}: "
                         f"{text}")
        self.function, self.status, self.messages = function, status, messages


class FmuRunner:
    """One instance of a co-simulation FMU, reused across runs.

    From construction to ``close()`` SIGINT is deferred (``process.DeferredSigint``): Ctrl-C
    never interrupts the FMU's Python code, and KeyboardInterrupt is raised from the runner's
    own code, between FMI calls. Constructing one also makes the process's exit skip
    pythonfmu 0.7.0's faulty library destructor (``process.guard_exit``)."""

    def __init__(self, fmu_path, instance_name="isofmu", unzip_dir=None):
        self._sigint = DeferredSigint().__enter__()
        try:
            self._open(fmu_path, instance_name, unzip_dir)
        except BaseException as err:
            self._sigint.__exit__(type(err), err, None)
            raise
        raise_if_interrupted()

    def _open(self, fmu_path, instance_name, unzip_dir):
        self.path = str(fmu_path)
        self.md = read_model_description(self.path)
        self._own_dir = unzip_dir is None  # extracted here: removed again by close()
        self.unzip_dir = unzip_dir or extract(self.path)
        self.variables = {v.name: v for v in self.md.modelVariables}
        self.messages = []  # (status, category, message) as the FMU logged them

        def logger(env, instance, status, category, message):
            self.messages.append((status, (category or b"").decode(errors="replace"),
                                  (message or b"").decode(errors="replace")))

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip_dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance_name)
        self._freed = False
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        guard_exit()  # after the first fmi2Instantiate, which registers the library's handler
        self._raw = {name: getattr(self.fmu.dll, name) for name in
                     ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep")}
        self._raw["fmi2SetReal"].argtypes = [
            ctypes.c_void_p, ctypes.POINTER(fmi2ValueReference), ctypes.c_size_t,
            ctypes.POINTER(fmi2Real)]
        self._raw["fmi2GetReal"].argtypes = [  # values: an address inside a result array
            ctypes.c_void_p, ctypes.POINTER(fmi2ValueReference), ctypes.c_size_t,
            ctypes.c_void_p]
        self._raw["fmi2DoStep"].argtypes = [ctypes.c_void_p, fmi2Real, fmi2Real, ctypes.c_int]
        for f in self._raw.values():
            f.restype = ctypes.c_int
        self._initialised = self._stepping = False

    # -- parameters and life cycle -------------------------------------------------------------

    def vr(self, name):
        return self.variables[name].valueReference

    def set(self, values):
        """Set variables by name, each with the FMI setter of its type."""
        for name, value in values.items():
            var = self.variables.get(name)
            if var is None:
                raise KeyError(f"the FMU has no variable {name!r}")
            setter = {"Real": self.fmu.setReal, "Integer": self.fmu.setInteger,
                      "Boolean": self.fmu.setBoolean}[var.type]
            setter([var.valueReference], [value])
        raise_if_interrupted()

    def get(self, names):
        """Current values by name, each read with the FMI getter of its type."""
        out = {}
        for name in names:
            var = self.variables[name]
            getter = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                      "Boolean": self.fmu.getBoolean}[var.type]
            out[name] = getter([var.valueReference])[0]
        raise_if_interrupted()
        return out

    def initialize(self, params=None, start_time=0.0, stop_time=None):
        """Reset if already used, set the parameters, and run through initialisation."""
        from fmpy.fmi1 import FMICallException
        if self._initialised:
            self.fmu.reset()
        self.messages.clear()
        self._initialised = True
        self._stepping = False  # fmi2Terminate is for an initialised instance only (FMI 2.0)
        try:
            self.fmu.setupExperiment(startTime=start_time, stopTime=stop_time)
            self.set(params or {})
            self.fmu.enterInitializationMode()
            self.fmu.exitInitializationMode()
            self._stepping = True
        except FMICallException as err:
            raise FmuError(err.function, err.status, list(self.messages)) from None
        raise_if_interrupted()

    def run(self, accel, step, outputs, params=None, start_time=0.0, progress=None):
        """Drive a fresh run; returns an array of shape (len(accel) + 1, len(outputs)): the
        outputs at t_0 and after every step. ``accel``: the ground acceleration at the start of
        each step, held over it (zero-order hold), or rows (a_g, slope) of a first-order hold
        (the FMU's ground_acceleration and ground_acceleration_slope).
        ``progress(k)`` is called after every k more steps."""
        n, m = len(accel), len(outputs)
        out_vrs = (fmi2ValueReference * m)(*[self.vr(o) for o in outputs])
        result = (fmi2Real * ((n + 1) * m))()  # fmi2GetReal writes each row in place
        base, row = ctypes.addressof(result), ctypes.sizeof(fmi2Real) * m
        get_real, comp = self._raw["fmi2GetReal"], self.fmu.component

        def record(i):
            get_real(comp, out_vrs, m, base + i * row)
        self._drive(accel, step, params, start_time, progress, record)
        return np.frombuffer(result, dtype=np.float64).reshape(n + 1, m).copy()

    def peaks(self, accel, step, outputs, params=None, start_time=0.0):
        """max |output| of a fresh run, read from the FMU's running peaks (every communication
        point and internal substep) at the end where the FMU tracks the output, else from the
        outputs at every communication point."""
        tracked = {o: RUNNING_PEAKS[o] for o in outputs if o in RUNNING_PEAKS}
        if len(tracked) < len(outputs):
            return np.max(np.abs(self.run(accel, step, outputs, params, start_time)), axis=0)
        self._drive(accel, step, params, start_time, None, None)
        peaks = np.array(self.fmu.getReal([self.vr(tracked[o]) for o in outputs]))
        raise_if_interrupted()
        return peaks

    def _drive(self, accel, step, params, start_time, progress, record):
        inputs = np.asarray(accel, dtype=float)
        inputs = inputs.reshape(len(inputs), -1)  # one row of input values per step
        n, k = inputs.shape
        names = INPUT_NAMES[:k]
        self.initialize(params, start_time, start_time + n * step)
        in_vr = (fmi2ValueReference * k)(*[self.vr(name) for name in names])
        value = (fmi2Real * k)()
        set_real, do_step = self._raw["fmi2SetReal"], self._raw["fmi2DoStep"]
        comp = self.fmu.component
        interrupted = _PENDING  # SIGINT noted during an FMI call: raised here, between calls
        if record is not None:
            record(0)
        for i, row in enumerate(inputs.tolist()):
            if interrupted:
                raise_if_interrupted()
            value[:] = row
            status = set_real(comp, in_vr, k, value)
            if status > 1:
                raise FmuError("fmi2SetReal", status, list(self.messages))
            status = do_step(comp, start_time + i * step, step, 1)
            if status > 1:
                raise FmuError("fmi2DoStep", status, list(self.messages))
            if record is not None:
                record(i + 1)
            if progress is not None and (i + 1) % 1024 == 0:
                progress(1024)
        if progress is not None and n % 1024:
            progress(n % 1024)
        raise_if_interrupted()

    def do_step_status(self, t, h):
        """fmi2DoStep without fmpy's status check: returns the raw fmi2Status."""
        return self._raw["fmi2DoStep"](self.fmu.component, t, h, 1)

    def close(self):
        """Terminate and free the instance (once), remove its folder, and end the SIGINT
        deferral (raising KeyboardInterrupt if one came in meanwhile)."""
        if self._freed:
            return
        self._freed = True
        try:
            try:
                if self._stepping:
                    self.fmu.terminate()
            finally:
                self.fmu.freeInstance()
                if self._own_dir:
                    shutil.rmtree(self.unzip_dir, ignore_errors=True)
        finally:
            self._sigint.__exit__(None, None, None)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

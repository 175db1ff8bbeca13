"""The C engine (fmu_src/native/engine.c) through ctypes: whole runs of the native kernel for
any bearing law, either integrator, either input hold, with every output bit for bit the native
FMU's driven step by step from rest, but without an FMI call per step.

    result = native.run({"bearing.model": 2}, accel, 0.02, ["base.displacement"])
    result.history, result.final, result.peak        # (n + 1, m), (m,), (m,) numpy arrays
    results = native.run_many([job, ...], threads=2)  # job: run's arguments, a dict or a tuple

``load`` finds the library (a platform wheel's package data isofmu/engine/lib/, then
``paths.dist()``, where build_fmu.py writes it), refuses one built from other sources than the
current ones (its engine_id, read from the file before it is loaded) and rebuilds it in a
subprocess as ``build.ensure_built`` does for FMUs; without a C compiler it returns None and
the caller takes the FMU. ctypes releases the GIL during each call, so ``run_many``'s threads
run in parallel.
"""

import ctypes
import math
import operator
import re
import shutil
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .. import paths
from ..fmu.structure_interface import VARIABLES
from ..fmu.variables import BOOLEAN, OUTPUT, PARAMETER, REAL
from ..packaging.build import engine_id
from ..packaging.fmus import ENGINE_LIBRARY

#: engine.h's statuses
STATUS = {1: "invalid parameters", 2: "unusable step size", 3: "a step failed",
          4: "malformed request"}
_MARKER = re.compile(rb"isofmu-engine-id:([0-9a-f]{32})")
_BY_NAME = {v.name: (vr, v) for vr, v in enumerate(VARIABLES)}
_FIRST_OUTPUT = next(vr for vr, v in enumerate(VARIABLES) if v.causality == OUTPUT)
_DP, _IP = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)


class EngineError(RuntimeError):
    """A run the engine refused or could not finish: ``status`` (STATUS's), the message (the
    native FMU's words) and the failed ``step`` (or None)."""

    def __init__(self, status, message, step=None):
        super().__init__(message)
        self.status, self.step = status, step


class Result(NamedTuple):
    history: np.ndarray  # (n_steps + 1, n_out): t_0 and after every step; None if not asked
    final: np.ndarray    # (n_out,) after the last step
    peak: np.ndarray     # (n_out,) max |output| over t_0 .. t_n


class _Run(ctypes.Structure):
    """engine.h's EngineRun."""
    _fields_ = [("r", _DP), ("i", _IP), ("h", ctypes.c_double), ("n_steps", ctypes.c_long),
                ("ag", _DP), ("slope", _DP), ("n_out", ctypes.c_int), ("out", _IP),
                ("history", _DP), ("final", _DP), ("peak", _DP), ("status", ctypes.c_int),
                ("failed_step", ctypes.c_long), ("msg", ctypes.c_char * 512)]


# ----------------------------------------------------------------------------------------------
# The library
# ----------------------------------------------------------------------------------------------

_lock = threading.Lock()
_libraries = {}  # (path, id) -> ctypes.CDLL
_default = []    # load()'s answer, once found: checked once per process


def candidates():
    """Where the library is looked for, in order: a wheel's package data, then dist/."""
    return [paths.PACKAGE / "engine" / "lib" / ENGINE_LIBRARY, paths.dist() / ENGINE_LIBRARY]


def file_id(path):
    """The engine_id a library file reports (read from its bytes, not loaded), or None."""
    try:
        found = _MARKER.search(Path(path).read_bytes())
    except OSError:
        return None
    return found.group(1).decode() if found else None


def load(path=None):
    """The engine library built from the current sources (ctypes.CDLL), rebuilt first in a
    separate process if it is missing or stale (at ``path``, default dist/); None where there
    is no C compiler to build it. Raises subprocess.CalledProcessError if the build fails.
    Without ``path`` the answer is found once per process."""
    with _lock:
        if path is None and _default:
            return _default[0]
        lib = _find(path)
        if path is None:
            _default.append(lib)
        return lib


def _find(path):
    expected = engine_id()
    for p in [Path(path)] if path else candidates():
        if file_id(p) == expected:
            return _open(p, expected)
    if shutil.which("gcc") is None:
        return None
    target = Path(path) if path else paths.dist() / ENGINE_LIBRARY
    subprocess.run([sys.executable, "-m", "isofmu.packaging.build", "--only", "engine",
                    "--dest", str(target)], check=True)
    if file_id(target) != expected:
        raise RuntimeError(f"{target}: the engine was rebuilt but reports another id than "
                           f"the current sources' {expected}")
    return _open(target, expected)


def _open(path, expected):
    key = (str(Path(path).resolve()), expected)
    if key not in _libraries:
        lib = ctypes.CDLL(key[0])
        lib.engine_run.argtypes = [ctypes.POINTER(_Run)]
        lib.engine_run_many.argtypes = [ctypes.c_int, ctypes.POINTER(_Run)]
        lib.engine_run.restype = lib.engine_run_many.restype = ctypes.c_int
        lib.engine_id.restype = ctypes.c_char_p
        if lib.engine_id().decode() != expected:
            raise RuntimeError(f"{path}: engine_id() is not the current sources' {expected}")
        _libraries[key] = lib
    return _libraries[key]


def _library(library):
    lib = library or load()
    if lib is None:
        raise EngineError(None, "the C engine is not available: building it needs gcc, which "
                          "is not on PATH")
    return lib


# ----------------------------------------------------------------------------------------------
# Runs
# ----------------------------------------------------------------------------------------------

def parameter_arrays(params):
    """The FMU's value arrays (r: Reals, i: Integers and Booleans, N_VR each) of the parameter
    set: the interface table's start values, then params by FMU name."""
    r = np.array([float(v.start) if v.type == REAL else 0.0 for v in VARIABLES])
    i = np.array([0 if v.type == REAL else int(v.start) for v in VARIABLES], dtype=np.intc)
    for name, value in params.items():
        vr, var = _BY_NAME.get(name, (None, None))
        if var is None or var.causality != PARAMETER:
            raise KeyError(f"{name!r} is not a parameter of the model")
        if var.type == REAL:
            r[vr] = float(value)
        elif var.type == BOOLEAN:
            i[vr] = 1 if value else 0
        else:
            try:  # an integral float is its integer (as a scenario file may write it)
                i[vr] = operator.index(int(value) if isinstance(value, float)
                                       and value.is_integer() else value)
            except (TypeError, OverflowError):
                raise ValueError(f"parameter {name} = {value!r} is invalid: it must be an "
                                 "integer") from None
    return r, i


class _Job:
    """One run's arrays (kept alive while the engine writes into them) and its EngineRun."""

    def __init__(self, params, inputs, step, outputs, history=True):
        self.r, self.i = parameter_arrays(params)
        inputs = np.asarray(inputs, dtype=float)
        inputs = inputs.reshape(len(inputs), -1)  # one row per step: a_g, or (a_g, slope)
        if inputs.shape[1] not in (1, 2):
            raise ValueError(f"the inputs have {inputs.shape[1]} columns: one (a_g, held) or "
                             "two (a_g and its slope over the step) are run")
        self.ag = np.ascontiguousarray(inputs[:, 0])
        self.slope = np.ascontiguousarray(inputs[:, 1]) if inputs.shape[1] == 2 else None
        offsets = []
        for name in outputs:
            vr, var = _BY_NAME.get(name, (None, None))
            if var is None or var.causality != OUTPUT:
                raise KeyError(f"{name!r} is not an output of the model")
            offsets.append(vr - _FIRST_OUTPUT)
        self.out = np.array(offsets, dtype=np.intc)
        n, m = len(self.ag), len(offsets)
        self.history = np.zeros((n + 1, m)) if history else None
        self.final, self.peak = np.zeros(m), np.zeros(m)
        self.step = float(step)

    def fill(self, run):
        def ptr(a, kind=_DP):
            return None if a is None else a.ctypes.data_as(kind)
        run.r, run.i, run.h, run.n_steps = ptr(self.r), ptr(self.i, _IP), self.step, len(self.ag)
        run.ag, run.slope, run.n_out, run.out = ptr(self.ag), ptr(self.slope), len(self.out), \
            ptr(self.out, _IP)
        run.history, run.final, run.peak = ptr(self.history), ptr(self.final), ptr(self.peak)

    def result(self, run):
        if run.status:
            raise EngineError(run.status, run.msg.decode(errors="replace"),
                              run.failed_step if run.failed_step >= 0 else None)
        return Result(self.history, self.final, self.peak)


def _job(job):
    return _Job(**job) if isinstance(job, dict) else _Job(*job)


def run(params, inputs, step, outputs, history=True, library=None):
    """One run from rest: ``params`` by FMU name (the others at the interface table's start
    values), ``inputs`` as isofmu.engine.runner.FmuRunner takes them (a_g at the start of each
    step, held; or rows (a_g, slope): first-order hold), communication ``step``, ``outputs`` by
    name. Returns a Result; raises EngineError with the native FMU's message."""
    job = _job((params, inputs, step, outputs, history))
    r = _Run()
    job.fill(r)
    _library(library).engine_run(ctypes.byref(r))
    return job.result(r)


def run_many(jobs, threads=1, errors="raise", library=None):
    """Many runs (each a dict or a tuple of ``run``'s arguments), each on its own, on
    ``threads`` threads (chunks of engine_run_many, which run in parallel: ctypes releases the
    GIL). Returns their Results in order; a failed run raises its EngineError (the first in
    order), or with ``errors="return"`` stands in the list as its EngineError."""
    lib = _library(library)
    prepared = [_job(j) for j in jobs]
    n = len(prepared)
    runs = (_Run * n)()
    for job, r in zip(prepared, runs):
        job.fill(r)
    size = ctypes.sizeof(_Run)
    chunk = max(1, math.ceil(n / (4 * max(1, threads))))  # a few chunks a thread: balance

    def work(start):
        count = min(chunk, n - start)
        lib.engine_run_many(count, ctypes.cast(ctypes.addressof(runs) + start * size,
                                               ctypes.POINTER(_Run)))
    with ThreadPoolExecutor(max_workers=max(1, threads)) as pool:
        list(pool.map(work, range(0, n, chunk)))
    out = []
    for job, r in zip(prepared, runs):
        try:
            out.append(job.result(r))
        except EngineError as err:
            if errors == "raise":
                raise
            out.append(err)
    return out

"""FMI 2.0 calls at the edges of the standard (issue 20): a start time that is not a number,
inputs after fmi2Terminate, fmi2Terminate twice, fmi2SetRealInputDerivatives before
initialisation, a GUID mismatch told to a logger that does not format, FMU states with a valid
checksum but values no run can reach. Both FMUs answer each call the same way wherever our code
decides (the status: fmi2Error from the native FMU, fmi2Fatal from pythonfmu 0.7.0, which has
no other for a refusal); the log line is ours in both."""

import ctypes
import json
import math
import struct

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from helpers import SHORT_INPUT as ACCEL
from helpers import fresh_instance_works, logged, outputs, steps
from isofmu.engine.runner import FmuRunner
from isofmu.fmu.structure_interface import OUTPUT_NAMES as OUTS

# every test of this module runs on both FMUs (conftest.any_fmu)
from helpers import fmu_path_of_any as fmu_path, unzipped_of_any as unzipped  # noqa: E402,F401


@pytest.fixture(scope="module")
def reference(fmu_path, unzipped):
    with FmuRunner(fmu_path, "reference", unzipped) as r:
        return r.run(ACCEL, 0.02, OUTS)


def no_wrapper_noise(r):
    """pythonfmu 0.7.0's wrapper logged "PyObject_CallMethod ... unknown error" after every
    refusal of ours (it had lost the exception by the time it wrote its line)."""
    return not any("unknown error" in m for _, _, m in r.messages)


@pytest.mark.parametrize("start", [math.nan, math.inf, -math.inf])
def test_a_start_time_that_is_not_finite_is_refused(any_fmu, fmu_path, unzipped, reference,
                                                    start):
    """Failed before: the pythonfmu FMU took fmi2SetupExperiment(nan) with fmi2OK (the native
    FMU refused it)."""
    r = FmuRunner(fmu_path, "start", unzipped)
    with pytest.raises(FMICallException) as err:
        r.fmu.setupExperiment(startTime=start)
    assert err.value.status == any_fmu.refusal
    assert logged(r, f"fmi2SetupExperiment: start time {start!r} is not finite"), r.messages
    assert no_wrapper_noise(r), r.messages
    r.fmu.freeInstance()
    fresh_instance_works(fmu_path, unzipped, reference)


def test_an_input_after_terminate_is_refused(any_fmu, fmu_path, unzipped, reference):
    """Failed before: pythonfmu took fmi2SetReal on an input after fmi2Terminate (FMI 2.0 table
    4.3: inputs are set in the instantiated, initialisation and step states only)."""
    r = FmuRunner(fmu_path, "terminated", unzipped)
    r.initialize()
    steps(r, ACCEL[:3])
    r.fmu.terminate()
    for vrs in ([r.vr("ground_acceleration")],
                [r.vr("ground_acceleration"), r.vr("ground_acceleration_slope")]):
        with pytest.raises(FMICallException) as err:
            r.fmu.setReal(vrs, [1.0] * len(vrs))
        assert err.value.status == any_fmu.refusal
    assert logged(r, "fmi2SetReal: called in the terminated state"), r.messages
    assert no_wrapper_noise(r), r.messages
    r.fmu.freeInstance()
    fresh_instance_works(fmu_path, unzipped, reference)


@pytest.mark.parametrize("when", ["instantiated", "initialisation", "terminated"])
def test_terminate_outside_the_step_state_is_refused(any_fmu, fmu_path, unzipped, reference,
                                                     when):
    """Failed before: pythonfmu's fmi2Terminate returned fmi2OK in any state (a second one
    too)."""
    r = FmuRunner(fmu_path, "twice", unzipped)
    if when != "instantiated":
        r.fmu.setupExperiment(startTime=0.0)
        r.fmu.enterInitializationMode()
    if when == "terminated":
        r.fmu.exitInitializationMode()
        r.fmu.terminate()
    with pytest.raises(FMICallException) as err:
        r.fmu.terminate()
    assert err.value.status == any_fmu.refusal
    assert logged(r, f"fmi2Terminate: called in the {when} state"), r.messages
    r.fmu.freeInstance()
    fresh_instance_works(fmu_path, unzipped, reference)


def test_a_refusal_is_logged_in_our_words_only(any_fmu, fmu_path, unzipped):
    """Failed before: pythonfmu's wrapper followed our line with its own "Fatal py exception
    encountered: [exitInitializationMode] PyObject_CallMethod / unknown error"; now the
    exception it reports carries our message (and the native FMU never had such a line)."""
    r = FmuRunner(fmu_path, "words", unzipped)
    with pytest.raises(Exception):
        r.initialize({"equipment.mass": -1.0})
    text = "fmi2ExitInitializationMode: parameter equipment.mass = -1.0 is invalid: it must be " \
           "positive"
    assert logged(r, text), r.messages
    assert no_wrapper_noise(r), r.messages
    assert all(text in m or "PyObject_CallMethod" not in m for _, _, m in r.messages)
    r.fmu.freeInstance()


# -- FMU states with a valid checksum whose values no run reaches -------------------------------

FNV_OFFSET, FNV_PRIME = 2166136261, 16777619


def fnv1a(data):
    """FNV-1a, 32 bits (Fowler, Noll, Vo): the native state's checksum."""
    h = FNV_OFFSET
    for b in data:
        h = ((h ^ b) * FNV_PRIME) & 0xFFFFFFFF
    return h


def native_state_with(blob, vr, value):
    """The native FMU's serialized state with Real vr set to value and the checksum made right
    again (the layout of fmi2Functions.c's Snapshot: 4 unsigned, r[N_VR], i[N_VR], the start
    and the last successful time, the checksum over everything before it)."""
    data = bytearray(blob)
    struct.pack_into("<d", data, 16 + 8 * vr, value)
    end = len(data) - 8  # the checksum, then the struct's padding to 8 bytes
    struct.pack_into("<I", data, end, fnv1a(data[:end]))
    return bytes(data)


def pythonfmu_state_with(blob, vr, value):
    state = json.loads(blob)
    state["values"][vr] = value
    return json.dumps(state).encode()


@pytest.mark.parametrize("value", [math.nan, math.inf])
@pytest.mark.parametrize("name", ["structure.displacement", "bearing.dissipated_energy",
                                  "equipment.peak_acceleration"])
def test_a_state_with_outputs_that_are_not_finite_is_refused(any_fmu, fmu_path, unzipped,
                                                             reference, name, value):
    """Failed before: a native state whose checksum was made right again was taken with NaN
    outputs, and the next step was discarded as "an input too large" with an input of 0 (the
    pythonfmu FMU took such a JSON state too). A step never leaves an output that is not finite,
    so such a state is not one of this FMU's: refused, the instance's values kept."""
    r = FmuRunner(fmu_path, "nan-state", unzipped)
    r.initialize()
    before = steps(r, ACCEL[:20])
    blob = r.fmu.serializeFMUstate(r.fmu.getFMUstate())
    vr = r.vr(name)
    change = native_state_with if any_fmu.kind == "native" else pythonfmu_state_with
    with pytest.raises(FMICallException) as err:
        r.fmu.setFMUstate(r.fmu.deSerializeFMUstate(change(blob, vr, value)))
    assert err.value.status == any_fmu.refusal
    assert logged(r, "not a state of this FMU", f"{name} = {value!r} is not finite"), r.messages
    assert np.array_equal(outputs(r), before)
    r.fmu.freeInstance()
    fresh_instance_works(fmu_path, unzipped, reference)


def test_a_state_with_a_time_that_is_not_finite_is_refused(any_fmu, fmu_path, unzipped):
    """The native state carries the start and the last successful time; NaN there is no
    state of this FMU (pythonfmu's state has no time)."""
    if any_fmu.kind != "native":
        pytest.skip("the pythonfmu FMU's state holds no time")
    with FmuRunner(fmu_path, "nan-time", unzipped) as r:
        r.initialize()
        blob = bytearray(r.fmu.serializeFMUstate(r.fmu.getFMUstate()))
        end = len(blob) - 8
        struct.pack_into("<d", blob, end - 8, math.nan)  # the last successful time
        struct.pack_into("<I", blob, end, fnv1a(blob[:end]))
        with pytest.raises(FMICallException):
            r.fmu.deSerializeFMUstate(bytes(blob))
        assert logged(r, "fmi2DeSerializeFMUstate: not a state of this FMU",
                      "time nan is not finite"), r.messages


def test_a_state_with_a_non_finite_input_is_one(any_fmu, fmu_path, unzipped):
    """An input may be set to NaN (the step is then discarded): a state taken then is a state
    of this FMU, and restoring it gives the same discard."""
    with FmuRunner(fmu_path, "nan-input", unzipped) as r:
        r.initialize()
        steps(r, ACCEL[:5])
        r.fmu.setReal([r.vr("ground_acceleration")], [math.nan])
        state = r.fmu.getFMUstate()
        r.fmu.setReal([r.vr("ground_acceleration")], [1.0])
        r.fmu.setFMUstate(state)
        assert r.do_step_status(0.1, 0.02) == 2
        assert logged(r, "input ground_acceleration = nan is not finite")


# -- the native FMU's own calls ---------------------------------------------------------------

def test_input_derivatives_are_taken_before_initialisation(any_fmu, fmu_path, unzipped):
    """FMI 2.0 (sec. 4.2.4, table 4.3) allows fmi2SetRealInputDerivatives in the instantiated
    state, in initialisation and after a step. Failed before: the native FMU refused it in the
    instantiated state. The slope set then is the first step's, exactly as the slope input set
    in initialisation."""
    if any_fmu.kind != "native":
        pytest.skip("pythonfmu 0.7.0's wrapper refuses fmi2SetRealInputDerivatives itself")
    got = []
    for how in ("derivative", "input"):
        with FmuRunner(fmu_path, how, unzipped) as r:
            vr = (ctypes.c_uint * 1)(r.vr("ground_acceleration"))
            if how == "derivative":
                order, slope = (ctypes.c_int * 1)(1), (ctypes.c_double * 1)(25.0)
                assert r.fmu.dll.fmi2SetRealInputDerivatives(r.fmu.component, vr, 1, order,
                                                             slope) == 0, r.messages
            r.fmu.setupExperiment(startTime=0.0)
            r.fmu.enterInitializationMode()
            if how == "input":
                r.fmu.setReal([r.vr("ground_acceleration_slope")], [25.0])
            r.fmu.exitInitializationMode()
            r.fmu.setReal([vr[0]], [1.0])
            assert r.do_step_status(0.0, 0.02) == 0
            got.append(outputs(r))
            r.fmu.terminate()
    assert np.array_equal(got[0], got[1]) and np.any(got[0] != 0.0)


def test_the_guid_mismatch_reaches_a_plain_logger_formatted(any_fmu, fmu_path, unzipped):
    """fmpy's logger does not apply printf formatting; no FMI 2.0 logger must. Failed before:
    the native FMU passed "GUID %s does not match this FMU's %s" with the GUIDs as extra
    arguments, and such a logger showed the two %s. Both GUIDs are in the message now."""
    from fmpy import read_model_description
    from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                           fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)
    from fmpy.fmi1 import calloc, free
    if any_fmu.kind != "native":
        pytest.skip("pythonfmu 0.7.0 does not check the GUID")
    md = read_model_description(str(fmu_path))
    wrong = "{00000000-0000-0000-0000-000000000000}"
    seen = []
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(
        lambda env, name, status, category, message: seen.append(message.decode()))
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    slave = FMU2Slave(guid=wrong, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="guid")
    with pytest.raises(Exception):
        slave.instantiate(callbacks=callbacks)
    assert seen == [f"fmi2Instantiate: GUID {wrong} does not match this FMU's {md.guid}"]

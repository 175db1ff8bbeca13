"""GroundMotionSourceNative.fmu: the ground-motion source without Python (fmu_src/native/
sampler.c + source.c), so that the shipped system needs no interpreter. Its description is the
pythonfmu source's (one table, one writer), it ships the same record, its outputs are the
record's samples and lines (checked against the CSV) and equal the pythonfmu source's bit for
bit on any communication grid, and it refuses as FMI 2.0 prescribes (fmi2Error, fmi2Discard)
with one log line."""

import math
import shutil
import subprocess
import zipfile
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from helpers import model_description_xml
from isofmu.fmu.sampler import Record, RecordError
from isofmu.packaging.fmus import NATIVE_SOURCE, SOURCE_NATIVE_SOURCES
from reference import HANDBOOK_PGA

NAMES = ("ground_acceleration", "ground_acceleration_slope", "scale",
         "peak_ground_acceleration", "record_end_time")


def test_the_native_source_is_the_pythonfmu_source_in_c(native_source_fmu, source_fmu):
    from fmpy.validation import validate_fmu
    from isofmu.packaging.build import vdmcheck_available
    path, build_log = native_source_fmu
    assert validate_fmu(str(path)) == []
    if vdmcheck_available():
        assert "VDMCheck2 skipped" not in build_log
    with zipfile.ZipFile(path) as z, zipfile.ZipFile(source_fmu[0]) as zp:
        names = z.namelist()
        assert z.read("resources/record.json") == zp.read("resources/record.json")
        so = z.read("binaries/linux64/GroundMotionSourceNative.so")
    assert not any(n.endswith(".py") for n in names)  # no Python inside
    assert {f"sources/{n}" for n in SOURCE_NATIVE_SOURCES} <= set(names)
    if shutil.which("x86_64-w64-mingw32-gcc"):
        assert "binaries/win64/GroundMotionSourceNative.dll" in names
    md, mdp = model_description_xml(path), model_description_xml(source_fmu[0])
    for part in ("UnitDefinitions", "TypeDefinitions", "DefaultExperiment", "ModelVariables",
                 "ModelStructure"):
        assert ET.tostring(md.find(part)) == ET.tostring(mdp.find(part)), part
    cs = md.find("CoSimulation")
    assert cs.get("modelIdentifier") == NATIVE_SOURCE.model_name == "GroundMotionSourceNative"
    assert [f.get("name") for f in cs.iter("File")] == list(SOURCE_NATIVE_SOURCES)
    assert cs.get("canGetAndSetFMUstate") == cs.get("canSerializeFMUstate") == "true"
    # the binary needs libc and libm only (no libpython)
    lib = path.parent / "needed.so"
    lib.write_bytes(so)
    dynamic = subprocess.run(["readelf", "-d", str(lib)], capture_output=True, text=True).stdout
    needed = {line.split("[")[1].rstrip("]") for line in dynamic.splitlines()
              if "(NEEDED)" in line}
    assert needed <= {"libc.so.6", "libm.so.6"}, needed


def _slave(path, name, unzipped=None):
    import fmpy
    from fmpy.fmi2 import FMU2Slave
    md = fmpy.read_model_description(str(path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped or fmpy.extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    return slave, [v.valueReference for v in md.modelVariables if v.name in NAMES]


def _play(path, start, steps, scale, name):
    """Every variable after initialisation and after each step of the grid (start, steps)."""
    slave, vrs = _slave(path, name)
    slave.setupExperiment(startTime=start)
    slave.setReal([vrs[2]], [scale])
    slave.enterInitializationMode()
    rows = [slave.getReal(vrs)]
    slave.exitInitializationMode()
    rows.append(slave.getReal(vrs))
    t = start
    for h in steps:
        slave.doStep(t, h)
        t += h
        rows.append(slave.getReal(vrs))
    slave.terminate()
    slave.freeInstance()
    return np.array(rows)


def test_native_source_outputs_are_the_record_and_its_lines(native_source_fmu, elcentro):
    """At the samples the scaled CSV values exactly, at midpoints their mean, 0 after the end;
    the slope is the segment's (the same checks as the pythonfmu source's test)."""
    import fmpy
    t, a = elcentro
    r = fmpy.simulate_fmu(str(native_source_fmu[0]), stop_time=54.0, output_interval=0.01,
                          start_values={"scale": 2.0},
                          output=["ground_acceleration", "ground_acceleration_slope",
                                  "peak_ground_acceleration", "record_end_time"])
    y = r["ground_acceleration"]
    assert np.array_equal(y[0:5378:2], 2.0 * a)
    assert np.max(np.abs(y[1:5376:2] - (a[:-1] + a[1:]))) <= 1e-12
    assert np.all(y[5377:] == 0.0)
    slope = r["ground_acceleration_slope"]
    segment = (2.0 * a[1:] - 2.0 * a[:-1]) / 0.02
    assert np.array_equal(slope[0:5376:2], segment) and np.array_equal(slope[1:5376:2], segment)
    assert np.all(slope[5376:] == 0.0)
    assert np.all(r["peak_ground_acceleration"] == 2.0 * np.max(np.abs(a)))
    assert np.all(r["record_end_time"] == t[-1])


@pytest.mark.parametrize("start, scale, kind", [
    (0.0, HANDBOOK_PGA / 3.417, "fixed 0.02"), (2.14, -2.5, "fixed 0.007"),
    (-0.5, 1.0, "random"), (0.013, 0.0, "random"), (53.7, 3.0, "fixed 0.001")])
def test_native_source_equals_the_pythonfmu_source_bit_for_bit(native_source_fmu, source_fmu,
                                                               start, scale, kind):
    """Any grid: sample times hit (to SNAP) after an accumulated time, points between samples,
    before the record and after its end; value, slope and the calculated parameters."""
    rng = np.random.default_rng(21)
    if kind == "random":
        steps = rng.uniform(1e-4, 0.05, 1500)
    else:
        h = float(kind.split()[1])
        steps = [h] * int(round(min(56.0 - start, 2000 * h) / h))
    native = _play(native_source_fmu[0], start, steps, scale, "native")
    python = _play(source_fmu[0], start, steps, scale, "python")
    assert native.shape == python.shape and np.array_equal(native, python, equal_nan=True)
    assert np.any(native[:, 0] != 0.0) or scale == 0.0


def _runner(path, name, unzipped=None):
    from isofmu.engine.runner import FmuRunner
    return FmuRunner(path, instance_name=name, unzip_dir=unzipped)


def test_native_source_refuses_with_fmi2error_and_one_line(native_source_fmu, tmp_path):
    import fmpy
    from fmpy.fmi1 import FMICallException
    from isofmu.engine.runner import FmuError
    path, _ = native_source_fmu
    unzipped = fmpy.extract(str(path), str(tmp_path / "unzipped"))
    refusals = [({"scale": math.nan}, {}, "fmi2ExitInitializationMode",
                 "fmi2ExitInitializationMode: parameter scale = nan is invalid: it must be "
                 "finite"),
                ({}, {"scale": 2.0}, "fmi2SetReal",
                 "fmi2SetReal: parameter scale is fixed after initialisation"),
                ({}, {"ground_acceleration": 1.0}, "fmi2SetReal",
                 "fmi2SetReal: ground_acceleration is not an input or a parameter and cannot be "
                 "set")]
    for params, later, function, message in refusals:
        with _runner(path, "refused", unzipped) as r:
            with pytest.raises((FMICallException, FmuError)) as err:
                r.initialize(params)
                r.set(later)
            assert (err.value.function, err.value.status) == (function, 3)  # fmi2Error
            assert [m for _, _, m in r.messages] == [message]
    with _runner(path, "steps", unzipped) as r:
        assert r.do_step_status(0.0, 0.02) == 3  # before initialisation: fmi2Error
        assert "fmi2DoStep: called in the instantiated state" in r.messages[-1][2]
        r.initialize()
        assert r.do_step_status(0.02, -1.0) == 2  # fmi2Discard
        assert r.messages[-1][2] == ("fmi2DoStep at t = 0.02: communication step size -1.0 "
                                     "from 0.02 must be positive and finite")
        assert r.do_step_status(0.0, math.inf) == 2
        r.fmu.doStep(0.0, 0.02)
        assert r.get(["ground_acceleration"]) == {"ground_acceleration": -0.014}
        r.initialize({"scale": 2.0})  # after fmi2Reset
        r.fmu.doStep(0.0, 0.04)
        assert r.get(["ground_acceleration"]) == {"ground_acceleration": -0.216}
        # an FMU state round trip; corrupted bytes are refused
        state = r.fmu.serializeFMUstate(r.fmu.getFMUstate())
        r.fmu.doStep(0.04, 0.01)
        after = r.get(NAMES)
        r.fmu.setFMUstate(r.fmu.deSerializeFMUstate(state))
        r.fmu.doStep(0.04, 0.01)
        assert r.get(NAMES) == after
        bad = bytearray(state)
        bad[20] ^= 1
        with pytest.raises(FMICallException):
            r.fmu.deSerializeFMUstate(bytes(bad))
        assert r.messages[-1][2] == ("fmi2DeSerializeFMUstate: not a state of this FMU "
                                     "(corrupted)")
    import fmpy.fmi2 as fmi2
    md = fmpy.read_model_description(str(path))
    wrong = fmi2.FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}",
                           unzipDirectory=unzipped, modelIdentifier=md.coSimulation.modelIdentifier,
                           instanceName="wrong guid")
    with pytest.raises(Exception, match="Failed to instantiate"):
        wrong.instantiate()
    wrong.freeLibrary()


def test_a_wrong_guid_is_logged_with_both_guids_by_a_logger_that_does_not_format(
        native_source_fmu, tmp_path):
    """fmi2Instantiate formats its message itself (fmi2_common.c, as the native structure did):
    before, the source handed "GUID %s does not match this FMU's %s" and the GUIDs as printf
    arguments to the host's logger, and a logger that does not format them (a plain ctypes
    callback here) logged the two %s instead of the GUIDs."""
    import ctypes

    import fmpy
    import fmpy.fmi2 as fmi2
    path, _ = native_source_fmu
    md = fmpy.read_model_description(str(path))
    wrong_guid = "{00000000-0000-0000-0000-000000000000}"
    messages = []

    def logger(env, name, status, category, message):
        messages.append((status, category.decode(), message.decode()))
    callbacks = fmi2.fmi2CallbackFunctions()
    callbacks.logger = fmi2.fmi2CallbackLoggerTYPE(logger)
    libc = ctypes.CDLL(None)
    libc.calloc.restype, libc.calloc.argtypes = ctypes.c_void_p, [ctypes.c_size_t] * 2
    libc.free.argtypes = [ctypes.c_void_p]
    callbacks.allocateMemory = fmi2.fmi2CallbackAllocateMemoryTYPE(libc.calloc)
    callbacks.freeMemory = fmi2.fmi2CallbackFreeMemoryTYPE(libc.free)
    wrong = fmi2.FMU2Slave(guid=wrong_guid, unzipDirectory=fmpy.extract(str(path), str(tmp_path)),
                           modelIdentifier=md.coSimulation.modelIdentifier,
                           instanceName="wrong guid")
    with pytest.raises(Exception, match="Failed to instantiate"):
        wrong.instantiate(callbacks=callbacks)
    wrong.freeLibrary()
    assert messages == [(3, "logStatusError", f"fmi2Instantiate: GUID {wrong_guid} does not "
                                              f"match this FMU's {md.guid}")]


@pytest.mark.parametrize("content", [
    '{"source": "bad.csv", "dt": -0.02, "accel": [0.0, 1.0]}',
    '{"source": "bad.csv", "dt": 0.02, "accel": [0.5]}',
    '{"source": "bad.csv", "dt": 0.02, "accel": [0.0, NaN, 1.0]}',
    '{"dt": 0.02, "accel": [0.0, 1.0}', "not json", None])
def test_a_record_that_cannot_be_used_fails_initialisation(native_source_fmu, tmp_path,
                                                           content):
    """sampler.Record's checks and words (the pythonfmu source's messages for the same file);
    a file that is not JSON or is missing: 'cannot be read'. The calculated parameters are nan
    before, and initialisation fails with fmi2Error."""
    import fmpy
    path, _ = native_source_fmu
    unzipped = fmpy.extract(str(path), str(tmp_path / "unzipped"))
    record = tmp_path / "unzipped" / "resources" / "record.json"
    if content is None:
        record.unlink()
    else:
        record.write_text(content)
    try:
        Record.from_json(record)
        raise AssertionError("the record should be refused")
    except RecordError as err:
        expected = str(err)
    with _runner(path, "bad record", unzipped) as r:
        assert all(math.isnan(x) for x in r.get(["peak_ground_acceleration",
                                                 "record_end_time"]).values())
        with pytest.raises(Exception) as err:
            r.initialize()
        assert err.value.status == 3
        message = r.messages[-1][2]
    prefix = "fmi2ExitInitializationMode: the ground-motion record cannot be used: "
    assert message.startswith(prefix), message
    if content is None or "bad.csv" not in content:
        assert message.startswith(f"{prefix}{record}: cannot be read ("), message
    else:
        assert message == prefix + expected

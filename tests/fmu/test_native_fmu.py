"""The native build of the same FMU (IsolatedStructureEquipmentNative: C99 sources compiled by
the build, no Python inside): the pythonfmu FMU's numbers to 1e-12 of every peak, the FMI 2.0
statuses pythonfmu cannot give (fmi2Error for refusals), input derivatives, FMU state. The first
part of the native-FMU issue: the whole FMU suite against both FMUs comes with it."""

import ctypes
import math
import shutil

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from helpers import model_description_xml
from isofmu.fmu.structure_interface import OUTPUT_NAMES
from isofmu.packaging.fmus import NATIVE, STRUCTURE
from isofmu.inputs.motion import step_inputs
from isofmu.fmu.sampler import Record
from isofmu.engine.runner import FmuError, FmuRunner
from reference import foh_response, mck

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


@pytest.fixture(scope="module")
def native_fmu(native_fmu_path):
    return native_fmu_path


def test_the_native_fmu_validates_and_has_the_same_interface(native_fmu, fmu_path):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(native_fmu)) == []
    native, py = model_description_xml(native_fmu), model_description_xml(fmu_path)
    strip = ("guid", "generationTool", "generationDateAndTime", "modelName", "description")
    assert ({k: v for k, v in native.attrib.items() if k not in strip} ==
            {k: v for k, v in py.attrib.items() if k not in strip})
    for tag in ("ModelVariables", "ModelStructure", "UnitDefinitions", "TypeDefinitions"):
        assert [ET_text(e) for e in native.find(tag)] == [ET_text(e) for e in py.find(tag)]
    cs = native.find("CoSimulation")
    assert cs.get("modelIdentifier") == NATIVE.model_name != STRUCTURE.model_name
    assert cs.get("canInterpolateInputs") == "true"
    assert [f.get("name") for f in cs.find("SourceFiles")] == [
        "linalg.c", "messages.c", "kernel.c", "laws.c", "bearings.c", "model.c",
        "fmi2_common.c", "fmi2Functions.c"]


def ET_text(element):
    from xml.etree import ElementTree as ET
    return ET.tostring(element)


@pytest.mark.parametrize("hold", ["linear", "zero"])
@pytest.mark.parametrize("integrator", [1, 2])
@pytest.mark.parametrize("fixed_base", [False, True])
def test_native_equals_pythonfmu_on_el_centro(native_fmu, fmu_path, elcentro_scaled, hold,
                                              integrator, fixed_base):
    t, a = elcentro_scaled
    inputs = step_inputs(Record(0.02, list(a)), t[:-1], hold)
    params = {"integrator": integrator, "fixed_base": fixed_base, "substeps": 2}
    runs = []
    for fmu in (native_fmu, fmu_path):
        with FmuRunner(fmu) as r:
            runs.append(r.run(inputs, 0.02, list(OUTPUT_NAMES), params=params))
    native, py = runs
    peak = np.max(np.abs(py), axis=0)
    err = np.max(np.abs(native - py), axis=0)
    assert np.all(err <= 1e-12 * np.where(peak > 0, peak, 1.0)), err / np.maximum(peak, 1e-300)


def test_input_derivatives_feed_the_first_order_hold(native_fmu, elcentro_scaled):
    """fmi2SetRealInputDerivatives (order 1 on ground_acceleration) is the slope input: the
    exact response to the linearly interpolated record (scipy expm), 1e-9 of the peak."""
    t, a = elcentro_scaled
    keep = t <= 20.0 + 1e-9
    t, a = t[keep], a[keep]
    with FmuRunner(native_fmu) as r:
        r.initialize()
        vr = (ctypes.c_uint * 1)(r.vr("ground_acceleration"))
        order = (ctypes.c_int * 1)(1)
        out = [r.get(["structure.acceleration"])["structure.acceleration"]]
        for n in range(len(a) - 1):
            r.fmu.setReal([vr[0]], [a[n]])
            slope = (ctypes.c_double * 1)((a[n + 1] - a[n]) / 0.02)
            assert r.fmu.dll.fmi2SetRealInputDerivatives(r.fmu.component, vr, 1, order,
                                                         slope) == 0
            assert r.do_step_status(n * 0.02, 0.02) == 0
            out.append(r.get(["structure.acceleration"])["structure.acceleration"])
        last = ctypes.c_double()
        assert r.fmu.dll.fmi2GetRealStatus(r.fmu.component, 2, ctypes.byref(last)) == 0
        assert last.value == pytest.approx(t[-1])  # fmi2LastSuccessfulTime
    M, K, C = mck()
    _, _, acc = foh_response(M, K, C, a, 0.02)
    assert np.max(np.abs(np.array(out) - acc[:, 1])) <= 1e-9 * np.max(np.abs(acc[:, 1]))


def test_refusals_return_fmi2error_and_the_instance_goes_on(native_fmu):
    with FmuRunner(native_fmu) as r:
        with pytest.raises(FmuError) as err:
            r.initialize({"structure.mass": -1.0})
        assert (err.value.function, err.value.status) == ("fmi2ExitInitializationMode", 3)
        assert any("parameter structure.mass = -1.0 is invalid: it must be positive" in m
                   for _, _, m in r.messages), r.messages
        r.initialize()
        with pytest.raises(FMICallException) as err:
            r.fmu.setReal([r.vr("bearing.stiffness")], [1.0])
        assert err.value.status == 3  # fmi2Error, not fmi2Fatal
        with pytest.raises(FMICallException) as err:
            r.fmu.setReal([r.vr("structure.acceleration")], [1.0])
        assert err.value.status == 3
        r.set({"ground_acceleration": math.nan})
        assert r.do_step_status(0.0, 0.02) == 2  # fmi2Discard
        r.set({"ground_acceleration": 1.0})
        assert r.do_step_status(0.0, 0.02) == 0  # the instance goes on


def test_a_wrong_guid_is_refused_at_instantiation(native_fmu, tmp_path):
    import fmpy
    from fmpy.fmi2 import FMU2Slave
    unzipped = fmpy.extract(str(native_fmu), str(tmp_path / "x"))
    slave = FMU2Slave(guid="{00000000-0000-0000-0000-000000000000}", unzipDirectory=unzipped,
                      modelIdentifier=NATIVE.model_name, instanceName="wrong")
    with pytest.raises(Exception):
        slave.instantiate()


def test_state_round_trips_and_corrupted_states_are_refused(native_fmu, elcentro_scaled):
    _, a = elcentro_scaled
    with FmuRunner(native_fmu) as r:
        r.initialize()
        for n in range(100):
            r.set({"ground_acceleration": a[n]})
            r.do_step_status(n * 0.02, 0.02)
        data = r.fmu.serializeFMUstate(r.fmu.getFMUstate())
        tail = []
        for n in range(100, 150):
            r.set({"ground_acceleration": a[n]})
            r.do_step_status(n * 0.02, 0.02)
            tail.append(r.get(["structure.acceleration"])["structure.acceleration"])
        r.fmu.setFMUstate(r.fmu.deSerializeFMUstate(data))
        again = []
        for n in range(100, 150):
            r.set({"ground_acceleration": a[n]})
            r.do_step_status(n * 0.02, 0.02)
            again.append(r.get(["structure.acceleration"])["structure.acceleration"])
        assert again == tail  # bit for bit
        for broken in (data[:-8], data[:7] + bytes([data[7] ^ 1]) + data[8:], b""):
            with pytest.raises(FMICallException) as err:
                r.fmu.deSerializeFMUstate(broken)
            assert err.value.status == 3


def test_isofmu_run_and_sweep_take_the_native_fmu(native_fmu, fmu_path, tmp_path):
    """Any FMU with the structure's interface runs (--fmu): the native one gives the pythonfmu
    FMU's peaks to 1e-12, in a run and in a sweep."""
    import json
    from helpers import ELCENTRO_SCENARIO, coarse_sweep
    from isofmu import cli
    peaks = []
    for k, fmu in enumerate((native_fmu, fmu_path)):
        assert cli.main(["run", str(ELCENTRO_SCENARIO), "--quiet", "--out", str(tmp_path / f"r{k}"),
                         "--fmu", str(fmu)]) == 0
        s = json.loads((tmp_path / f"r{k}" / "summary.json").read_text())
        peaks.append({(c, o): p["peak"] for c, v in s["cases"].items()
                      for o, p in v["peaks"].items()})
    assert peaks[0].keys() == peaks[1].keys()
    for key, value in peaks[1].items():
        assert peaks[0][key] == pytest.approx(value, rel=1e-12, abs=1e-300), key
    rows = []
    for k, fmu in enumerate((native_fmu, fmu_path)):
        out = tmp_path / f"s{k}"
        assert cli.main(["sweep", str(coarse_sweep(tmp_path)), "--workers", "1", "--quiet",
                         "--out", str(out), "--fmu", str(fmu)]) == 0
        rows.append(np.genfromtxt(out / "sweep.csv", delimiter=",", skip_header=1)[:, 3:])
    assert np.allclose(rows[0], rows[1], rtol=1e-12, atol=0)


def test_fmpy_set_input_derivatives_is_broken_in_0_3_32(native_fmu, elcentro_scaled):
    """simulate_fmu(..., set_input_derivatives=True) cannot give the native FMU the converged
    (first-order hold) response in fmpy 0.3.32, for two reasons this test pins, so that a fixed
    fmpy shows up here (then: assert the converged response, as the test above does through
    fmi2SetRealInputDerivatives directly):

    1. fmpy/simulation.py's Input allocates ``derivatives=(value_type * 9)()`` per variable type
       and assigns ``derivatives[:] = d``, which fails unless there are exactly 9 continuous
       Real inputs: the FMU's two (ground_acceleration and its slope) raise ValueError.
    2. At a sample time Input.interpolate returns the derivative of the segment to the LEFT of
       it (np.searchsorted finds the sample itself), while the step starting there needs the
       slope of the segment to the right.
    """
    import fmpy
    from fmpy.simulation import Input
    assert fmpy.__version__ == "0.3.32" or pytest.skip(f"fmpy {fmpy.__version__}: re-check")
    t, a = elcentro_scaled
    t, a = t[:200], a[:200]
    sig = np.array(list(zip(t, a, np.zeros_like(a))),
                   dtype=[("time", float), ("ground_acceleration", float),
                          ("ground_acceleration_slope", float)])
    with pytest.raises(ValueError, match="same size"):  # 2 derivatives into a 9-array
        fmpy.simulate_fmu(str(native_fmu), stop_time=t[-1], output_interval=0.02, input=sig,
                          set_input_derivatives=True, output=["structure.acceleration"])
    table = np.array([a])
    k = 50
    _, d = Input.interpolate(time=t[k], t=t, table=table)
    left, right = (a[k] - a[k - 1]) / 0.02, (a[k + 1] - a[k]) / 0.02
    assert left != right and d[0] == pytest.approx(left, rel=1e-9)

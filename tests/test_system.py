"""Drop-in proof, system level: IsolatedStructureEquipment as one block of an SSP 1.0 system,
driven by a second FMU (GroundMotionSource) instead of by a master that feeds the record.

The system (isofmu.system: ground.ground_acceleration -> building.ground_acceleration, the
source's scale set to the Handbook's PGA by the SSP's parameter set) runs in two SSP hosts:
libcosim's SSP loader and fmpy's simulate_ssp. Both must reproduce ``isofmu run``'s "isolated"
case of scenarios/elcentro_isolated_vs_fixed.toml to 1e-9 of each output's peak.
"""

import json
import math
import subprocess
import sys
import zipfile
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from conftest import ELCENTRO, ROOT

from isofmu import system

SCENARIO = ROOT / "scenarios" / "elcentro_isolated_vs_fixed.toml"
RTOL = 1e-9
OUTPUTS = ["structure.acceleration", "equipment.acceleration", "base.displacement",
           "base.acceleration", "structure.base_shear"]  # the scenario's, in its CSV order


@pytest.fixture(scope="module")
def source_fmu(tmp_path_factory):
    """Built in a separate process, as the structure's FMU (pythonfmu imports the slave module
    into the building interpreter): fmpy validate, and VDMCheck2 where java is installed."""
    dest = tmp_path_factory.mktemp("source") / "GroundMotionSource.fmu"
    run = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--only", "source",
                          "--vdmcheck", "--dest", str(dest)],
                         cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    return dest, run.stderr


@pytest.fixture(scope="module")
def ssp(source_fmu, fmu_path, tmp_path_factory):
    return system.write_ssp(tmp_path_factory.mktemp("ssp"), source_fmu[0], fmu_path)


@pytest.fixture(scope="module")
def scenario_run(fmu_path, tmp_path_factory):
    """``isofmu run`` of the El Centro scenario: the isolated case's CSV rows and summary."""
    from isofmu import cli
    out = tmp_path_factory.mktemp("scenario")
    assert cli.main(["run", str(SCENARIO), "--quiet", "--out", str(out),
                     "--fmu", str(fmu_path)]) == 0
    with open(out / "isolated.csv") as f:
        header = f.readline().strip().split(",")
    assert header == ["time [s]"] + [f"{o} [{u}]" for o, u in zip(
        OUTPUTS, ["m/s2", "m/s2", "m", "m/s2", "N"])]
    rows = np.loadtxt(out / "isolated.csv", delimiter=",", skiprows=1)
    summary = json.loads((out / "summary.json").read_text())
    return rows, summary


@pytest.fixture(scope="module")
def ground_input():
    """The ground acceleration ``isofmu run`` holds over each step, at t_0 .. t_{N-1}."""
    from isofmu.scenario import input_at, load
    sc = load(SCENARIO)
    n = int(round(sc.stop_time / sc.step))
    return input_at(sc.motion, np.arange(n) * sc.step, sc.motion_info["pad_zeros"])


def agreement(got, rows, outputs=OUTPUTS):
    """{output: max |got - scenario| / peak} over the rows given."""
    result = {}
    for j, name in enumerate(outputs, start=1):
        expected = rows[:, j]
        peak = float(np.max(np.abs(expected)))
        result[name] = float(np.max(np.abs(got[f"{system.STRUCTURE}.{name}"] - expected))) / peak
    return result


# -- the source FMU ----------------------------------------------------------------------------

def test_source_fmu_validates_and_its_description_is_complete(source_fmu):
    from fmpy.validation import validate_fmu
    from isofmu.build import vdmcheck_available
    path, build_log = source_fmu
    assert validate_fmu(str(path)) == []
    if vdmcheck_available():  # the build ran VDMCheck2 ("No errors found." or it fails)
        assert "VDMCheck2 skipped" not in build_log
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
        md = ET.fromstring(z.read("modelDescription.xml"))
        shipped = json.loads(z.read("resources/record.json"))
        entry = z.read("resources/slavemodule.txt").decode().strip()
        assert b"El Centro" in z.read("documentation/index.html")
    data = np.loadtxt(ELCENTRO, delimiter=",", skiprows=1)  # the record, sample for sample
    assert shipped["dt"] == 0.02 and shipped["accel"] == data[:, 1].tolist()
    package = entry.removesuffix("_entry")
    assert f"resources/{entry}.py" in names
    assert f"resources/{package}/ground_motion_fmu.py" in names
    assert not any("kernel" in n or "structure" in n for n in names)  # only the source's code
    svs = {sv.get("name"): sv for sv in md.find("ModelVariables")}
    got = {n: (sv.get("causality"), sv.get("variability"), sv.find("Real").get("unit"))
           for n, sv in svs.items()}
    assert got == {"ground_acceleration": ("output", "continuous", "m/s2"),
                   "scale": ("parameter", "fixed", "1"),
                   "peak_ground_acceleration": ("calculatedParameter", "fixed", "m/s2"),
                   "record_end_time": ("calculatedParameter", "fixed", "s")}
    assert float(svs["scale"].find("Real").get("start")) == 1.0
    ms = md.find("ModelStructure")
    assert [(u.get("index"), u.get("dependencies")) for u in ms.find("Outputs")] == [("1", "")]
    assert [(u.get("index"), u.get("dependencies")) for u in ms.find("InitialUnknowns")] == [
        ("1", "2"), ("3", "2"), ("4", "")]
    de = md.find("DefaultExperiment").attrib
    assert (float(de["startTime"]), float(de["stopTime"]), float(de["stepSize"])) == \
        (0.0, 53.76, 0.02)


def test_source_code_runs_on_the_standard_library_alone(source_fmu, tmp_path):
    """python -S (no site-packages): the entry module, the class and the record in resources."""
    with zipfile.ZipFile(source_fmu[0]) as z:
        z.extractall(tmp_path)
    code = (
        "import importlib, sys; sys.path.insert(0, sys.argv[1]);"
        "s = importlib.import_module(open(sys.argv[1] + '/slavemodule.txt').read().strip());"
        "m = s.GroundMotionSource(instance_name='x', resources=sys.argv[1]);"
        "m.setup_experiment(0.0); m.enter_initialization_mode(); m.exit_initialization_mode();"
        "assert m.do_step(0.0, 0.02);"
        "assert m.get_real([0, 2, 3]) == [-0.014, 3.417, 53.76], m.get_real([0, 2, 3]);"
        "bad = sorted(k for k in sys.modules if k.split('.')[0] in ('numpy', 'scipy', 'isofmu'));"
        "assert not bad, bad;"
        "assert not any('site-packages' in (getattr(v, '__file__', '') or '') "
        "for v in list(sys.modules.values())); print('ok')")
    run = subprocess.run([sys.executable, "-S", "-c", code, str(tmp_path / "resources")],
                         capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.strip() == "ok", run.stderr


def _slave(path, name="src"):
    import fmpy
    from fmpy.fmi2 import FMU2Slave
    md = fmpy.read_model_description(str(path))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(path)),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    return slave, {v.name: v.valueReference for v in md.modelVariables}


def test_source_output_is_the_record_at_the_communication_point(source_fmu):
    import fmpy
    path, _ = source_fmu
    t, a = np.loadtxt(ELCENTRO, delimiter=",", skiprows=1).T
    r = fmpy.simulate_fmu(str(path), stop_time=54.0, output_interval=0.01,
                          start_values={"scale": 2.0}, output=["ground_acceleration"])
    y = r["ground_acceleration"]
    assert np.array_equal(y[0:5378:2], 2.0 * a)  # at the samples: exactly
    assert np.max(np.abs(y[1:5376:2] - (a[:-1] + a[1:]))) <= 1e-12  # midpoints, scale 2
    assert np.all(y[5377:] == 0.0)  # after the record's end
    # the value at the start time in initialisation mode and after it; then t + h after a step
    slave, vr = _slave(path)
    slave.setupExperiment(startTime=2.14)
    slave.setReal([vr["scale"]], [3.4155 / 3.417])
    slave.enterInitializationMode()
    assert slave.getReal([vr["ground_acceleration"], vr["peak_ground_acceleration"]]) == \
        [3.417 * (3.4155 / 3.417), 3.4155]
    slave.exitInitializationMode()
    assert slave.getReal([vr["ground_acceleration"], vr["record_end_time"]]) == \
        [3.417 * (3.4155 / 3.417), 53.76]
    slave.doStep(2.14, 0.03)  # to 2.17: halfway between 2.16 and 2.18
    expected = (a[108] + a[109]) / 2 * (3.4155 / 3.417)
    assert slave.getReal([vr["ground_acceleration"]])[0] == pytest.approx(expected, rel=1e-12)
    state = slave.serializeFMUstate(slave.getFMUstate())
    slave.doStep(2.17, 0.01)
    after = slave.getReal([vr["ground_acceleration"]])
    slave.setFMUstate(slave.deSerializeFMUstate(state))
    slave.doStep(2.17, 0.01)
    assert slave.getReal([vr["ground_acceleration"]]) == after
    slave.terminate()
    slave.freeInstance()


def test_source_refusals_leave_the_process_usable(source_fmu, tmp_path):
    import fmpy
    from fmpy.fmi1 import FMICallException
    from isofmu.runner import FmuError, FmuRunner
    path, _ = source_fmu
    unzipped = fmpy.extract(str(path), str(tmp_path / "unzipped"))
    refusals = [({"scale": math.nan}, {}, "fmi2ExitInitializationMode",
                 "parameter scale = nan is invalid: it must be finite"),
                ({}, {"scale": 2.0}, "fmi2SetReal",
                 "parameter scale is fixed after initialisation"),
                ({}, {"ground_acceleration": 1.0}, "fmi2SetReal",
                 "ground_acceleration is not an input or a parameter and cannot be set")]
    for i in range(90):  # the wrapper's double release would crash within a few cycles
        params, later, function, message = refusals[i % 3]
        r = FmuRunner(path, instance_name=f"refused{i}", unzip_dir=unzipped)
        with pytest.raises((FMICallException, FmuError)) as err:
            r.initialize(params)
            r.set(later)
        assert (err.value.function, err.value.status) == (function, 4)  # fmi2Fatal (pythonfmu)
        assert any(message in m for _, _, m in r.messages), r.messages
        r.fmu.freeInstance()
    with FmuRunner(path, instance_name="fresh", unzip_dir=unzipped) as r:
        r.initialize()
        r.fmu.doStep(0.0, 0.02)
        assert r.get(["ground_acceleration"]) == {"ground_acceleration": -0.014}
        assert r.do_step_status(0.02, -1.0) == 2  # fmi2Discard
        assert any("must be positive and finite" in m for _, _, m in r.messages)
        r.initialize({"scale": 2.0})  # after fmi2Reset
        r.fmu.doStep(0.0, 0.04)
        assert r.get(["ground_acceleration"]) == {"ground_acceleration": -0.216}


# -- the system structure ----------------------------------------------------------------------

def test_ssp_layout_and_the_copy_in_scenarios_is_current(ssp):
    from fmpy.ssp.ssd import read_ssd
    with zipfile.ZipFile(ssp) as z:
        assert sorted(z.namelist()) == ["SystemStructure.ssd",
                                        "resources/GroundMotionSource.fmu",
                                        "resources/IsolatedStructureEquipment.fmu"]
        ssd = z.read("SystemStructure.ssd")
    assert ssd == system.SCENARIO_COPY.read_bytes(), \
        "scenarios/system/SystemStructure.ssd is stale: python -m isofmu.system --update-copy"
    read_ssd(str(ssp), validate=True)  # fmpy validates against the SSP 1.0 schema
    assert system.default_experiment(ssp) == (0.0, 53.76, 0.02)
    params = {p.name: p.value for p in system.fmpy_parameter_set(ssp).parameters}
    assert params["ground.scale"] == 3.4155 / 3.417
    assert params["building.fixed_base"] is False and params["building.integrator"] == 1


def test_fmpy_simulate_ssp_alone_ignores_the_ssd_parameters(ssp):
    """Why fmpy needs isofmu.system's adapter: simulate_ssp applies only the parameter set it is
    given (not the SSD's bindings), and sets a Boolean to ``value != 0.0`` (True for "false")."""
    from fmpy.ssp.ssd import Parameter, ParameterSet
    from fmpy.ssp.simulation import simulate_ssp
    plain = simulate_ssp(str(ssp), stop_time=2.5, step_size=0.02)
    assert np.max(np.abs(plain["ground.ground_acceleration"])) == 3.417  # scale 1, not 3.4155
    raw = ParameterSet(parameters=[Parameter(name="building.fixed_base", type="Boolean",
                                             value="false")])  # as fmpy's read_ssd gives it
    fixed = simulate_ssp(str(ssp), stop_time=2.5, step_size=0.02, parameter_set=raw)
    assert np.all(fixed["building.base.displacement"] == 0.0)  # "false" became fixed base
    assert np.max(np.abs(plain["building.base.displacement"])) > 1e-3


# -- the two hosts against isofmu run ----------------------------------------------------------

def test_fmpy_ssp_matches_the_scenario_runner(ssp, scenario_run, ground_input):
    rows, summary = scenario_run
    got = system.run_fmpy(ssp)  # rows at t_1 .. t_N (fmpy records none at t_0)
    n = len(rows) - 1
    assert np.allclose(got["time"], rows[1:, 0], rtol=0, atol=1e-12)
    errors = agreement(got, rows[1:])
    assert max(errors.values()) <= RTOL, errors
    # the source's output after step n is the record at t_{n+1}: what isofmu run holds next
    g = got[f"{system.SOURCE}.ground_acceleration"]
    assert np.max(np.abs(g[:n - 1] - ground_input[1:])) <= 1e-12 * 3.4155
    assert np.max(np.abs(g)) == pytest.approx(3.4155, rel=1e-15)
    for name in OUTPUTS:
        y = got[f"{system.STRUCTURE}.{name}"]
        peak = summary["cases"]["isolated"]["peaks"][name]
        assert abs(np.max(np.abs(y)) - peak["peak"]) <= RTOL * peak["peak"]


def test_libcosim_ssp_matches_the_scenario_runner(ssp, scenario_run, ground_input, capfd):
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    log_output_level(CosimLogLevel.WARNING)
    rows, summary = scenario_run
    got, finals = system.run_libcosim(ssp, values=[
        "ground.scale", "ground.peak_ground_acceleration", "building.bearing.stiffness"])
    log = capfd.readouterr()
    # libcosim applies the parameter sets itself and only warns about ones it cannot apply
    assert "SSP parameter set" not in log.out + log.err, log
    assert finals == {"ground.scale": 3.4155 / 3.417, "ground.peak_ground_acceleration": 3.4155,
                      "building.bearing.stiffness": 2.546e6}
    assert np.allclose(got["time"], rows[:, 0], rtol=0, atol=1e-12)  # t_0 .. t_N
    errors = agreement(got, rows)
    assert max(errors.values()) <= RTOL, errors
    g = got[f"{system.SOURCE}.ground_acceleration"]
    assert np.max(np.abs(g[:-1] - ground_input)) <= 1e-12 * 3.4155
    for name in OUTPUTS:
        y = got[f"{system.STRUCTURE}.{name}"]
        peak = summary["cases"]["isolated"]["peaks"][name]
        i = int(np.argmax(np.abs(y)))
        assert abs(abs(y[i]) - peak["peak"]) <= RTOL * peak["peak"]
        assert got["time"][i] == pytest.approx(peak["time_s"], abs=1e-9)

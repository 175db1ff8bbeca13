"""Drop-in proof, system level: IsolatedStructureEquipment as one block of an SSP 1.0 system,
driven by a second FMU (GroundMotionSource) instead of by a master that feeds the record.

The system (isofmu.interop.system: the source's ground_acceleration and its slope -> the building's
inputs of the same names, a first-order hold; the source's scale set to the Handbook's PGA by the
SSP's parameter set) is written by default of the two native FMUs (no Python anywhere), with the
pythonfmu FMUs as an option. The native system carries OMSimulator's annotation and runs in
libcosim's SSP loader, the Ecos engine and a Jacobi master on fmpy's FMU2Slave: each reproduces
``isofmu run``'s "isolated" case of scenarios/elcentro_isolated_vs_fixed.toml to 1e-9 of each
output's peak (measured: bit for bit, and the three hosts bit for bit alike). The pythonfmu system
runs in libcosim (likewise) and fmpy's simulate_ssp, which starts every input at 0 instead of the
connected output's value, so its first step sees no slope; it reproduces the FMU driven with
isofmu run's inputs but that first row, to 1e-9.
"""

import json
import zipfile
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from helpers import ELCENTRO_SCENARIO as SCENARIO
from isofmu.interop import system
from isofmu.fmu.structure_interface import UNITS
from reference import HANDBOOK_PGA, TABLE_22_2

RTOL = 1e-9
OUTPUTS = ["structure.acceleration", "equipment.acceleration", "base.displacement",
           "base.acceleration", "structure.base_shear"]  # the scenario's, in its CSV order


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
    assert header == ["time [s]"] + [f"{o} [{UNITS[o]}]" for o in OUTPUTS]
    rows = np.loadtxt(out / "isolated.csv", delimiter=",", skiprows=1)
    summary = json.loads((out / "summary.json").read_text())
    return rows, summary


@pytest.fixture(scope="module")
def fmpy_inputs_run(fmu_path):
    """The building driven by isofmu run's inputs (value and slope at t_0 .. t_{N-1}) except
    at t_0, where fmpy's SSP master gives 0 and 0: the isolated case's outputs (OUTPUTS)."""
    from isofmu.inputs.motion import step_inputs
    from isofmu.engine.runner import FmuRunner
    from isofmu.inputs.scenario import load
    sc = load(SCENARIO)
    n = int(round(sc.stop_time / sc.step))
    inputs = step_inputs(sc.motion, np.arange(n) * sc.step, "linear")
    inputs[0] = 0.0
    with FmuRunner(fmu_path) as r:
        return r.run(inputs, sc.step, OUTPUTS, params=sc.cases[0].params)


@pytest.fixture(scope="module")
def ground_input():
    """The ground acceleration ``isofmu run`` holds over each step, at t_0 .. t_{N-1}."""
    from isofmu.inputs.motion import input_at
    from isofmu.inputs.scenario import load
    sc = load(SCENARIO)
    n = int(round(sc.stop_time / sc.step))
    return input_at(sc.motion, np.arange(n) * sc.step)


def agreement(got, rows, outputs=OUTPUTS):
    """{output: max |got - scenario| / peak} over the rows given."""
    result = {}
    for j, name in enumerate(outputs, start=1):
        expected = rows[:, j]
        peak = float(np.max(np.abs(expected)))
        result[name] = float(np.max(np.abs(got[f"{system.STRUCTURE}.{name}"] - expected))) / peak
    return result


# -- the system structure ----------------------------------------------------------------------

def test_ssp_layout_and_the_copy_in_scenarios_is_current(ssp):
    """The pythonfmu option's SSD is the native one's (kept in scenarios/system/) but for the
    two FMU file names."""
    from fmpy.ssp.ssd import read_ssd
    with zipfile.ZipFile(ssp) as z:
        assert sorted(z.namelist()) == ["SystemStructure.ssd",
                                        "resources/GroundMotionSource.fmu",
                                        "resources/IsolatedStructureEquipment.fmu"]
        ssd = z.read("SystemStructure.ssd")
    copy = system.SCENARIO_COPY.read_bytes()
    for native, python in ((b"GroundMotionSourceNative.fmu", b"GroundMotionSource.fmu"),
                           (b"IsolatedStructureEquipmentNative.fmu",
                            b"IsolatedStructureEquipment.fmu")):
        assert copy.count(b'source="resources/' + native + b'"') == 1
        copy = copy.replace(b"resources/" + native, b"resources/" + python)
    assert ssd == copy, \
        "scenarios/system/SystemStructure.ssd is stale: isofmu system --update-copy"
    read_ssd(str(ssp), validate=True)  # fmpy validates against the SSP 1.0 schema
    assert system.default_experiment(ssp) == (0.0, 53.76, 0.02)
    params = {p.name: p.value for p in system.fmpy_parameter_set(ssp).parameters}
    assert params["ground.scale"] == HANDBOOK_PGA / 3.417
    assert params["building.fixed_base"] is False and params["building.integrator"] == 1
    # one name for both components' sets: a host applying a set by name (Ecos'
    # --parameterSet) sets the source's scale and the building's parameters together
    sets = {comp.name: [ps.name for b in comp.parameterBindings for ps in b.parameterValues]
            for comp in read_ssd(str(ssp)).system.elements}
    assert sets == {"ground": ["handbook_el_centro"], "building": ["handbook_el_centro"]}


def test_fmpy_simulate_ssp_alone_ignores_the_ssd_parameters(ssp):
    """Why fmpy needs isofmu.interop.system's adapter: simulate_ssp applies only the parameter set
    it is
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

def test_fmpy_ssp_matches_the_scenario_runner(ssp, scenario_run, ground_input,
                                              fmpy_inputs_run):
    rows, summary = scenario_run
    got = system.run_fmpy(ssp)  # rows at t_1 .. t_N (fmpy records none at t_0)
    n = len(rows) - 1
    assert np.allclose(got["time"], rows[1:, 0], rtol=0, atol=1e-12)
    expected = np.column_stack([rows[1:, 0], fmpy_inputs_run[1:]])
    errors = agreement(got, expected)
    assert max(errors.values()) <= RTOL, errors
    # ... and isofmu run's own result but for the response to the record's first segment
    assert max(agreement(got, rows[1:]).values()) <= 1e-3
    # the source's output after step n is the record at t_{n+1}: what isofmu run feeds next
    g = got[f"{system.SOURCE}.ground_acceleration"]
    assert np.max(np.abs(g[:n - 1] - ground_input[1:])) <= 1e-12 * HANDBOOK_PGA
    assert np.max(np.abs(g)) == pytest.approx(HANDBOOK_PGA, rel=1e-15)
    for name in OUTPUTS:
        y = got[f"{system.STRUCTURE}.{name}"]
        peak = summary["cases"]["isolated"]["peaks"][name]
        assert abs(np.max(np.abs(y)) - peak["peak"]) <= 1e-3 * peak["peak"]


def assert_as_isofmu_run(got, rows, summary, ground_input):
    """A host's system run is isofmu run's isolated case: its times, every output to RTOL of
    its peak, the source's input to 1e-12 of the PGA, each peak at its time."""
    assert np.allclose(got["time"], rows[:, 0], rtol=0, atol=1e-12)  # t_0 .. t_N
    errors = agreement(got, rows)
    assert max(errors.values()) <= RTOL, errors
    g = got[f"{system.SOURCE}.ground_acceleration"]
    assert np.max(np.abs(g[:-1] - ground_input)) <= 1e-12 * HANDBOOK_PGA
    for name in OUTPUTS:
        y = got[f"{system.STRUCTURE}.{name}"]
        peak = summary["cases"]["isolated"]["peaks"][name]
        i = int(np.argmax(np.abs(y)))
        assert abs(abs(y[i]) - peak["peak"]) <= RTOL * peak["peak"]
        assert got["time"][i] == pytest.approx(peak["time_s"], abs=1e-9)


def test_libcosim_ssp_matches_the_scenario_runner(ssp, scenario_run, ground_input, capfd):
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    log_output_level(CosimLogLevel.WARNING)
    rows, summary = scenario_run
    got, finals = system.run_libcosim(ssp, values=[
        "ground.scale", "ground.peak_ground_acceleration", "building.bearing.stiffness"])
    log = capfd.readouterr()
    # libcosim applies the parameter sets itself and only warns about ones it cannot apply
    assert "SSP parameter set" not in log.out + log.err, log
    assert finals == {"ground.scale": HANDBOOK_PGA / 3.417,
                      "ground.peak_ground_acceleration": HANDBOOK_PGA,
                      "building.bearing.stiffness": TABLE_22_2["bearing.stiffness"]}
    assert_as_isofmu_run(got, rows, summary, ground_input)


# -- the native structure FMU in the system ------------------------------------------------------

@pytest.fixture(scope="module")
def native_ssp(source_fmu, native_fmu_path, tmp_path_factory):
    return system.write_ssp(tmp_path_factory.mktemp("native_ssp"), source_fmu[0],
                            native_fmu_path)


def test_the_native_fmu_in_the_system_matches_the_scenario_runner(native_ssp, scenario_run,
                                                                  fmpy_inputs_run, capfd):
    """The same system with the native structure FMU (isofmu.interop.system.write_ssp(...,
    structure_fmu=)): libcosim and fmpy give what they give with the pythonfmu FMU, to 1e-9 of
    each output's peak."""
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    with zipfile.ZipFile(native_ssp) as z:
        assert b"IsolatedStructureEquipmentNative" in z.read(
            "resources/IsolatedStructureEquipmentNative.fmu")
        assert "resources/GroundMotionSource.fmu" in z.namelist()
    log_output_level(CosimLogLevel.WARNING)
    rows, _ = scenario_run
    got, _ = system.run_libcosim(native_ssp, values=["building.bearing.stiffness"])
    log = capfd.readouterr()
    assert "SSP parameter set" not in log.out + log.err, log
    errors = agreement(got, rows)
    assert max(errors.values()) <= RTOL, errors
    got = system.run_fmpy(native_ssp)
    expected = np.column_stack([rows[1:, 0], fmpy_inputs_run[1:]])
    errors = agreement(got, expected)
    assert max(errors.values()) <= RTOL, errors


# -- the Python-free system: both FMUs native (isofmu system's default) ---------------------------

NATIVE_NAMES = ["SystemStructure.ssd", "resources/GroundMotionSourceNative.fmu",
                "resources/IsolatedStructureEquipmentNative.fmu"]


@pytest.fixture(scope="module")
def python_free_ssp(native_source_fmu, native_fmu_path, tmp_path_factory):
    return system.write_ssp(tmp_path_factory.mktemp("python_free_ssp"), native_source_fmu[0],
                            native_fmu_path)


@pytest.fixture(scope="module")
def host_runs(python_free_ssp):
    """{host: (series t_0..t_N, final values)} of the native system in libcosim, Ecos and the
    Jacobi master on fmpy."""
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    log_output_level(CosimLogLevel.WARNING)
    finals = ["ground.scale", "ground.peak_ground_acceleration", "building.bearing.stiffness"]
    return {"libcosim": system.run_libcosim(python_free_ssp, values=finals),
            "ecos": system.run_ecos(python_free_ssp, values=finals),
            "fmpy": (system.run_fmpy_jacobi(python_free_ssp), None)}


def test_the_python_free_ssp_carries_the_omsimulator_annotation(python_free_ssp):
    """OMSimulator reads a system's type only from its org.openmodelica annotation on ssd:System
    (OMSimulatorLib Model::getSystemType; without it: "[NewSystem] internal error"), matching
    the prefixed names ssd:/ssc:/oms: literally. The SSD is the copy kept in scenarios/system/
    and valid SSP 1.0; no FMU inside holds Python."""
    from fmpy.ssp.ssd import read_ssd
    with zipfile.ZipFile(python_free_ssp) as z:
        assert sorted(z.namelist()) == NATIVE_NAMES
        ssd = z.read("SystemStructure.ssd")
        for name in NATIVE_NAMES[1:]:
            with zipfile.ZipFile(z.open(name)) as fmu:
                assert not any(n.endswith(".py") for n in fmu.namelist()), name
    assert ssd == system.SCENARIO_COPY.read_bytes(), \
        "scenarios/system/SystemStructure.ssd is stale: isofmu system --update-copy"
    read_ssd(str(python_free_ssp), validate=True)  # the SSP 1.0 schema (fmpy)
    root = ET.fromstring(ssd)
    ns = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
          "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
          "oms": "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/"
                 "oms.xsd"}
    sys_el = root.find("ssd:System", ns)
    assert sys_el[-1].tag == f"{{{ns['ssd']}}}Annotations"  # SSP 1.0: the System's last child
    annotations = sys_el.findall("ssd:Annotations/ssc:Annotation", ns)
    assert [a.get("type") for a in annotations] == ["org.openmodelica"]
    masters = annotations[0].findall("oms:Annotations/oms:SimulationInformation/*", ns)
    assert [(m.tag, m.attrib) for m in masters] == [
        (f"{{{ns['oms']}}}FixedStepMaster", {"description": "oms-ma", "stepSize": "0.02"})]
    for literal in (b"<ssd:System ", b"<ssd:Annotations>", b'<ssc:Annotation type="org.openmodelica">',
                    b"<oms:Annotations>", b"<oms:SimulationInformation>",
                    b'<oms:FixedStepMaster description="oms-ma" stepSize="0.02"'):
        assert literal in ssd, literal
    assert system.default_experiment(python_free_ssp) == (0.0, 53.76, 0.02)  # libcosim's step


@pytest.mark.parametrize("host", ["libcosim", "ecos", "fmpy"])
def test_the_python_free_ssp_runs_as_isofmu_run(host, host_runs, scenario_run, ground_input):
    """Every host initialises the connections (the source's value and slope at t_0) and steps
    Jacobi: isofmu run's isolated case to 1e-9 of each output's peak, its peaks at its times."""
    rows, summary = scenario_run
    got, finals = host_runs[host]
    if finals is not None:
        assert finals == {"ground.scale": HANDBOOK_PGA / 3.417,
                          "ground.peak_ground_acceleration": HANDBOOK_PGA,
                          "building.bearing.stiffness": TABLE_22_2["bearing.stiffness"]}
    assert_as_isofmu_run(got, rows, summary, ground_input)


def test_the_three_hosts_agree_bit_for_bit(host_runs, python_free_ssp):
    """They send the same inputs (Ecos's summed time still hits the record's samples: the
    sampler snaps to 1e-9 of a sample interval), so every connector is the same number."""
    series = {host: run[0] for host, run in host_runs.items()}
    for name in system.output_connectors(python_free_ssp):
        assert np.array_equal(series["ecos"][name], series["libcosim"][name]), name
        assert np.array_equal(series["fmpy"][name], series["libcosim"][name]), name


def test_fmpy_simulate_ssp_runs_the_python_free_ssp_but_for_its_first_step(python_free_ssp,
                                                                          scenario_run,
                                                                          fmpy_inputs_run):
    """fmpy's own SSP master on the native system: the structure driven by isofmu run's inputs
    with the first step's set to 0, to 1e-9 (what it gives on the pythonfmu system)."""
    rows, _ = scenario_run
    got = system.run_fmpy(python_free_ssp)
    expected = np.column_stack([rows[1:, 0], fmpy_inputs_run[1:]])
    errors = agreement(got, expected)
    assert max(errors.values()) <= RTOL, errors


def test_isofmu_system_writes_the_python_free_ssp_by_default(tmp_path, scenario_run):
    """``isofmu system`` builds the native FMUs (into $ISOFMU_DIST here) and writes their SSP;
    ``--pythonfmu`` the pythonfmu one; ``--run ecos`` prints the peaks isofmu run finds."""
    import os
    import subprocess
    import sys
    from helpers import ROOT
    env = {**os.environ, "ISOFMU_DIST": str(tmp_path / "dist")}
    run = subprocess.run([sys.executable, "-m", "isofmu", "system", "--out", str(tmp_path / "n"),
                          "--run", "ecos"], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=900)
    assert run.returncode == 0, run.stderr
    with zipfile.ZipFile(tmp_path / "n" / system.SSP_NAME) as z:
        assert sorted(z.namelist()) == NATIVE_NAMES
    peaks = scenario_run[1]["cases"]["isolated"]["peaks"]
    for name in ("structure.acceleration", "equipment.acceleration", "base.displacement",
                 "structure.base_shear"):
        value, at = peaks[name]["peak"], peaks[name]["time_s"]
        assert f"ecos: peak {name:24s} {value:12.5g} at {at:6.2f} s" in run.stdout, run.stdout
    run = subprocess.run([sys.executable, "-m", "isofmu", "system", "--out", str(tmp_path / "p"),
                          "--pythonfmu"], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=900)
    assert run.returncode == 0, run.stderr
    with zipfile.ZipFile(tmp_path / "p" / system.SSP_NAME) as z:
        assert sorted(z.namelist()) == ["SystemStructure.ssd", "resources/GroundMotionSource.fmu",
                                        "resources/IsolatedStructureEquipment.fmu"]
    run = subprocess.run([sys.executable, "-m", "isofmu", "system", "--pythonfmu",
                          "--update-copy", "--out", str(tmp_path / "q")], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 2 and run.stderr.count("\n") == 1, run.stderr
    assert "drop --pythonfmu" in run.stderr and not (tmp_path / "q").exists()

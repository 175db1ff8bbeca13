"""Drop-in proof: the FMU in FMI hosts we did not write, against fmpy.simulate_fmu.

* libcosim (DNV, C++ on the FMI Library), through libcosimpy, in this Python process: the El
  Centro record is fed through an override manipulator before each step, the outputs are read
  with a time-series observer.
* isofmu/interop/fmi_host.c csv: our plain C FMI 2.0 co-simulation master compiled here with gcc
  against the standard's headers shipped with fmpy. It runs in a process with no Python of its
  own, so the CPython shared library is preloaded and PYTHONHOME points at a Python home that
  holds the standard library only (no site-packages): the FMU needs nothing else. The native FMU
  runs there with an empty environment (no LD_PRELOAD, PYTHONHOME or PATH); libcosim runs both.

Both hosts use fmpy's semantics: the input value of record row n is set at t_n and held over
doStep(t_n, h). Every output must agree with fmpy to 1e-12 of its peak. (Both hosts hold the
record's values exactly; fmpy interpolates its input at its accumulated time, a few ulp off the
record's time, which leaves up to ~5e-13 of the peak in the equipment acceleration.)
"""

import gc
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import fmpy
import numpy as np
import pytest

from helpers import simulate
from isofmu.interop.check import HOST_SOURCE, fmi_headers
from isofmu.interop.system import libcosim_time_series  # libcosimpy 0.0.6 drops a sample

H = 0.02
H_NS = 20_000_000  # libcosim's time is in integer nanoseconds
RTOL = 1e-12
CASES = {
    "isolated": {},
    "fixed_base": {"fixed_base": True},
    "newmark": {"integrator": 2, "substeps": 3},  # exercises the Integer parameters too
}


# -- the reference: fmpy -----------------------------------------------------------------------

@pytest.fixture(scope="module")
def model(fmu_path):
    md = fmpy.read_model_description(str(fmu_path))
    vars_ = {v.name: v for v in md.modelVariables}
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs
    return md, vars_, outputs


@pytest.fixture(scope="module")
def fmpy_reference(fmu_path, elcentro, model):
    t, a = elcentro
    _, _, outputs = model
    cache = {}

    def reference(case):
        if case not in cache:
            cache[case] = simulate(fmu_path, t, a, H, outputs=outputs, **CASES[case])
        return cache[case]
    return reference


def assert_agrees(got, ref, outputs):
    """got: (N, len(outputs)) array, one row per communication point from t = 0."""
    assert got.shape == (len(ref), len(outputs))
    for j, name in enumerate(outputs):
        expected = np.asarray(ref[name], dtype=float)
        err = float(np.max(np.abs(got[:, j] - expected)))
        peak = float(np.max(np.abs(expected)))
        assert err <= RTOL * peak, (name, err, peak)  # peak 0 (fixed base): exactly 0


# -- libcosim ----------------------------------------------------------------------------------

@pytest.mark.parametrize("case", list(CASES))
def test_libcosim_matches_fmpy(any_fmu, elcentro, model, fmpy_reference, case, capfd):
    """Both FMUs in libcosim against fmpy on the pythonfmu FMU."""
    from libcosimpy.CosimEnums import CosimErrorCode, CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave
    from libcosimpy._internal import get_last_error_message

    _, a = elcentro
    md, _, outputs = model
    fmu_path = any_fmu.path
    n_steps = len(a) - 1
    log_output_level(CosimLogLevel.WARNING)

    execution = CosimExecution.from_step_size(H_NS)
    slave = CosimLocalSlave(fmu_path=str(fmu_path), instance_name="isolated_structure")
    index = execution.add_local_slave(slave)
    assert index >= 0, get_last_error_message()
    # libcosim's own reading of the model description (FMI Library) agrees with fmpy's
    lc_vars = {v.name.decode(): v for v in execution.slave_variables(index)}
    assert {n: v.reference for n, v in lc_vars.items()} == {
        v.name: v.valueReference for v in md.modelVariables}
    vin = lc_vars["ground_acceleration"].reference
    vouts = [lc_vars[name].reference for name in outputs]

    for name, value in CASES[case].items():
        kind = CosimVariableType(lc_vars[name].type)
        setter = {CosimVariableType.BOOLEAN: execution.boolean_initial_value,
                  CosimVariableType.INTEGER: execution.integer_initial_value,
                  CosimVariableType.REAL: execution.real_initial_value}[kind]
        assert setter(index, lc_vars[name].reference, value), get_last_error_message()

    manipulator = CosimManipulator.create_override()
    assert execution.add_manipulator(manipulator)
    observer = CosimObserver.create_time_series(buffer_size=n_steps + 10)
    assert execution.add_observer(observer)
    for vr in vouts:
        assert observer.start_time_series(index, vr, CosimVariableType.REAL)

    for n in range(n_steps):  # record row n held over the step from t_n
        assert manipulator.slave_real_values(index, [vin], [float(a[n])])
        assert execution.step(), get_last_error_message()
    status = execution.status()
    assert status.current_time == n_steps * H_NS
    assert CosimErrorCode(status.error_code) == CosimErrorCode.SUCCESS

    got = np.empty((n_steps + 1, len(vouts)))
    for j, vr in enumerate(vouts):
        series = libcosim_time_series(observer, index, vr, n_steps)
        assert [series[n][0] for n in range(n_steps + 1)] == [n * H_NS for n in
                                                              range(n_steps + 1)]
        got[:, j] = [series[n][1] for n in range(n_steps + 1)]

    # tear down (fmi2Terminate, fmi2FreeInstance, unload) before judging the log
    del observer, manipulator, execution, slave
    gc.collect()
    log = capfd.readouterr().err
    assert not any(f"[{level}]" in log for level in ("warning", "error", "fatal")), log

    assert_agrees(got, fmpy_reference(case), outputs)
    if case == "fixed_base":  # the base moves with the ground: exactly the value held
        assert np.array_equal(got[1:, outputs.index("base.acceleration")], a[:-1])


# -- a C host ----------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    gcc = shutil.which("gcc")
    assert gcc, f"gcc is needed to build {HOST_SOURCE.name}"
    headers = fmi_headers()
    assert (headers / "fmi2FunctionTypes.h").is_file()
    exe = tmp_path_factory.mktemp("c_host") / "fmi_host"
    build = subprocess.run([gcc, "-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-I",
                            str(headers), "-o", str(exe), str(HOST_SOURCE), "-ldl", "-lm"],
                           capture_output=True, text=True, timeout=120)
    assert build.returncode == 0, build.stderr
    assert "warning" not in build.stderr, build.stderr
    return exe


@pytest.fixture(scope="module")
def libpython():
    """The shared CPython library of the interpreter running the tests: what a non-Python host
    must preload (pythonfmu's binary leaves the Py* symbols to the host process)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        pytest.skip("this Python is linked statically: there is no libpython to preload")
    libdir = Path(sysconfig.get_config_var("LIBDIR"))
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and (libdir / name).is_file():
            return libdir / name
    pytest.fail(f"no CPython shared library in {libdir}")


@pytest.fixture(scope="module")
def stdlib_home(tmp_path_factory):
    """A PYTHONHOME with the running Python's standard library (lib-dynload included) and no
    site-packages, made of symbolic links."""
    stdlib = Path(sysconfig.get_paths()["stdlib"])
    rel = stdlib.relative_to(sys.base_prefix)
    home = tmp_path_factory.mktemp("stdlib_home")
    (home / rel).mkdir(parents=True)
    for entry in stdlib.iterdir():
        if entry.name not in ("site-packages", "dist-packages"):
            (home / rel / entry.name).symlink_to(entry)
    assert (home / rel / "os.py").exists() and (home / rel / "encodings").is_dir()
    return home


def host_args(c_host, unzipped, model, t, a, tmp_path, params, md=None):
    """The C host's command line; md: the model description of the FMU in unzipped, if it is
    not model's (model's names and value references are both FMUs')."""
    _, vars_, outputs = model
    md = md or model[0]
    inp, out = tmp_path / "input.csv", tmp_path / "output.csv"
    with open(inp, "w") as f:
        f.write("time,ground_acceleration\n")
        f.writelines(f"{ti!r},{ai!r}\n" for ti, ai in zip(t.tolist(), a.tolist()))
    args = [str(c_host), "csv", str(unzipped), md.coSimulation.modelIdentifier, md.guid, str(inp),
            str(out), repr(H), str(vars_["ground_acceleration"].valueReference),
            ",".join(str(vars_[name].valueReference) for name in outputs)]
    for name, value in params.items():
        vr = vars_[name].valueReference
        kind = vars_[name].type
        args.append({"Boolean": f"b:{vr}={int(value)}", "Integer": f"i:{vr}={int(value)}",
                     "Real": f"r:{vr}={float(value)!r}"}[kind])
    return args, out


def host_env(**extra):
    """No PATH, nothing inherited: PYTHONHOME alone tells the embedded interpreter where its
    standard library is (without it, CPython looks for `python3` on PATH and takes the standard
    library of whatever it finds, see the test below)."""
    return {"PYTHONDONTWRITEBYTECODE": "1", **extra}


@pytest.mark.parametrize("case", list(CASES))
def test_c_host_matches_fmpy(c_host, unzipped, model, elcentro, fmpy_reference, libpython,
                             stdlib_home, tmp_path, case):
    t, a = elcentro
    args, out = host_args(c_host, unzipped, model, t, a, tmp_path, CASES[case])
    run = subprocess.run(args, env=host_env(LD_PRELOAD=str(libpython),
                                            PYTHONHOME=str(stdlib_home)),
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, (run.returncode, run.stdout, run.stderr)
    # dlclose went through and the process then exited normally (no crash at unload)
    assert run.stdout.splitlines()[-1] == "host: unloaded cleanly", run.stdout
    assert f"host: {len(t) - 1} steps" in run.stdout
    assert "0 warnings, 0 log messages" in run.stdout and run.stderr == "", run.stderr

    data = np.loadtxt(out, delimiter=",", skiprows=1)
    ref = fmpy_reference(case)
    assert np.allclose(data[:, 0], ref["time"], rtol=0, atol=1e-9)
    assert_agrees(data[:, 1:], ref, model[2])
    if case == "fixed_base":  # the base moves with the ground: exactly the value held
        assert np.array_equal(data[1:, 1 + model[2].index("base.acceleration")], a[:-1])


def test_c_host_without_libpython_preload_fails_cleanly(c_host, unzipped, model, elcentro,
                                                         stdlib_home, tmp_path):
    t, a = elcentro
    args, out = host_args(c_host, unzipped, model, t[:10], a[:10], tmp_path, {})
    run = subprocess.run(args, env=host_env(PYTHONHOME=str(stdlib_home)),
                         capture_output=True, text=True, timeout=60)
    # dlopen refuses the binary (a data symbol of libpython cannot be bound lazily)
    assert run.returncode == 2, (run.returncode, run.stdout, run.stderr)
    assert "host: cannot load" in run.stderr and "undefined symbol: _Py" in run.stderr
    assert not out.exists()


def test_c_host_without_pythonhome_takes_the_stdlib_of_python3_on_path(
        c_host, unzipped, model, elcentro, libpython, tmp_path):
    """Why PYTHONHOME is needed: the embedded interpreter locates its prefix from the first
    `python3` on PATH, whatever installation that is (here a decoy with a landmark `os.py` and no
    standard library). CPython's initialisation error then ends the whole host process with
    exit status 1 from inside fmi2Instantiate, which never returns."""
    decoy = tmp_path / "decoy"
    (decoy / "bin").mkdir(parents=True)
    (decoy / "bin" / "python3").write_text("#!/bin/sh\nexit 1\n")
    (decoy / "bin" / "python3").chmod(0o755)
    stdlib = decoy / Path(sysconfig.get_paths()["stdlib"]).relative_to(sys.base_prefix)
    stdlib.mkdir(parents=True)
    (stdlib / "os.py").write_text("")
    t, a = elcentro
    args, out = host_args(c_host, unzipped, model, t[:10], a[:10], tmp_path, {})
    run = subprocess.run(args, env=host_env(LD_PRELOAD=str(libpython), PATH=str(decoy / "bin")),
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 1, (run.returncode, run.stdout, run.stderr)
    assert f"sys.prefix = '{decoy}'" in run.stderr, run.stderr
    assert "Fatal Python error" in run.stderr and "No module named 'encodings'" in run.stderr
    # the host's own code never ran again: no message of its own, no output file
    assert not any(line.startswith("host:") for line in (run.stdout + run.stderr).splitlines())
    assert not out.exists()


def test_c_host_gets_the_fmus_log_messages(c_host, unzipped, model, elcentro, libpython,
                                           stdlib_home, tmp_path):
    """An invalid parameter: the message reaches the host's logger callback, the call fails and
    the host exits by itself (after fmi2Fatal it may not even free the instance)."""
    t, a = elcentro
    args, out = host_args(c_host, unzipped, model, t[:10], a[:10], tmp_path,
                          {"equipment.mass": -1.0})
    run = subprocess.run(args, env=host_env(LD_PRELOAD=str(libpython),
                                            PYTHONHOME=str(stdlib_home)),
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 3, (run.returncode, run.stdout, run.stderr)
    # pythonfmu 0.7.0 logs every exception as one fmi2Fatal line of its own, the exception's
    # repr (our message) on its second line (issue 20: it said "unknown error" while our line
    # was queued before it, see fmu_src/runtime.py)
    assert ("[LOG Fatal ] c_host: Fatal py exception encountered: [exitInitializationMode] "
            "PyObject_CallMethod\nfmi2ExitInitializationMode: parameter equipment.mass = -1.0 "
            "is invalid: it must be positive\n") in run.stderr, run.stderr
    assert "unknown error" not in run.stderr
    # pythonfmu 0.7.0 maps the exception to fmi2Fatal (see test_fmi_behaviour.py)
    assert "host: fmi2ExitInitializationMode returned fmi2Fatal" in run.stderr, run.stderr


@pytest.mark.parametrize("case", list(CASES))
def test_c_host_runs_the_native_fmu_without_python(c_host, native_fmu_path, native_unzipped,
                                                  model, elcentro, fmpy_reference, tmp_path,
                                                  case):
    """The native FMU in the C host with an empty environment: no LD_PRELOAD, no PYTHONHOME, no
    PATH; every output equals fmpy's run of the pythonfmu FMU to 1e-12 of its peak."""
    t, a = elcentro
    md = fmpy.read_model_description(str(native_fmu_path))
    args, out = host_args(c_host, native_unzipped, model, t, a, tmp_path, CASES[case], md=md)
    run = subprocess.run(args, env={}, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, (run.returncode, run.stdout, run.stderr)
    assert run.stdout.splitlines()[-1] == "host: unloaded cleanly", run.stdout
    assert f"host: {len(t) - 1} steps" in run.stdout
    assert "0 warnings, 0 log messages" in run.stdout and run.stderr == "", run.stderr
    data = np.loadtxt(out, delimiter=",", skiprows=1)
    ref = fmpy_reference(case)
    assert np.allclose(data[:, 0], ref["time"], rtol=0, atol=1e-9)
    assert_agrees(data[:, 1:], ref, model[2])

"""Session fixtures: the FMUs are built once per session in a separate process (pythonfmu
imports the slave module into the building interpreter; simulations must not share it), and
the El Centro record is read once. Shared helpers are in helpers.py, the independent references
in reference.py."""

import shutil
import subprocess
import sys
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from helpers import ELCENTRO, ROOT
from reference import HANDBOOK_PGA


@pytest.fixture(scope="session")
def fmu_path(pythonfmu_path):
    """The pythonfmu FMU, the reference (test modules that run on both FMUs override it)."""
    return pythonfmu_path


@pytest.fixture(scope="session")
def pythonfmu_path(tmp_path_factory):
    dest = tmp_path_factory.mktemp("fmu") / "IsolatedStructureEquipment.fmu"
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--only", "structure",
                    "--dest", str(dest)],
                   check=True, cwd=ROOT)
    return dest


@pytest.fixture(scope="session")
def unzipped(pythonfmu_unzipped):
    return pythonfmu_unzipped


@pytest.fixture(scope="session")
def pythonfmu_unzipped(pythonfmu_path, tmp_path_factory):
    import fmpy
    return fmpy.extract(str(pythonfmu_path), str(tmp_path_factory.mktemp("unzipped")))


@pytest.fixture(scope="session")
def native_fmu_path(tmp_path_factory):
    """IsolatedStructureEquipmentNative.fmu (C99, no Python inside), built once in a separate
    process as the pythonfmu FMU; skipped where gcc is missing. $ISOFMU_TEST_NATIVE_FMU names
    another build of it instead (test_native_memory.py: the sanitizer build)."""
    import os
    if os.environ.get("ISOFMU_TEST_NATIVE_FMU"):
        return Path(os.environ["ISOFMU_TEST_NATIVE_FMU"])
    if shutil.which("gcc") is None:
        pytest.skip("the native FMU needs gcc")
    from isofmu.packaging.fmus import NATIVE
    dest = tmp_path_factory.mktemp("native") / f"{NATIVE.model_name}.fmu"
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--only", "native",
                    "--dest", str(dest)], check=True, cwd=ROOT)
    return dest


@pytest.fixture(scope="session")
def native_unzipped(native_fmu_path, tmp_path_factory):
    import fmpy
    return fmpy.extract(str(native_fmu_path), str(tmp_path_factory.mktemp("native_unzipped")))


class Fmu(NamedTuple):
    """One of the two builds of the structure's FMU, for tests that run on both."""
    kind: str        # "pythonfmu" or "native"
    path: Path
    unzipped: str
    #: the status of a refused call: pythonfmu 0.7.0 maps every exception to fmi2Fatal (it
    #: cannot return fmi2Error); the native FMU returns fmi2Error, as FMI 2.0 prescribes
    refusal: int
    #: fmi2DoStep outside the step state: pythonfmu can only discard it (fmi2Discard); the
    #: native FMU returns fmi2Error, as for any call in the wrong state
    wrong_state_step: int


@pytest.fixture(scope="session", params=["pythonfmu", "native"])
def any_fmu(request):
    """Both FMUs of the structure, with the same tolerances: a test module that overrides its
    fmu_path/unzipped fixtures with any_fmu's runs every test on both."""
    if request.param == "pythonfmu":
        return Fmu("pythonfmu", request.getfixturevalue("pythonfmu_path"),
                   request.getfixturevalue("pythonfmu_unzipped"), 4, 2)
    return Fmu("native", request.getfixturevalue("native_fmu_path"),
               request.getfixturevalue("native_unzipped"), 3, 3)


@pytest.fixture(scope="session")
def source_fmu(tmp_path_factory):
    """GroundMotionSource.fmu, built in a separate process as the structure's FMU: fmpy
    validate, and VDMCheck2 where java is installed. (path, the build's stderr)"""
    dest = tmp_path_factory.mktemp("source") / "GroundMotionSource.fmu"
    run = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--only", "source",
                          "--vdmcheck", "--dest", str(dest)],
                         cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    return dest, run.stderr


@pytest.fixture(scope="session")
def native_source_fmu(tmp_path_factory):
    """GroundMotionSourceNative.fmu (C99, the sampler's twin), built once in a separate process
    with fmpy validate and VDMCheck2 where java is installed. (path, the build's stderr)"""
    assert shutil.which("gcc"), "the native source FMU needs gcc"
    from isofmu.packaging.fmus import NATIVE_SOURCE
    dest = tmp_path_factory.mktemp("native_source") / f"{NATIVE_SOURCE.model_name}.fmu"
    run = subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--only", "native_source",
                          "--vdmcheck", "--dest", str(dest)],
                         cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    return dest, run.stderr


@pytest.fixture(scope="session")
def elcentro():
    """The shipped El Centro 1940 NS record as it is: (time, acceleration in m/s2)."""
    data = np.loadtxt(ELCENTRO, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1]


@pytest.fixture(scope="session")
def elcentro_scaled(elcentro):
    """The record scaled to the Handbook's PGA of 3.4155 m/s2: (time, acceleration)."""
    t, a = elcentro
    return t, a * HANDBOOK_PGA / np.max(np.abs(a))


def pytest_unconfigure(config):
    """Tests load FMUs into this process (FmuRunner guards itself, fmpy's simulate_fmu does
    not): pytest's exit must skip pythonfmu 0.7.0's faulty library destructor
    (isofmu.engine.process)."""
    from isofmu.engine.process import guard_exit_if_fmu_loaded
    guard_exit_if_fmu_loaded()

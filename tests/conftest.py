"""Session fixtures: the FMUs are built once per session in a separate process (pythonfmu
imports the slave module into the building interpreter; simulations must not share it), and
the El Centro record is read once. Shared helpers are in helpers.py, the independent references
in reference.py."""

import subprocess
import sys

import numpy as np
import pytest

from helpers import ELCENTRO, ROOT
from reference import HANDBOOK_PGA


@pytest.fixture(scope="session")
def fmu_path(tmp_path_factory):
    dest = tmp_path_factory.mktemp("fmu") / "IsolatedStructureEquipment.fmu"
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--only", "structure",
                    "--dest", str(dest)],
                   check=True, cwd=ROOT)
    return dest


@pytest.fixture(scope="session")
def unzipped(fmu_path, tmp_path_factory):
    import fmpy
    return fmpy.extract(str(fmu_path), str(tmp_path_factory.mktemp("unzipped")))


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
    not): pytest's exit must skip pythonfmu 0.7.0's faulty library destructor (isofmu.process)."""
    from isofmu.process import guard_exit_if_fmu_loaded
    guard_exit_if_fmu_loaded()

"""Shared fixtures: the FMU is built once per session in a separate process (pythonfmu imports
the slave module into the building interpreter; simulations must not share it)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ELCENTRO = ROOT / "records" / "elcentro_1940_ns.csv"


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
def elcentro():
    data = np.loadtxt(ELCENTRO, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1]

"""Where things are: the FMU sources, the shipped scenarios and records, and dist/.

From a checkout (``pip install -e .``) they are the checkout's own folders. From an installed
wheel (``pip install .``) the FMU sources, scenarios and records are package data of ``isofmu``
(pyproject.toml maps the top-level folders into the package), and FMUs are built into
``$ISOFMU_DIST`` or ``./dist``.
"""

import os
from pathlib import Path

from . import fmu as _fmu

PACKAGE = Path(__file__).resolve().parent
FMU_SRC = Path(_fmu.__file__).resolve().parent
#: the checkout this package runs from, or None for an installed wheel
CHECKOUT = PACKAGE.parent if (PACKAGE.parent / "build_fmu.py").is_file() else None
DATA = CHECKOUT if CHECKOUT is not None else PACKAGE / "data"
SCENARIOS = DATA / "scenarios"
RECORDS = DATA / "records"
ELCENTRO = RECORDS / "elcentro_1940_ns.csv"


def dist():
    """The folder FMUs are built into by default."""
    if os.environ.get("ISOFMU_DIST"):
        return Path(os.environ["ISOFMU_DIST"])
    return (CHECKOUT if CHECKOUT is not None else Path.cwd()) / "dist"

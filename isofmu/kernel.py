"""The FMU's physics kernel (``fmu_src/isofmu_kernel.py``) for the host-side tools.

It is loaded from its file under the name ``isofmu.kernel``: a host that runs the FMU in-process
shares one interpreter with it, and a host-imported module named ``isofmu_kernel`` would shadow
the copy inside the FMU.
"""

import importlib.util
import sys
from pathlib import Path

PATH = Path(__file__).resolve().parents[1] / "fmu_src" / "isofmu_kernel.py"

_spec = importlib.util.spec_from_file_location(__name__, PATH)
_module = importlib.util.module_from_spec(_spec)
sys.modules[__name__] = _module
_spec.loader.exec_module(_module)

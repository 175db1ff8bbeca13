"""isofmu: the Vibration and Shock Handbook's isolated structure-equipment model (sec. 22.3) as an
FMI 2.0 co-simulation FMU, with host-side tools (closed forms, modal analysis, runners)."""

from importlib.metadata import version as _version

__version__ = _version("isofmu")  # declared once, in pyproject.toml

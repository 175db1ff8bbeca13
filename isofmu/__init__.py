"""isofmu: the Vibration and Shock Handbook's isolated structure-equipment model (sec. 22.3) as an
FMI 2.0 co-simulation FMU, with host-side tools (closed forms, modal analysis, runners)."""

__version__ = "0.1.0"

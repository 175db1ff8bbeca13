"""Build dist/GroundMotionSource.fmu: pythonfmu packages fmu_src/isofmu_gms*.py with the El Centro
record in its resources, the model description is completed (units, types, model structure,
capability flags: what pythonfmu 0.7.0 leaves out), the documentation is added, and the result is
validated (fmpy validate, VDMCheck2) before it replaces the old file.

The packaging, completion, documentation and validation are ``isofmu.build``'s; this module
holds the source's own tables.
"""

import uuid
from pathlib import Path

from . import build as _build
from .build import FMU_SRC, ROOT

MODEL_NAME = "GroundMotionSource"
SOURCES = ("isofmu_gms_slave.py", "isofmu_gms.py")
RECORD = ROOT / "records" / "elcentro_1940_ns.csv"
DEFAULT_SOURCE_FMU = ROOT / "dist" / f"{MODEL_NAME}.fmu"
GUID_NAMESPACE = uuid.UUID("9d3c2f5e-6a41-4b8e-8f0c-2e7b5a1d4c63")

#: variable -> unit
VARIABLE_UNITS = {"ground_acceleration": "m/s2", "scale": "1",
                  "peak_ground_acceleration": "m/s2", "record_end_time": "s"}
#: InitialUnknowns: variable -> the variables it depends on during initialisation
INITIAL_DEPENDENCIES = {"ground_acceleration": ["scale"], "peak_ground_acceleration": ["scale"],
                        "record_end_time": []}
UNITS = {"m/s2": _build.UNITS["m/s2"], "s": {"s": 1}, "1": _build.UNITS["1"]}
TYPES = {"Acceleration": _build.TYPES["Acceleration"], "Time": ("Time", "s", None),
         "Ratio": _build.TYPES["Ratio"]}


def source_guid():
    """A GUID that changes exactly when the FMU's sources, record or build code change."""
    return _build.content_guid([FMU_SRC / n for n in SOURCES] +
                               [RECORD, Path(__file__), Path(_build.__file__)], GUID_NAMESPACE)


def complete(root, guid):
    """This FMU's tables into the shared completion: the output depends on time only, its
    initial value (and the PGA) on ``scale``."""
    return _build.complete_model_description(root, guid, VARIABLE_UNITS,
                                             ["ground_acceleration"], INITIAL_DEPENDENCIES,
                                             UNITS, TYPES)


def _record_facts(path):
    lines = [ln.split(",") for ln in path.read_text(encoding="utf-8").splitlines()[1:] if ln]
    t = [float(c[0]) for c in lines]
    a = [float(c[1]) for c in lines]
    return {"@SAMPLES@": str(len(t)), "@DT@": f"{(t[-1] - t[0]) / (len(t) - 1):g}",
            "@END@": f"{t[-1]:g}", "@PGA@": f"{max(abs(x) for x in a):.4g}"}


#: the template of documentation/index.html (@...@ are filled in at build time)
DOCUMENTATION = """\
<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>GroundMotionSource FMU</title>
<style>
body { font-family: sans-serif; max-width: 60em; margin: 2em auto; line-height: 1.4; }
table { border-collapse: collapse; font-size: 90%; }
td, th { border: 1px solid #bbb; padding: 0.2em 0.4em; vertical-align: top; }
pre { background: #f4f4f4; padding: 0.5em; }
</style>
</head>
<body>
<h1>GroundMotionSource</h1>
<p>FMI 2.0 Co-Simulation FMU, version @VERSION@, GUID <code>@GUID@</code>, built with pythonfmu.
It is the ground-motion block in front of <code>IsolatedStructureEquipment</code> (Vibration and
Shock Handbook 2005, sec. 22.3) in a system such as <code>isolated_building.ssp</code>.</p>

<h2>Model</h2>
<p>The FMU plays the accelerogram shipped in <code>resources/records/elcentro_1940_ns.csv</code>
(1940 El Centro NS, public-domain strong-motion data of the USGS and Caltech; @SAMPLES@ samples at
dt = @DT@ s from 0 to @END@ s, PGA @PGA@ m/s²). At every communication point t:</p>
<pre>ground_acceleration(t) = scale * a(t)</pre>
<p>where a is the linear interpolation of the record; a time within 1e-9 sample intervals of a
sample time gives that sample exactly, and a(t) = 0 before the first and after the last sample
(the ground is at rest). The output at the start time is available in initialisation mode and
after <code>fmi2ExitInitializationMode</code>; after <code>fmi2DoStep(t, h)</code> it is the value
at t + h. The FMU has no input and no state besides its time: any communication step size
works.</p>

<h2>Use in a system</h2>
<p>Connect <code>ground_acceleration</code> to the <code>ground_acceleration</code> input of
IsolatedStructureEquipment. A fixed-step master that transfers outputs to inputs at every
communication point (libcosim, fmpy's SSP master) then sets the structure's input at t<sub>n</sub>
to scale·a(t<sub>n</sub>) and the structure holds it over [t<sub>n</sub>, t<sub>n+1</sub>], the
same input as <code>isofmu run</code> gives it. The Handbook scales the record to a PGA of 3.4155
m/s²: <code>scale</code> = 3.4155 / 3.417.</p>

<h2>Errors</h2>
<ul>
<li>A non-finite <code>scale</code>, or a record that cannot be read, makes
<code>fmi2ExitInitializationMode</code> fail (fmi2Fatal: pythonfmu 0.7.0 maps every Python
exception to it) with a log message naming the parameter and value or the file and line.</li>
<li>Setting the output or a calculated parameter, or <code>scale</code> after initialisation, is
refused with a log message. <code>fmi2DoStep</code> before initialisation or with a step size that
is not positive and finite returns fmi2Discard.</li>
</ul>

<h2>Interface</h2>
<table>
<tr><th>name</th><th>causality</th><th>variability</th><th>type</th><th>unit</th><th>start</th><th>description</th></tr>
@INTERFACE_ROWS@
</table>
</body>
</html>
"""


# ----------------------------------------------------------------------------------------------
# Build
# ----------------------------------------------------------------------------------------------

def build_source(dest=DEFAULT_SOURCE_FMU, validate=True, vdmcheck=True):
    """Build, complete and validate the FMU; returns the path. Raises SystemExit on problems.
    ``vdmcheck``: also run VDMCheck2 (skipped with a note on stderr when java is missing)."""
    guid = source_guid()
    return _build.package(dest, SOURCES, lambda root: complete(root, guid),
                          lambda root: _build.documentation_html(root, DOCUMENTATION,
                                                                 _record_facts(RECORD)),
                          data_dirs=[RECORD.parent], validate=validate, vdmcheck=vdmcheck)


def is_stale(path=DEFAULT_SOURCE_FMU):
    """True if the FMU is missing or was built from other sources than the current ones."""
    return _build.is_stale(path, source_guid())


def ensure_built(path=DEFAULT_SOURCE_FMU):
    """Build the FMU in a separate process if it is missing or stale."""
    return _build.ensure_built(path, "source", source_guid())

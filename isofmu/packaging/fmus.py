"""The FMUs this project builds, one description each: what goes in, which glue, which docs.

``isofmu.packaging.build`` takes a description and makes the FMU; nothing about a particular FMU
lives in
the builder. A description names modules of ``fmu_src/`` (the package ``isofmu.fmu``); the build
ships them inside the FMU as the package ``isofmu_<build id>`` and generates the entry module
pythonfmu loads, so the same source files serve both FMUs without a copy.
"""

import ast
import hashlib
import importlib
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from .. import paths

#: metadata common to every FMU of the project
METADATA = {"author": "isofmu developers", "license": "MIT", "copyright": "isofmu developers"}
#: the capabilities of the pythonfmu runtime (fmu_src/runtime.py)
PYTHONFMU_CO_SIMULATION = {
    "needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true"}
#: the capabilities of the native FMI plumbing (fmu_src/native/fmi2Functions.c)
NATIVE_CO_SIMULATION = {
    "needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "true", "maxOutputDerivativeOrder": "0",
    "canRunAsynchronuously": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "false", "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true", "providesDirectionalDerivative": "false"}
#: the native source's (fmu_src/native/source.c): no inputs, so nothing to interpolate
NATIVE_SOURCE_CO_SIMULATION = {**NATIVE_CO_SIMULATION, "canInterpolateInputs": "false"}
#: the C rooms of the native kernel (fmu_src/native/, each a .c and its .h; includes point
#: down this list): the native FMU is them, the FMI 2.0 plumbing both native FMUs share
#: (fmi2_common.c) and its FMI face (shipped in its sources/ as well), the engine library (dist/isofmu_engine.so, host tools through ctypes) them and engine.c
KERNEL_ROOMS = ("linalg", "messages", "kernel", "laws", "bearings", "model")
KERNEL_SOURCES = tuple(f"{room}.c" for room in KERNEL_ROOMS)
KERNEL_HEADERS = tuple(f"{room}.h" for room in KERNEL_ROOMS)
NATIVE_SOURCES = KERNEL_SOURCES + ("fmi2_common.c", "fmi2Functions.c")
NATIVE_HEADERS = KERNEL_HEADERS + ("fmi2_common.h",)
ENGINE_SOURCES = KERNEL_SOURCES + ("engine.c",)
ENGINE_HEADERS = KERNEL_HEADERS + ("engine.h",)
#: the native ground-motion source: the sampler's C twin, its FMI face, the shared messages and
#: FMI 2.0 plumbing (fmi2_common.c, also the native structure's)
SOURCE_NATIVE_SOURCES = ("messages.c", "sampler.c", "fmi2_common.c", "source.c")
SOURCE_NATIVE_HEADERS = ("messages.h", "sampler.h", "fmi2_common.h")
#: the engine library's file name on linux64, in dist/ or a wheel's isofmu/engine/lib/
ENGINE_LIBRARY = "isofmu_engine.so"


#: what a file of fmu_src/ imports and a GUID's digest, by the files' (path, mtime, size): a
#: command asks whether an FMU is stale more than once, and parsing fmu_src is most of the cost
_seen = {}


def _stamp(path):
    st = path.stat()
    return (str(path), st.st_mtime_ns, st.st_size)


def _relative_imports(path):
    """The modules of fmu_src/ that ``path`` imports (relative imports)."""
    key = ("imports",) + _stamp(path)
    if key not in _seen:
        names = []
        for node in ast.walk(ast.parse(path.read_text("utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                names += [node.module] if node.module else [a.name for a in node.names]
        _seen[key] = tuple(names)
    return _seen[key]


def fmu_imports(module):
    """module and the modules of fmu_src/ it imports, transitively (relative imports: fmu_src
    imports nothing outside itself but the standard library), in a fixed order."""
    seen, todo = [], [module]
    while todo:
        name = todo.pop(0)
        if name in seen:
            continue
        seen.append(name)
        todo += _relative_imports(paths.FMU_SRC / f"{name}.py")
    return tuple(sorted(seen))


@dataclass(frozen=True)
class FmuDescription:
    key: str                 # the name on the command line (build_fmu.py --only KEY)
    interface: str           # module of isofmu.fmu with MODEL_NAME, DESCRIPTION, VARIABLES
    glue: str                # module of isofmu.fmu with the slave class, named MODEL_NAME
    documentation: str       # template in fmu_src/documentation/
    guid_namespace: uuid.UUID
    data_files: tuple = ()   # files whose content goes into the FMU (they count for the GUID)
    extras: object = field(default=None, compare=False)  # -> (resources, facts, experiment)
    flavour: str = "pythonfmu"   # or "native": C sources compiled into the binary
    identifier: str = None       # the model identifier, if not the interface's MODEL_NAME
    #: native: the C files of fmu_src/native/ compiled into the binary (and shipped in
    #: sources/), the headers beside them, the CoSimulation capability flags
    c_sources: tuple = NATIVE_SOURCES
    c_headers: tuple = NATIVE_HEADERS
    capabilities: dict = field(default=None, compare=False)

    @property
    def table(self):
        return importlib.import_module(f"isofmu.fmu.{self.interface}")

    @property
    def model_name(self):
        return self.identifier or self.table.MODEL_NAME

    @property
    def variables(self):
        return self.table.VARIABLES

    def module_names(self):
        """The modules of isofmu.fmu the FMU is made of: what its glue imports, transitively
        (the native FMU: what its interface table imports, from which its C headers are
        written), with the package's __init__."""
        return ("__init__",) + fmu_imports(self.glue or self.interface)

    def source_files(self):
        """Every file the FMU is made from: its modules, its documentation template, its data
        and the build code itself (a change of any gives a new GUID)."""
        here = Path(__file__).resolve().parent
        native = ([paths.FMU_SRC / "native" / n for n in self.c_sources + self.c_headers]
                  + [here / "c_header.py"] if self.flavour == "native" else [])
        return (native + [paths.FMU_SRC / f"{m}.py" for m in self.module_names()] +
                [paths.FMU_SRC / "documentation" / self.documentation] +
                [Path(p) for p in self.data_files] +
                [here / "fmus.py", here / "build.py", here / "model_description.py"])

    def guid(self, version):
        """A GUID that changes exactly when a source file or the version changes."""
        files = [Path(p) for p in self.source_files()]
        key = ("guid", version, self.guid_namespace) + tuple(_stamp(p) for p in files)
        if key not in _seen:
            digest = hashlib.sha256(version.encode())
            for path in files:
                digest.update(path.read_bytes())
            _seen[key] = str(uuid.uuid5(self.guid_namespace, digest.hexdigest()))
        return _seen[key]

    def build_extras(self):
        """(resources {name: bytes}, documentation facts {placeholder: text}, default
        experiment {startTime, stopTime, stepSize})."""
        if self.extras is None:
            return {}, {}, dict(self.table.DEFAULT_EXPERIMENT)
        return self.extras()

    def default_path(self):
        return paths.dist() / f"{self.model_name}.fmu"


def _source_extras():
    """The source ships the El Centro record, read by the one record reader of the tools
    (isofmu.inputs.records), as the sampler's JSON; its default experiment is the record's length."""
    from ..fmu.ground_motion_interface import RECORD_FILE
    from ..fmu.sampler import Record
    from ..inputs.records import read_csv
    rec = read_csv(paths.ELCENTRO)
    record = Record(rec.dt, rec.accel.tolist(), paths.ELCENTRO.name)
    facts = {"@SAMPLES@": str(record.n), "@DT@": f"{record.dt:g}", "@END@": f"{record.t_end:g}",
             "@PGA@": f"{record.pga:.4g}", "@RECORD_FILE@": RECORD_FILE}
    experiment = {"startTime": 0.0, "stopTime": float(rec.time[-1]), "stepSize": record.dt}
    return {RECORD_FILE: record.to_json().encode()}, facts, experiment


STRUCTURE = FmuDescription(
    key="structure", interface="structure_interface", glue="structure_fmu",
    documentation="structure.html.in",
    guid_namespace=uuid.UUID("5b0e6a4e-3c1f-4d0b-9a51-0d1f6c2a7e10"))

SOURCE = FmuDescription(
    key="source", interface="ground_motion_interface", glue="ground_motion_fmu",
    documentation="ground_motion.html.in",
    guid_namespace=uuid.UUID("9d3c2f5e-6a41-4b8e-8f0c-2e7b5a1d4c63"),
    data_files=(paths.ELCENTRO,), extras=_source_extras)

NATIVE = FmuDescription(
    key="native", interface="structure_interface", glue=None,
    documentation="native.html.in",
    guid_namespace=uuid.UUID("b6f1c0de-2a7d-4e55-9a0b-6c3d8e4f1a27"),
    flavour="native", identifier="IsolatedStructureEquipmentNative")

NATIVE_SOURCE = FmuDescription(
    key="native_source", interface="ground_motion_interface", glue=None,
    documentation="ground_motion_native.html.in",
    guid_namespace=uuid.UUID("3f8a1c2e-7b64-4d19-a2e5-9c0d4b6f8e31"),
    data_files=(paths.ELCENTRO,), extras=_source_extras, flavour="native",
    identifier="GroundMotionSourceNative", c_sources=SOURCE_NATIVE_SOURCES,
    c_headers=SOURCE_NATIVE_HEADERS, capabilities=NATIVE_SOURCE_CO_SIMULATION)

FMUS = {d.key: d for d in (STRUCTURE, SOURCE, NATIVE, NATIVE_SOURCE)}

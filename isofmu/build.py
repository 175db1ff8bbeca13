"""Build dist/IsolatedStructureEquipment.fmu: pythonfmu packages fmu_src/, then the model
description is completed (pythonfmu 0.7.0 writes no units and no InitialUnknowns), the
documentation is added, and the result is validated before it replaces the old file.
"""

import argparse
import datetime
import hashlib
import html
import os
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from isofmu import kernel

ROOT = Path(__file__).resolve().parents[1]
FMU_SRC = ROOT / "fmu_src"
SOURCES = ("isofmu_slave.py", "isofmu_fmi.py", "isofmu_kernel.py")
MODEL_NAME = "IsolatedStructureEquipment"
DEFAULT_FMU = ROOT / "dist" / f"{MODEL_NAME}.fmu"
GUID_NAMESPACE = uuid.UUID("5b0e6a4e-3c1f-4d0b-9a51-0d1f6c2a7e10")

#: unit -> base-unit exponents (FMI 2.0 UnitDefinitions).
UNITS = {
    "kg": {"kg": 1}, "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2},
    "N": {"kg": 1, "m": 1, "s": -2}, "N/m": {"kg": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1},
    "rad/s": {"rad": 1, "s": -1}, "1": {},
}
#: declared type -> (quantity, unit, min)
TYPES = {
    "Mass": ("Mass", "kg", "0"),
    "Stiffness": ("TranslationalSpringConstant", "N/m", "0"),
    "Damping": ("TranslationalDampingConstant", "N.s/m", "0"),
    "Displacement": ("Length", "m", None),
    "Velocity": ("Velocity", "m/s", None),
    "Acceleration": ("Acceleration", "m/s2", None),
    "Force": ("Force", "N", None),
    "AngularFrequency": ("AngularFrequency", "rad/s", "0"),
    "Ratio": ("", "1", None),
}

def variable_units():
    """Unit of every Real variable, by name (from the kernel's tables)."""
    units = {"ground_acceleration": "m/s2", "newmark_gamma": "1", "newmark_beta": "1"}
    units.update({n: u for n, _, u, _ in kernel.PHYSICAL_PARAMETERS})
    units.update({n: u for n, u, _ in kernel.OUTPUTS})
    units.update({n: u for n, u, _, _ in kernel.CALCULATED})
    return units


def content_guid(paths, namespace=GUID_NAMESPACE):
    """A GUID that changes exactly when one of the files changes (reproducible builds)."""
    digest = hashlib.sha256()
    for path in paths:
        digest.update(Path(path).read_bytes())
    return str(uuid.uuid5(namespace, digest.hexdigest()))


def source_guid():
    """The structure FMU's GUID: from its sources, its documentation and this build code."""
    return content_guid([FMU_SRC / name for name in SOURCES] +
                        [FMU_SRC / "documentation" / "index.html.in", Path(__file__)])


# ----------------------------------------------------------------------------------------------
# Model description
# ----------------------------------------------------------------------------------------------

def complete_model_description(root, guid, variable_units, outputs, initial, units=UNITS,
                               types=TYPES):
    """Add what pythonfmu 0.7.0 leaves out: capability flags, UnitDefinitions, TypeDefinitions,
    a unit and declared type on every Real, and ModelStructure.

    ``variable_units``: Real variable name -> unit; ``outputs``: the outputs (none depends
    directly on an input); ``initial``: InitialUnknowns, name -> the knowns it depends on.
    """
    root.set("guid", "{" + guid + "}")
    # FMI 2.0 wants xs:dateTime in UTC as YYYY-MM-DDThh:mm:ssZ (pythonfmu writes +00:00)
    root.set("generationDateAndTime",
             datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"))
    cs = root.find("CoSimulation")
    for flag, value in (("needsExecutionTool", "false"),
                        ("canHandleVariableCommunicationStepSize", "true"),
                        ("canInterpolateInputs", "false"), ("canGetAndSetFMUstate", "true"),
                        ("canSerializeFMUstate", "true")):
        cs.set(flag, value)

    unit_defs = ET.Element("UnitDefinitions")
    for name, exponents in units.items():
        unit = ET.SubElement(unit_defs, "Unit", name=name)
        if exponents:
            ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in exponents.items()})
    type_defs = ET.Element("TypeDefinitions")
    type_of_unit = {}
    for name, (quantity, unit, minimum) in types.items():
        type_of_unit.setdefault(unit, name)
        st = ET.SubElement(type_defs, "SimpleType", name=name)
        attrib = {"unit": unit}
        if quantity:
            attrib["quantity"] = quantity
        if minimum is not None:
            attrib["min"] = minimum
        ET.SubElement(st, "Real", attrib)
    # FMI 2.0 order: CoSimulation, UnitDefinitions, TypeDefinitions, LogCategories, ...
    index = list(root).index(cs) + 1
    root.insert(index, unit_defs)
    root.insert(index + 1, type_defs)

    index_of = {}
    for i, sv in enumerate(root.find("ModelVariables").findall("ScalarVariable"), start=1):
        index_of[sv.get("name")] = i
        real = sv.find("Real")
        if real is not None:
            unit = variable_units[sv.get("name")]
            real.set("declaredType", type_of_unit[unit])
            real.set("unit", unit)

    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    out = ET.SubElement(structure, "Outputs")
    for name in sorted(outputs, key=index_of.get):
        ET.SubElement(out, "Unknown", index=str(index_of[name]), dependencies="")
    init = ET.SubElement(structure, "InitialUnknowns")
    for name in sorted(initial, key=index_of.get):
        deps = sorted(initial[name], key=index_of.get)
        ET.SubElement(init, "Unknown", index=str(index_of[name]),
                      dependencies=" ".join(str(index_of[d]) for d in deps))
    return root


def complete_structure_description(root, guid):
    """The structure FMU: outputs (from the state: no direct feedthrough, zero at t0) and the
    calculated parameters with the parameters they follow."""
    outputs = [name for name, _, _ in kernel.OUTPUTS]
    initial = {name: [] for name in outputs}
    initial.update({name: list(deps) for name, _, _, deps in kernel.CALCULATED})
    return complete_model_description(root, guid, variable_units(), outputs, initial)


def check_model_description(root):
    """Our own requirements on the description (beyond the schema): a list of problems."""
    problems = []
    declared = {u.get("name") for u in root.iter("Unit")}
    for sv in root.find("ModelVariables"):
        name = sv.get("name")
        for attr in ("description", "variability", "causality"):
            if not sv.get(attr):
                problems.append(f"variable {name} has no {attr}")
        real = sv.find("Real")
        if real is not None and real.get("unit") not in declared:
            problems.append(f"Real variable {name} has no declared unit")
    wanted = {str(i) for i, sv in enumerate(root.find("ModelVariables"), start=1)
              if sv.get("causality") in ("output", "calculatedParameter")}
    listed = {u.get("index") for u in root.find("ModelStructure/InitialUnknowns")}
    if wanted != listed:
        problems.append(f"InitialUnknowns lists {sorted(listed)}, expected {sorted(wanted)}")
    cs = root.find("CoSimulation")
    for flag, value in (("needsExecutionTool", "false"), ("canInterpolateInputs", "false"),
                        ("canHandleVariableCommunicationStepSize", "true"),
                        ("canGetAndSetFMUstate", "true"), ("canSerializeFMUstate", "true")):
        if cs.get(flag) != value:
            problems.append(f"CoSimulation {flag} should be {value}")
    return problems


# ----------------------------------------------------------------------------------------------
# Documentation (generated from the same tables, so it cannot drift from the interface)
# ----------------------------------------------------------------------------------------------

def interface_rows(root):
    """HTML table rows of every variable of a model description."""
    rows = []
    for sv in root.find("ModelVariables"):
        typed = next(iter(sv))
        cells = (f"<code>{sv.get('name')}</code>", sv.get("causality"), sv.get("variability"),
                 typed.tag, typed.get("unit", ""), typed.get("start", ""), sv.get("description"))
        rows.append("<tr>" + "".join(f"<td>{c if i == 0 else html.escape(c)}</td>"
                                     for i, c in enumerate(cells)) + "</tr>")
    return "\n".join(rows)


def documentation_html(root, template, extra=None):
    """A documentation page: ``template`` with @GUID@, @VERSION@, @INTERFACE_ROWS@ and the
    ``extra`` placeholders filled in."""
    values = {"@GUID@": root.get("guid"), "@VERSION@": root.get("version", ""),
              "@INTERFACE_ROWS@": interface_rows(root)}
    values.update(extra or {})
    for key, value in values.items():
        template = template.replace(key, value)
    return template


# ----------------------------------------------------------------------------------------------
# Build
# ----------------------------------------------------------------------------------------------

def _pretty(root):
    ET.indent(root, "  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _validate(path):
    from fmpy.validation import validate_fmu
    return list(validate_fmu(str(path)))


VDMCHECK = ROOT / "tools" / "vdmcheck" / "vdmcheck"


def vdmcheck_available():
    """VDMCheck2 needs java, and mvn unless its jars were fetched already."""
    fetched = (VDMCHECK.parent / "dist" / "vdmcheck2.jar").exists()
    return bool(shutil.which("java") and (fetched or shutil.which("mvn")))


def run_vdmcheck(path):
    """Problems VDMCheck2 reports for the FMU (none if it says "No errors found.")."""
    run = subprocess.run([str(VDMCHECK), str(path)], capture_output=True, text=True,
                         timeout=600)
    if run.returncode == 0 and "No errors found." in run.stdout:
        return []
    return [f"VDMCheck2: {(run.stdout + run.stderr).strip()}"]


def package(dest, sources, complete, documentation, data_dirs=(), validate=True,
            vdmcheck=False):
    """Build an FMU from fmu_src/: pythonfmu packages ``sources`` (the entry module first) and
    the ``data_dirs`` (copied into resources/), ``complete(root)`` finishes the model description,
    ``documentation(root)`` gives documentation/index.html; the result is checked (our rules,
    fmpy validate, optionally VDMCheck2) and only then replaces ``dest``. Raises SystemExit on
    problems; returns the path."""
    from pythonfmu.builder import FmuBuilder

    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="isofmu_build_") as tmp:
        tmp = Path(tmp)
        stage = tmp / "src"
        stage.mkdir()
        for name in sources:
            shutil.copy2(FMU_SRC / name, stage / name)
        for folder in data_dirs:
            shutil.copytree(folder, stage / Path(folder).name)
        raw = FmuBuilder.build_FMU(stage / sources[0], dest=tmp / "raw",
                                   project_files=[stage / n for n in sources[1:]] +
                                   [stage / Path(d).name for d in data_dirs],
                                   needsExecutionTool=False, canGetAndSetFMUstate=True,
                                   canSerializeFMUstate=True)
        with zipfile.ZipFile(raw) as zin:
            root = ET.fromstring(zin.read("modelDescription.xml"))
            complete(root)
            problems = check_model_description(root)
            candidate = tmp / dest.name
            with zipfile.ZipFile(candidate, "w", zipfile.ZIP_DEFLATED) as zout:
                for item in zin.infolist():
                    if item.filename == "modelDescription.xml" or "__pycache__" in item.filename:
                        continue
                    zout.writestr(item, zin.read(item.filename))
                zout.writestr("modelDescription.xml", _pretty(root))
                zout.writestr("documentation/index.html", documentation(root))
        if validate:
            problems += _validate(candidate)
            if vdmcheck and not problems:
                if vdmcheck_available():
                    problems += run_vdmcheck(candidate)
                else:
                    print(f"{candidate.name}: VDMCheck2 skipped (it needs java and mvn)",
                          file=sys.stderr)
        if problems:
            raise SystemExit(f"{candidate.name}: {len(problems)} problem(s):\n  "
                             + "\n  ".join(str(p) for p in problems))
        tmp_dest = dest.with_suffix(".fmu.part")
        shutil.copyfile(candidate, tmp_dest)
        os.replace(tmp_dest, dest)  # never leave a half-written FMU behind
    return dest


def build(dest=DEFAULT_FMU, validate=True, vdmcheck=False):
    """Build, complete and validate the structure FMU; returns the path."""
    template = (FMU_SRC / "documentation" / "index.html.in").read_text("utf-8")
    guid = source_guid()
    return package(dest, SOURCES, lambda root: complete_structure_description(root, guid),
                   lambda root: documentation_html(root, template), validate=validate,
                   vdmcheck=vdmcheck)


def is_stale(path=DEFAULT_FMU, expected=None):
    """True if the FMU is missing or was built from other sources than the current ones
    (its GUID is not ``expected``, by default the structure FMU's)."""
    path = Path(path)
    if not path.exists():
        return True
    try:
        with zipfile.ZipFile(path) as z:
            guid = ET.fromstring(z.read("modelDescription.xml")).get("guid")
    except (zipfile.BadZipFile, KeyError, ET.ParseError):
        return True
    return guid != "{" + (expected or source_guid()) + "}"


def ensure_built(path=DEFAULT_FMU, which="structure", expected=None):
    """Build the FMU (``which``: "structure" or "source", whose GUID is ``expected``) in a
    separate process if it is missing or stale (pythonfmu imports the slave module into the
    building interpreter; simulation must not share it)."""
    if is_stale(path, expected):
        dest = "--dest" if which == "structure" else "--source-dest"
        subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--only", which, dest,
                        str(path)], check=True)
    return Path(path)


def main(argv=None):
    from .build_source import DEFAULT_SOURCE_FMU, build_source
    parser = argparse.ArgumentParser(
        description="Build, complete and validate dist/IsolatedStructureEquipment.fmu and the "
                    "system example's dist/GroundMotionSource.fmu.")
    parser.add_argument("--dest", default=str(DEFAULT_FMU), help="structure FMU to write")
    parser.add_argument("--source-dest", default=str(DEFAULT_SOURCE_FMU),
                        help="GroundMotionSource FMU to write")
    parser.add_argument("--only", choices=("structure", "source"), help="build just one")
    parser.add_argument("--no-validate", action="store_true", help="skip fmpy validate")
    parser.add_argument("--vdmcheck", action="store_true", help="also run VDMCheck2")
    args = parser.parse_args(argv)
    if args.only != "source":
        path = build(args.dest, validate=not args.no_validate, vdmcheck=args.vdmcheck)
        print(f"built and validated {path}")
    if args.only != "structure":
        path = build_source(args.source_dest, validate=not args.no_validate,
                            vdmcheck=args.vdmcheck)
        print(f"built and validated {path}")


if __name__ == "__main__":
    main()

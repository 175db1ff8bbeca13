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
_TYPE_OF_UNIT = {"kg": "Mass", "N/m": "Stiffness", "N.s/m": "Damping", "m": "Displacement",
                 "m/s": "Velocity", "m/s2": "Acceleration", "N": "Force",
                 "rad/s": "AngularFrequency", "1": "Ratio"}


def variable_units():
    """Unit of every Real variable, by name (from the kernel's tables)."""
    units = {"ground_acceleration": "m/s2", "newmark_gamma": "1", "newmark_beta": "1"}
    units.update({n: u for n, _, u, _ in kernel.PHYSICAL_PARAMETERS})
    units.update({n: u for n, u, _ in kernel.OUTPUTS})
    units.update({n: u for n, u, _, _ in kernel.CALCULATED})
    return units


def source_guid():
    """A GUID that changes exactly when the FMU's sources change (reproducible builds)."""
    digest = hashlib.sha256()
    for name in SOURCES:
        digest.update((FMU_SRC / name).read_bytes())
    digest.update(Path(__file__).read_bytes())
    return str(uuid.uuid5(GUID_NAMESPACE, digest.hexdigest()))


# ----------------------------------------------------------------------------------------------
# Model description
# ----------------------------------------------------------------------------------------------

def complete_model_description(root, guid):
    """Add units, types, model structure and capability flags to pythonfmu's description."""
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
    for name, exponents in UNITS.items():
        unit = ET.SubElement(unit_defs, "Unit", name=name)
        if exponents:
            ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in exponents.items()})
    type_defs = ET.Element("TypeDefinitions")
    for name, (quantity, unit, minimum) in TYPES.items():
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

    units = variable_units()
    variables = root.find("ModelVariables").findall("ScalarVariable")
    index_of = {}
    for i, sv in enumerate(variables, start=1):
        index_of[sv.get("name")] = i
        real = sv.find("Real")
        if real is not None:
            unit = units[sv.get("name")]
            real.set("declaredType", _TYPE_OF_UNIT[unit])
            real.set("unit", unit)

    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    outputs = ET.SubElement(structure, "Outputs")
    initial = ET.SubElement(structure, "InitialUnknowns")
    for name, _, _ in kernel.OUTPUTS:  # absolute accelerations come from the state: no input
        ET.SubElement(outputs, "Unknown", index=str(index_of[name]), dependencies="")
        ET.SubElement(initial, "Unknown", index=str(index_of[name]), dependencies="")
    for name, _, _, deps in kernel.CALCULATED:
        ET.SubElement(initial, "Unknown", index=str(index_of[name]),
                      dependencies=" ".join(str(index_of[d]) for d in sorted(deps, key=index_of.get)))
    return root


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

def documentation_html(root):
    """documentation/index.html: the template in fmu_src/documentation with the interface table."""
    rows = []
    for sv in root.find("ModelVariables"):
        typed = next(iter(sv))
        cells = (f"<code>{sv.get('name')}</code>", sv.get("causality"), sv.get("variability"),
                 typed.tag, typed.get("unit", ""), typed.get("start", ""), sv.get("description"))
        rows.append("<tr>" + "".join(f"<td>{c if i == 0 else html.escape(c)}</td>"
                                     for i, c in enumerate(cells)) + "</tr>")
    template = (FMU_SRC / "documentation" / "index.html.in").read_text(encoding="utf-8")
    return (template.replace("@GUID@", root.get("guid"))
            .replace("@VERSION@", root.get("version", ""))
            .replace("@INTERFACE_ROWS@", "\n".join(rows)))


# ----------------------------------------------------------------------------------------------
# Build
# ----------------------------------------------------------------------------------------------

def _pretty(root):
    ET.indent(root, "  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def _validate(path):
    from fmpy.validation import validate_fmu
    return list(validate_fmu(str(path)))


def build(dest=DEFAULT_FMU, validate=True):
    """Build, complete and validate the FMU; returns the path. Raises SystemExit on problems."""
    from pythonfmu.builder import FmuBuilder

    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="isofmu_build_") as tmp:
        tmp = Path(tmp)
        stage = tmp / "src"
        stage.mkdir()
        for name in SOURCES:
            shutil.copy2(FMU_SRC / name, stage / name)
        raw = FmuBuilder.build_FMU(stage / "isofmu_slave.py", dest=tmp / "raw",
                                   project_files=[stage / n for n in SOURCES[1:]],
                                   needsExecutionTool=False, canGetAndSetFMUstate=True,
                                   canSerializeFMUstate=True)
        with zipfile.ZipFile(raw) as zin:
            root = ET.fromstring(zin.read("modelDescription.xml"))
            complete_model_description(root, source_guid())
            problems = check_model_description(root)
            candidate = tmp / f"{MODEL_NAME}.fmu"
            with zipfile.ZipFile(candidate, "w", zipfile.ZIP_DEFLATED) as zout:
                for item in zin.infolist():
                    if item.filename == "modelDescription.xml" or "__pycache__" in item.filename:
                        continue
                    zout.writestr(item, zin.read(item.filename))
                zout.writestr("modelDescription.xml", _pretty(root))
                zout.writestr("documentation/index.html", documentation_html(root))
        if validate:
            problems += _validate(candidate)
        if problems:
            raise SystemExit(f"{candidate.name}: {len(problems)} problem(s):\n  "
                             + "\n  ".join(str(p) for p in problems))
        tmp_dest = dest.with_suffix(".fmu.part")
        shutil.copyfile(candidate, tmp_dest)
        os.replace(tmp_dest, dest)  # never leave a half-written FMU behind
    return dest


def is_stale(path=DEFAULT_FMU):
    """True if the FMU is missing or was built from other sources than the current ones."""
    path = Path(path)
    if not path.exists():
        return True
    try:
        with zipfile.ZipFile(path) as z:
            guid = ET.fromstring(z.read("modelDescription.xml")).get("guid")
    except (zipfile.BadZipFile, KeyError, ET.ParseError):
        return True
    return guid != "{" + source_guid() + "}"


def ensure_built(path=DEFAULT_FMU):
    """Build the FMU in a separate process if it is missing or stale (pythonfmu imports the
    slave module into the building interpreter; simulation must not share it)."""
    if is_stale(path):
        subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--dest", str(path)],
                       check=True)
    return Path(path)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dest", default=str(DEFAULT_FMU), help="FMU file to write")
    parser.add_argument("--no-validate", action="store_true", help="skip fmpy validate")
    args = parser.parse_args(argv)
    path = build(args.dest, validate=not args.no_validate)
    print(f"built and validated {path}")


if __name__ == "__main__":
    main()

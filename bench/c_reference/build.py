#!/usr/bin/env python3
"""Build the hand-written C reference FMU IsolatedStructureEquipmentC.fmu (benchmark baseline).

    python bench/c_reference/build.py [--dest DIR] [--source-fmu FMU]

Compiles isolated_structure_equipment.c with gcc (-O2 -shared -fPIC, FMI 2.0 headers from the
installed fmpy) and packages DIR/IsolatedStructureEquipmentC.fmu (default DIR: dist/bench) with
binaries/linux64/IsolatedStructureEquipmentC.so and a modelDescription.xml derived from the
Python FMU's (default dist/IsolatedStructureEquipment.fmu): same variables and value
references, modelIdentifier/modelName IsolatedStructureEquipmentC, its own GUID (compiled into
the binary, checked by fmi2Instantiate), and capability flags of what the C code implements.

Before building it checks that the variable table of the C source (VARS) matches the Python
FMU's model description (names, value references, types, causalities, start values), so the
baseline cannot silently drift from the FMU it is compared with. The result is validated with
fmpy and loaded once (fmi2GetVersion). Exits non-zero with a one-line message on any failure.
"""

import argparse
import datetime
import hashlib
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SOURCE = HERE / "isolated_structure_equipment.c"
MODEL_ID = "IsolatedStructureEquipmentC"
DEFAULT_DEST = ROOT / "dist" / "bench"
DEFAULT_SOURCE_FMU = ROOT / "dist" / "IsolatedStructureEquipment.fmu"
GUID_NAMESPACE = uuid.UUID("0f3c2d6e-8a41-4b7e-9c55-2e1d7a9b3c48")

_TYPES = {"REAL": "Real", "INTEGER": "Integer", "BOOLEAN": "Boolean"}
_CAUSALITIES = {"INPUT": "input", "PARAMETER": "parameter", "OUTPUT": "output",
                "CALCULATED": "calculatedParameter"}
_ROW = re.compile(r'^\s*\{(\d+),\s*"([^"]+)",\s*T_(\w+),\s*C_(\w+),\s*([^}]+)\},\s*$')


class BuildError(Exception):
    """A failure; its message is the one line printed before exiting."""


def fmi2_include_dir():
    try:
        import fmpy
    except ImportError:
        raise BuildError("fmpy is not installed (its c-code/ holds the FMI 2.0 headers)") from None
    inc = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (inc / "fmi2Functions.h").is_file():
        raise BuildError(f"no fmi2Functions.h in {inc}")
    return inc


def c_variable_table(source_text):
    """[(vr, name, type, causality, start)] from the VARS rows of the C source."""
    rows = []
    for line in source_text.splitlines():
        m = _ROW.match(line)
        if m:
            vr, name, typ, caus, start = m.groups()
            if typ not in _TYPES or caus not in _CAUSALITIES:
                raise BuildError(f"{SOURCE.name}: unknown type/causality in row {line.strip()}")
            start = start.strip()
            rows.append((int(vr), name, _TYPES[typ], _CAUSALITIES[caus],
                         None if start == "NAN" else float(start)))
    if not rows:
        raise BuildError(f"{SOURCE.name}: no rows of the VARS table found")
    return rows


def fmu_variable_table(root):
    rows = []
    for sv in root.find("ModelVariables"):
        typ = next(iter(sv)).tag
        start = next(iter(sv)).get("start")
        if start is not None:
            start = {"true": 1.0, "false": 0.0}.get(start, None) if typ == "Boolean" \
                else float(start)
        rows.append((int(sv.get("valueReference")), sv.get("name"), typ, sv.get("causality"),
                     start))
    return rows


def check_interface(c_rows, md_rows, source_fmu):
    md_by_vr = {r[0]: r for r in md_rows}
    if len(md_by_vr) != len(md_rows):
        raise BuildError(f"{source_fmu}: value references are not unique")
    c_by_vr = {r[0]: r for r in c_rows}
    for vr in sorted(set(md_by_vr) | set(c_by_vr)):
        a, b = c_by_vr.get(vr), md_by_vr.get(vr)
        if a is None or b is None:
            raise BuildError(f"value reference {vr} exists only in "
                             f"{SOURCE.name if b is None else source_fmu}")
        if a[1:4] != b[1:4]:
            raise BuildError(f"value reference {vr}: C source has {a[1:4]}, {source_fmu} has "
                             f"{b[1:4]}")
        # start values: only variables with a start in the FMU (inputs and parameters)
        if b[4] is not None and a[4] != b[4]:
            raise BuildError(f"{b[1]} (value reference {vr}): start {a[4]!r} in the C source, "
                             f"{b[4]!r} in {source_fmu}")


def derived_model_description(root, guid):
    """The Python FMU's model description, re-labelled for the C FMU."""
    root.set("modelName", MODEL_ID)
    root.set("guid", guid)
    root.set("generationTool", "hand-written C (bench/c_reference/build.py)")
    root.set("generationDateAndTime",
             datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"))
    root.set("description", "Hand-written C reference (benchmark baseline) of "
             + (root.get("description") or "IsolatedStructureEquipment")
             + "; always Newmark-beta (the integrator parameter is ignored)")
    cs = root.find("CoSimulation")
    if cs is None or root.find("ModelExchange") is not None:
        raise BuildError("source model description is not a pure Co-Simulation FMU")
    for child in list(cs):  # e.g. SourceFiles of the source FMU: not ours
        cs.remove(child)
    cs.attrib.clear()
    cs.attrib.update({
        "modelIdentifier": MODEL_ID,
        "needsExecutionTool": "false",
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        "canRunAsynchronuously": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "false",
        "canSerializeFMUstate": "false",
        "providesDirectionalDerivative": "false",
    })
    return root


def default_step_size(root):
    de = root.find("DefaultExperiment")
    if de is None or de.get("stepSize") is None:
        return 0.02
    return float(de.get("stepSize"))


def compile_so(out, guid, step, inc):
    gcc = shutil.which("gcc")
    if gcc is None:
        raise BuildError("gcc not found on PATH")
    cmd = [gcc, "-O2", "-shared", "-fPIC", "-std=c99", "-Wall", "-Wextra", "-Werror",
           "-fvisibility=hidden", f"-I{inc}", f'-DMODEL_GUID="{guid}"',
           f"-DDEFAULT_STEP_SIZE={step!r}", "-o", str(out), str(SOURCE), "-lm"]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:
        first = next((ln for ln in run.stderr.splitlines() if "error" in ln),
                     run.stderr.strip().splitlines()[0] if run.stderr.strip() else "")
        raise BuildError(f"gcc failed (exit {run.returncode}): {first}")


def smoke_test(so):
    import ctypes
    try:
        lib = ctypes.CDLL(str(so))
        lib.fmi2GetVersion.restype = ctypes.c_char_p
        version = lib.fmi2GetVersion()
    except (OSError, AttributeError) as err:
        raise BuildError(f"the compiled library cannot be loaded: {err}") from None
    if version != b"2.0":
        raise BuildError(f"fmi2GetVersion() returned {version!r}, expected b'2.0'")


def build(dest=DEFAULT_DEST, source_fmu=DEFAULT_SOURCE_FMU):
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        raise BuildError(f"only linux64 is supported (this is {sys.platform}/"
                         f"{platform.machine()})")
    source_fmu = Path(source_fmu)
    try:
        with zipfile.ZipFile(source_fmu) as z:
            md_bytes = z.read("modelDescription.xml")
    except (OSError, zipfile.BadZipFile, KeyError) as err:
        raise BuildError(f"cannot read modelDescription.xml of {source_fmu}: {err}") from None
    try:
        root = ET.fromstring(md_bytes)
    except ET.ParseError as err:
        raise BuildError(f"{source_fmu}: modelDescription.xml: {err}") from None
    source_text = SOURCE.read_text(encoding="utf-8")
    check_interface(c_variable_table(source_text), fmu_variable_table(root), source_fmu)

    # GUID: from the C source and the source FMU's interface (not its GUID or date)
    digest = hashlib.sha256(source_text.encode())
    for sv in root.find("ModelVariables"):
        digest.update(ET.tostring(sv))
    guid = "{" + str(uuid.uuid5(GUID_NAMESPACE, digest.hexdigest())) + "}"
    step = default_step_size(root)
    md = derived_model_description(root, guid)
    inc = fmi2_include_dir()

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / f"{MODEL_ID}.fmu"
    with tempfile.TemporaryDirectory(prefix="isofmu_cref_") as tmp:
        tmp = Path(tmp)
        so = tmp / f"{MODEL_ID}.so"
        compile_so(so, guid, step, inc)
        smoke_test(so)
        ET.indent(md, "  ")
        md_text = ET.tostring(md, encoding="UTF-8", xml_declaration=True)
        fmu_tmp = tmp / f"{MODEL_ID}.fmu"
        with zipfile.ZipFile(fmu_tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr("modelDescription.xml", md_text)
            z.write(so, f"binaries/linux64/{MODEL_ID}.so")
        from fmpy.validation import validate_fmu
        problems = validate_fmu(str(fmu_tmp))
        if problems:
            raise BuildError(f"fmpy validate: {len(problems)} problem(s): "
                             + " | ".join(p.replace("\n", " ") for p in problems))
        # replace the old FMU atomically (same file system: copy beside it, then rename)
        part = target.with_name(target.name + ".part")
        shutil.copyfile(fmu_tmp, part)
        os.replace(part, target)
    return target


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dest", default=str(DEFAULT_DEST),
                    help="output directory (default: dist/bench)")
    ap.add_argument("--source-fmu", default=str(DEFAULT_SOURCE_FMU),
                    help="Python FMU whose interface is copied "
                         "(default: dist/IsolatedStructureEquipment.fmu)")
    args = ap.parse_args(argv)
    try:
        target = build(args.dest, args.source_fmu)
    except BuildError as err:
        print(f"build.py: error: {err}", file=sys.stderr)
        sys.exit(1)
    except Exception as err:  # anything unexpected: still one line
        print(f"build.py: error: unexpected {type(err).__name__}: {err}", file=sys.stderr)
        sys.exit(1)
    print(target)


if __name__ == "__main__":
    main()

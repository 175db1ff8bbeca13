#!/usr/bin/env python3
"""Build the hand-written C reference FMU IsolatedStructureEquipmentC.fmu (benchmark baseline).

    python bench/c_reference/build.py [--dest DIR]

Compiles isolated_structure_equipment.c with gcc (-O2 -shared -fPIC, FMI 2.0 headers from the
installed fmpy) and packages DIR/IsolatedStructureEquipmentC.fmu (default DIR: dist/bench) with
binaries/linux64/IsolatedStructureEquipmentC.so. The C code keeps no copy of the interface: its
``interface.h`` (value references, VARS) is generated from the structure FMU's interface table
(isofmu.c_header), and its modelDescription.xml is written from the same table by the same code
as the Python FMU's (isofmu.model_description), with modelIdentifier IsolatedStructureEquipmentC,
its own GUID (compiled into the binary, checked by fmi2Instantiate) and the capability flags of
what the C code implements. The result is validated with fmpy and loaded once
(fmi2GetVersion). Exits non-zero with a one-line message on any failure.
"""

import argparse
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
SOURCE = HERE / "isolated_structure_equipment.c"
MODEL_ID = "IsolatedStructureEquipmentC"
DEFAULT_DEST = ROOT / "dist" / "bench"
GUID_NAMESPACE = uuid.UUID("0f3c2d6e-8a41-4b7e-9c55-2e1d7a9b3c48")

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


C_CO_SIMULATION = {
    "needsExecutionTool": "false", "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "false", "maxOutputDerivativeOrder": "0",
    "canRunAsynchronuously": "false", "canBeInstantiatedOnlyOncePerProcess": "false",
    "canNotUseMemoryManagementFunctions": "true", "canGetAndSetFMUstate": "false",
    "canSerializeFMUstate": "false", "providesDirectionalDerivative": "false"}


def model_description_of(guid):
    """The structure FMU's interface, labelled for the C FMU (same writer, other flags)."""
    from pythonfmu import Fmi2Slave
    from isofmu import __version__, model_description
    from isofmu.fmus import METADATA, STRUCTURE
    return model_description.write(
        STRUCTURE.variables, model_name=MODEL_ID, guid=guid, version=__version__,
        description="Hand-written C reference (benchmark baseline) of "
                    f"{STRUCTURE.table.DESCRIPTION}; always Newmark-beta (the integrator "
                    "parameter is ignored)",
        default_experiment=STRUCTURE.table.DEFAULT_EXPERIMENT, co_simulation=C_CO_SIMULATION,
        log_categories=Fmi2Slave.log_categories,
        generation_tool="hand-written C (bench/c_reference/build.py)", metadata=METADATA)


def compile_so(out, guid, step, inc, generated):
    gcc = shutil.which("gcc")
    if gcc is None:
        raise BuildError("gcc not found on PATH")
    cmd = [gcc, "-O2", "-shared", "-fPIC", "-std=c99", "-Wall", "-Wextra", "-Werror",
           "-fvisibility=hidden", f"-I{inc}", f"-I{generated}", f'-DMODEL_GUID="{guid}"',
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


def build(dest=DEFAULT_DEST):
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        raise BuildError(f"only linux64 is supported (this is {sys.platform}/"
                         f"{platform.machine()})")
    from isofmu.c_header import header
    from isofmu.fmus import STRUCTURE
    source_text = SOURCE.read_text(encoding="utf-8")
    interface_h = header(STRUCTURE.variables, "ISOFMU_INTERFACE_H")
    # GUID: from the C source and the interface it is compiled with
    digest = hashlib.sha256((source_text + interface_h).encode())
    guid = "{" + str(uuid.uuid5(GUID_NAMESPACE, digest.hexdigest())) + "}"
    step = STRUCTURE.table.DEFAULT_EXPERIMENT["stepSize"]
    md = model_description_of(guid.strip("{}"))
    inc = fmi2_include_dir()

    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    target = dest / f"{MODEL_ID}.fmu"
    with tempfile.TemporaryDirectory(prefix="isofmu_cref_") as tmp:
        tmp = Path(tmp)
        so = tmp / f"{MODEL_ID}.so"
        (tmp / "interface.h").write_text(interface_h, encoding="utf-8")
        compile_so(so, guid, step, inc, tmp)
        smoke_test(so)
        from isofmu.model_description import to_bytes
        md_text = to_bytes(md)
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
    args = ap.parse_args(argv)
    try:
        target = build(args.dest)
    except BuildError as err:
        print(f"build.py: error: {err}", file=sys.stderr)
        sys.exit(1)
    except Exception as err:  # anything unexpected: still one line
        print(f"build.py: error: unexpected {type(err).__name__}: {err}", file=sys.stderr)
        sys.exit(1)
    print(target)


if __name__ == "__main__":
    main()

"""The native FMU's binaries/win64 DLL, exercised and not just produced.

The build cross-compiles the native FMU's C sources with Debian's gcc-mingw-w64-x86-64
(x86_64-w64-mingw32-gcc) into binaries/win64/IsolatedStructureEquipmentNative.dll. Here:

* the DLL exports the fmi2 functions only (the same ones as the linux64 .so) and imports
  nothing but Windows' own KERNEL32.dll and msvcrt.dll (libgcc is linked statically);
* isofmu/interop/fmi_host.c record, cross-compiled with the same compiler, loads the DLL under
  Wine (Debian wine64), runs El Centro scaled to 3.4155 m/s2 with the first-order hold, and prints
  its peaks; they equal those of the linux64 binary driven by isofmu.engine.runner.FmuRunner with
  isofmu.inputs.motion.step_inputs(..., "linear") to 1e-12 relative;
* without the cross compiler the build still makes a valid linux64 FMU and says on stderr, in
  one line, that win64 was skipped;
* the native ground-motion source's DLL reads its record from a Windows resource URI under Wine.

Skipped (with the reason) where the cross compiler or Wine is missing. The first Wine start
initialises a fresh prefix (WINEPREFIX: a temporary folder), which takes several seconds.
"""

import os
import re
import shutil
import subprocess
import sys
import time
import zipfile

import fmpy
import numpy as np
import pytest

from helpers import ELCENTRO, ROOT
from isofmu.packaging import build
from isofmu.packaging.fmus import NATIVE
from isofmu.fmu.sampler import Record
from isofmu.inputs.motion import step_inputs
from isofmu.engine.runner import FmuRunner
from isofmu.interop.check import HOST_SOURCE, fmi_headers
from reference import HANDBOOK_PGA

MINGW = "x86_64-w64-mingw32-gcc"
OBJDUMP = "x86_64-w64-mingw32-objdump"
H = 0.02
RTOL = 1e-12
#: the peaks the host prints: the absolute accelerations and the base displacement, both as
#: the outputs at the communication points and as the FMU's running peaks
OUTPUTS = ("equipment.acceleration", "structure.acceleration", "base.acceleration",
           "base.displacement", "equipment.peak_acceleration", "structure.peak_acceleration",
           "base.peak_acceleration", "base.peak_displacement")
CASES = {
    "isolated": {},
    "fixed_base": {"fixed_base": True},
    "newmark": {"integrator": 2, "substeps": 3},
    # the nonlinear bearing laws (bearings.c): events, Taylor segments, Newton iterations
    "lead_rubber": {"bearing.model": 2, "bearing.stiffness": 2.546e7,
                    "bearing.post_yield_ratio": 0.1, "bearing.yield_force": 2.196e5},
    "friction_pendulum": {"bearing.model": 4, "bearing.friction_coefficient": 0.05,
                          "bearing.radius": 1.5523},
    "sliding_newmark": {"bearing.model": 3, "integrator": 2, "bearing.stick_stiffness": 5e8},
    "bouc_wen": {"bearing.model": 5, "bearing.stiffness": 2.546e7, "bearing.post_yield_ratio": 0.1,
                 "bearing.yield_force": 2.196e5, "bearing.bouc_wen_n": 2.0},
}
#: the DLLs every Windows has: the FMU's DLL may import these only
SYSTEM_DLLS = {"kernel32.dll", "msvcrt.dll"}


def _wine():
    """wine64 on PATH, else Debian's /usr/lib/wine/wine64, else wine; None if there is none."""
    for candidate in ("wine64", "/usr/lib/wine/wine64", "wine"):
        found = shutil.which(candidate)
        if found:
            return found
    return None


WINE = _wine()

needs_mingw = pytest.mark.skipif(shutil.which(MINGW) is None or shutil.which(OBJDUMP) is None,
                                 reason=f"needs {MINGW} and {OBJDUMP} "
                                        "(Debian: apt-get install gcc-mingw-w64-x86-64)")
needs_wine = pytest.mark.skipif(WINE is None, reason="needs Wine (Debian: apt-get install wine64)")
pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


def windows_path(path):
    """The Wine (Windows) name of a local path: Wine maps drive Z: to /."""
    return "Z:" + str(path).replace("/", "\\")


@pytest.fixture(scope="module")
def native_fmu(tmp_path_factory):
    dest = tmp_path_factory.mktemp("native_win") / f"{NATIVE.model_name}.fmu"
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--only", "native", "--dest",
                    str(dest)], check=True, cwd=ROOT)
    return dest


@pytest.fixture(scope="module")
def unzipped(native_fmu, tmp_path_factory):
    folder = tmp_path_factory.mktemp("native_win_unzipped")
    with zipfile.ZipFile(native_fmu) as z:
        z.extractall(folder)
    return folder


@pytest.fixture(scope="module")
def dll(unzipped):
    path = unzipped / "binaries" / "win64" / f"{NATIVE.model_name}.dll"
    assert path.is_file(), "the native FMU has no binaries/win64 DLL"
    return path


def objdump(path):
    return subprocess.run([OBJDUMP, "-p", str(path)], capture_output=True, text=True,
                          check=True).stdout


def dll_exports(text):
    """The names of objdump -p's "[Ordinal/Name Pointer] Table"."""
    table = text.split("[Ordinal/Name Pointer] Table", 1)[1]
    names = []
    for line in table.splitlines()[1:]:
        m = re.match(r"\s+\[\s*\d+\]\s+(\S+)\s*$", line)
        if not m:
            break
        names.append(m.group(1))
    return names


@needs_mingw
def test_the_win64_dll_exports_the_fmi2_functions_only(dll, unzipped):
    text = objdump(dll)
    assert "file format pei-x86-64" in text
    exports = dll_exports(text)
    assert exports and all(n.startswith("fmi2") for n in exports), exports
    so = unzipped / "binaries" / "linux64" / f"{NATIVE.model_name}.so"
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                        check=True).stdout.split()
    assert sorted(exports) == sorted(n for n in nm if n.startswith("fmi2"))
    imports = re.findall(r"DLL Name: (\S+)", text)
    assert imports and {n.lower() for n in imports} <= SYSTEM_DLLS, imports


def test_without_the_cross_compiler_the_build_skips_win64_in_one_line(tmp_path, monkeypatch,
                                                                      capsys):
    monkeypatch.setitem(build.NATIVE_PLATFORMS, "win64",
                        ("no-such-x86_64-w64-mingw32-gcc",) + build.NATIVE_PLATFORMS["win64"][1:])
    path = build.build(NATIVE, tmp_path / f"{NATIVE.model_name}.fmu")  # validated with fmpy
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "binaries/win64 skipped" in err[0], err
    with zipfile.ZipFile(path) as z:
        binaries = [n for n in z.namelist() if n.startswith("binaries/")]
    assert binaries == [f"binaries/linux64/{NATIVE.model_name}.so"]


# -- the DLL under Wine ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def win_host(tmp_path_factory):
    exe = tmp_path_factory.mktemp("win_host") / "fmi_host.exe"
    subprocess.run([MINGW, "-O2", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror",
                    "-static-libgcc", "-D__USE_MINGW_ANSI_STDIO=1", f"-I{fmi_headers()}", "-o",
                    str(exe), str(HOST_SOURCE)], check=True)
    return exe


@pytest.fixture(scope="module")
def wine_env(tmp_path_factory):
    """A fresh Wine prefix, initialised once (timed), its wineserver ended afterwards. (No
    persistent wineserver -p: Wine's background processes would then keep the captured pipes
    of every run open.)"""
    prefix = tmp_path_factory.mktemp("wineprefix")
    env = dict(os.environ, WINEPREFIX=str(prefix), WINEDEBUG="-all",
               WINEDLLOVERRIDES="mscoree,mshtml=")  # no Mono/Gecko installer on first start
    env.pop("DISPLAY", None)
    t0 = time.monotonic()
    boot = subprocess.run([WINE, "cmd", "/c", "exit"], env=env, capture_output=True,
                          text=True, timeout=300)
    elapsed = time.monotonic() - t0
    print(f"wine prefix initialised in {elapsed:.1f} s (rc {boot.returncode})")
    yield env
    server = shutil.which("wineserver") or "/usr/lib/wine/wineserver64"
    if os.path.exists(server):  # this prefix's server only (it would quit 3 s later anyway)
        subprocess.run([server, "-k"], env=env, capture_output=True, timeout=60)


def linux64_peaks(fmu, params):
    data = np.loadtxt(ELCENTRO, delimiter=",", skiprows=1)
    t, a = data[:, 0], data[:, 1]
    scale = HANDBOOK_PGA / np.max(np.abs(a))
    inputs = step_inputs(Record(H, list(a * scale)), t[:-1], "linear")
    with FmuRunner(fmu) as r:
        y = r.run(inputs, H, list(OUTPUTS), params=params)
    return np.max(np.abs(y), axis=0), scale


@needs_mingw
@needs_wine
@pytest.mark.parametrize("case", sorted(CASES))
def test_win64_under_wine_equals_linux64_on_el_centro(case, native_fmu, unzipped, dll, win_host,
                                                      wine_env):
    md = fmpy.read_model_description(str(native_fmu))
    variables = {v.name: v for v in md.modelVariables}
    reference, scale = linux64_peaks(native_fmu, CASES[case])
    params = [f"{variables[n].type[0].lower()}:{variables[n].valueReference}="
              f"{int(v) if isinstance(v, bool) else v}" for n, v in CASES[case].items()]
    args = [WINE, str(win_host), "record", windows_path(unzipped), md.coSimulation.modelIdentifier,
            md.guid, windows_path(ELCENTRO), repr(float(scale)), repr(H),
            str(variables["ground_acceleration"].valueReference),
            str(variables["ground_acceleration_slope"].valueReference),
            ",".join(str(variables[n].valueReference) for n in OUTPUTS)] + params
    t0 = time.monotonic()
    run = subprocess.run(args, env=wine_env, capture_output=True, text=True, timeout=300)
    elapsed = time.monotonic() - t0
    assert run.returncode == 0, (run.returncode, run.stdout, run.stderr)
    assert run.stdout.splitlines()[-1] == "host: unloaded cleanly", run.stdout
    assert "0 warnings, 0 log messages" in run.stdout, run.stdout
    printed = dict(re.findall(r"^peak (\d+) (\S+)$", run.stdout, re.M))
    win = np.array([float(printed[str(variables[n].valueReference)]) for n in OUTPUTS])
    rel = np.abs(win - reference) / np.where(reference > 0, reference, 1.0)  # fixed base: x_b = 0
    print(f"{case}: win64 under Wine in {elapsed:.2f} s; max relative peak difference "
          f"win64 vs linux64 {rel.max():.3g}")
    assert np.all(reference[:3] > 0)
    assert np.all(rel <= RTOL), dict(zip(OUTPUTS, rel))
    # the running peaks cover every substep: at least the communication points' maximum
    assert np.all(win[4:] >= win[:4])


@needs_mingw
@needs_wine
def test_the_native_source_dll_reads_its_record_under_wine(native_source_fmu, win_host, wine_env,
                                                           tmp_path):
    """GroundMotionSourceNative's DLL finds resources/record.json from a Windows resource URI
    (file:///Z:/...: source.c's record_path) and plays the whole record: initialisation and 2688
    steps return fmi2OK. Without the record, initialisation fails with fmi2Error (exit 3): the
    smoke run's success is the record read."""
    path, _ = native_source_fmu
    md = fmpy.read_model_description(str(path))
    folder = tmp_path / "source"
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
        assert "binaries/win64/GroundMotionSourceNative.dll" in z.namelist()
    args = [WINE, str(win_host), "smoke", windows_path(folder), md.coSimulation.modelIdentifier,
            md.guid, "0.0", repr(2688 * H), repr(H)]
    run = subprocess.run(args, env=wine_env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, (run.stdout, run.stderr)
    assert "call fmi2ExitInitializationMode: fmi2OK" in run.stdout
    assert "call fmi2DoStep x2688: fmi2OK" in run.stdout
    assert run.stdout.splitlines()[-1] == "host: unloaded cleanly"
    (folder / "resources" / "record.json").unlink()
    run = subprocess.run(args, env=wine_env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 3, (run.stdout, run.stderr)
    assert "call fmi2ExitInitializationMode: fmi2Error" in run.stdout

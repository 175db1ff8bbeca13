"""Every compliance check available here, on any FMI 2.0 or 3.0 FMU (ours or another's), for
each interface it has (Co-Simulation, Model Exchange).

``check(fmu)`` returns one ``Result`` per check (``passed``, ``failed``, ``skipped`` with the
reason, ``n/a`` when the check does not apply to this FMU, ``error`` when the checker itself
could not run), in the style of fmpy's ``validate_fmu``; ``isofmu check FMU…`` prints them as one
table, writes JUnit XML (``--junit FILE``), GitHub annotations (``--annotations``, or whenever
GITHUB_ACTIONS is set) and exits with ``exit_code``: 0 no check failed, 1 a check failed (with
``--strict`` also: one was skipped), 2 usage or a checker that could not run. The checks:

* ``fmpy validate``: fmpy's ``validate_fmu`` (schema and model-description rules, FMI 2.0 and
  3.0), 0 problems.
* ``VDMCheck2``: the INTO-CPS FMI 2.0 static semantics (a checkout's ``tools/vdmcheck`` with java,
  and Maven on first use; or ISOFMU_VDMCHECK2, its script or jar); n/a on FMI 3.0.
* ``VDMCheck3``: the same for FMI 3.0 (not on Maven Central: ISOFMU_VDMCHECK3 or VDMCheck3.sh on
  PATH, built from INTO-CPS-Association/FMI-VDM-Model); n/a on FMI 2.0.
* ``fmutool -check``: fmu-manipulation-toolbox's schema and semantic checks (FMI 2.0 and 3.0).
* ``C smoke run CS`` / ``C smoke run ME``: ``fmi_host.c smoke`` (isofmu's one C host, compiled
  once with gcc, cached by the hash of its source and the FMI headers) with the Face of the
  FMU's version and interface (n/a without that interface) instantiates the FMU from its
  unzipped folder (binaries/linux64 for FMI 2.0, binaries/x86_64-linux for 3.0), initialises
  it, runs the whole default experiment (or ``stop_time``/``step``: co-simulation steps, or
  explicit Euler with event handling for Model Exchange), terminates and frees it; it passes
  when every call returned OK and the host exited with 0. A pythonfmu FMU gets the running
  Python's shared libpython preloaded and PYTHONHOME set (its binary embeds CPython).
* ``reference results``: where the FMU ships a result (the Reference-FMUs'
  ``extra/org.fmi-standard.fmi-ls-ref/<model>_out.csv``; ``<model>_ref.csv`` or ``_out.csv``
  next to it, with ``_in.csv`` and ``_ref.opt`` of the FMI Cross-Check layout, as ``isofmu
  export-crosscheck`` writes), fmpy simulates it over the reference's times (co-simulation if
  it has it, else Model Exchange with CVode) and fmpy's cross-check ``validate_result`` compares
  the two; n/a where none ships.

No FMU is loaded into this process: each tool runs in its own, with ``timeout`` seconds, so a
crashing or hanging FMU is one failed check.
"""

import hashlib
import importlib.util
import json
import math
import os
import platform
import re
import shutil
import signal
import subprocess
import sys
import sysconfig
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

PASSED, FAILED, SKIPPED, NOT_APPLICABLE, ERROR = "passed", "failed", "skipped", "n/a", "error"
HOST_SOURCE = Path(__file__).with_name("fmi_host.c")  # the smoke run; the tests' csv and record
TIMEOUT = 600  # s, for each external tool unless Options says otherwise
#: exit codes of ``isofmu check`` (``exit_code``)
EXIT_OK, EXIT_FAILED, EXIT_COULD_NOT_RUN = 0, 1, 2


@dataclass(frozen=True)
class Result:
    """The outcome of one check: its name, passed/failed/skipped/n/a/error and a one-line detail
    (the problems, or why it was skipped); ``seconds`` it took."""
    check: str
    status: str
    detail: str = ""
    seconds: float = 0.0


@dataclass(frozen=True)
class Options:
    """``timeout``: seconds for each external tool; ``stop_time``, ``step``: the smoke run's
    (default: the FMU's default experiment)."""
    timeout: float = TIMEOUT
    stop_time: float = None
    step: float = None


class NotAnFmu(Exception):
    """The file is no FMU this module can read (no zip, no or a broken modelDescription.xml)."""


@dataclass(frozen=True)
class Fmu:
    """What the checks need of an FMU file: its path, members, parsed model description, FMI
    major version (2 or 3), the model identifiers of its interfaces and its GUID/token."""
    path: Path
    names: frozenset
    root: ET.Element
    version: int
    identifiers: dict  # {"CS": id, "ME": id} of the interfaces it has
    token: str

    @classmethod
    def read(cls, path):
        path = Path(path)
        try:
            with zipfile.ZipFile(path) as z:
                names = frozenset(z.namelist())
                if "modelDescription.xml" not in names:
                    raise NotAnFmu("the zip has no modelDescription.xml at its top (not an FMU)")
                data = z.read("modelDescription.xml")
        except (zipfile.BadZipFile, OSError) as err:
            raise NotAnFmu(f"not a readable zip file ({err})") from None
        try:
            root = ET.fromstring(data)
        except ET.ParseError as err:
            raise NotAnFmu(f"modelDescription.xml is not well-formed XML ({err})") from None
        version = root.get("fmiVersion") or ""
        if root.tag != "fmiModelDescription" or not re.match(r"^[23]\.", version):
            raise NotAnFmu(f"modelDescription.xml: root <{root.tag}> fmiVersion "
                           f"{version or 'missing'!r} (expected fmiModelDescription of FMI 2.0 "
                           "or 3.0)")
        identifiers = {}
        for kind, tag in (("CS", "CoSimulation"), ("ME", "ModelExchange")):
            element = root.find(tag)
            if element is not None:
                identifiers[kind] = element.get("modelIdentifier") or ""
        major = int(version[0])
        token = root.get("guid" if major == 2 else "instantiationToken") or ""
        return cls(path, names, root, major, identifiers, token)


def _summarise(problems, what="problem"):
    """The first problem and how many there are, in one line."""
    first = " ".join(str(problems[0]).split())
    more = f" ({len(problems)} {what}s)" if len(problems) > 1 else ""
    return first + more


# -- fmpy validate -----------------------------------------------------------------------------

def check_fmpy(fmu, opts):
    from fmpy.validation import validate_fmu
    try:
        problems = list(validate_fmu(str(fmu.path)))
    except Exception as err:  # fmpy raises on what it cannot read at all
        return FAILED, f"fmpy could not read it: {err}"
    if problems:
        return FAILED, _summarise(problems)
    return PASSED, "0 problems"


# -- VDMCheck2 and VDMCheck3 ------------------------------------------------------------------

_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def _vdm_command(tool):
    """(command list, None) of VDMCheck2/3, or (None, why it is not here)."""
    env = os.environ.get(f"ISOFMU_{tool.upper()}")
    if env:
        path = Path(env)
        if not path.is_file():
            return None, f"ISOFMU_{tool.upper()}={env} is not a file"
        if path.suffix == ".jar":
            if not shutil.which("java"):
                return None, "needs java (not on PATH)"
            return ["java", "-jar", str(path)], None
        return [str(path)], None
    if tool == "VDMCheck3":
        exe = shutil.which("VDMCheck3.sh")
        if exe and shutil.which("java"):
            return [exe], None
        return None, ("no FMI 3.0 static checker here: VDMCheck3 is not on Maven Central; "
                      "build it from INTO-CPS-Association/FMI-VDM-Model and set "
                      "ISOFMU_VDMCHECK3 to its VDMCheck3.sh")
    from ..packaging import build
    if build.VDMCHECK is None:
        return None, ("needs a checkout's tools/vdmcheck (not in an installed wheel) or "
                      "ISOFMU_VDMCHECK2 (vdmcheck2.jar)")
    if not shutil.which("java"):
        return None, "needs java (not on PATH)"
    if not build.vdmcheck_available():
        return None, "needs mvn to fetch VDMCheck2 from Maven Central (not on PATH)"
    return [str(build.VDMCHECK)], None


def _vdmcheck(tool, version, fmu, opts):
    if fmu.version != version:
        return NOT_APPLICABLE, f"an FMI {version}.0 checker; this FMU is FMI {fmu.version}.0"
    command, why = _vdm_command(tool)
    if command is None:
        return SKIPPED, why
    path = str(fmu.path.resolve())
    try:
        run = subprocess.run(command + [path], capture_output=True, text=True,
                             timeout=opts.timeout)
    except subprocess.TimeoutExpired:
        return FAILED, f"{tool} did not finish in {opts.timeout:g} s"
    if tool == "VDMCheck2" and len(command) == 1:  # the checkout's script fetches on first use
        from ..packaging import build
        if not (build.VDMCHECK.parent / "dist" / "vdmcheck2.jar").exists():
            return SKIPPED, "fetching VDMCheck2 with mvn failed (offline?)"
    out = _ANSI.sub("", (run.stdout + run.stderr).strip())
    if run.returncode == 0 and re.search(r"^(.*: )?No errors found\.$", out, re.M):
        return PASSED, "No errors found."
    text = out.split(": ", 1)[1] if out.startswith(path + ": ") else out
    lines = [line.strip() for line in text.splitlines()
             if line.strip() and not line.strip().startswith("http")
             and line.strip() != "Errors found." and not line.strip().startswith("at ")]
    return FAILED, _summarise(lines or [f"exit code {run.returncode} without a message"])


def check_vdmcheck2(fmu, opts):
    return _vdmcheck("VDMCheck2", 2, fmu, opts)


def check_vdmcheck3(fmu, opts):
    return _vdmcheck("VDMCheck3", 3, fmu, opts)


# -- fmutool -check ----------------------------------------------------------------------------

#: fmutool's own summaries of the errors it logged before
_FMUTOOL_SUMMARY = re.compile(r"This FMU does not validate|semantic error\(s\) against|"
                              r"-check: \d+ error\(s\) found")


def _fmutool_command():
    if importlib.util.find_spec("fmu_manipulation_toolbox") is not None:
        return [sys.executable, "-m", "fmu_manipulation_toolbox"]
    exe = shutil.which("fmutool")
    return [exe] if exe else None


def check_fmutool(fmu, opts):
    command = _fmutool_command()
    if command is None:
        return SKIPPED, "fmu-manipulation-toolbox is not installed (pip install " \
                        "fmu-manipulation-toolbox)"
    with tempfile.TemporaryDirectory(prefix="isofmu-fmutool-") as cwd:  # it may leave files
        try:
            run = subprocess.run(command + ["-input", str(fmu.path.resolve()), "-check"],
                                 capture_output=True, text=True, timeout=opts.timeout, cwd=cwd)
        except subprocess.TimeoutExpired:
            return FAILED, f"fmutool did not finish in {opts.timeout:g} s"
    lines = (run.stdout + run.stderr).splitlines()
    errors = [line.split("|", 1)[1].strip() for line in lines
              if line.startswith(("ERROR", "FATAL")) and "|" in line]
    problems = [e for e in errors if not _FMUTOOL_SUMMARY.search(e)] or errors
    if run.returncode != 0 or problems:
        if not problems:
            tail = [line for line in lines if line.strip()][-1:] or ["no output"]
            problems = [f"exit code {run.returncode}: {tail[0]}"]
        return FAILED, _summarise(problems, "error")
    said = [line.split("|", 1)[1].strip() for line in lines if "|" in line]
    compliant = re.compile(r"This FMU seems to be compliant with (FMI-\d+(?:\.\d+)*)")
    version = [m.group(1) for s in said for m in [compliant.match(s)] if m]
    return PASSED, (f"compliant with {version[0]}, " if version else "") + "no semantic error"


# -- the C smoke run ---------------------------------------------------------------------------

def fmi_headers():
    """The folder of fmpy's copies of the FMI headers (what fmi_host.c is written against)."""
    import fmpy
    return Path(fmpy.__file__).parent / "c-code"


def _cache_folder():
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    for folder in (Path(base) / "isofmu",
                   Path(tempfile.gettempdir()) / f"isofmu-cache-{os.getuid()}"):
        try:
            folder.mkdir(parents=True, exist_ok=True)
            if os.access(folder, os.W_OK | os.X_OK):
                return folder
        except OSError:
            continue
    return Path(tempfile.mkdtemp(prefix="isofmu-cache-"))


def fmi_host():
    """The compiled C host (built once per source and header version); ``LookupError``
    without gcc, ``RuntimeError`` when it does not compile."""
    headers = fmi_headers()
    digest = hashlib.sha256(HOST_SOURCE.read_bytes())
    for name in ("fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "fmi3FunctionTypes.h",
                 "fmi3PlatformTypes.h"):
        digest.update((headers / name).read_bytes())
    exe = _cache_folder() / f"fmi_host-{digest.hexdigest()[:16]}"
    if exe.is_file() and os.access(exe, os.X_OK):
        return exe
    gcc = shutil.which("gcc")
    if gcc is None:
        raise LookupError("needs gcc (not on PATH) to compile the C host")
    tmp = exe.with_name(f"{exe.name}.{os.getpid()}.tmp")
    build = subprocess.run([gcc, "-std=c99", "-O1", "-Wall", "-I", str(headers), "-o", str(tmp),
                            str(HOST_SOURCE), "-ldl", "-lm"], capture_output=True, text=True,
                           timeout=120)
    if build.returncode != 0:
        tmp.unlink(missing_ok=True)
        raise RuntimeError(f"compiling the C host failed: {build.stderr.strip()}")
    os.replace(tmp, exe)  # atomic: concurrent checks never run a half-written host
    return exe


def libpython():
    """The shared CPython library of this interpreter (what a pythonfmu binary needs
    preloaded), or None when this Python is linked statically."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    for name in (sysconfig.get_config_var("INSTSONAME"), sysconfig.get_config_var("LDLIBRARY")):
        if name and (libdir / name).is_file():
            return libdir / name
    return None


def platform_folder(version):
    """binaries/<this> of an FMI 2.0 or 3.0 FMU on this machine (Linux only)."""
    if version == 2:
        return "linux64" if sys.maxsize > 2 ** 32 else "linux32"
    machine = {"amd64": "x86_64", "arm64": "aarch64", "i686": "x86", "i386": "x86"}.get(
        platform.machine().lower(), platform.machine().lower())
    return f"{machine}-linux"


#: the most steps a smoke run takes (a DefaultExperiment of 1e308 s in 1e-308 s steps would be
#: no run at all, 1e12 steps a "hang" after the timeout)
MAX_SMOKE_STEPS = 1e7


def experiment(root, opts=Options()):
    """(start, stop, step, how they were chosen) of a run: the DefaultExperiment's unless
    ``opts`` gives them; without a stop time 1 s after the start, without a step 1/500 of the
    time span (fmpy's defaults). Raises ValueError with what is wrong."""
    exp = root.find("DefaultExperiment")
    get = (lambda key: exp.get(key)) if exp is not None else (lambda key: None)
    said = []

    def value(key):
        text = get(key)
        try:
            return float(text) if text is not None else None
        except ValueError:
            raise ValueError(f"DefaultExperiment {key}={text!r} is not a number") from None

    start = value("startTime") or 0.0
    stop = opts.stop_time if opts.stop_time is not None else value("stopTime")
    if stop is None:
        stop = start + 1.0
        said.append("no stopTime: 1 s")
    elif opts.stop_time is not None:
        said.append("--stop-time")
    step = opts.step if opts.step is not None else value("stepSize")
    if step is None:
        step = (stop - start) / 500
        said.append("no stepSize: 1/500 of the span")
    elif opts.step is not None:
        said.append("--step")
    if not all(math.isfinite(x) for x in (start, stop, step)):
        raise ValueError(f"start {start:g}, stop {stop:g} and step {step:g} must be finite")
    if not stop > start:
        raise ValueError(f"stop time {stop:g} is not after the start time {start:g}")
    if not step > 0:
        raise ValueError(f"step size {step:g} is not positive")
    if (stop - start) / step > MAX_SMOKE_STEPS:  # the C host counts steps in a long
        raise ValueError(f"{(stop - start) / step:.3g} steps of {step:g} s from {start:g} to "
                         f"{stop:g} s: more than a smoke run takes ({MAX_SMOKE_STEPS:.0e}); "
                         "give --stop-time/--step")
    return start, stop, step, f" ({', '.join(said)})" if said else ""


def _binary_problem(fmu, identifier, folder):
    if f"binaries/{folder}/{identifier}.so" in fmu.names:
        return None
    others = sorted({n.split("/")[1] for n in fmu.names
                     if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[1]})
    if others:
        return SKIPPED, f"no binary for {folder} here (it has {', '.join(others)})"
    return FAILED, f"has no binary binaries/{folder}/{identifier}.so (and none for any platform)"


def _smoke(kind, fmu, opts):
    name, tag = {"CS": ("co-simulation", "CoSimulation"),
                 "ME": ("Model Exchange", "ModelExchange")}[kind]
    if kind not in fmu.identifiers:
        return NOT_APPLICABLE, f"not a {name} FMU (no {tag} element)"
    if not sys.platform.startswith("linux"):
        return SKIPPED, "the smoke run runs on Linux only"
    identifier = fmu.identifiers[kind]
    if not identifier:
        return FAILED, f"the {name} element has no modelIdentifier"
    folder = platform_folder(fmu.version)
    problem = _binary_problem(fmu, identifier, folder)
    if problem:
        return problem
    try:
        start, stop, step, chosen = experiment(fmu.root, opts)
    except ValueError as err:
        return FAILED, str(err)
    face = [f"--face=fmi{fmu.version}{kind.lower()}"]
    if kind == "ME" and fmu.version == 2:
        derivatives = fmu.root.findall("ModelStructure/Derivatives/Unknown")
        try:
            nz = int(fmu.root.get("numberOfEventIndicators") or 0)
        except ValueError:
            return FAILED, ("numberOfEventIndicators="
                            f"{fmu.root.get('numberOfEventIndicators')!r} is not an integer")
        face += [f"--nx={len(derivatives)}", f"--nz={nz}"]
    env = {k: v for k, v in os.environ.items()
           if k not in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH")}
    note = ""
    if "pythonfmu" in (fmu.root.get("generationTool") or "").lower():
        lib = libpython()
        if lib is None:
            return SKIPPED, ("a pythonfmu FMU needs a shared libpython to preload; this "
                             "Python is linked statically")
        env.update(LD_PRELOAD=str(lib), PYTHONHOME=sys.base_prefix, PYTHONDONTWRITEBYTECODE="1")
        note = f"; pythonfmu: LD_PRELOAD={lib.name}, PYTHONHOME={sys.base_prefix}"
    try:
        host = fmi_host()
    except LookupError as err:
        return SKIPPED, str(err)
    except RuntimeError as err:
        return ERROR, str(err)
    with tempfile.TemporaryDirectory(prefix="isofmu-smoke-") as unzipped:
        try:
            with zipfile.ZipFile(fmu.path) as z:
                z.extractall(unzipped)  # zipfile keeps every member below the folder
        except (zipfile.BadZipFile, OSError, EOFError, NotImplementedError) as err:
            return FAILED, f"cannot unzip it ({err})"
        binary = Path(unzipped) / "binaries" / folder / f"{identifier}.so"
        binary.chmod(binary.stat().st_mode | 0o700)
        try:
            run = subprocess.run([str(host), "smoke", unzipped, identifier, fmu.token,
                                  repr(start), repr(stop), repr(step), *face],
                                 capture_output=True, text=True, timeout=opts.timeout, env=env,
                                 cwd=unzipped)
        except subprocess.TimeoutExpired as err:
            said = (err.stdout or b"").decode(errors="replace").splitlines()
            last = f" (its last line: {said[-1]!r})" if said else ""
            return FAILED, (f"the smoke run did not finish in {opts.timeout:g} s: killed, the "
                            f"FMU hangs or is too slow{last}{note}")
    lines = run.stdout.splitlines()
    calls = [line.removeprefix("call ") for line in lines if line.startswith("call ")]
    ok = tuple(f": fmi{fmu.version}{s}" for s in ("OK",)) + (": an instance", ": done")
    bad = [c for c in calls if not c.endswith(ok)]
    host_said = [line.removeprefix("host: ") for line in lines if line.startswith("host: ")]
    if run.returncode == 0 and not bad:
        steps = next((m.group(1) for h in host_said for m in [re.match(r"(\d+) steps in", h)]
                      if m), "?")
        extra = [h for h in host_said if h.startswith(("the FMU ended", "Model Exchange"))]
        solver = "explicit Euler " if kind == "ME" else ""
        return PASSED, (f"{solver}{steps} steps of {step:g} s from {start:g} to {stop:g} s"
                        f"{chosen}, all {len(calls)} calls OK"
                        + "".join(f"; {e}" for e in extra) + note)
    if run.returncode < 0:
        try:
            why = f"the host was killed by {signal.Signals(-run.returncode).name}"
        except ValueError:
            why = f"the host was killed by signal {-run.returncode}"
    else:
        why = f"exit code {run.returncode}"
    errors = run.stderr.splitlines()
    said = bad or [line for line in errors if line.startswith("host:")][-1:]
    if run.returncode < 0 and not bad:  # where it crashed: after the last line it wrote
        said = [f"its last line was {(lines or ['none'])[-1]!r}"]
    logs = [line for line in errors if line.strip() and not line.startswith("host:")]
    detail = "; ".join(said[:1] + logs[-1:]) or "no output"
    return FAILED, f"{why}: {detail}{note}"


def check_smoke_cs(fmu, opts):
    return _smoke("CS", fmu, opts)


def check_smoke_me(fmu, opts):
    return _smoke("ME", fmu, opts)


# -- reference results -------------------------------------------------------------------------

#: where the Reference-FMUs (v0.0.41) keep the result of the default experiment in the FMU
LS_REF = "extra/org.fmi-standard.fmi-ls-ref/"


def reference_files(fmu):
    """(reference csv, input csv or None, options file or None, where) the FMU ships, or
    None: the FMU's own LS_REF<model>_out.csv, else <stem>_ref.csv or <stem>_out.csv beside
    it (FMI Cross-Check layout: <stem>_in.csv and <stem>_ref.opt beside them)."""
    beside = fmu.path.parent
    stem = fmu.path.stem
    for name in (f"{stem}_ref.csv", f"{stem}_out.csv"):
        if (beside / name).is_file():
            inp, opt = beside / f"{stem}_in.csv", beside / f"{stem}_ref.opt"
            return (beside / name, inp if inp.is_file() else None,
                    opt if opt.is_file() else None, name)
    inside = sorted(n for n in fmu.names if n.startswith(LS_REF) and n.endswith("_out.csv"))
    if inside:
        return inside[0], None, None, f"{inside[0]} in the FMU"
    return None


_SIMULATE = r"""
import json, sys
import fmpy, numpy
from fmpy.util import read_csv
a = json.loads(sys.argv[1])
result = fmpy.simulate_fmu(a["fmu"], fmi_type=a["fmi_type"], start_time=a["start"],
                           stop_time=a["stop"], output_interval=a["interval"],
                           input=read_csv(a["input"]) if a["input"] else None,
                           output=a["outputs"], relative_tolerance=a["rtol"])
numpy.save(a["out"], result, allow_pickle=False)
"""


def read_result(path):
    """(structured array of the numeric columns, names of the others) of a result CSV: a
    header line 'time,<name>...', then rows; true/false are Booleans; space-separated numbers
    an array variable's elements (columns name[1], name[2], ...); a column with any other text
    (strings, binaries) is left out. Raises ValueError."""
    import csv
    import numpy as np
    with open(path, newline="", encoding="utf-8") as f:
        rows = [row for row in csv.reader(f) if row]
    if len(rows) < 3 or rows[0][0].strip() != "time":
        raise ValueError("expected a header 'time,<variable>...' and 2 rows or more")
    head = [h.strip() for h in rows[0]]
    if any(len(row) != len(head) for row in rows[1:]):
        raise ValueError(f"a row has not the header's {len(head)} columns")
    columns, dtypes, left_out = [], [], []
    for j, name in enumerate(head):
        cells = [row[j].strip() for row in rows[1:]]
        if set(cells) <= {"true", "false"}:
            columns.append([c == "true" for c in cells])
            dtypes.append((name, np.bool_))
            continue
        try:
            values = [[float(x) for x in c.split()] for c in cells]
            width = {len(v) for v in values}
            if len(width) != 1 or 0 in width:
                raise ValueError
            for k in range(width.pop()):
                columns.append([v[k] for v in values])
                dtypes.append((name if len(values[0]) == 1 else f"{name}[{k + 1}]", np.float64))
        except ValueError:
            if j == 0:
                raise ValueError("a time is not a number") from None
            left_out.append(name)
    return np.array(list(zip(*columns)), dtype=dtypes), left_out


def _flatten(result):
    """fmpy's result with an array variable's columns as name[1], name[2], ... (1-based, as
    read_result names them)."""
    import numpy as np
    columns, dtypes = [], []
    for name in result.dtype.names:
        values = result[name].reshape(len(result), -1)
        for k in range(values.shape[1]):
            columns.append(values[:, k])
            dtypes.append((name if result[name].ndim == 1 else f"{name}[{k + 1}]",
                           values.dtype))
    out = np.empty(len(result), dtype=dtypes)
    for (name, _), column in zip(dtypes, columns):
        out[name] = column
    return out


def check_reference(fmu, opts):
    found = reference_files(fmu)
    if found is None:
        return NOT_APPLICABLE, (f"no reference result ships ({LS_REF}<model>_out.csv in the "
                                f"FMU, {fmu.path.stem}_ref.csv or _out.csv beside it)")
    ref, inp, opt, where = found
    import numpy as np
    from fmpy.cross_check import validate_result
    from fmpy.util import read_ref_opt_file
    with tempfile.TemporaryDirectory(prefix="isofmu-ref-") as tmp:
        if isinstance(ref, str):  # a member of the FMU
            with zipfile.ZipFile(fmu.path) as z:
                (Path(tmp) / "ref.csv").write_bytes(z.read(ref))
            ref = Path(tmp) / "ref.csv"
        try:
            reference, left_out = read_result(ref)
        except (ValueError, UnicodeDecodeError) as err:
            return FAILED, f"{where}: not a readable result ({err})"
        names = list(reference.dtype.names)
        if len(names) < 2:
            return SKIPPED, f"{where}: no numeric column to compare ({', '.join(left_out)})"
        t = reference["time"]
        settings = read_ref_opt_file(str(opt)) if opt else {}
        start = float(settings.get("StartTime", t[0]))
        stop = float(settings.get("StopTime", t[-1]))
        interval = float(settings.get("StepSize", np.min(np.diff(t)) if len(t) > 1 else 0))
        if not interval > 0:
            interval = (stop - start) / 500
        kind = "CoSimulation" if "CS" in fmu.identifiers else "ModelExchange"
        known = {v.get("name") for v in fmu.root.findall("ModelVariables/*")}
        variables = list(dict.fromkeys(re.sub(r"\[\d+\]$", "", n) for n in names[1:]))
        unknown = [v for v in variables if v not in known]  # a reference of another version
        variables = [v for v in variables if v in known]
        if not variables:
            return FAILED, f"{where}: no column names a variable of this FMU ({', '.join(unknown)})"
        names = ["time"] + [n for n in names[1:] if re.sub(r"\[\d+\]$", "", n) in variables]
        reference = reference[names]
        args = {"fmu": str(fmu.path.resolve()), "fmi_type": kind, "start": start, "stop": stop,
                "interval": interval, "input": str(inp) if inp else None,
                "outputs": variables, "rtol": float(settings.get("RelTol", 1e-6)),
                "out": str(Path(tmp) / "result.npy")}
        try:
            run = subprocess.run([sys.executable, "-c", _SIMULATE, json.dumps(args)],
                                 capture_output=True, text=True, timeout=opts.timeout)
        except subprocess.TimeoutExpired:
            return FAILED, f"fmpy's {kind} run did not finish in {opts.timeout:g} s"
        if run.returncode != 0:
            said = [line for line in run.stderr.splitlines() if line.strip()][-1:] or \
                   [f"exit code {run.returncode}"]
            return FAILED, f"fmpy's {kind} run for {where} failed: {said[0]}"
        result = np.load(args["out"], allow_pickle=False)
    result = _flatten(result)
    t_res = result["time"]  # the grid's rounding is no missing end: within 1e-6 of a step
    t_start = max(start, t_res[0]) if abs(t_res[0] - start) <= 1e-6 * interval else start
    t_stop = min(stop, t_res[-1]) if abs(t_res[-1] - stop) <= 1e-6 * interval else stop
    problem = validate_result(result=result, reference=reference, t_start=t_start,
                              t_stop=t_stop)
    if problem:
        return FAILED, f"{where}: {problem} (fmpy {kind}, cross-check band)"
    note = f"; not compared (not numbers): {', '.join(left_out)}" if left_out else ""
    note += f"; not variables of this FMU: {', '.join(unknown)}" if unknown else ""
    return PASSED, (f"{', '.join(names[1:])} within the cross-check band of {where} "
                    f"(fmpy {kind}, {start:g} to {stop:g} s every {interval:g} s){note}")


CHECKS = {
    "fmpy validate": check_fmpy,
    "VDMCheck2": check_vdmcheck2,
    "VDMCheck3": check_vdmcheck3,
    "fmutool -check": check_fmutool,
    "C smoke run CS": check_smoke_cs,
    "C smoke run ME": check_smoke_me,
    "reference results": check_reference,
}
#: the one row of an FMU whose model description cannot be read (no other check runs on it)
READ_CHECK = "modelDescription.xml"


def check(fmu, checks=None, opts=Options()):
    """One ``Result`` per check (all of ``CHECKS`` unless ``checks`` names some) on the FMU
    file ``fmu``; a single failed ``READ_CHECK`` when it has no readable model description. A
    check that raises is an ``error`` with the exception as its detail."""
    t0 = time.perf_counter()
    try:
        info = Fmu.read(fmu)
    except NotAnFmu as err:
        return [Result(READ_CHECK, FAILED, str(err), time.perf_counter() - t0)]
    results = []
    for name in checks or CHECKS:
        t0 = time.perf_counter()
        try:
            status, detail = CHECKS[name](info, opts)
        except Exception as err:  # noqa: BLE001  (a checker's own failure: it could not run)
            status, detail = ERROR, f"{type(err).__name__}: {err}"
        results.append(Result(name, status, " ".join(str(detail).split()),
                              time.perf_counter() - t0))
    return results


def exit_code(results_by_fmu, strict=False):
    """EXIT_FAILED if a check failed (``strict``: or was skipped), else EXIT_COULD_NOT_RUN if a
    checker could not run, else EXIT_OK."""
    statuses = {r.status for rs in results_by_fmu.values() for r in rs}
    if FAILED in statuses or (strict and SKIPPED in statuses):
        return EXIT_FAILED
    if ERROR in statuses:
        return EXIT_COULD_NOT_RUN
    return EXIT_OK


# -- reporting ---------------------------------------------------------------------------------

def labels(fmus):
    """{fmu: its shortest distinct name}: the file name, or as many of its last folders as it
    takes to tell same-named FMUs apart (a/BouncingBall.fmu, b/BouncingBall.fmu)."""
    parts = {fmu: Path(os.path.abspath(fmu)).parts for fmu in fmus}
    out = {}
    for fmu, p in parts.items():
        for n in range(1, len(p) + 1):
            label = "/".join(p[-n:])
            if sum("/".join(q[-n:]) == label for q in parts.values()) == 1:
                break
        out[fmu] = label
    return out


def format_table(results_by_fmu, width=150):
    """One table: FMU, check, result, detail (cut to ``width`` characters)."""
    names = labels(results_by_fmu)
    rows = [(names[fmu], r.check, r.status, r.detail if len(r.detail) <= width
             else r.detail[:width - 1] + "…")
            for fmu, results in results_by_fmu.items() for r in results]
    head = ("FMU", "check", "result", "detail")
    widths = [max(len(x[i]) for x in rows + [head]) for i in range(3)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(head, widths)) + "  " + head[3]]
    lines.append("  ".join("-" * w for w in widths) + "  " + "-" * len(head[3]))
    lines += ["  ".join(c.ljust(w) for c, w in zip(row, widths)) + "  " + row[3]
              for row in rows]
    return "\n".join(lines)


def _escape(text, property=False):
    """GitHub workflow-command escaping (data: %, CR, LF; properties also : and ,)."""
    text = str(text).replace("%", "%25").replace("\r", "%0D").replace("\n", "%0A")
    return text.replace(":", "%3A").replace(",", "%2C") if property else text


def annotations(results_by_fmu, strict=False):
    """GitHub Actions workflow commands, one line per failed, could-not-run or skipped check:
    ``::error file=<fmu>,title=isofmu check: <check>::<detail>`` (skipped: ``::warning``,
    ``::error`` with ``strict``)."""
    names = labels(results_by_fmu)
    lines = []
    for fmu, results in results_by_fmu.items():
        for r in results:
            if r.status in (FAILED, ERROR) or (r.status == SKIPPED and strict):
                level = "error"
            elif r.status == SKIPPED:
                level = "warning"
            else:
                continue
            what = {FAILED: "failed", ERROR: "could not run", SKIPPED: "skipped"}[r.status]
            lines.append(f"::{level} file={_escape(fmu, True)},"
                         f"title={_escape(f'isofmu check {names[fmu]}: {r.check} {what}', True)}"
                         f"::{_escape(r.detail)}")
    return lines


def junit_xml(results_by_fmu, strict=False):
    """JUnit XML: one testsuite per FMU (named by ``labels``: unique), one testcase per check
    (failure/skipped with the detail as its message; a could-not-run check an error; n/a a
    passed case saying so in system-out; ``strict``: a skipped check is a failure), as bytes."""
    names = labels(results_by_fmu)
    suites = ET.Element("testsuites", name="isofmu check")
    totals = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}

    def failing(r):
        return r.status == FAILED or (strict and r.status == SKIPPED)

    for fmu, results in results_by_fmu.items():
        counts = {"tests": len(results),
                  "failures": sum(failing(r) for r in results),
                  "errors": sum(r.status == ERROR for r in results),
                  "skipped": sum(r.status == SKIPPED and not strict for r in results)}
        suite = ET.SubElement(suites, "testsuite", name=names[fmu],
                              **{k: str(v) for k, v in counts.items()},
                              time=f"{sum(r.seconds for r in results):.3f}")
        ET.SubElement(ET.SubElement(suite, "properties"), "property", name="path",
                      value=str(fmu))
        classname = "isofmu.check." + re.sub(r"[^A-Za-z0-9_]+", "_",
                                             names[fmu].removesuffix(".fmu"))
        for r in results:
            case = ET.SubElement(suite, "testcase", name=r.check, classname=classname,
                                 time=f"{r.seconds:.3f}")
            if failing(r):
                message = r.detail if r.status == FAILED else f"skipped (--strict): {r.detail}"
                ET.SubElement(case, "failure", message=message, type=r.status).text = message
            elif r.status == ERROR:
                ET.SubElement(case, "error", message=r.detail, type="could not run").text = \
                    r.detail
            elif r.status == SKIPPED:
                ET.SubElement(case, "skipped", message=r.detail)
            elif r.status == NOT_APPLICABLE:
                ET.SubElement(case, "system-out").text = f"not applicable: {r.detail}"
        for k in totals:
            totals[k] += counts[k]
    suites.attrib.update({k: str(v) for k, v in totals.items()})
    ET.indent(suites)
    return ET.tostring(suites, encoding="utf-8", xml_declaration=True) + b"\n"

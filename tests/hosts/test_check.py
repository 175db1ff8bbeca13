"""``isofmu check FMU…`` (isofmu.interop.check): every compliance check available here on any FMU.

Our four FMUs and a tiny FMI 2.0 and 3.0 FMU written here (tiny_fmu.py: CS and ME, ME only)
pass every check (or skip one with a reason only where its tool is missing here); broken
copies and variants compiled from our own native sources fail the checks that should catch
them with exit code 1 and a message naming the fault; ``--junit`` writes JUnit XML whose counts
match the table; a bad argument exits 2 with one line.
"""

import math
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import pytest

import tiny_fmu
from helpers import ROOT
from isofmu.interop import check as chk

NAMES = ("IsolatedStructureEquipment", "GroundMotionSource", "IsolatedStructureEquipmentNative",
         "GroundMotionSourceNative")
CHECKS = list(chk.CHECKS)
ROW = re.compile(r"^(\S+\.fmu)\s{2,}(.+?)\s{2,}(passed|failed|skipped|n/a|error)\s{2,}(.*)$")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """The four FMUs, built once into a folder of their own (in a separate process)."""
    assert shutil.which("gcc"), "gcc is needed for the native FMU and the C host"
    folder = tmp_path_factory.mktemp("check_fmus")
    subprocess.run([sys.executable, str(ROOT / "build_fmu.py"), "--dest-dir", str(folder)],
                   check=True, cwd=ROOT, capture_output=True)
    paths = {name: folder / f"{name}.fmu" for name in NAMES}
    assert all(p.is_file() for p in paths.values())
    return paths


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """The CLI's environment: a private cache folder (the C host is compiled there once)."""
    return {**os.environ, "XDG_CACHE_HOME": str(tmp_path_factory.mktemp("cache"))}


def isofmu_check(env, *args):
    run = subprocess.run([sys.executable, "-m", "isofmu", "check", *map(str, args)],
                         capture_output=True, text=True, env=env, timeout=1200)
    rows = [ROW.match(line).groups() for line in run.stdout.splitlines() if ROW.match(line)]
    return run, rows


def rewrite(src, dest, md=lambda text: text, keep=lambda name: True):
    """A copy of the FMU src with its model description changed by md and only the members
    keep accepts."""
    with zipfile.ZipFile(src) as zi, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zo:
        for info in zi.infolist():
            if not keep(info.filename):
                continue
            data = zi.read(info)
            if info.filename == "modelDescription.xml":
                new = md(data.decode("utf-8"))
                assert new != data.decode("utf-8"), "the model description did not change"
                data = new.encode("utf-8")
            zo.writestr(info, data)
    return dest


def vdmcheck_expected():
    """What VDMCheck2 gives here: it runs where java is (and mvn or its fetched jars)."""
    from isofmu.packaging import build
    if build.vdmcheck_available():
        return "run"
    if os.environ.get("ISOFMU_REQUIRE_VDMCHECK"):
        pytest.fail("VDMCheck2 needs java and mvn, and CI requires it")
    return "skipped"


def junit_counts(path):
    root = ET.parse(path).getroot()
    assert root.tag == "testsuites"
    cases = root.findall("testsuite/testcase")
    return root, {"tests": len(cases),
                  "failures": sum(c.find("failure") is not None for c in cases),
                  "skipped": sum(c.find("skipped") is not None for c in cases)}


def default_experiment(fmu):
    """(start, stop, step) of the FMU's DefaultExperiment, read here from its XML."""
    with zipfile.ZipFile(fmu) as z:
        exp = ET.fromstring(z.read("modelDescription.xml")).find("DefaultExperiment")
    return tuple(float(exp.get(k)) for k in ("startTime", "stopTime", "stepSize"))


def vdmcheck3_expected():
    """VDMCheck3 runs where ISOFMU_VDMCHECK3 names it (it is not on Maven Central)."""
    return "run" if os.environ.get("ISOFMU_VDMCHECK3") else "skipped"


def test_our_four_fmus_pass_every_check(fmus, env, tmp_path):
    """Before: the smoke run was 10 steps whatever the default experiment said; now the whole
    default experiment (53.76 s in 0.02 s steps: 2688)."""
    junit = tmp_path / "check.xml"
    run, rows = isofmu_check(env, *fmus.values(), "--junit", junit)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stderr == ""
    assert [(fmu, c) for fmu, c, _, _ in rows] == [(f"{n}.fmu", c) for n in NAMES for c in CHECKS]
    for fmu, name, status, detail in rows:
        assert status in ("passed", "skipped", "n/a"), (fmu, name, detail)
        assert detail, (fmu, name)  # a skipped check says why
    results = {(fmu, c): (s, d) for fmu, c, s, d in rows}
    for n in NAMES:
        assert results[(f"{n}.fmu", "fmpy validate")] == ("passed", "0 problems")
        assert results[(f"{n}.fmu", "fmutool -check")][0] == "passed"  # the test extra has it
        start, stop, step = default_experiment(fmus[n])
        status, detail = results[(f"{n}.fmu", "C smoke run CS")]
        steps = round((stop - start) / step)
        assert status == "passed" and f"{steps} steps of {step:g} s from {start:g} to " \
                                      f"{stop:g} s" in detail, detail
        # libpython is preloaded for the pythonfmu FMUs only, and the detail says so
        assert ("LD_PRELOAD=libpython" in detail) == (not n.endswith("Native"))
        vdm = results[(f"{n}.fmu", "VDMCheck2")]
        assert vdm[0] == ("passed" if vdmcheck_expected() == "run" else "skipped"), vdm
        for name in ("VDMCheck3", "C smoke run ME", "reference results"):  # FMI 2.0 CS only
            assert results[(f"{n}.fmu", name)][0] == "n/a"
    root, counts = junit_counts(junit)
    assert counts == {"tests": 28, "failures": 0,
                      "skipped": sum(s == "skipped" for _, _, s, _ in rows)}
    assert {k: int(root.get(k)) for k in counts} == counts
    assert [s.get("name") for s in root.findall("testsuite")] == [f"{n}.fmu" for n in NAMES]
    assert f"wrote {junit}" in run.stdout and "none failed; exit code 0" in run.stdout


# -- valid FMI 2.0 and 3.0 FMUs, CS and ME: no false failure ----------------------------------

TINY = {"Tiny2.fmu": (2, ("CS", "ME")), "Tiny2ME.fmu": (2, ("ME",)),
        "Tiny3.fmu": (3, ("CS", "ME")), "Tiny3ME.fmu": (3, ("ME",))}


def closed_form_reference(path, scale=1.0):
    """x(t) = exp(-t) of der(x) = -x, x(0) = 1 on the default experiment's grid (scale: a
    wrong one)."""
    lines = ["time,x"] + [f"{k * tiny_fmu.STEP!r},{scale * math.exp(-k * tiny_fmu.STEP)!r}"
                          for k in range(round(tiny_fmu.STOP / tiny_fmu.STEP) + 1)]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny FMUs (tiny_fmu.py), Tiny3's and Tiny2ME's with the closed-form result beside
    them as <model>_ref.csv."""
    assert shutil.which("gcc"), "gcc is needed for the tiny FMUs"
    folder = tmp_path_factory.mktemp("tiny")
    paths = {}
    for name, (version, interfaces) in TINY.items():
        paths[name] = tiny_fmu.build(folder / name, version, interfaces, name=Path(name).stem)
    closed_form_reference(folder / "Tiny3_ref.csv")
    closed_form_reference(folder / "Tiny2ME_ref.csv")
    return paths


def test_valid_fmi2_and_fmi3_fmus_cs_and_me_pass(tiny, env):
    """Before: every FMI 3.0 FMU failed (VDMCheck2 ran on it) and its smoke run was skipped
    ("no binary for linux64"); an ME-only FMU passed with its smoke run skipped. Now: FMI 3.0
    finds binaries/x86_64-linux, VDMCheck2 is n/a on it, and ME runs (explicit Euler): one
    state event, where x = 0.9^n (Euler, h = 0.1) falls through 1/2; the shipped closed-form
    results compare."""
    strict = vdmcheck_expected() == "run" and vdmcheck3_expected() == "run"
    run, rows = isofmu_check(env, *tiny.values(), *(["--strict"] if strict else []))
    assert run.returncode == 0, run.stdout + run.stderr
    results = {(fmu, c): (s, d) for fmu, c, s, d in rows}
    assert len(results) == len(TINY) * len(CHECKS), run.stdout
    for name, (version, interfaces) in TINY.items():
        for check in CHECKS:
            status, detail = results[(name, check)]
            applies = {"VDMCheck2": version == 2, "VDMCheck3": version == 3,
                       "C smoke run CS": "CS" in interfaces,
                       "C smoke run ME": "ME" in interfaces,
                       "reference results": name in ("Tiny3.fmu", "Tiny2ME.fmu")}.get(check, True)
            if not applies:
                assert status == "n/a", (name, check, detail)
            elif check == "VDMCheck2" and vdmcheck_expected() != "run" or \
                    check == "VDMCheck3" and vdmcheck3_expected() != "run":
                assert status == "skipped" and ("java" in detail or "ISOFMU_VDMCHECK" in detail
                                                or "mvn" in detail), detail
            else:
                assert status == "passed", (name, check, detail)
        n = round(tiny_fmu.STOP / tiny_fmu.STEP)
        if "ME" in interfaces:
            detail = results[(name, "C smoke run ME")][1]
            assert f"explicit Euler {n} steps of 0.1 s from 0 to 2 s" in detail, detail
            assert "1 states, 1 event indicators, 1 events after initialization" in detail
        if "CS" in interfaces:
            assert f"{n} steps of 0.1 s" in results[(name, "C smoke run CS")][1]
    assert "fmpy CoSimulation" in results[("Tiny3.fmu", "reference results")][1]
    assert "fmpy ModelExchange" in results[("Tiny2ME.fmu", "reference results")][1]


def test_a_wrong_reference_result_fails(tiny, env, tmp_path):
    fmu = Path(shutil.copy(tiny["Tiny3.fmu"], tmp_path / "Tiny3.fmu"))
    closed_form_reference(tmp_path / "Tiny3_ref.csv", scale=1.5)
    run, rows = isofmu_check({**env, "GITHUB_ACTIONS": ""}, fmu, "--annotations")
    results = {c: (s, d) for _, c, s, d in rows}
    assert run.returncode == 1, run.stdout
    notes = [line for line in run.stdout.splitlines() if line.startswith("::error")]
    assert len(notes) == 1 and notes[0].startswith(
        f"::error file={str(fmu).replace(':', '%3A').replace(',', '%2C')},title=isofmu check "
        "Tiny3.fmu%3A reference results failed::Tiny3_ref.csv: "), notes
    status, detail = results["reference results"]
    assert status == "failed" and "Tiny3_ref.csv" in detail and '"x"' in detail, detail


def test_stop_time_and_step_are_the_smoke_runs(tiny, env):
    run, rows = isofmu_check({**env, "GITHUB_ACTIONS": ""}, tiny["Tiny3.fmu"], "--stop-time",
                             "1", "--step", "0.25")
    results = {c: d for _, c, _, d in rows}
    assert run.returncode == 0, run.stdout
    assert "::" not in run.stdout  # no annotations unless asked for or in GitHub Actions
    for face in ("CS", "ME"):
        assert "4 steps of 0.25 s from 0 to 1 s (--stop-time, --step)" in \
            results[f"C smoke run {face}"]
    for bad in (("--timeout", "0"), ("--step", "-1"), ("--stop-time", "nan")):
        run, _ = isofmu_check(env, tiny["Tiny3.fmu"], *bad)
        assert run.returncode == 2 and run.stdout == "" and run.stderr.count("\n") == 1
        assert bad[0] in run.stderr


def test_same_named_fmus_from_two_folders_stay_apart(tiny, env, tmp_path):
    """Before: both were testsuite "Tiny3.fmu" with one classname in the JUnit output."""
    for folder in ("a", "b"):
        (tmp_path / folder).mkdir()
        shutil.copy(tiny["Tiny3.fmu"], tmp_path / folder / "Tiny3.fmu")
    junit = tmp_path / "j.xml"
    run, rows = isofmu_check(env, tmp_path / "a" / "Tiny3.fmu", tmp_path / "b" / "Tiny3.fmu",
                             "--junit", junit)
    assert run.returncode == 0, run.stdout
    assert {fmu for fmu, _, _, _ in rows} == {"a/Tiny3.fmu", "b/Tiny3.fmu"}
    suites = ET.parse(junit).getroot().findall("testsuite")
    assert [s.get("name") for s in suites] == ["a/Tiny3.fmu", "b/Tiny3.fmu"]
    classes = [{c.get("classname") for c in s.findall("testcase")} for s in suites]
    assert all(len(c) == 1 for c in classes) and classes[0] != classes[1]


def test_a_zip_without_a_model_description_is_one_clear_line(env, tmp_path):
    """Before: VDMCheck2's raw Java NullPointerException."""
    fmu = tmp_path / "Empty.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("binaries/linux64/x.so", b"")
    run, rows = isofmu_check(env, fmu)
    assert run.returncode == 1 and run.stderr == ""
    assert rows == [("Empty.fmu", "modelDescription.xml", "failed",
                     "the zip has no modelDescription.xml at its top (not an FMU)")]
    assert "Exception" not in run.stdout and "Traceback" not in run.stdout


@pytest.fixture(scope="module")
def broken(fmus, tmp_path_factory):
    """Broken copies: the native FMU without the unit "kg" and without its binary; the native
    FMU with an output of causality "bogus"; the pythonfmu FMU without its resources/ (its
    binary ends the process that loads it)."""
    folder = tmp_path_factory.mktemp("broken")
    native, py = fmus["IsolatedStructureEquipmentNative"], fmus["IsolatedStructureEquipment"]
    no_unit = rewrite(
        native, folder / "NoUnitNoBinary.fmu",
        md=lambda t: re.sub(r'<Unit name="kg">.*?</Unit>\s*', "", t, flags=re.S),
        keep=lambda n: not n.startswith("binaries/"))
    bogus = rewrite(native, folder / "BogusCausality.fmu",
                    md=lambda t: t.replace('causality="output"', 'causality="bogus"', 1))
    no_resources = rewrite(py, folder / "NoResources.fmu",
                           md=lambda t: t.replace('version="0.1.0"', 'version="0.1.1"', 1),
                           keep=lambda n: not n.startswith("resources/"))
    return no_unit, bogus, no_resources


def test_broken_fmus_fail_the_relevant_checks(broken, env, tmp_path):
    junit = tmp_path / "broken.xml"
    run, rows = isofmu_check(env, *broken, "--junit", junit)
    results = {(fmu, c): (s, d) for fmu, c, s, d in rows}
    assert len(results) == 21, run.stdout + run.stderr
    vdm = "failed" if vdmcheck_expected() == "run" else "skipped"
    expected = {
        ("NoUnitNoBinary.fmu", "fmpy validate"): "failed",
        ("NoUnitNoBinary.fmu", "VDMCheck2"): vdm,
        ("NoUnitNoBinary.fmu", "fmutool -check"): "passed",  # it does not check units
        ("NoUnitNoBinary.fmu", "C smoke run CS"): "failed",
        ("BogusCausality.fmu", "fmpy validate"): "failed",
        ("BogusCausality.fmu", "VDMCheck2"): vdm,
        ("BogusCausality.fmu", "fmutool -check"): "failed",
        ("BogusCausality.fmu", "C smoke run CS"): "passed",  # the binary does not read it
        ("NoResources.fmu", "fmpy validate"): "passed",
        ("NoResources.fmu", "VDMCheck2"): "passed" if vdm == "failed" else "skipped",
        ("NoResources.fmu", "fmutool -check"): "passed",
        ("NoResources.fmu", "C smoke run CS"): "failed",
    }
    for fmu in ("NoUnitNoBinary.fmu", "BogusCausality.fmu", "NoResources.fmu"):
        for name in ("VDMCheck3", "C smoke run ME", "reference results"):
            expected[(fmu, name)] = "n/a"
    assert {k: s for k, (s, _) in results.items()} == expected, run.stdout
    failed = sum(s == "failed" for s in expected.values())
    assert run.returncode == 1, run.stdout + run.stderr  # before: the number of failures
    assert f"21 checks on 3 FMU(s): {failed} failed" in run.stdout
    assert 'unit "kg"' in results[("NoUnitNoBinary.fmu", "fmpy validate")][1]
    assert "no binary" in results[("NoUnitNoBinary.fmu", "C smoke run CS")][1]
    assert "bogus" in results[("BogusCausality.fmu", "fmutool -check")][1]
    smoke = results[("NoResources.fmu", "C smoke run CS")][1]
    assert "LD_PRELOAD=libpython" in smoke and ("killed by" in smoke or "exit code" in smoke)
    root, counts = junit_counts(junit)
    assert counts["failures"] == failed and counts["tests"] == 21
    assert {k: int(root.get(k)) for k in counts} == counts
    for case in root.iter("testcase"):
        f = case.find("failure")
        if f is not None:
            assert f.get("message") and f.text == f.get("message")
        s = case.find("skipped")
        if s is not None:
            assert s.get("message")


# -- broken variants of our native FMU, compiled from its own sources --------------------------

#: C put at the top of a function of fmu_src/native/fmi2Functions.c (its sources/ in the FMU)
FAULTS = {
    # fmi2Error once t passes 0.55 s: step 29 (from t = 0.56) of the 53.76 s default experiment
    "LateStepFailure": ("fmi2DoStep", "if (t > 0.55) return fmi2Error;"),
    "CrashInInstantiate": ("fmi2Instantiate", "*(volatile int *)0 = 1;"),
    "Hang": ("fmi2DoStep", "{ volatile int spin = 1; if (t > 1.0) while (spin) {} }"),
}
TIMEOUT = 10  # s, --timeout for the hanging variant


def with_fault(native, dest, function, code, work):
    """A copy of the native FMU whose linux64 binary is compiled from its own sources/ with
    ``code`` as the first statement of ``function`` (isofmu.packaging.build.compile_native)."""
    from isofmu.packaging import build
    sources = work / "sources"
    sources.mkdir(parents=True)
    with zipfile.ZipFile(native) as z:
        for name in z.namelist():
            if name.startswith("sources/"):
                (sources / Path(name).name).write_bytes(z.read(name))
    c = sources / "fmi2Functions.c"
    text, n = re.subn(rf"(\n\S[^\n]*\b{function}\([^{{]*\{{)", rf"\1\n    {code}",
                      c.read_text(), count=1)
    assert n == 1, function
    c.write_text(text)
    library = work / "IsolatedStructureEquipmentNative.so"
    build.compile_native(sources, library)
    binary = "binaries/linux64/IsolatedStructureEquipmentNative.so"
    with zipfile.ZipFile(native) as zi, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zo:
        for info in zi.infolist():
            zo.writestr(info, library.read_bytes() if info.filename == binary else zi.read(info))
    return dest


@pytest.fixture(scope="module")
def variants(fmus, tmp_path_factory):
    """{name: FMU}: our native FMU with one fault each (a duplicate value reference, no
    binary, a wrong GUID, a parameter of variability continuous; compiled in: a step that
    fails late, a crash in fmi2Instantiate, a hang)."""
    folder = tmp_path_factory.mktemp("variants")
    native = fmus["IsolatedStructureEquipmentNative"]
    out = {
        "DuplicateVR": rewrite(native, folder / "DuplicateVR.fmu", md=lambda t: t.replace(
            'name="equipment.stiffness" valueReference="3"',
            'name="equipment.stiffness" valueReference="2"', 1)),
        "NoBinary": rewrite(native, folder / "NoBinary.fmu",
                            md=lambda t: t.replace('version="0.1.0"', 'version="0.1.1"', 1),
                            keep=lambda n: not n.startswith("binaries/")),
        "WrongGuid": rewrite(native, folder / "WrongGuid.fmu", md=lambda t: re.sub(
            r'guid="\{[^}]*\}"', 'guid="{00000000-0000-0000-0000-000000000000}"', t, count=1)),
        "ParameterContinuous": rewrite(native, folder / "ParameterContinuous.fmu",
                                       md=lambda t: re.sub(
            r'(name="equipment.stiffness"[^>]*causality="parameter" variability=)"fixed"',
            r'\1"continuous"', t, count=1)),
    }
    for name, (function, code) in FAULTS.items():
        out[name] = with_fault(native, folder / f"{name}.fmu", function, code, folder / name)
    return out


@pytest.fixture(scope="module")
def variant_results(variants):
    """{name: (results, exit code)} of check() and --strict's exit code (no FMU is loaded
    here: every tool runs in its own process): every check on the model-description faults;
    fmpy validate and the smoke run on the compiled-in ones (their model description is our
    valid one), the hang with --timeout TIMEOUT."""
    out = {}
    for name, fmu in variants.items():
        compiled = name in FAULTS
        results = chk.check(fmu, checks=["fmpy validate", "C smoke run CS"] if compiled
                            else None, opts=chk.Options(timeout=TIMEOUT if name == "Hang"
                                                         else chk.TIMEOUT))
        out[name] = ({r.check: r for r in results}, chk.exit_code({fmu: results}, strict=True))
    return out


#: what fails and what it says (VDMCheck2: where java runs it)
VARIANTS = {
    "DuplicateVR": ("VDMCheck2", "Multiple aliases of reference"),
    "NoBinary": ("C smoke run CS",
                 "has no binary binaries/linux64/IsolatedStructureEquipmentNative.so"),
    "WrongGuid": ("C smoke run CS", "exit code 3: fmi2Instantiate: NULL"),
    "ParameterContinuous": ("fmpy validate", 'illegal combination of causality="parameter" '
                                             'and variability="continuous"'),
    "LateStepFailure": ("C smoke run CS", "exit code 3: fmi2DoStep (step 29 of 2688): "
                                          "fmi2Error"),
    "CrashInInstantiate": ("C smoke run CS", "the host was killed by SIGSEGV: its last line "
                                             "was 'host: loaded the binary"),
    "Hang": ("C smoke run CS", f"the smoke run did not finish in {TIMEOUT} s: killed"),
}


@pytest.mark.parametrize("name", VARIANTS)
def test_a_broken_variant_fails_with_exit_code_1_and_says_why(name, variant_results):
    """Before: a step failing at t = 0.56 passed (10 smoke steps), and without java the
    duplicate value reference passed silently; now the whole default experiment runs and
    --strict turns a skipped VDMCheck2 into a failure."""
    results, code = variant_results[name]
    assert code == 1, results
    check, message = VARIANTS[name]
    if check == "VDMCheck2" and vdmcheck_expected() != "run":
        assert results[check].status == "skipped"  # the failure --strict makes of it
        return
    assert results[check].status == "failed", results[check]
    assert message in results[check].detail, results[check].detail
    if name == "WrongGuid":
        assert "GUID" in results[check].detail  # the FMU's own log line
    if name == "ParameterContinuous":
        assert results["fmutool -check"].status == "failed"
    if name in FAULTS:  # compiled in: the model description is still valid
        assert results["fmpy validate"].status == "passed"


def test_model_exchange_and_fmi3_faults_fail(tmp_path):
    """Before: ME was never run (an ME-only FMU passed with its smoke run skipped) and an FMI
    3.0 FMU's smoke run was skipped. Now: derivatives failing after t = 1.25 s fail the ME
    smoke run in Euler step 14 of 20 (0.1 s steps: step k reads them at t = 0.1 (k - 1), first
    past 1.25 s at k = 14); a wrong instantiationToken fails the FMI 3.0 instantiation."""
    late = {v: tiny_fmu.build(tmp_path / f"Late{v}.fmu", v, ("ME",), name=f"Late{v}",
                              fail_after=1.25) for v in (2, 3)}
    token = tiny_fmu.build(tmp_path / "Token3.fmu", 3, name="Token3",
                           token="{00000000-0000-0000-0000-000000000000}")
    checks = ["C smoke run CS", "C smoke run ME"]
    for v, fmu in late.items():
        results = {r.check: r for r in chk.check(fmu, checks=checks)}
        derivatives = "fmi2GetDerivatives" if v == 2 else "fmi3GetContinuousStateDerivatives"
        assert results["C smoke run CS"].status == "n/a"
        assert results["C smoke run ME"].status == "failed"
        assert results["C smoke run ME"].detail == \
            f"exit code 3: {derivatives} (step 14 of 20): fmi{v}Error", results
        assert chk.exit_code({fmu: list(results.values())}) == 1
    results = {r.check: r for r in chk.check(token, checks=checks)}
    assert results["C smoke run CS"].detail == "exit code 3: fmi3InstantiateCoSimulation: NULL"
    assert results["C smoke run ME"].detail == "exit code 3: fmi3InstantiateModelExchange: NULL"


def test_model_exchange_time_events_and_an_endless_event_iteration(tmp_path):
    """The ME face steps exactly to each time event (the FMU fails if one is missed): time
    events at 0.55 and 1.55 s and the state event where x falls through 1/2 (Euler, cut at
    0.55 s: x(0.6) = 0.9^5 0.95^2 = 0.533, x(0.7) = 0.480) are 3 events in 2 s; an FMU that
    always asks for another event iteration fails with the host's own message."""
    for v in (2, 3):
        timed = tiny_fmu.build(tmp_path / f"Timed{v}.fmu", v, ("ME",), name=f"Timed{v}",
                               defines=["TIME_EVENTS"])
        (result,) = chk.check(timed, checks=["C smoke run ME"])
        assert result.status == "passed", result
        assert "explicit Euler 20 steps" in result.detail
        assert "3 events after initialization" in result.detail, result.detail
        endless = tiny_fmu.build(tmp_path / f"Endless{v}.fmu", v, ("ME",), name=f"Endless{v}",
                                 defines=["ENDLESS_EVENTS"])
        (result,) = chk.check(endless, checks=["C smoke run ME"])
        call = "fmi2NewDiscreteStates" if v == 2 else "fmi3UpdateDiscreteStates"
        assert result.status == "failed"
        assert result.detail == ("exit code 3: host: the event iteration at t = 0 did not end "
                                 f"after 1000 calls of {call}"), result.detail


def test_ci_annotations(variants, env):
    """GitHub's workflow commands, one per failed check, with --annotations or GITHUB_ACTIONS;
    not otherwise."""
    fmu = variants["LateStepFailure"]
    for extra, environ in (([], {"GITHUB_ACTIONS": "true"}),):  # --annotations: below
        run, _ = isofmu_check({**env, **environ}, fmu, *extra)
        assert run.returncode == 1
        lines = [line for line in run.stdout.splitlines() if line.startswith("::")]
        assert lines == [f"::error file={str(fmu).replace(':', '%3A').replace(',', '%2C')},"
                         "title=isofmu check LateStepFailure.fmu%3A C smoke run CS failed::"
                         "exit code 3: fmi2DoStep (step 29 of 2688): fmi2Error"], run.stdout


def test_a_missing_argument_exits_2_with_one_line(env, tmp_path):
    for bad in (tmp_path / "nothing.fmu", tmp_path):
        run, _ = isofmu_check(env, bad)
        assert run.returncode == 2 and run.stdout == ""
        assert run.stderr.count("\n") == 1 and f"{bad}: no such file" in run.stderr
    text = tmp_path / "text.fmu"
    text.write_text("not a zip")
    run, _ = isofmu_check(env, text)
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "not an FMU" in run.stderr


def test_exit_codes_separate_failed_from_could_not_run(monkeypatch, tmp_path, capsys):
    """Before: the exit code was the number of failed checks (2 failures read like a usage
    error); now 1 for any number of failures, 2 when a checker could not run."""
    from isofmu import cli
    fmu = tmp_path / "x.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
    for statuses, strict, code in (([chk.FAILED] * 200, False, 1),
                                   ([chk.FAILED, chk.FAILED], False, 1),
                                   ([chk.ERROR, chk.PASSED], False, 2),
                                   ([chk.ERROR, chk.FAILED], False, 1),
                                   ([chk.SKIPPED, chk.PASSED, chk.NOT_APPLICABLE], False, 0),
                                   ([chk.SKIPPED, chk.PASSED], True, 1)):
        monkeypatch.setattr(chk, "check", lambda path, opts, s=statuses: [
            chk.Result(f"c{i}", st, "why") for i, st in enumerate(s)])
        assert cli.main(["check", str(fmu)] + (["--strict"] if strict else [])) == code
        assert f"exit code {code}" in capsys.readouterr().out


def test_a_checker_that_cannot_run_is_an_error(tiny, monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))

    def broken_host():
        raise RuntimeError("compiling the C host failed: no")
    monkeypatch.setattr(chk, "fmi_host", broken_host)
    results = {fmu: chk.check(fmu, checks=["C smoke run CS"]) for fmu in [tiny["Tiny3.fmu"]]}
    assert [r.status for rs in results.values() for r in rs] == [chk.ERROR]
    assert chk.exit_code(results) == chk.EXIT_COULD_NOT_RUN == 2


def test_the_c_host_is_compiled_once(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    first = chk.fmi_host()
    stamp = first.stat().st_mtime_ns
    assert first.parent == tmp_path / "isofmu" and chk.fmi_host() == first
    assert first.stat().st_mtime_ns == stamp
    assert not [p for p in first.parent.iterdir() if p.name.endswith(".tmp")]


def test_a_skipped_tool_says_why(fmus, monkeypatch, tmp_path):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))  # no C host compiled yet
    monkeypatch.setattr(chk, "_fmutool_command", lambda: None)
    monkeypatch.setattr(chk.shutil, "which", lambda name: None)  # no java, no gcc
    monkeypatch.delenv("ISOFMU_VDMCHECK2", raising=False)
    monkeypatch.delenv("ISOFMU_VDMCHECK3", raising=False)
    results = {fmus["IsolatedStructureEquipmentNative"]: chk.check(
        fmus["IsolatedStructureEquipmentNative"])}
    by_name = {r.check: r for r in results[fmus["IsolatedStructureEquipmentNative"]]}
    assert by_name["fmpy validate"].status == "passed"
    for name, why in (("VDMCheck2", "java"), ("fmutool -check", "pip install"),
                      ("C smoke run CS", "gcc")):
        assert by_name[name].status == "skipped" and why in by_name[name].detail, by_name[name]
    assert chk.exit_code(results) == 0 and chk.exit_code(results, strict=True) == 1


@pytest.mark.parametrize("attrs,words", [
    ('startTime="0" stopTime="1e308" stepSize="1e-308"', "more than a smoke run takes"),
    ('startTime="0" stopTime="1e6" stepSize="1e-6"', "1e+12 steps of 1e-06 s"),
    ('startTime="0" stopTime="inf" stepSize="0.01"', "must be finite"),
    ('startTime="0" stopTime="nan" stepSize="0.01"', "must be finite"),
])
def test_a_default_experiment_no_smoke_run_can_cover_fails_with_the_reason(attrs, words):
    """Before: 1e308 s in 1e-308 s steps made the C host's step count undefined (a cast of
    inf: one step, passed); 1e12 steps ran into the timeout and read as a hang. Now the
    smoke run fails at once saying why (--stop-time/--step choose another)."""
    root = ET.fromstring(f"<fmiModelDescription><DefaultExperiment {attrs}/>"
                         "</fmiModelDescription>")
    with pytest.raises(ValueError, match=re.escape(words)):
        chk.experiment(root)
    assert chk.experiment(root, chk.Options(stop_time=1.0, step=0.01))[:3] == (0.0, 1.0, 0.01)

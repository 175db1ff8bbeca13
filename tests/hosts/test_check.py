"""``isofmu check FMU…`` (isofmu.interop.check): every compliance check available here on any FMU.

Our four FMUs pass every check (or skip it with a reason); deliberately broken copies fail the
checks that should catch them, and the exit code is the number of failed checks; ``--junit``
writes JUnit XML whose counts match the table; a bad argument exits 2 with one line.
"""

import os
import re
import shutil
import subprocess
import sys
import zipfile
from xml.etree import ElementTree as ET

import pytest

from helpers import ROOT
from isofmu.interop import check as chk

NAMES = ("IsolatedStructureEquipment", "GroundMotionSource", "IsolatedStructureEquipmentNative",
         "GroundMotionSourceNative")
CHECKS = list(chk.CHECKS)
ROW = re.compile(r"^(\S+\.fmu)\s{2,}(.+?)\s{2,}(passed|failed|skipped)\s{2,}(.*)$")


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


def test_our_four_fmus_pass_every_check(fmus, env, tmp_path):
    junit = tmp_path / "check.xml"
    run, rows = isofmu_check(env, *fmus.values(), "--junit", junit)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stderr == ""
    assert [(fmu, c) for fmu, c, _, _ in rows] == [(f"{n}.fmu", c) for n in NAMES for c in CHECKS]
    for fmu, name, status, detail in rows:
        assert status in ("passed", "skipped"), (fmu, name, detail)
        assert detail, (fmu, name)  # a skipped check says why
    results = {(fmu, c): (s, d) for fmu, c, s, d in rows}
    for n in NAMES:
        assert results[(f"{n}.fmu", "fmpy validate")] == ("passed", "0 problems")
        assert results[(f"{n}.fmu", "fmutool -check")][0] == "passed"  # the test extra has it
        status, detail = results[(f"{n}.fmu", "C smoke run")]
        assert status == "passed" and "10 steps of 0.02 s" in detail
        # libpython is preloaded for the pythonfmu FMUs only, and the detail says so
        assert ("LD_PRELOAD=libpython" in detail) == (not n.endswith("Native"))
        vdm = results[(f"{n}.fmu", "VDMCheck2")]
        assert vdm[0] == ("passed" if vdmcheck_expected() == "run" else "skipped"), vdm
    root, counts = junit_counts(junit)
    assert counts == {"tests": 16, "failures": 0,
                      "skipped": sum(s == "skipped" for _, _, s, _ in rows)}
    assert {k: int(root.get(k)) for k in counts} == counts
    assert [s.get("name") for s in root.findall("testsuite")] == [f"{n}.fmu" for n in NAMES]
    assert f"wrote {junit}" in run.stdout and "no check failed" in run.stdout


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
    assert len(results) == 12, run.stdout + run.stderr
    vdm = "failed" if vdmcheck_expected() == "run" else "skipped"
    expected = {
        ("NoUnitNoBinary.fmu", "fmpy validate"): "failed",
        ("NoUnitNoBinary.fmu", "VDMCheck2"): vdm,
        ("NoUnitNoBinary.fmu", "fmutool -check"): "passed",  # it does not check units
        ("NoUnitNoBinary.fmu", "C smoke run"): "failed",
        ("BogusCausality.fmu", "fmpy validate"): "failed",
        ("BogusCausality.fmu", "VDMCheck2"): vdm,
        ("BogusCausality.fmu", "fmutool -check"): "failed",
        ("BogusCausality.fmu", "C smoke run"): "passed",  # the binary does not read it
        ("NoResources.fmu", "fmpy validate"): "passed",
        ("NoResources.fmu", "VDMCheck2"): "passed" if vdm == "failed" else "skipped",
        ("NoResources.fmu", "fmutool -check"): "passed",
        ("NoResources.fmu", "C smoke run"): "failed",
    }
    assert {k: s for k, (s, _) in results.items()} == expected, run.stdout
    failed = sum(s == "failed" for s in expected.values())
    assert run.returncode == failed, run.stdout + run.stderr
    assert f"{failed} of 12 checks failed" in run.stdout
    assert 'unit "kg"' in results[("NoUnitNoBinary.fmu", "fmpy validate")][1]
    assert "no binary" in results[("NoUnitNoBinary.fmu", "C smoke run")][1]
    assert "bogus" in results[("BogusCausality.fmu", "fmutool -check")][1]
    smoke = results[("NoResources.fmu", "C smoke run")][1]
    assert "LD_PRELOAD=libpython" in smoke and ("killed by" in smoke or "exit code" in smoke)
    root, counts = junit_counts(junit)
    assert counts["failures"] == failed and counts["tests"] == 12
    assert {k: int(root.get(k)) for k in counts} == counts
    for case in root.iter("testcase"):
        f = case.find("failure")
        if f is not None:
            assert f.get("message") and f.text == f.get("message")
        s = case.find("skipped")
        if s is not None:
            assert s.get("message")


def test_a_missing_argument_exits_2_with_one_line(env, tmp_path):
    for bad in (tmp_path / "nothing.fmu", tmp_path):
        run, _ = isofmu_check(env, bad)
        assert run.returncode == 2 and run.stdout == ""
        assert run.stderr.count("\n") == 1 and f"{bad}: no such file" in run.stderr
    text = tmp_path / "text.fmu"
    text.write_text("not a zip")
    run, _ = isofmu_check(env, text)
    assert run.returncode == 2 and run.stderr.count("\n") == 1 and "not an FMU" in run.stderr


def test_the_exit_code_is_capped_at_125(monkeypatch, tmp_path, capsys):
    from isofmu import cli
    fmu = tmp_path / "x.fmu"
    with zipfile.ZipFile(fmu, "w") as z:
        z.writestr("modelDescription.xml", "<fmiModelDescription/>")
    monkeypatch.setattr(chk, "check", lambda path: [chk.Result(f"c{i}", chk.FAILED, "no")
                                                    for i in range(200)])
    assert cli.main(["check", str(fmu)]) == 125
    assert "200 of 200 checks failed" in capsys.readouterr().out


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
    results = {r.check: r for r in chk.check(fmus["IsolatedStructureEquipmentNative"])}
    assert results["fmpy validate"].status == "passed"
    for name, why in (("VDMCheck2", "java"), ("fmutool -check", "pip install"),
                      ("C smoke run", "gcc")):
        assert results[name].status == "skipped" and why in results[name].detail, results[name]

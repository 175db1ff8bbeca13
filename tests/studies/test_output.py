"""Publishing results (isofmu.results.output.Staging) under attack (issue 10): a foreign
summary.json
listing the user's files, a failure in the middle of publishing, kill -9 while writing or
between the two renames of the swap."""

import errno
import hashlib
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from helpers import ELCENTRO_SCENARIO, ROOT
from helpers import elcentro_run  # noqa: F401 (the fixture)
from helpers import coarse_sweep as coarse
from isofmu import cli
from isofmu.results import output


def contents(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in Path(folder).iterdir() if p.is_file()}


def leftovers(out):
    """Staging or trash folders of ``out`` (beside it, or inside it as the old code made)."""
    return sorted(str(p) for d in (out.parent, out) if d.is_dir()
                  for p in d.glob(f".{out.name}.*") if p.is_dir())


def publish(out, files):
    with output.Staging(out) as staging:
        for name, text in files.items():
            output.write_text(staging.path / name, text)
        staging.publish()


def test_a_foreign_summary_listing_user_files_keeps_them(tmp_path, fmu_path, capsys):
    out = tmp_path / "theirs"
    out.mkdir()
    (out / "notes.txt").write_text("my notes\n")
    (out / "data.csv").write_text("1,2\n")
    (out / "summary.json").write_text(json.dumps({"files": ["notes.txt", "data.csv"]}))
    before = contents(out)
    for args in (["run", str(ELCENTRO_SCENARIO)], ["sweep", str(coarse(tmp_path, count=3))]):
        capsys.readouterr()
        assert cli.main(args + ["--quiet", "--out", str(out), "--fmu", str(fmu_path)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "summary.json there was not written by isofmu" in err
        assert contents(out) == before and leftovers(out) == []


def test_results_beside_user_files_replace_only_their_own(tmp_path, fmu_path):
    out = tmp_path / "mixed"
    out.mkdir()
    (out / "notes.txt").write_text("my notes\n")
    assert cli.main(["run", str(ELCENTRO_SCENARIO), "--quiet", "--out", str(out), "--fmu",
                     str(fmu_path)]) == 0
    files = set(json.loads((out / "summary.json").read_text())["files"])
    assert files and (out / "notes.txt").read_text() == "my notes\n"
    publish(out, {"summary.json": json.dumps({"files": ["summary.json"]})})
    assert {p.name for p in out.iterdir()} == {"notes.txt", "summary.json", output.MARKER}
    assert (out / "notes.txt").read_text() == "my notes\n"


@pytest.mark.parametrize("call", ["rename", "replace"])
def test_a_failure_mid_publish_leaves_the_old_results(tmp_path, monkeypatch, call):
    """EIO injected at the k-th os.rename/os.replace of a publish, for every k until one
    succeeds: each time the folder holds exactly the old results, and nothing is left beside."""
    out = tmp_path / "out"
    old = {"a.csv": "old a\n", "b.csv": "old b\n", "summary.json": '{"run": "old"}\n'}
    new = {"a.csv": "new a\n", "c.csv": "new c\n", "summary.json": '{"run": "new"}\n'}
    publish(out, old)
    old_contents = contents(out)
    real = {"rename": os.rename, "replace": os.replace}
    for k in range(1, 50):
        calls = []

        def failing(name):
            def f(*a, **kw):
                calls.append(name)
                if len(calls) == k and name == call:
                    raise OSError(errno.EIO, "Input/output error (injected)")
                return real[name](*a, **kw)
            return f
        monkeypatch.setattr(os, "rename", failing("rename"))
        monkeypatch.setattr(os, "replace", failing("replace"))
        try:
            publish(out, new)
            failed = False
        except OSError as err:
            assert err.errno == errno.EIO
            failed = True
        finally:
            monkeypatch.undo()
        if not failed and len(calls) < k:
            break
        assert leftovers(out) == [], k
        if failed:
            assert contents(out) == old_contents, k
        else:  # the k-th call was of the other kind: published
            assert {n: (out / n).read_text() for n in new} == new
            publish(out, old)
    else:
        pytest.fail("publishing never finished")
    assert {n: (out / n).read_text() for n in new} == new
    assert {p.name for p in out.iterdir()} == set(new) | {output.MARKER}


KILLED_WHILE_WRITING = """
import os, signal, sys
from isofmu.results import output
s = output.Staging(sys.argv[1])
output.write_text(s.path / "big.csv", "1.0,2.0\\n" * 200_000)
os.kill(os.getpid(), signal.SIGKILL)
"""

KILLED_BETWEEN_RENAMES = """
import os, signal, sys
from isofmu.results import output
real, calls = os.rename, []
def rename(a, b):
    calls.append(b)
    if len(calls) == 2:  # the old folder is renamed away, the new one not yet in place
        os.kill(os.getpid(), signal.SIGKILL)
    return real(a, b)
with output.Staging(sys.argv[1]) as s:
    output.write_text(s.path / "summary.json", "new\\n")
    os.rename = rename
    s.publish()
"""


@pytest.mark.parametrize("script", [KILLED_WHILE_WRITING, KILLED_BETWEEN_RENAMES])
def test_kill_9_leaves_nothing_after_the_next_run(tmp_path, script):
    out = tmp_path / "out"
    publish(out, {"summary.json": "old\n", "x.csv": "1\n"})
    run = subprocess.run([sys.executable, "-c", script, str(out)], cwd=ROOT,
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == -signal.SIGKILL, run.stderr
    assert leftovers(out)  # what the killed run left
    if out.exists():
        assert (out / "summary.json").read_text() == "old\n"
    publish(out, {"summary.json": "next\n"})
    assert leftovers(out) == []
    assert {p.name for p in out.iterdir()} == {"summary.json", output.MARKER}
    assert (out / "summary.json").read_text() == "next\n"


# -- one lock for every command that writes a folder (issue 20) -------------------------------

def test_a_run_into_a_running_sweeps_folder_is_refused(tmp_path, fmu_path, capsys):
    """Before: ``isofmu run`` into the --out of a running sweep (or suite) replaced the folder
    and deleted its partial log; the sweep went on, exited 0 and printed "results in OUT/", with
    none of its files there. Now the run is refused in one line (exit 2) and the sweep ends with
    all its rows and no lock file left."""
    from helpers import GOOD_SCENARIO, write_scenario
    from isofmu.studies import sweep as sweep_module
    import time
    path = coarse(tmp_path, count=40)
    out = tmp_path / "o"
    first = subprocess.Popen([sys.executable, "-m", "isofmu", "sweep", str(path), "--workers",
                              "1", "--quiet", "--out", str(out), "--fmu", str(fmu_path)],
                             cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True)
    partial = out / sweep_module.PARTIAL
    deadline = time.time() + 60
    while time.time() < deadline and not (
            partial.exists() and len(partial.read_text().splitlines()) >= 3):
        time.sleep(0.05)
    assert first.poll() is None, "the sweep ended too early for the test"
    capsys.readouterr()
    run = write_scenario(tmp_path, GOOD_SCENARIO.replace("records/", f"{ROOT}/records/"))
    assert cli.main(["run", str(run), "--quiet", "--out", str(out), "--fmu",
                     str(fmu_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert f"--out {out}: another isofmu command is writing into it (pid {first.pid})" in err
    assert partial.exists()
    assert first.wait(timeout=180) == 0, first.stderr.read()
    rows = (out / "sweep.csv").read_text().splitlines()[1:]
    assert [int(r.split(",")[0]) for r in rows] == list(range(40))
    assert not partial.exists() and not (out / output.LOCK).exists()


def test_every_command_writing_a_folder_takes_its_lock(tmp_path, fmu_path, elcentro_run,
                                                       capsys):
    """Before: only sweeps and suites took the folder's lock; a run, ``report``, ``system`` and
    ``export-crosscheck`` wrote into a folder another command held. Each is refused now in one
    line with exit 2 and the folder as it was; the lock released, each writes."""
    import shutil
    results = tmp_path / "results"
    shutil.copytree(elcentro_run[0], results)
    before = contents(results)
    calls = {"run": ["run", str(ELCENTRO_SCENARIO), "--quiet", "--out", str(results), "--fmu",
                     str(fmu_path)],
             "report": ["report", str(results)],
             "system": ["system", "--out", str(tmp_path / "ssp")],
             "export-crosscheck": ["export-crosscheck", str(tmp_path / "xc"), "--fmu",
                                   str(fmu_path), "--stop-time", "1"]}
    from isofmu.interop.crosscheck import TOOL, model_dir, PLATFORM
    from isofmu import __version__
    held_folders = {"run": results, "report": results, "system": tmp_path / "ssp",
                    "export-crosscheck": model_dir(tmp_path / "xc", TOOL, __version__, PLATFORM,
                                                   "IsolatedStructureEquipment").parent}
    for command, argv in calls.items():
        held = output.lock(held_folders[command])
        try:
            capsys.readouterr()
            assert cli.main(argv) == 2, command
            err = capsys.readouterr().err
            assert err.count("\n") == 1, (command, err)
            assert (f"another isofmu command is writing into it (pid {os.getpid()}); wait for "
                    "it or choose another folder") in err, (command, err)
            assert {k: v for k, v in contents(results).items() if k != output.LOCK} == before
        finally:
            held.close()
        assert contents(results) == before
    assert not (tmp_path / "ssp" / "isolated_building.ssp").exists()
    for command in ("report", "system"):
        assert cli.main(calls[command]) == 0, command
        assert not (held_folders[command] / output.LOCK).exists()
    assert (tmp_path / "ssp" / "isolated_building.ssp").is_file()

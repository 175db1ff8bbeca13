"""`isofmu sweep` under attack (issue 10): resuming after the record changed, a finished sweep
resumed, torn and bad rows of the partial log, a reused Dask cluster given a rebuilt FMU, a
ratio and a stiffness swept together, too many points or workers, ranges on integer and boolean
parameters, two sweeps into one folder."""

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import COARSE_SWEEP, ELCENTRO, ROOT, interrupt_after
from helpers import coarse_sweep as coarse
from helpers import isofmu_sweep as sweep
from isofmu.engine import executor
from isofmu.studies import sweep as sweep_module


def rows_of(out):
    lines = (Path(out) / "sweep.csv").read_text().splitlines()
    return [r.split(",") for r in lines[1:]]


def peaks_of(out):
    return np.array([[float(x) for x in r[3:]] for r in rows_of(out)])


def unscaled(tmp_path, record, count=6, name="u.toml"):
    """The coarse sweep on a copy of the record, not scaled (scale_to_pga would hide a change of
    the record's amplitude)."""
    text = COARSE_SWEEP.format(record=record, count=count).replace("scale_to_pga = 3.4155\n", "")
    p = tmp_path / name
    p.write_text(text)
    return p


def test_resume_after_the_record_changed_is_refused(tmp_path, fmu_path, monkeypatch, capsys):
    """The record doubled after 3 of 6 points: resuming would mix peaks of both records (the
    old fingerprint hashed the scenario text, which did not change). It is refused with one
    line, and a fresh run gives exactly twice the first record's peaks (the model is linear)."""
    record = tmp_path / "record.csv"
    shutil.copy(ELCENTRO, record)
    path = unscaled(tmp_path, record)
    first = tmp_path / "first"
    assert sweep(path, "--workers", 1, "--quiet", "--out", first, "--fmu", fmu_path) == 0
    out = tmp_path / "out"
    interrupt_after(monkeypatch, 3)
    assert sweep(path, "--workers", 1, "--quiet", "--out", out, "--fmu", fmu_path) == 130
    monkeypatch.undo()
    t, a = np.loadtxt(ELCENTRO, delimiter=",", skiprows=1).T
    header = ELCENTRO.read_text().splitlines()[0]
    record.write_text(header + "\n" + "".join(f"{ti:.2f},{float(2 * ai)!r}\n" for ti, ai in zip(t, a)))
    partial = (out / sweep_module.PARTIAL).read_bytes()
    capsys.readouterr()
    assert sweep(path, "--workers", 1, "--quiet", "--resume", "--out", out, "--fmu",
                 fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another sweep definition" in err, err
    assert (out / sweep_module.PARTIAL).read_bytes() == partial  # nothing lost
    assert sweep(path, "--workers", 1, "--quiet", "--out", out, "--fmu", fmu_path) == 0
    assert np.allclose(peaks_of(out), 2 * peaks_of(first), rtol=1e-12, atol=0)


def test_comment_edit_resumes_and_finished_sweep_is_complete(tmp_path, fmu_path, monkeypatch,
                                                              capsys):
    path = coarse(tmp_path, count=6)
    full = tmp_path / "full"
    assert sweep(path, "--workers", 1, "--quiet", "--out", full, "--fmu", fmu_path) == 0
    out = tmp_path / "out"
    interrupt_after(monkeypatch, 2)
    assert sweep(path, "--workers", 1, "--quiet", "--out", out, "--fmu", fmu_path) == 130
    monkeypatch.undo()
    path.write_text("# a comment, and a blank line\n\n" + path.read_text())
    assert sweep(path, "--workers", 1, "--quiet", "--resume", "--out", out, "--fmu",
                 fmu_path) == 0
    s = json.loads((out / "summary.json").read_text())
    assert (s["computed_now"], s["resumed"]) == (4, 2)
    assert (out / "sweep.csv").read_text() == (full / "sweep.csv").read_text()
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def never(*a):
        raise AssertionError("a finished sweep was run again")
    monkeypatch.setattr(executor, "_worker_run", never)
    capsys.readouterr()
    assert sweep(path, "--workers", 1, "--quiet", "--resume", "--check", "--out", out, "--fmu",
                 fmu_path) == 0
    assert "is complete" in capsys.readouterr().out
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_torn_and_bad_rows_of_the_partial_log_are_recomputed(tmp_path, fmu_path, monkeypatch):
    """Rows whose peak is nan, 1e999 (inf), 1_0 (float() reads 10.0), invalid UTF-8, or a last
    row torn inside its last number without a line break: all five points run again, and the
    result is byte-identical to an uninterrupted sweep."""
    path = coarse(tmp_path, count=7)
    full = tmp_path / "full"
    assert sweep(path, "--workers", 1, "--quiet", "--out", full, "--fmu", fmu_path) == 0
    expected = rows_of(full)
    out = tmp_path / "out"
    interrupt_after(monkeypatch, 6)
    assert sweep(path, "--workers", 1, "--quiet", "--out", out, "--fmu", fmu_path) == 130
    monkeypatch.undo()
    log = out / sweep_module.PARTIAL
    lines = log.read_bytes().split(b"\n")
    assert len(lines) == 2 + 6 + 1 and lines[-1] == b""
    body = lines[2:8]

    def swap(i, new):
        peak = expected[i][-1].encode()  # the point's last peak, as written
        assert peak in body[i]
        body[i] = body[i].replace(peak, new)
    swap(0, b"nan")
    swap(1, b"1e999")
    swap(2, b"1_0")
    swap(3, b"\xff\xfe1.0")
    peak = expected[5][-1].encode()
    body[5] = body[5][:body[5].index(peak) + len(peak) // 2]  # torn inside the last number
    log.write_bytes(b"\n".join(lines[:2] + body[:5]) + b"\n" + body[5])
    assert sweep(path, "--workers", 1, "--quiet", "--resume", "--out", out, "--fmu",
                 fmu_path) == 0
    s = json.loads((out / "summary.json").read_text())
    assert (s["computed_now"], s["resumed"]) == (6, 1)  # only point 4 was kept
    assert (out / "sweep.csv").read_text() == (full / "sweep.csv").read_text()


def _modified_checkout(tmp_path):
    """A copy of the package (wheel layout) whose structure FMU doubles its ground input."""
    root = tmp_path / "copy"
    shutil.copytree(ROOT / "isofmu", root / "isofmu",
                    ignore=shutil.ignore_patterns("__pycache__", "fmu"))
    shutil.copytree(ROOT / "fmu_src", root / "isofmu" / "fmu",
                    ignore=shutil.ignore_patterns("__pycache__"))
    glue = root / "isofmu" / "fmu" / "structure_fmu.py"
    text = glue.read_text()
    assert text.count("step(v, _OUTPUTS, u, r)") == 1
    glue.write_text(text.replace("step(v, _OUTPUTS, u, r)",
                                 "step(v, _OUTPUTS, 2.0 * u, 2.0 * r)"))
    return root


def test_a_reused_dask_cluster_runs_the_rebuilt_fmu(tmp_path, fmu_path):
    """Two builds whose GUIDs differ, the second doubling the ground input, swept on the same
    Dask worker process: the second sweep's peaks are exactly twice the first's (the model is
    linear), so the worker ran the second build's code, not the first's kept modules."""
    from distributed import Client, LocalCluster
    copy = _modified_checkout(tmp_path)
    doubled = tmp_path / "doubled" / "IsolatedStructureEquipment.fmu"
    subprocess.run([sys.executable, "-m", "isofmu.packaging.build", "--only", "structure", "--dest",
                    str(doubled), "--no-validate"], check=True, cwd=copy,
                   env=dict(os.environ, PYTHONPATH=str(copy)))
    path = coarse(tmp_path, count=4)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        pids = []
        summaries = []
        for fmu, out in ((fmu_path, tmp_path / "a"), (doubled, tmp_path / "b")):
            assert sweep(path, "--scheduler", cluster.scheduler_address, "--quiet", "--out",
                         out, "--fmu", fmu) == 0
            pids.append(list(client.run(os.getpid).values()))
            summaries.append(json.loads((out / "summary.json").read_text()))
            loaded = list(client.run(lambda: sorted(
                m for m in sys.modules if m.startswith("isofmu_") and "." not in m)).values())
        assert pids[0] == pids[1]  # the same worker process ran both sweeps
    guids = [s["fmu"]["guid"] for s in summaries]
    assert guids[0] != guids[1]
    from isofmu.packaging.build import package_name
    assert {package_name(g.strip("{}")) for g in guids} <= set(loaded[0])
    assert np.allclose(peaks_of(tmp_path / "b"), 2 * peaks_of(tmp_path / "a"), rtol=1e-12,
                       atol=0)


def _bad(tmp_path, table):
    p = tmp_path / "bad.toml"
    p.write_text(coarse(tmp_path).read_text().split("[sweep]")[0] + table)
    return p


@pytest.mark.parametrize("table,message", [
    ("[sweep]\nequipment.frequency_ratio = [0.2, 0.3]\n\"equipment.stiffness\" = [1e5, 2e5]\n",
     'give "equipment.frequency_ratio" or "equipment.stiffness", not both'),
    ("[sweep]\nintegrator = { from = 1, to = 2, count = 2 }\n",
     "[sweep] integrator: a {from, to, count} range needs a real-valued parameter"),
    ("[sweep]\nfixed_base = { from = 0, to = 1, count = 2 }\n",
     "[sweep] fixed_base: a {from, to, count} range needs a real-valued parameter"),
    ("[sweep]\nequipment.frequency_ratio = { from = 0.1, to = 1.0, count = 100000000 }\n",
     "count = 100000000: must be <= 100000"),
    ("[sweep]\nequipment.frequency_ratio = { from = 0.1, to = 1.0, count = 1000000000000 }\n",
     "count = 1000000000000: must be <= 100000"),
    ("[sweep]\nequipment.frequency_ratio = { from = 0.1, to = 1.0, count = 100000 }\n"
     "bearing.damping_ratio = { from = 0.05, to = 0.3, count = 100000 }\n",
     "10000000000 points (100000 x 100000 x 1 case(s)): at most 100000 per sweep"),
])
def test_bad_sweeps_are_refused_in_one_line(tmp_path, fmu_path, table, message):
    """In a subprocess with a time limit: before the fix these ran (ignoring the ratio, or
    rounding a range of integers), hung, raised MemoryError or were OOM-killed."""
    p = _bad(tmp_path, table)
    out = tmp_path / "o"
    run = subprocess.run([sys.executable, "-m", "isofmu", "sweep", str(p), "--quiet", "--out",
                          str(out), "--fmu", str(fmu_path)], capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 2 and run.stderr.count("\n") == 1, run.stderr
    assert message in run.stderr and str(p) in run.stderr, run.stderr
    assert not out.exists()


def test_too_many_workers_are_refused(tmp_path, fmu_path, capsys):
    n = sweep_module.MAX_WORKERS + 1
    assert sweep_module.MAX_WORKERS == 4 * (os.cpu_count() or 1)
    assert sweep(coarse(tmp_path, count=3), "--workers", n, "--quiet", "--out", tmp_path / "o",
                 "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"--workers {n}: at most {n - 1}" in err, err


def test_lists_of_integer_and_boolean_parameters(tmp_path, fmu_path):
    """fixed_base = [true, false] x integrator = ["exact", "newmark"]: on a fixed base the base
    moves with the ground, so its peak is the record's PGA (3.4155 m/s2, scale_to_pga); isolated,
    less; the two integrators agree to 2 % but are not the same computation."""
    p = _bad(tmp_path, '[sweep]\nfixed_base = [true, false]\nintegrator = ["exact", "newmark"]\n')
    out = tmp_path / "o"
    assert sweep(p, "--workers", 2, "--quiet", "--out", out, "--fmu", fmu_path) == 0
    rows = {(r[2], r[3]): [float(x) for x in r[4:]] for r in rows_of(out)}
    assert sorted(rows) == [("False", "1"), ("False", "2"), ("True", "1"), ("True", "2")]
    for integrator in ("1", "2"):
        assert rows[("True", integrator)][2] == pytest.approx(3.4155, rel=1e-9)
        assert rows[("False", integrator)][2] < 3.4155
    exact, newmark = np.array(rows[("False", "1")]), np.array(rows[("False", "2")])
    assert np.allclose(exact, newmark, rtol=0.02) and not np.array_equal(exact, newmark)


def test_a_second_sweep_into_the_same_folder_is_refused(tmp_path, fmu_path, capsys):
    path = coarse(tmp_path, count=40)
    out = tmp_path / "o"
    cmd = [sys.executable, "-m", "isofmu", "sweep", str(path), "--workers", "1", "--quiet",
           "--out", str(out), "--fmu", str(fmu_path)]
    first = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    partial = out / sweep_module.PARTIAL
    deadline = time.time() + 60
    while time.time() < deadline and not (
            partial.exists() and len(partial.read_text().splitlines()) >= 3):
        time.sleep(0.05)
    assert first.poll() is None, "the first sweep ended too early for the test"
    capsys.readouterr()
    assert sweep(path, "--workers", 1, "--quiet", "--out", out, "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another isofmu command is writing into it (pid " in err, err
    assert first.wait(timeout=120) == 0, first.stderr.read()
    assert [int(r[0]) for r in rows_of(out)] == list(range(40))


# -- Ctrl-C and kill -9 of a sweep on local workers --------------------------------------------

def _children(pid):
    """The pids whose parent is pid (from /proc)."""
    import os
    kids = []
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as f:
                    if int(f.read().rsplit(")", 1)[1].split()[1]) == pid:
                        kids.append(int(entry))
            except (OSError, ValueError, IndexError):
                pass
    return kids


def _wait_for_workers(p, timeout=60.0):
    """Until both pool workers have loaded the FMU (so each is past its set-up, which makes it
    end with its parent, and in the run): a readiness signal that holds on a loaded machine,
    where a fixed sleep did not. (A parent killed while a worker is still importing leaves
    that worker to end only when it finds the pool's pipe closed.)"""
    import time
    def ready():  # the pool's spawned interpreters, set up: past init_worker, FMU loaded
        found = []
        for kid in _children(p.pid):
            try:
                with open(f"/proc/{kid}/cmdline", "rb") as f:
                    if b"spawn_main" not in f.read():
                        continue  # a short-lived helper process, the resource tracker
                with open(f"/proc/{kid}/maps") as f:
                    if "IsolatedStructureEquipment.so" in f.read():
                        found.append(kid)
            except OSError:
                pass
        return found
    deadline = time.time() + timeout
    while len(ready()) < 2 and time.time() < deadline and p.poll() is None:
        time.sleep(0.05)


def _start_sweep(tmp_path, fmu_path, k):
    import subprocess
    import sys
    from helpers import SCENARIOS
    return subprocess.Popen(
        [sys.executable, "-m", "isofmu", "sweep", str(SCENARIOS / "fig22_14_frequency_ratio.toml"),
         "--workers", "2", "--quiet", "--out", str(tmp_path / f"o{k}"), "--fmu", str(fmu_path)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_ctrl_c_of_a_sweep_on_two_workers_ends_it_with_130(tmp_path, fmu_path):
    """Before: 4 of 10 tries hung (the workers took the SIGINT too)."""
    import signal
    import time
    for k in range(5):
        p = _start_sweep(tmp_path, fmu_path, k)
        _wait_for_workers(p)
        time.sleep(0.2 * k)
        p.send_signal(signal.SIGINT)
        _, err = p.communicate(timeout=30)
        assert p.returncode == 130 and "interrupted" in err, (k, p.returncode, err)


def test_kill_9_of_the_sweep_parent_ends_its_workers(tmp_path, fmu_path):
    """Before: the workers and the resource tracker ran on forever."""
    import os
    import signal
    import time
    p = _start_sweep(tmp_path, fmu_path, "k")
    _wait_for_workers(p)
    kids = _children(p.pid)
    assert kids, ("the sweep started no worker", p.poll(), p.poll() is not None and p.communicate())
    os.kill(p.pid, signal.SIGKILL)
    p.communicate(timeout=10)
    deadline = time.time() + 10
    while time.time() < deadline and any(os.path.exists(f"/proc/{k}") and
                                         "Z" not in open(f"/proc/{k}/stat").read().split()[2]
                                         for k in kids if os.path.exists(f"/proc/{k}")):
        time.sleep(0.2)
    alive = [k for k in kids if os.path.exists(f"/proc/{k}")
             and open(f"/proc/{k}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"]
    assert not alive, alive

"""`isofmu sweep`: the Fig. 22.14 study against an independent reference, identical results
from every executor, resuming an interrupted sweep, and bad input."""

import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from helpers import SCENARIOS, interrupt_after, on_every_executor, read_table, summary_of
from helpers import coarse_sweep as coarse
from helpers import isofmu_sweep as sweep
from helpers import write_scenario as write
from isofmu.studies import sweep as sweep_module
from reference import TABLE_22_2, foh_response, mck


def reference_peaks(a, ratio):
    """scipy-expm peaks for one point of a (the record scaled to the Handbook's PGA), parameters
    derived here by hand from Table 22.2."""
    p = dict(TABLE_22_2)
    w_s = math.sqrt(p["structure.stiffness"] / p["structure.mass"])
    p["equipment.stiffness"] = p["equipment.mass"] * (ratio * w_s) ** 2
    p["equipment.damping"] = 2 * 0.05 * math.sqrt(p["equipment.stiffness"] * p["equipment.mass"])
    _, _, acc = foh_response(*mck(p), a, 0.02)  # the record linear between samples
    return np.max(np.abs(acc), axis=0)


def test_coarse_fig22_14_matches_independent_reference(tmp_path, fmu_path, elcentro_scaled,
                                                         capsys):
    out = tmp_path / "out"
    assert sweep(coarse(tmp_path), "--workers", 2, "--quiet", "--check", "--out", out,
                 "--fmu", fmu_path, "--figures", "all") == 0
    header, rows = read_table(out / "sweep.csv")
    assert header == ["point", "case", "equipment.frequency_ratio",
                      "peak equipment.acceleration [m/s2]", "peak structure.acceleration [m/s2]",
                      "peak base.acceleration [m/s2]"]
    assert len(rows) == 9 and [int(r[0]) for r in rows] == list(range(9))
    for r in rows:
        ref = reference_peaks(elcentro_scaled[1], float(r[2]))
        got = np.array([float(x) for x in r[3:]])
        assert np.allclose(got, ref, rtol=1e-9, atol=0), (r[2], got, ref)
    s = summary_of(out)
    f = s["findings"]["isolated"]
    p = TABLE_22_2  # eq. 22.26 and eq. 22.13 / w_s, from the Handbook's table
    m_tot = p["equipment.mass"] + p["structure.mass"] + p["base.mass"]
    w_s = math.sqrt(p["structure.stiffness"] / p["structure.mass"])
    assert f["critical_frequency_ratio"] == pytest.approx(math.sqrt(
        (p["bearing.stiffness"] / p["structure.stiffness"]) /
        (2 * (1 + (p["base.mass"] + p["equipment.mass"]) / p["structure.mass"]))), rel=1e-12)
    assert f["tuning_frequency_ratio"] == pytest.approx(
        math.sqrt(p["bearing.stiffness"] / m_tot) / w_s, rel=1e-12)
    assert s["expectations"][0]["passed"] and (out / "sweep.png").stat().st_size > 10_000
    assert not (out / sweep_module.PARTIAL).exists()


def test_full_fig22_14_scenario_reproduces_the_handbook(tmp_path, fmu_path):
    """200 points: the equipment peak lies at 0.23-0.24 (tuning to w_1), and the equipment
    curve drops below the structure's near 0.16, close to eq. 22.26's 0.169."""
    out = tmp_path / "fig"
    assert sweep(SCENARIOS / "fig22_14_frequency_ratio.toml", "--quiet", "--check",
                 "--out", out, "--fmu", fmu_path) == 0
    s = summary_of(out)
    f = s["findings"]["isolated"]
    assert 0.22 <= f["equipment.acceleration"]["argmax"] <= 0.245
    assert 0.15 <= f["equipment_below_structure_up_to"] <= 0.17
    assert s["points"] == 200 and all(e["passed"] for e in s["expectations"])


def test_local_processes_and_dask_give_identical_results(tmp_path, fmu_path):
    outs = on_every_executor(coarse(tmp_path, count=6), tmp_path, fmu_path)
    texts = [(o / "sweep.csv").read_text() for o in outs]
    assert texts[0] == texts[1] == texts[2]


def test_resume_finishes_an_interrupted_sweep(tmp_path, fmu_path, monkeypatch):
    path = coarse(tmp_path, count=8)
    full = tmp_path / "full"
    assert sweep(path, "--workers", 1, "--quiet", "--out", full, "--fmu", fmu_path) == 0

    out = tmp_path / "interrupted"
    interrupt_after(monkeypatch, 5)
    assert sweep(path, "--workers", 1, "--quiet", "--out", out, "--fmu", fmu_path) == 130
    monkeypatch.undo()
    partial = (out / sweep_module.PARTIAL).read_text().splitlines()
    assert len(partial) == 2 + 5 and not (out / "sweep.csv").exists()
    with open(out / sweep_module.PARTIAL, "a") as f:
        f.write("6,isolated,0.3")  # a torn last line, as a kill mid-write leaves
    assert sweep(path, "--workers", 2, "--quiet", "--resume", "--out", out, "--fmu",
                 fmu_path) == 0
    s = summary_of(out)
    assert (s["computed_now"], s["resumed"]) == (3, 5)
    assert (out / "sweep.csv").read_text() == (full / "sweep.csv").read_text()


def test_resume_after_the_process_is_killed(tmp_path, fmu_path):
    path = coarse(tmp_path, count=40)
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "isofmu", "sweep", str(path), "--workers", "2", "--quiet",
           "--out", str(out), "--fmu", str(fmu_path)]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    partial = out / sweep_module.PARTIAL
    deadline = time.time() + 60
    while time.time() < deadline:
        if partial.exists() and len(partial.read_text().splitlines()) >= 2 + 4:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the whole session: parent and its workers
    proc.wait(timeout=30)
    done = len(partial.read_text().splitlines()) - 2
    assert 4 <= done < 40
    run = subprocess.run(cmd + ["--resume"], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    s = summary_of(out)
    assert s["resumed"] >= 4 and s["computed_now"] + s["resumed"] == 40
    header, rows = read_table(out / "sweep.csv")
    assert [int(r[0]) for r in rows] == list(range(40))


def test_resume_refuses_results_of_another_sweep(tmp_path, fmu_path, capsys):
    out = tmp_path / "o"
    out.mkdir()
    (out / sweep_module.PARTIAL).write_text("# sweep 0123456789abcdef\npoint,case\n")
    assert sweep(coarse(tmp_path, count=3), "--resume", "--quiet", "--out", out, "--fmu",
                 fmu_path) == 2
    assert "another sweep definition" in capsys.readouterr().err


@pytest.mark.parametrize("table,message", [
    ("[sweep]\nequipment.frequency_ratoi = [0.1, 0.2]\n",
     'unknown key "equipment.frequency_ratoi" (did you mean "equipment.frequency_ratio"?)'),
    ("[sweep]\n\"base.mass\" = [1.0, -2.0]\n", "base.mass = -2.0: must be positive"),
    ("[sweep]\n\"bearing.stiffness\" = { from = 1.0, to = 2.0 }\n",
     'missing required key "count"'),
    ("[sweep]\n\"bearing.stiffness\" = 3.0\n", "expected a list of values or a table"),
])
def test_bad_sweeps_give_one_line_and_exit_2(tmp_path, fmu_path, capsys, table, message):
    text = coarse(tmp_path).read_text().split("[sweep]")[0] + table
    p = write(tmp_path, text, "bad.toml")
    assert sweep(p, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and str(p) in err, err


def test_grid_of_two_parameters(tmp_path, fmu_path):
    text = coarse(tmp_path).read_text().split("[sweep]")[0] + (
        '[sweep]\nequipment.frequency_ratio = [0.2, 2.0]\n"bearing.damping_ratio" = '
        '[0.05, 0.15, 0.25]\n')
    p = write(tmp_path, text, "grid.toml")
    out = tmp_path / "g"
    assert sweep(p, "--workers", 2, "--quiet", "--out", out, "--fmu", fmu_path) == 0
    header, rows = read_table(out / "sweep.csv")
    assert len(rows) == 6 and header[2:4] == ["equipment.frequency_ratio",
                                               "bearing.damping_ratio"]
    # more bearing damping, less base acceleration at the same equipment ratio (isolation)
    base = {(float(r[2]), float(r[3])): float(r[6]) for r in rows}
    assert base[(0.2, 0.05)] > base[(0.2, 0.15)] > base[(0.2, 0.25)]

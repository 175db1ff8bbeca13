"""`isofmu sweep` on the batch engine: the FMU's peaks to 1e-12, the engine 'auto' picks, a
sweep.csv that does not depend on how the points were chunked, resuming an interrupted batch
sweep, and the refusals (an executor with --engine batch, resuming on the other engine)."""

import json
from pathlib import Path

import numpy as np
import pytest

from helpers import coarse_sweep as coarse
from isofmu import batch, cli, sweep as sweep_module


def sweep(*args):
    return cli.main(["sweep", *map(str, args)])


def peaks_of(out):
    lines = (Path(out) / "sweep.csv").read_text().splitlines()
    return lines[0], np.array([[float(x) for x in r.split(",")[3:]] for r in lines[1:]])


def test_batch_sweep_equals_the_fmu_sweep(tmp_path, fmu_path):
    path = coarse(tmp_path, count=9)
    for engine, extra in (("fmu", ["--workers", 1]), ("batch", []), ("auto", [])):
        assert sweep(path, "--quiet", "--check", "--engine", engine, *extra, "--out",
                     tmp_path / engine, "--fmu", fmu_path) == 0
    head_f, fmu = peaks_of(tmp_path / "fmu")
    head_b, mine = peaks_of(tmp_path / "batch")
    assert head_f == head_b and np.allclose(mine, fmu, rtol=1e-12, atol=0)
    s = json.loads((tmp_path / "batch" / "summary.json").read_text())
    assert s["engine"] == "batch" and s["executor"] == "the batch engine in this process"
    auto = json.loads((tmp_path / "auto" / "summary.json").read_text())
    assert auto["engine"] == "batch" and auto["engine_choice"].startswith("auto")
    assert (tmp_path / "auto" / "sweep.csv").read_bytes() == \
        (tmp_path / "batch" / "sweep.csv").read_bytes()
    assert json.loads((tmp_path / "fmu" / "summary.json").read_text())["engine"] == "fmu"


def test_auto_with_workers_runs_the_fmu(tmp_path, fmu_path):
    out = tmp_path / "o"
    assert sweep(coarse(tmp_path, count=3), "--quiet", "--workers", 1, "--out", out,
                 "--fmu", fmu_path) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["engine"] == "fmu" and "--workers" in s["engine_choice"]


def test_chunking_does_not_change_a_byte(tmp_path, fmu_path, monkeypatch):
    path = coarse(tmp_path, count=7)
    texts = []
    for chunk in (1, 3, 64):
        monkeypatch.setattr(batch, "SWEEP_CHUNK", chunk)
        out = tmp_path / f"c{chunk}"
        assert sweep(path, "--quiet", "--out", out, "--fmu", fmu_path) == 0
        texts.append((out / "sweep.csv").read_bytes())
    assert texts[0] == texts[1] == texts[2]


def test_an_interrupted_batch_sweep_resumes(tmp_path, fmu_path, monkeypatch, capsys):
    path = coarse(tmp_path, count=8)
    full = tmp_path / "full"
    assert sweep(path, "--quiet", "--out", full, "--fmu", fmu_path) == 0
    out = tmp_path / "out"
    monkeypatch.setattr(batch, "SWEEP_CHUNK", 2)
    real, calls = batch.simulate, []

    def dying(*args, **kwargs):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*args, **kwargs)
    monkeypatch.setattr(batch, "simulate", dying)
    assert sweep(path, "--quiet", "--out", out, "--fmu", fmu_path) == 130
    monkeypatch.setattr(batch, "simulate", real)
    partial = (out / sweep_module.PARTIAL).read_text().splitlines()
    assert len(partial) == 2 + 4 and not (out / "sweep.csv").exists()
    capsys.readouterr()
    # the FMU's peaks differ in the last digits: not mixed into a batch sweep's log
    assert sweep(path, "--quiet", "--resume", "--engine", "fmu", "--workers", 1, "--out", out,
                 "--fmu", fmu_path) == 2
    assert "another sweep definition" in capsys.readouterr().err
    assert sweep(path, "--quiet", "--resume", "--out", out, "--fmu", fmu_path) == 0
    s = json.loads((out / "summary.json").read_text())
    assert (s["computed_now"], s["resumed"]) == (4, 4)
    assert (out / "sweep.csv").read_bytes() == (full / "sweep.csv").read_bytes()


@pytest.mark.parametrize("extra,message", [
    (["--workers", "2"], "--engine batch runs in this process; --workers distributes FMU runs"),
    (["--scheduler", "tcp://127.0.0.1:1"], "--engine batch runs in this process; --scheduler"),
])
def test_engine_batch_refuses_an_executor(tmp_path, fmu_path, capsys, extra, message):
    assert sweep(coarse(tmp_path, count=3), "--quiet", "--engine", "batch", *extra, "--out",
                 tmp_path / "o", "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err

"""Record suites (`[ground_motion] records`): statistics against numpy/scipy from the per-record
peaks, every record's peaks equal to a single-record `isofmu run` (to 1e-12), spectral-
acceleration scaling against eqsig's Nigam-Jennings oscillator at the isolated period from
numpy's eigenvalues, a suite over a sweep equal to the sweep of each record, identical results
from every executor (local 1 and 2 processes, a Dask LocalCluster), resuming after an
interruption, bad suites in one line with exit 2, and the shipped records' provenance."""

import json
import math
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from helpers import (ELCENTRO, ROOT, SCENARIOS, interrupt_after, isofmu_run, on_every_executor,
                     read_table, summary_of)
from helpers import isofmu_sweep as sweep
from isofmu.studies import suite as suite_module
from reference import TABLE_22_2, mck

SHIPPED = SCENARIOS / "suite_kanai_tajimi.toml"
KT = ROOT / "records" / "suite_kt"
G = 9.80665


def peaks_of(path):
    """{(case, record): {output: peak}} of a suite.csv."""
    header, rows = read_table(path)
    cols = [(i, h[len("peak "):].rsplit(" [", 1)[0]) for i, h in enumerate(header)
            if h.startswith("peak ")]
    return {(r[0], r[1]): {o: float(r[i]) for i, o in cols} for r in rows}


def isolated_period():
    """2 pi / w_1 of Table 22.2 from numpy's generalised eigenvalues (eq. 22.12)."""
    M, K, _ = mck()
    w2 = np.linalg.eigvals(np.linalg.solve(M, K)).real
    return 2 * math.pi / math.sqrt(min(w2))


@pytest.fixture(scope="module")
def shipped(tmp_path_factory, fmu_path):
    out = tmp_path_factory.mktemp("suite") / "out"
    assert sweep(SHIPPED, "--workers", 2, "--quiet", "--check", "--out", out,
                 "--fmu", fmu_path, "--figures", "all") == 0
    return out, summary_of(out)


def suite_text(records, extra="", cases='[[case]]\nname = "isolated"\n', scaling=""):
    return (f'[scenario]\nname = "s"\n[ground_motion]\nrecords = {json.dumps(records)}\n'
            f'{scaling}\n{extra}\n[simulation]\noutputs = ["equipment.acceleration", '
            f'"structure.acceleration", "base.displacement", "structure.base_shear"]\n{cases}')


def two_records(tmp_path):
    """Two short records of the shipped suite in tmp_path/suite/ (10 s each)."""
    folder = tmp_path / "suite"
    folder.mkdir()
    for name in ("kt_01.csv", "kt_02.csv"):
        lines = (KT / name).read_text().splitlines()[:502]
        (folder / name).write_text("\n".join(lines) + "\n")
    return folder


# -- statistics ---------------------------------------------------------------------------------

def test_statistics_equal_numpy_and_scipy_of_the_per_record_peaks(shipped):
    from scipy import stats
    out, s = shipped
    peaks = peaks_of(out / "suite.csv")
    assert len(peaks) == 7 * 2
    header, rows = read_table(out / "suite_statistics.csv")
    table = {(r[0], r[1]): dict(zip(header, r)) for r in rows}
    for case in ("isolated", "fixed base"):
        for o in s["outputs"]:
            x = np.array([peaks[(case, f"kt_{k:02d}.csv")][o] for k in range(1, 8)])
            st = s["cases"][case]["statistics"][o]
            assert st["records"] == 7
            assert st["mean"] == pytest.approx(np.mean(x), rel=1e-12, abs=0)
            assert st["median"] == pytest.approx(np.sort(x)[3], rel=1e-12, abs=0)
            assert st["max"] == np.max(x) and st["min"] == np.min(x)
            assert st["design"] == st["mean"]  # 7 records: the mean (EN 1998-1 4.3.3.4.3)
            row = table[(case, o)]
            assert float(row["mean"]) == st["mean"] and float(row["max"]) == st["max"]
            if np.all(x > 0):
                beta = np.std(np.log(x), ddof=1)
                fit = stats.lognorm(s=beta, scale=stats.gmean(x))
                assert st["lognormal_median"] == pytest.approx(fit.median(), rel=1e-12)
                assert st["dispersion"] == pytest.approx(beta, rel=1e-12)
                # the 84th percentile: the lognormal's quantile at Phi(1) = 0.8413
                assert st["p84"] == pytest.approx(fit.ppf(stats.norm.cdf(1.0)), rel=1e-9)
                assert float(row["p84"]) == st["p84"]
            else:  # the fixed base's base displacement: all zero, no lognormal
                assert np.all(x == 0) and st["p84"] is None and row["p84"] == ""


def test_statistics_of_few_records_and_the_design_value():
    from isofmu.results.stats import suite_statistics
    st = suite_statistics([2.0, 8.0])
    assert st["design"] == 8.0  # fewer than 7 records: the maximum
    # ln 2, ln 8: mean ln 4, sample std (ddof 1) sqrt(2) ln 2, so p84 = 4 * 2^sqrt(2)
    assert st["p84"] == pytest.approx(4.0 * 2.0 ** math.sqrt(2), rel=1e-12)
    one = suite_statistics([3.0])
    assert one["mean"] == one["max"] == 3.0 and one["dispersion"] is None


def test_shipped_suite_meets_the_modal_estimate(shipped):
    """Scaled to PSa(T1, zeta_1), every record's base displacement is the modal estimate
    G_1 phi_b PSa / w_1^2 of numpy's modes within 1 % (the scenario's [[expect]])."""
    out, s = shipped
    M, K, _ = mck()
    w2, v = np.linalg.eig(np.linalg.solve(M, K))
    k = int(np.argmin(w2.real))
    phi = v[:, k].real
    gamma = phi @ M @ np.ones(3) / (phi @ M @ phi)
    estimate = gamma * phi[2] * 0.1 * G / w2[k].real
    peaks = peaks_of(out / "suite.csv")
    for k in range(1, 8):
        assert peaks[("isolated", f"kt_{k:02d}.csv")]["base.displacement"] == \
            pytest.approx(estimate, rel=0.01)
    assert all(e["passed"] for e in s["expectations"]) and len(s["expectations"]) == 4


# -- equivalence --------------------------------------------------------------------------------

def test_every_record_equals_a_single_record_run(shipped, tmp_path, fmu_path):
    out, s = shipped
    peaks = peaks_of(out / "suite.csv")
    for name, rec in s["records"].items():
        text = (f'[scenario]\nname = "one"\n[ground_motion]\nrecord = "{KT / name}"\n'
                f'scale = {rec["scale_factor"]!r}\n[simulation]\noutputs = {json.dumps(s["outputs"])}\n'
                '[[case]]\nname = "isolated"\n[[case]]\nname = "fixed base"\nfixed_base = true\n')
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        single = tmp_path / name
        assert isofmu_run(path, "--quiet", "--out", single, "--fmu", fmu_path) == 0
        one = summary_of(single)
        for case in ("isolated", "fixed base"):
            for o in s["outputs"]:
                want = one["cases"][case]["peaks"][o]["peak"]
                assert peaks[(case, name)][o] == pytest.approx(want, rel=1e-12, abs=1e-300)
                assert s["cases"][case]["peaks"][name][o] == peaks[(case, name)][o]


def test_scale_to_sa_against_eqsig_at_the_isolated_period(shipped):
    """Every record, scaled by the suite's factor, has eqsig's Nigam-Jennings PSa = 0.1 g at
    T1 = 2 pi / w_1 (numpy) and 2.38 % damping."""
    from eqsig import sdof
    _, s = shipped
    period = isolated_period()
    assert s["records"]["kt_01.csv"]["scale_to_sa"]["period_s"] == pytest.approx(period,
                                                                                 rel=1e-9)
    for name, rec in s["records"].items():
        raw = np.loadtxt(KT / name, delimiter=",", skiprows=1)[:, 1]
        _, _, psa = sdof.pseudo_response_spectra(raw * rec["scale_factor"], 0.02,
                                                 np.array([period]), 0.0238)
        assert psa[0] == pytest.approx(0.1 * G, rel=1e-7), name
        assert rec["pga_m_s2"] == pytest.approx(np.max(np.abs(raw)) * rec["scale_factor"],
                                                rel=1e-12)


def test_a_suite_of_mixed_formats_scaled_to_a_pga(tmp_path, fmu_path):
    """An AT2 file (in g, with its event and station) and a CSV in one suite: each read by its
    own format, both scaled to 0.3 g; each equals its single-record run."""
    folder = two_records(tmp_path)
    t, a = np.loadtxt(ELCENTRO, delimiter=",", skiprows=1, unpack=True)
    values = " ".join(f"{v / G:.7E}" for v in a[:750])
    (folder / "elc.AT2").write_text(
        "PEER NGA STRONG MOTION DATABASE RECORD\nImperial Valley-02, 5/19/1940, El Centro "
        "Array #9, 180\nACCELERATION TIME SERIES IN UNITS OF G\nNPTS=  750, DT=   .0200 SEC\n"
        + values + "\n")
    path = tmp_path / "mixed.toml"
    path.write_text(suite_text(["suite/*.AT2", "suite/kt_02.csv"],
                               scaling='scale_to_pga = "0.3 g"'))
    out = tmp_path / "mixed"
    assert isofmu_run(path, "--quiet", "--out", out, "--fmu", fmu_path) == 0
    s = summary_of(out)
    assert list(s["records"]) == ["elc.AT2", "kt_02.csv"]
    assert s["records"]["elc.AT2"]["record"]["station"].startswith("El Centro")
    assert all(r["pga_m_s2"] == pytest.approx(0.3 * G, rel=1e-12)
               for r in s["records"].values())
    peaks = peaks_of(out / "suite.csv")
    for name in ("elc.AT2", "kt_02.csv"):
        single = tmp_path / f"one_{name}"
        p = tmp_path / f"one_{name}.toml"
        p.write_text(f'[scenario]\nname = "one"\n[ground_motion]\nrecord = "suite/{name}"\n'
                     'scale_to_pga = "0.3 g"\n[simulation]\noutputs = ["equipment.acceleration"'
                     ', "structure.acceleration", "base.displacement", "structure.base_shear"]'
                     '\n[[case]]\nname = "isolated"\n')
        assert isofmu_run(p, "--quiet", "--out", single, "--fmu", fmu_path) == 0
        one = summary_of(single)["cases"]["isolated"]["peaks"]
        for o, v in peaks[("isolated", name)].items():
            assert v == pytest.approx(one[o]["peak"], rel=1e-12)


def test_a_sweep_over_a_suite_equals_the_sweep_of_each_record(tmp_path, fmu_path):
    """Also with a sweep value (floor.spectral_demand) among the outputs."""
    two_records(tmp_path)
    grid = '[sweep]\nequipment.frequency_ratio = [0.2, 1.0, 5.0]\n'
    path = tmp_path / "over.toml"
    path.write_text(suite_text(["suite/*.csv"]).replace(
        '"structure.base_shear"]', '"structure.base_shear", "floor.spectral_demand"]') + grid)
    out = tmp_path / "over"
    assert sweep(path, "--workers", 2, "--quiet", "--out", out, "--fmu", fmu_path,
                 "--figures", "all") == 0
    header, rows = read_table(out / "suite.csv")
    assert header[:3] == ["case", "record", "equipment.frequency_ratio"] and len(rows) == 6
    suite_peaks = {(r[1], float(r[2])): [float(x) for x in r[5:]] for r in rows}
    for name in ("kt_01.csv", "kt_02.csv"):
        p = tmp_path / f"{name}.toml"
        p.write_text(f'[scenario]\nname = "one"\n[ground_motion]\nrecord = "suite/{name}"\n'
                     '[simulation]\noutputs = ["equipment.acceleration", '
                     '"structure.acceleration", "base.displacement", "structure.base_shear", '
                     '"floor.spectral_demand"]\n[[case]]\nname = "isolated"\n' + grid)
        one = tmp_path / f"sweep_{name}"
        assert sweep(p, "--workers", 1, "--quiet", "--out", one, "--fmu", fmu_path) == 0
        _, srows = read_table(one / "sweep.csv")
        for r in srows:
            assert np.allclose(suite_peaks[(name, float(r[2]))], [float(x) for x in r[3:]],
                               rtol=1e-12, atol=0)
    # each point's statistics are those of its two records
    _, stat_rows = read_table(out / "suite_statistics.csv")
    for r in stat_rows:
        ratio, o = float(r[1]), r[2]
        j = ["equipment.acceleration", "structure.acceleration", "base.displacement",
             "structure.base_shear", "floor.spectral_demand"].index(o)
        x = [suite_peaks[(n, ratio)][j] for n in ("kt_01.csv", "kt_02.csv")]
        assert float(r[5]) == pytest.approx(np.mean(x), rel=1e-12)
        assert float(r[10]) == max(x)
    assert (out / "suite.png").stat().st_size > 10_000


# -- executors and resume -----------------------------------------------------------------------

def test_local_processes_and_dask_give_identical_suite_csv(tmp_path, fmu_path):
    two_records(tmp_path)
    path = tmp_path / "s.toml"
    path.write_text(suite_text(["suite/*.csv"], cases='[[case]]\nname = "isolated"\n'
                               '[[case]]\nname = "fixed"\nfixed_base = true\n'))
    outs = on_every_executor(path, tmp_path, fmu_path)
    texts = [(o / "suite.csv").read_bytes() for o in outs]
    assert texts[0] == texts[1] == texts[2]
    assert [(o / "suite_statistics.csv").read_bytes() for o in outs].count(
        (outs[0] / "suite_statistics.csv").read_bytes()) == 3


def test_resume_finishes_an_interrupted_suite(tmp_path, fmu_path, monkeypatch):
    two_records(tmp_path)
    path = tmp_path / "s.toml"
    path.write_text(suite_text(["suite/*.csv"], extra="", cases='[[case]]\nname = "a"\n'
                               '[[case]]\nname = "b"\n"bearing.damping_ratio" = 0.2\n'))
    full = tmp_path / "full"
    assert sweep(path, "--workers", 1, "--quiet", "--out", full, "--fmu", fmu_path) == 0
    out = tmp_path / "cut"
    calls = interrupt_after(monkeypatch, 3)
    assert sweep(path, "--workers", 1, "--quiet", "--out", out, "--fmu", fmu_path) == 130
    monkeypatch.undo()
    assert [m for _, m in calls] == [0, 1, 0]  # the runs alternate between the two records
    partial = (out / suite_module.PARTIAL).read_text().splitlines()
    assert len(partial) == 2 + 3 and not (out / "suite.csv").exists()
    assert sweep(path, "--workers", 2, "--quiet", "--resume", "--out", out, "--fmu",
                 fmu_path) == 0
    s = summary_of(out)
    assert (s["computed_now"], s["resumed"]) == (1, 3)
    assert (out / "suite.csv").read_bytes() == (full / "suite.csv").read_bytes()
    assert not (out / suite_module.PARTIAL).exists()
    assert sweep(path, "--quiet", "--resume", "--out", out, "--fmu", fmu_path) == 0  # complete


def test_resume_after_a_record_changed_is_refused(tmp_path, fmu_path, monkeypatch, capsys):
    folder = two_records(tmp_path)
    path = tmp_path / "s.toml"
    path.write_text(suite_text(["suite/*.csv"]))
    out = tmp_path / "o"
    interrupt_after(monkeypatch, 1)
    assert sweep(path, "--workers", 1, "--quiet", "--out", out, "--fmu", fmu_path) == 130
    monkeypatch.undo()
    lines = (folder / "kt_02.csv").read_text().splitlines()
    lines[3] = "0.04,0.5"  # one sample of the second record changed
    (folder / "kt_02.csv").write_text("\n".join(lines) + "\n")
    capsys.readouterr()
    assert sweep(path, "--quiet", "--resume", "--out", out, "--fmu", fmu_path) == 2
    assert "another sweep definition" in capsys.readouterr().err


# -- figures ------------------------------------------------------------------------------------

def test_the_figure_is_png_at_150_dpi_and_svg(shipped):
    from PIL import Image
    import xml.etree.ElementTree as ET
    out, _ = shipped
    with Image.open(out / "suite.png") as im:
        assert round(im.info["dpi"][0]) >= 150 and im.size[0] >= 1200
    root = ET.parse(out / "suite.svg").getroot()
    assert root.tag.endswith("svg")
    text = (out / "suite.svg").read_text()
    assert "peak absolute equipment acceleration" in text and "84th percentile" in text


# -- bad input ----------------------------------------------------------------------------------

BAD = [
    ('records = []', "expected a list of record files or globs"),
    ('records = ["nowhere/*.AT2"]', "records[0] = 'nowhere/*.AT2': matches no file in any of "
                                    "the folders searched"),
    ('records = ["suite/missing.csv"]', "no such file in any of the folders searched"),
    ('records = ["suite/*.csv", "suite/kt_01.csv"]', "kt_01.csv is already in the suite"),
    ('records = ["suite/*.csv"]\nrecord = "suite/kt_01.csv"', 'give "record" (one file) or '
                                                              '"records" (a suite), not both'),
    ('records = ["suite/*.csv"]\nscale = 2.0\nscale_to_pga = 3.0', 'give one of "scale"'),
    ('records = ["suite/*.csv"]\nscale_to_sa = { period = 2.5 }', 'missing required key "value"'),
    ('records = ["suite/*.csv"]\nscale_to_sa = { period = "long", value = 1.0 }',
     'expected a period in s or "isolated"'),
    ('records = ["suite/*.csv"]\nscale_to_sa = { period = 2.5, value = "1 furlong" }',
     "expected a number (m/s2) or a number and a unit"),
    ('records = ["suite/*.csv"]\nscale_to_sa = { period = 2.5, value = 1.0, damping = 1.5 }',
     "must be below 1"),
    ('records = ["suite/*.csv"]\nscale_to_sa = { period = 2.5, value = 1.0, dampign = 0.1 }',
     'unknown key "dampign" (did you mean "damping"?)'),
    ('records = [3]', "expected a list of record files or globs"),
    # before (issue 20): a PSa of nan, reported as "the motion is all zeros"
    ('records = ["suite/*.csv"]\nscale_to_sa = { period = 1e-300, value = 1.0 }',
     "scale_to_sa] period = 1e-300: must be between 1e-06 and 1e+06 s"),
]


@pytest.mark.parametrize("table,message", BAD, ids=[m[:30] for _, m in BAD])
def test_bad_suites_give_one_line_and_exit_2(tmp_path, fmu_path, capsys, table, message):
    two_records(tmp_path)
    p = tmp_path / "bad.toml"
    p.write_text(f'[scenario]\nname = "s"\n[ground_motion]\n{table}\n[[case]]\nname = "i"\n')
    assert isofmu_run(p, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and str(p) in err, err
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("name,content,message", [
    ("torn.csv", "time_s,accel_m_s2\n0.0,0.1\n0.02,0.2\n0.04,0.", "truncated"),
    ("vel.VT2", "x\n", "PEER velocity record"),
    ("empty.csv", "", "empty"),
])
def test_a_bad_file_in_a_glob_is_named(tmp_path, fmu_path, capsys, name, content, message):
    folder = two_records(tmp_path)
    (folder / name).write_text(content)
    p = tmp_path / "bad.toml"
    p.write_text(suite_text(["suite/*"]))
    assert isofmu_run(p, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"records: 'suite/{name}'" in err and message in err, err


@pytest.mark.parametrize("case,message", [
    ("fixed_base = true", "needs an isolated case"),
    # eq. 22.12's period is the linear bearing's: a friction pendulum has none to scale to
    ('"bearing.model" = 4', "bearing.model = 4 (friction pendulum); give the period in s"),
])
def test_the_isolated_period_needs_an_isolated_linear_case(tmp_path, fmu_path, capsys, case,
                                                           message):
    two_records(tmp_path)
    p = tmp_path / "bad.toml"
    p.write_text(suite_text(["suite/*.csv"], cases=f'[[case]]\nname = "c"\n{case}\n',
                            scaling='scale_to_sa = { period = "isolated", value = 1.0 }'))
    assert isofmu_run(p, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


@pytest.mark.parametrize("simulation,message", [
    ("stop_time = 30.0", "past the end of the ground motion kt_01.csv (10 s)"),
    ("step = 0.015", "the ground motion elcentro.csv is sampled at dt = 0.02 s"),
])
def test_a_run_length_or_step_one_record_cannot_take_names_it(tmp_path, fmu_path, capsys,
                                                              simulation, message):
    folder = two_records(tmp_path)
    shutil.copy(ELCENTRO, folder / "elcentro.csv")
    p = tmp_path / "bad.toml"
    p.write_text(suite_text(["suite/*.csv"]).replace("[simulation]\n",
                                                     f"[simulation]\n{simulation}\n"))
    assert isofmu_run(p, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_expectations_of_a_suite_are_statistics(tmp_path, fmu_path, capsys):
    two_records(tmp_path)
    p = tmp_path / "bad.toml"
    p.write_text(suite_text(["suite/*.csv"]) + '[[expect]]\noutput = "base.displacement"\n'
                 'stat = "peak"\nmax = 1.0\n')
    assert isofmu_run(p, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert "stat = 'peak': must be one of" in err and "'p84'" in err
    p.write_text(suite_text(["suite/*.csv"]) + '[[expect]]\noutput = "base.displacement"\n'
                 'stat = "max"\nmax = 1e-6\nwhy = "fails"\n')
    assert isofmu_run(p, "--quiet", "--check", "--out", tmp_path / "o", "--fmu",
                      fmu_path) == 1


# -- the shipped records ------------------------------------------------------------------------

def test_the_shipped_records_are_what_their_generator_writes():
    sys.path.insert(0, str(KT))
    try:
        import generate
    finally:
        sys.path.remove(str(KT))
    made = generate.records()
    assert sorted(made) == sorted(p.name for p in KT.glob("*.csv")) and len(made) == 7
    for name, rec in made.items():
        assert (KT / name).read_text() == generate.text(rec), name
        shipped = np.loadtxt(KT / name, delimiter=",", skiprows=1)[:, 1]
        assert np.max(np.abs(shipped - rec.accel)) <= 5e-7


def test_scale_to_sa_of_a_single_record(tmp_path, fmu_path):
    """scale_to_sa works for one record too: El Centro to PSa(1.0 s, 5 %) = 0.2 g by eqsig."""
    from eqsig import sdof
    p = tmp_path / "one.toml"
    p.write_text(f'[scenario]\nname = "one"\n[ground_motion]\nrecord = "{ELCENTRO}"\n'
                 'scale_to_sa = { period = 1.0, value = "0.2 g" }\n[simulation]\n'
                 'stop_time = 2.0\n')
    out = tmp_path / "o"
    assert isofmu_run(p, "--quiet", "--out", out, "--fmu", fmu_path) == 0
    g = summary_of(out)["ground_motion"]
    assert g["scale_to_sa"]["damping"] == 0.05 and g["scale_to_sa"]["period_s"] == 1.0
    raw = np.loadtxt(ELCENTRO, delimiter=",", skiprows=1)[:, 1]
    _, _, psa = sdof.pseudo_response_spectra(raw * g["scale_factor"], 0.02, np.array([1.0]),
                                             0.05)
    assert psa[0] == pytest.approx(0.2 * G, rel=1e-7)


# -- scaling a record too short for its period, by an implausible factor (issue 20) ------------

def test_a_record_shorter_than_its_scaling_period_is_refused(tmp_path, fmu_path, capsys):
    """Before: a 2-sample record in a scale_to_sa suite got a factor of 2435 (PGA 248 g) and
    entered the statistics silently. A record shorter than the period it is scaled at (T1 =
    2.554 s, numpy) is refused in one line: an oscillator of that period has not finished one
    cycle within it."""
    folder = two_records(tmp_path)
    lines = (KT / "kt_03.csv").read_text().splitlines()
    (folder / "short.csv").write_text("\n".join(lines[:1] + lines[400:402]) + "\n")
    path = tmp_path / "s.toml"
    path.write_text(suite_text(["suite/*.csv"], scaling='scale_to_sa = { period = "isolated", '
                               'value = "0.1 g", damping = 0.0238 }'))
    capsys.readouterr()
    assert isofmu_run(path, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert ('[ground_motion] scale_to_sa (record "short.csv"): the motion lasts 0.02 s, less '
            f"than the period {isolated_period():.4g} s it is scaled at") in err, err
    assert not (tmp_path / "o").exists()


def test_an_implausible_scale_factor_is_warned_about(tmp_path, fmu_path, capsys):
    """Before: any factor was applied silently. A factor outside 1/4 .. 4 (each record's factor
    from eqsig's PSa at T1 here) is said on stderr and in the record's notes; the run goes
    on."""
    from eqsig import sdof
    folder = two_records(tmp_path)
    path = tmp_path / "s.toml"
    path.write_text(suite_text(["suite/*.csv"], scaling='scale_to_sa = { period = "isolated", '
                               'value = "1 g", damping = 0.0238 }'))
    capsys.readouterr()
    assert isofmu_run(path, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path) == 0
    err = capsys.readouterr().err.splitlines()
    notes = {n: r["notes"] for n, r in summary_of(tmp_path / "o")["records"].items()}
    warned = 0
    for name in ("kt_01.csv", "kt_02.csv"):
        raw = np.loadtxt(folder / name, delimiter=",", skiprows=1)[:, 1]
        psa = sdof.pseudo_response_spectra(raw, 0.02, np.array([isolated_period()]), 0.0238)[2]
        factor = G / psa[0]
        text = f"scale factor {factor:.4g} is outside 0.25 .. 4"
        said = [line for line in err if f'(record "{name}"): {text}' in line]
        if not 0.25 <= factor <= 4:
            warned += 1
            assert len(said) == 1 and said[0].startswith("isofmu: warning: [ground_motion] "
                                                         "scale_to_sa"), err
            assert any(n.startswith(text) for n in notes[name]), notes
        else:
            assert not said and not notes[name]
    assert warned, "the test needs a factor outside 1/4 .. 4"


def test_a_resampled_record_keeps_its_warnings(tmp_path, fmu_path, capsys):
    """Before: resampling a record ([simulation] resample = true) dropped its warnings (and
    metadata): a record scaled 5.7x (El Centro's 0.348 g to 2 g) said nothing."""
    p = tmp_path / "one.toml"
    p.write_text(f'[scenario]\nname = "one"\n[ground_motion]\nrecord = "{ELCENTRO}"\n'
                 'scale_to_pga = "2 g"\n[simulation]\nstop_time = 0.3\nstep = 0.015\n'
                 'resample = true\n')
    capsys.readouterr()
    assert isofmu_run(p, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path) == 0
    raw = np.loadtxt(ELCENTRO, delimiter=",", skiprows=1)[:, 1]
    factor = 2 * G / np.max(np.abs(raw))
    err = capsys.readouterr().err
    assert (f"isofmu: warning: [ground_motion] scale_to_pga = '2 g': scale factor {factor:.4g} "
            "is outside 0.25 .. 4") in err, err

"""Incremental dynamic analysis (isofmu.studies.ida, issue 23) end to end on a small suite: every
point of ida.csv against a single ``isofmu run`` of its record scaled by its factor through
the FMU (1e-12), the records' intensity against scipy.signal.lsim's PSa (a first-order hold:
exact for the record linear between samples), the fragility fits against scipy's optimiser and
lognormal fit on the first exceedances the test derives from ida.csv itself, resume, the lean
default (no PNG) and bad [ida] input as one line."""

import json
import math

import numpy as np
import pytest
from helpers import ROOT, isofmu_run, isofmu_sweep, read_table, summary_of, write_scenario
from scipy import optimize, signal, stats

from isofmu.fmu.constants import GRAVITY as G

RECORDS = [ROOT / "records" / "suite_kt" / f"kt_0{k}.csv" for k in (2, 5)]
CASES = """
[[case]]
name = "lead-rubber"
"bearing.model" = 2
"bearing.stiffness" = 2.546e7
"bearing.post_yield_ratio" = 0.1
"bearing.yield_force" = 2.196e5
"bearing.damping" = 0.0

[[case]]
name = "Bouc-Wen"
"bearing.model" = 5
"bearing.stiffness" = 2.546e7
"bearing.post_yield_ratio" = 0.1
"bearing.yield_force" = 2.196e5
"bearing.bouc_wen_n" = 2.0
"bearing.damping" = 0.0
"""
OUTPUTS = '["equipment.acceleration", "base.displacement"]'
SIMULATION = f"""
[simulation]
integrator = "exact"
stop_time = 8.0
outputs = {OUTPUTS}
"""
IDA = """
[ida]
intensity = "PSa"
period = 2.5
damping = 0.05
levels = ["0.1 g", "0.35 g", "0.45 g", "0.6 g"]
[[ida.limit_state]]
output = "equipment.acceleration"
capacity = "0.3 g"
[ida.fragility]
bootstrap = 50
"""


def ida_scenario(tmp_path, ida=IDA, extra="", name="ida.toml"):
    records = ", ".join(f'"{p}"' for p in RECORDS)
    text = (f'[scenario]\nname = "small_ida"\n[ground_motion]\nrecords = [{records}]\n{extra}'
            + SIMULATION + ida + CASES)
    return write_scenario(tmp_path, text, name)


@pytest.fixture(scope="module")
def small_ida(tmp_path_factory, fmu_path):
    tmp = tmp_path_factory.mktemp("ida")
    out = tmp / "out"
    assert isofmu_sweep(ida_scenario(tmp), "--quiet", "--out", out, "--fmu", fmu_path) == 0
    return tmp, out, summary_of(out)


def psa_by_lsim(path, period, damping):
    """PSa of the record in ``path`` by scipy.signal.lsim (interp: linear between samples)."""
    t, a = np.loadtxt(path, delimiter=",", skiprows=1, unpack=True)
    w = 2 * math.pi / period
    sdof = signal.StateSpace([[0, 1], [-w * w, -2 * damping * w]], [[0], [-1]], [[1, 0]], 0)
    _, u, _ = signal.lsim(sdof, a, t, interp=True)
    return w * w * float(np.max(np.abs(u)))


def test_every_point_is_a_single_isofmu_run_of_its_record_and_scale(small_ida, fmu_path):
    tmp, out, summary = small_ida
    header, rows = read_table(out / "ida.csv")
    assert header == ["case", "record", "level [m/s2]", "record IM [m/s2]", "scale factor",
                      "peak equipment.acceleration [m/s2]", "peak base.displacement [m]"]
    assert len(rows) == 2 * 2 * 4 == summary["runs"] == summary["computed_now"]
    by_run = {}
    for case, record, level, im, factor, *peaks in rows:
        by_run.setdefault((record, factor), {})[case] = [float(p) for p in peaks]
        assert float(im) * float(factor) == pytest.approx(float(level), rel=1e-14)
    for k, ((record, factor), cases) in enumerate(sorted(by_run.items())):
        path = write_scenario(tmp, f'[scenario]\nname = "single{k}"\n[ground_motion]\n'
                              f'record = "{ROOT / "records" / "suite_kt" / record}"\n'
                              f"scale = {factor}\n" + SIMULATION + CASES, f"single{k}.toml")
        single = tmp / f"single{k}"
        assert isofmu_run(path, "--quiet", "--no-figures", "--out", single, "--fmu",
                          fmu_path) == 0
        s = summary_of(single)
        for case, peaks in cases.items():
            for o, p in zip(("equipment.acceleration", "base.displacement"), peaks):
                assert p == pytest.approx(s["cases"][case]["peaks"][o]["peak"], rel=1e-12,
                                          abs=1e-15)


def test_the_records_intensity_is_scipys_psa(small_ida):
    _, out, summary = small_ida
    for path in RECORDS:
        im = summary["records"][path.name]["intensity_m_s2"]
        assert im == pytest.approx(psa_by_lsim(path, 2.5, 0.05), rel=1e-7)


def first_crossing(levels, edp, capacity):
    """The test's own IDA first exceedance: the curve through (0, 0) and the stripes,
    linear between them."""
    x, y = [0.0] + list(levels), [0.0] + list(edp)
    for k in range(1, len(x)):
        if y[k] >= capacity:
            return x[k - 1] + (capacity - y[k - 1]) * (x[k] - x[k - 1]) / (y[k] - y[k - 1])
    return None


def test_the_fragility_fits_are_scipys_on_the_runs(small_ida):
    _, out, summary = small_ida
    header, rows = read_table(out / "ida.csv")
    capacity = 0.3 * G
    levels = [0.1 * G, 0.35 * G, 0.45 * G, 0.6 * G]
    assert summary["ida"]["levels_m_s2"] == pytest.approx(levels, rel=1e-15)
    closed = 0  # fits checked against scipy's closed form (at least one: else it never ran)
    for fit in summary["fragility"]:
        mine = [r for r in rows if r[0] == fit["case"]]
        curves = {}
        for r in mine:
            curves.setdefault(r[1], []).append(float(r[5]))
        first = [first_crossing(levels, edp, capacity) for edp in curves.values()]
        counts = [sum(edp[j] >= capacity for edp in curves.values()) for j in range(4)]
        assert fit["exceedances_per_level"] == counts
        if None in first:
            assert "none" in fit["ida"]
        else:
            assert fit["first_exceedance_m_s2"] == pytest.approx(first, rel=1e-12)
            shape, _, scale = stats.lognorm.fit(first, floc=0.0)
            assert fit["ida"]["median_m_s2"] == pytest.approx(scale, rel=1e-9)
            assert fit["ida"]["dispersion"] == pytest.approx(shape * math.sqrt(2), rel=1e-6)
            closed += 1
        assert "none" not in fit["msa"]  # the records' exceedances overlap at 0.35, 0.45 g

        def nll(v):
            p = stats.norm.cdf(np.log(np.array(levels) / math.exp(v[0])) / math.exp(v[1]))
            return -np.sum(stats.binom.logpmf(counts, 2, np.clip(p, 1e-300, 1 - 1e-16)))
        res = optimize.minimize(nll, [math.log(0.3 * G), math.log(0.3)],
                                method="Nelder-Mead",
                                options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 20000})
        assert fit["msa"]["median_m_s2"] == pytest.approx(math.exp(res.x[0]), rel=1e-6)
        assert fit["msa"]["dispersion"] == pytest.approx(math.exp(res.x[1]), rel=1e-6)
    assert closed >= 1
    table = read_table(out / "fragility.csv")[1]
    assert len(table) == 2 * 1 * 2  # cases x limit states x methods


def test_lean_figures_resume_and_no_figures(small_ida, fmu_path, capsys):
    tmp, out, summary = small_ida
    assert (out / "ida.svg").exists() and (out / "fragility.svg").exists()
    assert not (out / "ida.png").exists() and not (out / "ida.partial.csv").exists()
    assert summary["files"] == ["fragility.csv", "fragility.svg", "ida.csv", "ida.svg",
                                "report.html", "summary.json"]
    page = (out / "report.html").read_text()
    assert page.count("data:image/svg+xml;base64,") == 2  # the fragility and the IDA curves
    for fit in summary["fragility"]:
        assert f"{fit['msa']['median_g']:.4g}"[:5] in page
    capsys.readouterr()
    assert isofmu_sweep(ida_scenario(tmp), "--quiet", "--resume", "--out", out, "--fmu",
                        fmu_path) == 0
    assert "is complete" in capsys.readouterr().out
    bare = tmp / "bare"
    assert isofmu_sweep(ida_scenario(tmp), "--quiet", "--no-figures", "--out", bare,
                        "--fmu", fmu_path) == 0
    assert sorted(p.name for p in bare.iterdir() if not p.name.startswith(".")) == [
        "fragility.csv", "ida.csv", "report.html", "summary.json"]
    assert (bare / "ida.csv").read_text() == (out / "ida.csv").read_text()
    assert json.loads((bare / "summary.json").read_text())["fragility"] == summary["fragility"]


def test_an_interrupted_ida_resumes_to_the_same_results(small_ida, fmu_path, monkeypatch):
    """Interrupted after four FMU runs (local workers), then --resume: the same ida.csv."""
    from helpers import interrupt_after
    tmp, out, _ = small_ida
    again = tmp / "again"
    calls = interrupt_after(monkeypatch, 4)
    code = isofmu_sweep(ida_scenario(tmp), "--quiet", "--workers", 1, "--out", again,
                        "--fmu", fmu_path)
    assert code == 130 and len(calls) == 4 and (again / "ida.partial.csv").exists()
    monkeypatch.undo()
    assert isofmu_sweep(ida_scenario(tmp), "--quiet", "--workers", 1, "--resume", "--out",
                        again, "--fmu", fmu_path) == 0
    s = summary_of(again)
    assert s["resumed"] == 4 and s["computed_now"] == 12
    fmu_rows, batch_rows = read_table(again / "ida.csv")[1], read_table(out / "ida.csv")[1]
    for a, b in zip(fmu_rows, batch_rows):
        assert a[:5] == b[:5]
        assert [float(x) for x in a[5:]] == pytest.approx([float(x) for x in b[5:]],
                                                          rel=1e-12, abs=1e-15)


BAD = [
    ('[ida]\nperiod = 2.5\n[[ida.limit_state]]\noutput = "equipment.acceleration"\n'
     'capacity = 1.0\n', 'missing required key "levels"'),
    ('[ida]\nperiod = 2.5\nlevels = [1.0, 0.5]\n[[ida.limit_state]]\n'
     'output = "equipment.acceleration"\ncapacity = 1.0\n', "must increase strictly"),
    ('[ida]\nintensity = "SaAvg"\nlevels = [1.0]\n[[ida.limit_state]]\n'
     'output = "equipment.acceleration"\ncapacity = 1.0\n', 'expected "PSa" or "PGA"'),
    ('[ida]\nlevels = [1.0]\n[[ida.limit_state]]\noutput = "equipment.acceleration"\n'
     'capacity = 1.0\n', 'missing required key "period"'),
    ('[ida]\nintensity = "PGA"\nlevels = [1.0]\n[[ida.limit_state]]\n'
     'output = "structure.drift"\ncapacity = 1.0\n', "must be a peak output of [simulation]"),
    ('[ida]\nintensity = "PGA"\nlevels = [1.0]\n[[ida.limit_state]]\n'
     'output = "equipment.acceleration"\ncapacity = "tall"\n', "expected a number (m/s2)"),
    ('[ida]\nintensity = "PGA"\nlevels = [1.0]\n[[ida.limit_state]]\n'
     'output = "base.displacement"\ncapacity = -0.1\n', "capacity = -0.1"),
    ('[ida]\nintensity = "PGA"\nlevels = { min = 1.0, max = 0.5, count = 5 }\n'
     '[[ida.limit_state]]\noutput = "base.displacement"\ncapacity = 0.1\n', "must exceed min"),
    ('[ida]\nintensity = "PGA"\nlevels = [1.0]\nstripes = 3\n[[ida.limit_state]]\n'
     'output = "base.displacement"\ncapacity = 0.1\n', 'unknown key "stripes"'),
    ('[ida]\nintensity = "PGA"\nlevels = [1.0]\n[[ida.limit_state]]\n'
     'output = "base.displacement"\ncapacity = 0.1\n[ida.fragility]\nconfidence = 1.5\n',
     "must be below 1"),
    (IDA + '[[expect]]\noutput = "equipment.acceleration"\nstat = "median"\nmin = 1.0\n',
     "must be one of ['ida_dispersion', 'ida_median', 'msa_dispersion', 'msa_median']"),
    (IDA + '[[expect]]\noutput = "base.displacement"\nstat = "msa_median"\nmin = 1.0\n',
     "has no [[ida.limit_state]]"),
]


@pytest.mark.parametrize("table, message", BAD)
def test_bad_ida_input_is_one_line(tmp_path, capsys, table, message):
    path = ida_scenario(tmp_path, ida=table)
    assert isofmu_sweep(path, "--quiet", "--out", tmp_path / "o") == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert not (tmp_path / "o").exists()


def test_an_ida_scales_the_records_itself(tmp_path, capsys):
    path = ida_scenario(tmp_path, extra='scale_to_pga = "0.3 g"\n')
    assert isofmu_sweep(path, "--quiet", "--out", tmp_path / "o") == 2
    err = capsys.readouterr().err.strip()
    assert "scales the records itself" in err and len(err.splitlines()) == 1


def test_the_report_renders_in_chromium(small_ida, tmp_path):
    from studies.test_report import CHROMIUM, render  # tests/ is on the path (helpers)
    if CHROMIUM is None:
        pytest.fail("no chromium here (Debian: apt-get install chromium)")
    _, out, _ = small_ida
    result, console = render((out / "report.html").read_text("utf-8"), tmp_path)
    assert result["images"] == 2 and result["broken"] == [] and result["errors"] == []
    assert console == []


def test_pga_stripes_scale_each_record_to_its_level(tmp_path, fmu_path):
    """intensity = "PGA": each record's IM is max |a| of its file (numpy), every run's factor
    its stripe over that; bootstrap = 0 gives fits without bands."""
    table = ('[ida]\nintensity = "PGA"\nlevels = { min = "0.1 g", max = "0.3 g", count = 2 }\n'
             '[[ida.limit_state]]\noutput = "base.displacement"\ncapacity = 0.05\n'
             '[ida.fragility]\nbootstrap = 0\n')
    out = tmp_path / "pga"
    assert isofmu_sweep(ida_scenario(tmp_path, ida=table), "--quiet", "--no-figures", "--out",
                        out, "--fmu", fmu_path) == 0
    s = summary_of(out)
    for path in RECORDS:
        pga = float(np.max(np.abs(np.loadtxt(path, delimiter=",", skiprows=1)[:, 1])))
        assert s["records"][path.name]["intensity_m_s2"] == pga
    _, rows = read_table(out / "ida.csv")
    assert len(rows) == 2 * 2 * 2
    for case, record, level, im, factor, *_ in rows:
        assert float(level) in (pytest.approx(0.1 * G, rel=1e-15),
                                pytest.approx(0.3 * G, rel=1e-15))
        assert float(factor) == float(level) / float(im)
    assert all("band" not in f["msa"] and "band" not in f["ida"] for f in s["fragility"])

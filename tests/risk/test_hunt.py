"""Hunt-and-fill IDA (``[ida] method = "hunt"``, isofmu.analysis.hunt_fill, issue 23 item 1).

For the linear elastomeric bearing the peaks are proportional to the scale factor, so each
limit state's first exceedance is capacity / peak(scale 1) x IM(scale 1), the peak from a
single ``isofmu run`` of the unscaled record and the IM from scipy.signal.lsim: found within
the tolerance, with the run count of the hunt sequence and the bisections derived here. For
the bilinear (lead-rubber) law each final bracket is checked by single ``isofmu run``s of the
record at its two scales. An interrupted hunt resumes to the same ida.csv; bad keys are one
line."""

import math

import pytest
from helpers import (ROOT, SCENARIOS, interrupt_after, isofmu_run, isofmu_sweep, read_table,
                     summary_of, write_scenario)
from scipy import stats
from test_ida import RECORDS, psa_by_lsim

from isofmu.fmu.constants import GRAVITY as G

OUTPUTS = ("equipment.acceleration", "base.displacement")
SIMULATION = """
[simulation]
integrator = "exact"
stop_time = 8.0
outputs = ["equipment.acceleration", "base.displacement"]
"""
LINEAR = """
[[case]]
name = "linear"
"bearing.model" = 1
"""
BILINEAR = """
[[case]]
name = "lead-rubber"
"bearing.model" = 2
"bearing.stiffness" = 2.546e7
"bearing.post_yield_ratio" = 0.1
"bearing.yield_force" = 2.196e5
"bearing.damping" = 0.0
"""
START, STEP, GROWTH, TOL, MAX_RUNS = 0.05 * G, 0.05 * G, 1.5, 0.005 * G, 40
CAPACITY = {"equipment.acceleration": 0.3 * G, "base.displacement": 0.1}
HUNT = f"""
[ida]
method = "hunt"
intensity = "PSa"
period = 2.5
[ida.hunt]
start = "0.05 g"
step = "0.05 g"
growth = 1.5
tolerance = "0.005 g"
max_runs = {MAX_RUNS}
[[ida.limit_state]]
output = "equipment.acceleration"
capacity = "0.3 g"
[[ida.limit_state]]
output = "base.displacement"
capacity = 0.1
[ida.fragility]
bootstrap = 20
"""


def hunt_scenario(tmp_path, cases, ida=HUNT, name="hunt.toml"):
    records = ", ".join(f'"{p}"' for p in RECORDS)
    return write_scenario(tmp_path, f'[scenario]\nname = "hunt"\n[ground_motion]\nrecords = '
                          f'[{records}]\n' + SIMULATION + ida + cases, name)


def single_peaks(tmp, record, scale, cases, name):
    """The peaks of one ``isofmu run`` of ``record`` scaled by ``scale``: {case: {output}}."""
    path = write_scenario(tmp, f'[scenario]\nname = "{name}"\n[ground_motion]\nrecord = '
                          f'"{record}"\nscale = {scale!r}\n' + SIMULATION + cases,
                          f"{name}.toml")
    assert isofmu_run(path, "--quiet", "--no-figures", "--out", tmp / name) == 0
    return {c: {o: v["peak"] for o, v in case["peaks"].items()}
            for c, case in summary_of(tmp / name)["cases"].items()}


def hunt_intensities(up_to):
    """The hunt's intensities I_0 = start, I_k = I_(k-1) + step growth^(k-1), up to the first
    at or above ``up_to``."""
    seq = [START]
    while seq[-1] < up_to:
        seq.append(seq[-1] + STEP * GROWTH ** (len(seq) - 1))
    return seq


@pytest.fixture(scope="module")
def linear_hunt(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("hunt")
    out = tmp / "out"
    assert isofmu_sweep(hunt_scenario(tmp, LINEAR), "--quiet", "--out", out) == 0
    return tmp, out, summary_of(out)


def test_linear_first_exceedances_are_the_closed_form_within_the_tolerance(linear_hunt):
    tmp, out, s = linear_hunt
    _, rows = read_table(out / "ida.csv")
    assert len(rows) == s["runs"] == s["computed_now"]
    total = 0
    for r, path in enumerate(RECORDS):
        im1 = psa_by_lsim(path, 2.5, 0.05)
        assert s["records"][path.name]["intensity_m_s2"] == pytest.approx(im1, rel=1e-7)
        peak1 = single_peaks(tmp, path, 1.0, LINEAR, f"unit{r}")["linear"]
        exact = {o: CAPACITY[o] / peak1[o] * im1 for o in OUTPUTS}
        mine = [row for row in rows if row[1] == path.name]
        for row in mine:  # every run: its peaks are the scale factor times the unit peaks
            factor = float(row[4])
            assert float(row[2]) == pytest.approx(factor * im1, rel=1e-7)
            for o, v in zip(OUTPUTS, row[5:]):
                assert float(v) == pytest.approx(factor * peak1[o], rel=1e-10)
        # the run count: the hunt up to the higher exceedance, then per limit state the
        # bisections of its hunt interval (here in different intervals) to the tolerance
        seq = hunt_intensities(max(exact.values()))
        runs = len(seq)
        intervals = set()
        for o in OUTPUTS:
            k = next(i for i, x in enumerate(seq) if x >= exact[o])
            intervals.add(k)
            width = seq[k] - (seq[k - 1] if k else 0.0)
            runs += max(0, math.ceil(math.log2(width / TOL)))
        assert len(intervals) == 2, "the derivation assumes the limits in different intervals"
        assert len(mine) == runs
        total += runs
        for f in s["fragility"]:
            b = next(x for x in f["brackets"] if x["record"] == path.name)
            x = exact[f["output"]]
            assert b["runs"] == runs
            assert b["below_m_s2"] < x <= b["above_m_s2"] * (1 + 1e-9)
            assert b["above_m_s2"] - b["below_m_s2"] <= TOL
            assert f["first_exceedance_m_s2"][r] == pytest.approx(x, rel=1e-6)
    assert s["runs"] == total
    for f in s["fragility"]:  # the closed form of Baker 2015 on exactly these intensities
        shape, _, scale = stats.lognorm.fit(f["first_exceedance_m_s2"], floc=0.0)
        assert f["ida"]["median_m_s2"] == pytest.approx(scale, rel=1e-9)
        assert f["ida"]["dispersion"] == pytest.approx(shape * math.sqrt(2), rel=1e-6)
        assert "none" in f["msa"] and f["exceedances_per_level"] is None
    assert (out / "ida.svg").exists() and (out / "fragility.svg").exists()
    page = (out / "report.html").read_text()
    assert "hunt-and-fill" in page and page.count("data:image/svg+xml;base64,") == 2


def test_bilinear_brackets_hold_in_single_runs(tmp_path):
    """Each final bracket of the lead-rubber law: the record run alone at the bracket's lower
    scale does not exceed the capacity, at its upper scale it does."""
    out = tmp_path / "out"
    assert isofmu_sweep(hunt_scenario(tmp_path, BILINEAR), "--quiet", "--no-figures", "--out",
                        out) == 0
    s = summary_of(out)
    checked = 0
    for f in s["fragility"]:
        for r, b in enumerate(f["brackets"]):
            assert b["runs"] <= MAX_RUNS and "above_scale" in b
            assert b["above_m_s2"] - b["below_m_s2"] <= TOL
            assert b["below_m_s2"] < f["first_exceedance_m_s2"][r] <= b["above_m_s2"]
            path = ROOT / "records" / "suite_kt" / b["record"]
            cap = CAPACITY[f["output"]]
            for side in ("below", "above"):
                peak = single_peaks(tmp_path, path, b[f"{side}_scale"], BILINEAR,
                                    f"{side}{checked}")["lead-rubber"][f["output"]]
                assert peak == pytest.approx(b[f"{side}_peak"], rel=1e-10)
                assert (peak >= cap) == (side == "above"), (b, side, peak, cap)
            checked += 1
    assert checked == 2 * 2


def test_an_interrupted_hunt_resumes_to_the_same_results(tmp_path):
    """Interrupted in its third round (after 5 FMU runs; a round is the 2 records here), then
    --resume: the rounds are planned again from the logged runs, the same ida.csv as an
    uninterrupted run on the same engine."""
    path = hunt_scenario(tmp_path, LINEAR)
    whole = tmp_path / "whole"
    assert isofmu_sweep(path, "--quiet", "--workers", 1, "--out", whole) == 0
    again = tmp_path / "again"
    with pytest.MonkeyPatch.context() as mp:
        calls = interrupt_after(mp, 5)
        code = isofmu_sweep(path, "--quiet", "--workers", 1, "--out", again)
    assert code == 130 and len(calls) == 5 and (again / "ida.partial.csv").exists()
    assert isofmu_sweep(path, "--quiet", "--workers", 1, "--resume", "--out", again) == 0
    s = summary_of(again)
    assert s["resumed"] == 5 and s["computed_now"] == s["runs"] - 5
    assert (again / "ida.csv").read_text() == (whole / "ida.csv").read_text()
    assert s["fragility"] == summary_of(whole)["fragility"]
    assert not (again / "ida.partial.csv").exists()


def ida_table(**hunt):
    keys = ", ".join(f"{k} = {v}" for k, v in hunt.items())
    return ('[ida]\nmethod = "hunt"\nintensity = "PGA"\nhunt = { ' + keys + ' }\n'
            '[[ida.limit_state]]\noutput = "base.displacement"\ncapacity = 0.1\n')


GOOD = dict(start='"0.1 g"', step='"0.1 g"', tolerance='"0.01 g"')
BAD = [
    (ida_table(**GOOD).replace('method = "hunt"\n', 'method = "hunt"\nlevels = [1.0]\n'),
     '[ida] levels: is not for method = "hunt"; remove it'),
    (ida_table(**GOOD).replace('method = "hunt"', 'method = "cloud"'),
     "[ida] method = 'cloud'"),
    ('[ida]\nmethod = "hunt"\nintensity = "PGA"\n[[ida.limit_state]]\n'
     'output = "base.displacement"\ncapacity = 0.1\n', 'missing required key "hunt"'),
    (ida_table(start='"0.1 g"', step='"0.1 g"'), 'missing required key "tolerance"'),
    (ida_table(**GOOD, growth=0.5), "[ida] hunt growth = 0.5: must be from 1 to 10"),
    # before: accepted; growth ** runs overflowed (a traceback) past 1.8e308
    (ida_table(**GOOD, growth=1e10), "[ida] hunt growth = 10000000000.0: must be from 1 to 10"),
    # before: accepted, far beyond the 1e6 m/s2 any scaled record is held to
    (ida_table(start='"2e6 m/s2"', step='"0.1 g"', tolerance='"0.01 g"'),
     "must be at most 1e+06 m/s2"),
    (ida_table(**GOOD, max_runs=1), "[ida] hunt max_runs = 1"),
    (ida_table(**GOOD, max_runs=100000), "[ida] hunt max_runs = 100000"),
    (ida_table(**GOOD, bisect=3), 'unknown key "bisect"'),
    (ida_table(start='"0.1 g"', step='"0.1 g"', tolerance='"tall"'), "tolerance"),
    (ida_table(start=-1.0, step='"0.1 g"', tolerance='"0.01 g"'), "start = -1.0"),
    (ida_table(**GOOD) + '[[expect]]\noutput = "base.displacement"\nstat = "msa_median"\n'
     'min = 1.0\n', "hunt-and-fill has no stripes to fit"),
]


@pytest.mark.parametrize("table, message", BAD)
def test_bad_hunt_keys_are_one_line(tmp_path, capsys, table, message):
    path = hunt_scenario(tmp_path, LINEAR, ida=table)
    assert isofmu_sweep(path, "--quiet", "--out", tmp_path / "o") == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert not (tmp_path / "o").exists()


def test_the_budget_ends_a_hunt_that_never_exceeds(tmp_path):
    """A limit state no run reaches keeps the hunt going to max_runs (4): the runs are the
    hunt sequence, that limit state has no closed form; the other, exceeded at the start
    already, keeps its bracket [0, start] and, linear, its exact first exceedance."""
    table = HUNT.replace("max_runs = 40", "max_runs = 4").replace(
        'capacity = "0.3 g"', 'capacity = "0.01 g"').replace("capacity = 0.1", "capacity = 100.0")
    out = tmp_path / "out"
    assert isofmu_sweep(hunt_scenario(tmp_path, LINEAR, ida=table), "--quiet", "--no-figures",
                        "--out", out) == 0
    s = summary_of(out)
    _, rows = read_table(out / "ida.csv")
    seq = [START + STEP * sum(GROWTH ** i for i in range(k)) for k in range(4)]
    assert len(rows) == 2 * 4 == s["runs"]
    for r, path in enumerate(RECORDS):
        mine = [float(row[2]) for row in rows if row[1] == path.name]
        assert mine == pytest.approx(seq, rel=1e-14)
        acc, disp = s["fragility"]
        b = acc["brackets"][r]
        assert b["below_m_s2"] == 0.0 and b["above_m_s2"] == pytest.approx(START, rel=1e-14)
        peak1 = single_peaks(tmp_path, path, 1.0, LINEAR, f"unit{r}")["linear"]
        exact = 0.01 * G / peak1["equipment.acceleration"] * psa_by_lsim(path, 2.5, 0.05)
        assert acc["first_exceedance_m_s2"][r] == pytest.approx(exact, rel=1e-6)
        assert disp["brackets"][r] == {"record": path.name, "runs": 4}
    assert disp["first_exceedance_m_s2"] == [None, None]
    assert disp["ida"]["none"] == "2 of 2 records do not reach the capacity within max_runs"


def test_the_shipped_hunt_scenario_brackets_every_first_exceedance(tmp_path):
    """scenarios/ida_hunt_kanai_tajimi.toml: 7 records x 4 laws x 3 limit states, every record
    exceeding every limit within its budget, every bracket within the tolerance."""
    import tomllib
    hunt = tomllib.loads((SCENARIOS / "ida_hunt_kanai_tajimi.toml").read_text())["ida"]["hunt"]
    out = tmp_path / "out"
    assert isofmu_sweep(SCENARIOS / "ida_hunt_kanai_tajimi.toml", "--quiet", "--no-figures",
                        "--out", out) == 0
    s = summary_of(out)
    assert len(s["fragility"]) == 4 * 3
    tolerance = float(hunt["tolerance"].split()[0]) * G
    for f in s["fragility"]:
        assert len(f["brackets"]) == 7 and "none" not in f["ida"]
        for b in f["brackets"]:
            assert b["runs"] <= hunt["max_runs"]
            assert 0 < b["above_m_s2"] - b["below_m_s2"] <= tolerance
            assert b["below_peak"] < f["capacity"] <= b["above_peak"]


def test_an_interrupted_hunt_on_the_batch_engine_resumes_to_the_same_results(linear_hunt,
                                                                             monkeypatch):
    """The default engine: interrupted in its third round (the C engine's third call), then
    --resume runs only the rounds after the two logged: the same ida.csv as the whole run."""
    from isofmu.engine import batch
    tmp, whole, first = linear_hunt
    real, calls = batch.simulate, []

    def dying(*args, **kwargs):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(len(args[0]))
        return real(*args, **kwargs)
    monkeypatch.setattr(batch, "simulate", dying)
    again = tmp / "again_batch"
    path = hunt_scenario(tmp, LINEAR)
    assert isofmu_sweep(path, "--quiet", "--out", again) == 130
    assert calls == [2, 2] and (again / "ida.partial.csv").exists()
    monkeypatch.undo()
    assert isofmu_sweep(path, "--quiet", "--resume", "--out", again) == 0
    s = summary_of(again)
    assert s["engine"] == "batch" and s["resumed"] == 4 and s["computed_now"] == s["runs"] - 4
    assert (again / "ida.csv").read_text() == (whole / "ida.csv").read_text()
    assert s["fragility"] == first["fragility"]


def test_the_hunt_ends_at_the_ceiling_without_overflow():
    """hunt_fill.next_intensity: a limit state never exceeded, growth 10: the intensities are
    start + step (1 + 10 + ... + 10^(k-1)) until the next would pass the ceiling, then None;
    and past 1e308 (a growth the scenario refuses, called directly) None, not OverflowError."""
    from isofmu.analysis.hunt_fill import next_intensity
    from isofmu.inputs.ida import HuntSettings
    h = HuntSettings(start=1.0, step=1.0, growth=10.0, tolerance=0.1, max_runs=200)
    runs = []
    while (im := next_intensity(runs, [math.inf], h, ceiling=1e6)) is not None:
        runs.append((im, [0.0]))
    assert [r[0] for r in runs] == [1.0 + sum(10.0 ** i for i in range(k)) for k in range(7)]
    assert runs[-1][0] + 10.0 ** 6 > 1e6  # the next one would have passed the ceiling
    wild = HuntSettings(start=1.0, step=1.0, growth=1e10, tolerance=0.1, max_runs=200)
    runs = [(1.0, [0.0])] * 40  # growth ** 39 = 1e390
    assert next_intensity(runs, [math.inf], wild) is None


def test_a_resume_after_the_intensity_measure_changed_is_refused(tmp_path, monkeypatch,
                                                                capsys):
    """Before: the hunt's fingerprint left out the IM (its period, damping and the records'
    values), so a --resume after [ida] period changed reused peaks run at other scale factors
    (exit 0, wrong fits). Now the partial log is refused in one line, exit 2."""
    from isofmu.engine import batch
    real, calls = batch.simulate, []

    def dying(*args, **kwargs):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*args, **kwargs)
    monkeypatch.setattr(batch, "simulate", dying)
    out = tmp_path / "out"
    assert isofmu_sweep(hunt_scenario(tmp_path, LINEAR), "--quiet", "--out", out) == 130
    monkeypatch.undo()
    assert (out / "ida.partial.csv").exists()
    other = hunt_scenario(tmp_path, LINEAR, ida=HUNT.replace("period = 2.5", "period = 2.0"))
    capsys.readouterr()
    assert isofmu_sweep(other, "--quiet", "--resume", "--out", out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "was written for another sweep definition" in err, err

"""`isofmu run`: shipped scenarios with --check, El Centro against an independent reference,
the outputs it writes, and bad input."""

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT
from isofmu import cli, output as output_module
from isofmu.scenario import ScenarioError, load
from reference import TABLE_22_2, mck, zoh_response

SHIPPED = sorted((ROOT / "scenarios").glob("*.toml"))


def isofmu(*args):
    return cli.main(["run", *map(str, args)])


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_scenario_meets_its_expectations(path, fmu_path, tmp_path, capsys):
    assert isofmu(path, "--check", "--quiet", "--out", tmp_path, "--fmu", fmu_path) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["expectations"] and all(e["passed"] for e in summary["expectations"])
    assert all(e["why"] for e in summary["expectations"])
    assert "FAIL" not in capsys.readouterr().out


@pytest.fixture(scope="module")
def elcentro_run(fmu_path, tmp_path_factory):
    out = tmp_path_factory.mktemp("elcentro")
    assert isofmu(ROOT / "scenarios" / "elcentro_isolated_vs_fixed.toml", "--quiet", "--out",
                  out, "--fmu", fmu_path) == 0
    return out, json.loads((out / "summary.json").read_text())


def reference(fixed_base):
    """scipy-expm response to the record scaled to the Handbook's PGA, held over each step."""
    data = np.loadtxt(ROOT / "records" / "elcentro_1940_ns.csv", delimiter=",", skiprows=1)
    a = data[:, 1] * 3.4155 / np.max(np.abs(data[:, 1]))
    M, K, C = mck(fixed_base=fixed_base)
    x, v, acc = zoh_response(M, K, C, a[:-1], 0.02)
    k_s, c_s = 3.3030e7, 3.1479e5
    if fixed_base:
        shear = k_s * x[:, 1] + c_s * v[:, 1]
        base_disp, base_acc = np.zeros(len(x)), np.r_[0.0, a[:-1]]
    else:
        shear = k_s * (x[:, 1] - x[:, 2]) + c_s * (v[:, 1] - v[:, 2])
        base_disp, base_acc = x[:, 2], acc[:, 2]
    t = np.arange(len(x)) * 0.02
    return t, {"structure.acceleration": acc[:, 1], "equipment.acceleration": acc[:, 0],
               "base.displacement": base_disp, "base.acceleration": base_acc,
               "structure.base_shear": shear}


@pytest.mark.parametrize("case,fixed_base", [("isolated", False), ("fixed base", True)])
def test_elcentro_peaks_match_independent_reference(elcentro_run, case, fixed_base):
    out, summary = elcentro_run
    t, ref = reference(fixed_base)
    peaks = summary["cases"][case]["peaks"]
    assert set(peaks) == set(ref)
    for name, series in ref.items():
        expected = np.max(np.abs(series))
        got = peaks[name]["peak"]
        assert got == pytest.approx(expected, rel=5e-3, abs=1e-12), name
        if expected > 0:
            assert peaks[name]["time_s"] == pytest.approx(t[np.argmax(np.abs(series))]), name
    # and the CSV time series, sample by sample
    data = np.loadtxt(out / f"{case.replace(' ', '_')}.csv", delimiter=",", skiprows=1)
    header = (out / f"{case.replace(' ', '_')}.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time [s]" and "structure.acceleration [m/s2]" in header
    assert "structure.base_shear [N]" in header
    for name, series in ref.items():
        col = data[:, header.index(f"{name} [{peaks[name]['unit']}]")]
        assert np.max(np.abs(col - series)) <= 1e-9 * max(np.max(np.abs(series)), 1e-30), name


def test_elcentro_summary_describes_the_run(elcentro_run):
    _, s = elcentro_run
    g = s["ground_motion"]
    assert g["pga_m_s2"] == pytest.approx(3.4155, rel=1e-12)
    assert g["scale_factor"] == pytest.approx(3.4155 / 3.417, rel=1e-12)
    assert g["dt_s"] == pytest.approx(0.02) and g["duration_s"] == pytest.approx(53.76)
    assert s["simulation"]["step_s"] == 0.02 and s["simulation"]["steps"] == 2688
    assert s["fmu"]["guid"].startswith("{") and s["fmu"]["version"] == "0.1.0"
    iso, fixed = s["cases"]["isolated"], s["cases"]["fixed base"]
    assert iso["integrator"] == "exact" and iso["substeps"] == 1
    assert iso["parameters"]["fixed_base"] is False and fixed["parameters"]["fixed_base"] is True
    assert iso["parameters"]["bearing.stiffness"] == 2.546e6
    # Fig. 22.11: isolation removes most of the structural acceleration
    assert iso["peaks"]["structure.acceleration"]["peak"] < \
        0.3 * fixed["peaks"]["structure.acceleration"]["peak"]


def test_plots_exist_are_nonempty_and_labelled(elcentro_run, fmu_path, tmp_path, monkeypatch):
    import matplotlib.image as mpimg
    out, summary = elcentro_run
    pngs = sorted(out.glob("*.png"))
    assert {p.name for p in pngs} == {"ground_motion.png"} | {
        f"{o}.png" for o in summary["outputs"]}
    for p in pngs:
        img = mpimg.imread(p)
        assert p.stat().st_size > 10_000 and img.shape[0] > 300 and img.shape[1] > 800
        assert np.std(img[..., :3]) > 0.05  # not a blank canvas
    labels = []
    real_save = output_module.save_figure

    def spy(fig, path):
        ax = fig.axes[0]
        labels.append((Path(path).name, ax.get_xlabel(), ax.get_ylabel(), ax.get_title(),
                       len(ax.get_lines())))
        return real_save(fig, path)

    monkeypatch.setattr(output_module, "save_figure", spy)
    assert isofmu(ROOT / "scenarios" / "elcentro_isolated_vs_fixed.toml", "--quiet", "--out",
                  tmp_path, "--fmu", fmu_path) == 0
    for name, xlabel, ylabel, title, lines in labels:
        assert xlabel == "time [s]" and title, name
        assert "[" in ylabel and "]" in ylabel, name
        assert lines == (1 if name == "ground_motion.png" else 2), name  # cases overlaid
    assert ("structure.acceleration.png", "time [s]", "structure.acceleration [m/s2]") in \
        [lab[:3] for lab in labels]


def test_default_scenario_is_el_centro():
    from isofmu.scenario import DEFAULT_SCENARIO
    assert DEFAULT_SCENARIO.name == "elcentro_isolated_vs_fixed.toml"


# -- derived parameters and synthetic motions ---------------------------------------------------

def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_derived_model_keys(tmp_path):
    s = load(write(tmp_path, """
[model]
equipment.frequency_ratio = 0.2
equipment.damping_ratio = 0.02
bearing.damping_ratio = 0.1
[ground_motion]
type = "harmonic"
amplitude = 1.0
frequency = 2.0
duration = 1.0
dt = 0.01
[[case]]
name = "a"
[[case]]
name = "b"
"equipment.stiffness" = 1.0e5
"""))
    a, b = (c.params for c in s.cases)
    w_s = math.sqrt(3.3030e7 / 3.0e5)
    assert a["equipment.stiffness"] == pytest.approx(3000 * (0.2 * w_s) ** 2, rel=1e-12)
    assert a["equipment.damping"] == pytest.approx(2 * 0.02 * math.sqrt(
        a["equipment.stiffness"] * 3000), rel=1e-12)
    assert a["bearing.damping"] == pytest.approx(2 * 0.1 * math.sqrt(2.546e6 * 1e5), rel=1e-12)
    # a case's direct stiffness overrides the model's ratio; the damping ratio follows it
    assert b["equipment.stiffness"] == 1.0e5
    assert b["equipment.damping"] == pytest.approx(2 * 0.02 * math.sqrt(1.0e5 * 3000))


@pytest.mark.parametrize("motion,check", [
    ('type = "harmonic"\namplitude = 2.0\nfrequency = 3.0\nduration = 10.0\ndt = 0.01',
     lambda r: np.allclose(r.accel, 2.0 * np.sin(3.0 * r.time))),
    ('type = "sine_sweep"\namplitude = 1.5\nstart_frequency = 1.0\nend_frequency = 20.0\n'
     'duration = 20.0\ndt = 0.005', lambda r: abs(r.pga - 1.5) < 1e-3),
    ('type = "white_noise"\nrms = 0.7\nduration = 200.0\ndt = 0.01\nseed = 3',
     lambda r: abs(np.std(r.accel) / 0.7 - 1) < 0.02),
    ('type = "kanai_tajimi"\ns0 = 0.01\nomega_g = 15.0\nzeta_g = 0.6\nduration = 400.0\n'
     'dt = 0.005\nseed = 1', lambda r: kt_variance_ok(r, 0.01, 15.0, 0.6)),
])
def test_synthetic_motions(tmp_path, motion, check):
    s = load(write(tmp_path, f"[ground_motion]\n{motion}\n"))
    assert check(s.motion)


def kt_variance_ok(rec, s0, wg, zg):
    """Kanai-Tajimi: the variance of a_g is the integral of S0 |H(w)|^2 over all w, with
    H = (wg^2 + 2 i zg wg w)/(wg^2 - w^2 + 2 i zg wg w): pi S0 wg (1 + 4 zg^2) / (2 zg) for
    white noise of two-sided density S0 (independent of the filter code)."""
    expected = math.pi * s0 * wg * (1 + 4 * zg**2) / (2 * zg)
    return abs(np.var(rec.accel[2000:]) / expected - 1) < 0.08


def test_seeded_motions_are_reproducible(tmp_path):
    text = '[ground_motion]\ntype = "white_noise"\nrms = 1.0\nduration = 5.0\ndt = 0.01\nseed = 9\n'
    assert np.array_equal(load(write(tmp_path, text)).motion.accel,
                          load(write(tmp_path, text, "t.toml")).motion.accel)


def test_window_scaling_and_padding(tmp_path):
    s = load(write(tmp_path, """
[ground_motion]
record = "records/elcentro_1940_ns.csv"
start = 1.0
end = 11.0
scale = 2.0
pad_zeros = true
[simulation]
stop_time = 15.0
step = 0.01
"""))
    assert s.motion.time[0] == 0.0 and s.motion.duration == pytest.approx(10.0)
    assert s.stop_time == pytest.approx(15.0) and s.step == 0.01
    data = np.loadtxt(ROOT / "records" / "elcentro_1940_ns.csv", delimiter=",", skiprows=1)
    assert s.motion.accel[0] == pytest.approx(2.0 * data[50, 1])


# -- bad input ----------------------------------------------------------------------------------

GOOD = """
[scenario]
name = "t"
[ground_motion]
record = "records/elcentro_1940_ns.csv"
[simulation]
stop_time = 1.0
"""

BAD = [
    (GOOD.replace('[scenario]', '[scenari]'), 'top level: unknown key "scenari" (did you mean '
                                              '"scenario"?)'),
    (GOOD + '[model]\n"equipment.mas" = 3.0\n', '[model]: unknown key "equipment.mas" (did you '
                                                 'mean "equipment.mass"?)'),
    (GOOD + '[model]\n"equipment.mass" = -3.0\n', '[model] equipment.mass = -3.0: must be '
                                                   'positive'),
    (GOOD + '[model]\n"structure.stiffness" = "stiff"\n',
     "[model] structure.stiffness = 'stiff': expected a number"),
    (GOOD + '[model]\nfixed_base = 1\n', "[model] fixed_base = 1: expected true or false"),
    (GOOD + '[[case]]\nname = "x"\n"bearing.damping" = -1.0\n',
     '[[case]] "x" bearing.damping = -1.0: must be non-negative'),
    (GOOD + '[model]\nintegrator = "rk4"\n', "[model] integrator = 'rk4': must be one of"),
    (GOOD.replace("stop_time = 1.0", "stop_time = 1.0\nstep = 0.0"),
     "[simulation] step = 0.0: must be positive"),
    (GOOD.replace("stop_time = 1.0", "stop_time = 1.0\nstep = -0.01"),
     "[simulation] step = -0.01: must be positive"),
    (GOOD.replace("stop_time = 1.0", "stop_time = 60.0"),
     "[simulation] stop_time = 60.0: is past the end of the ground motion (53.76 s)"),
    (GOOD.replace("elcentro_1940_ns.csv", "missing.csv"), "no such file"),
    (GOOD + '[simulation.x]\n', '[simulation]: unknown key "x"'),
    (GOOD.replace('stop_time = 1.0', 'outputs = ["structure.acceleratoin"]'),
     'unknown output "structure.acceleratoin" (did you mean "structure.acceleration"?)'),
    (GOOD + '[[expect]]\noutput = "base.acceleration"\nmax = 1.0\ncase = "nope"\n',
     "[[expect]] #1 case = 'nope': no such case"),
    ("[ground_motion\n", "invalid TOML"),
    (GOOD + '[model]\n"equipment.frequency_ratio" = 0.2\n"equipment.stiffness" = 1.0\n',
     'give "equipment.frequency_ratio" or "equipment.stiffness", not both'),
    (GOOD.replace('[simulation]', '[simulation]\nsubsteps = 0'),
     "[simulation] substeps = 0: must be >= 1"),
    (GOOD.replace('record = "records/elcentro_1940_ns.csv"',
                  'type = "harmonic"\namplitude = 1.0\nfrequency = -2.0\nduration = 5.0\n'
                  'dt = 0.01'), "[ground_motion] frequency = -2.0: must be positive"),
]


@pytest.mark.parametrize("text,message", BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_bad_scenarios_give_one_clear_line_and_exit_2(tmp_path, capsys, text, message,
                                                      fmu_path):
    path = write(tmp_path, text)
    out = tmp_path / "out"
    assert isofmu(path, "--quiet", "--out", out, "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert str(path) in err and message in err, err
    assert not out.exists()


def test_a_failed_run_leaves_earlier_results_untouched(tmp_path, fmu_path, capsys):
    out = tmp_path / "out"
    good = write(tmp_path, GOOD, "good.toml")
    assert isofmu(good, "--quiet", "--out", out, "--fmu", fmu_path) == 0
    before = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in out.iterdir()}
    bad = write(tmp_path, GOOD + '[model]\n"base.mass" = 0.0\n', "bad.toml")
    assert isofmu(bad, "--quiet", "--out", out, "--fmu", fmu_path) == 2
    after = {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in out.iterdir()}
    assert before == after and not any(n.endswith(".part") for n in after)


def test_check_fails_on_a_violated_bound(tmp_path, fmu_path, capsys):
    path = write(tmp_path, GOOD + '[[expect]]\noutput = "structure.acceleration"\nmax = 1e-6\n'
                                  'why = "deliberately impossible"\n')
    assert isofmu(path, "--quiet", "--check", "--out", tmp_path / "o", "--fmu", fmu_path) == 1
    assert isofmu(path, "--quiet", "--out", tmp_path / "p", "--fmu", fmu_path) == 0
    assert "[FAIL]" in capsys.readouterr().out


def test_scenario_error_is_a_single_line(tmp_path):
    with pytest.raises(ScenarioError) as err:
        load(write(tmp_path, GOOD + '[model]\n"equipment.mass" = nan\n'))
    assert "\n" not in str(err.value) and "equipment.mass = nan" in str(err.value)


@pytest.mark.parametrize("name", ["harmonic_equipment_resonance", "harmonic_isolation_resonance"])
def test_harmonic_bounds_hold_the_damped_frequency_response(name):
    """The shipped bounds (typed into the files) contain the damped steady state computed here
    from the file's own numbers, and are at most +-1.5 % wide around it (or, for the structure
    at the equipment frequency, only an upper bound that eq. 22.22 says tends to zero)."""
    import tomllib
    data = tomllib.loads((ROOT / "scenarios" / f"{name}.toml").read_text())
    p = dict(TABLE_22_2)
    pairs = {"equipment": ("equipment.stiffness", "equipment.mass", "equipment.damping"),
             "structure": ("structure.stiffness", "structure.mass", "structure.damping"),
             "bearing": ("bearing.stiffness", "base.mass", "bearing.damping")}
    for group, (k, m, c) in pairs.items():
        zeta = data.get("model", {}).get(group, {}).get("damping_ratio")
        if zeta is not None:
            p[c] = 2 * zeta * math.sqrt(p[k] * p[m])
    w, amp = data["ground_motion"]["frequency"], data["ground_motion"]["amplitude"]
    M, K, C = mck(p)
    x = np.linalg.solve(K - w**2 * M + 1j * w * C, -M @ np.ones(3))
    frf = dict(zip(["equipment.acceleration", "structure.acceleration", "base.acceleration"],
                   np.abs(-w**2 * x + 1.0) * amp))
    for e in data["expect"]:
        expected = frf[e["output"]]
        lo, hi = e.get("min", -math.inf), e["max"]
        assert lo <= expected <= hi, (e, expected)
        if "min" in e:
            assert hi - lo <= 0.03 * expected, e
        else:
            assert expected < 0.05 * frf["equipment.acceleration"], e


def test_a_record_starting_later_is_shifted_to_zero(tmp_path):
    (tmp_path / "late.csv").write_text("time_s,accel_m_s2\n5.00,0.0\n5.02,1.0\n5.04,-1.0\n"
                                       "5.06,0.5\n")
    s = load(write(tmp_path, '[ground_motion]\nrecord = "late.csv"\n'))
    assert list(s.motion.time) == [0.0, 0.02, 0.04, 0.06] and s.stop_time == pytest.approx(0.06)
    assert list(s.motion.accel) == [0.0, 1.0, -1.0, 0.5]
    assert "shifted to start at 0" in s.motion_info["notes"][0]


@pytest.mark.parametrize("extra,message", [
    ('units = "g"', 'units = \'g\': a csv record states its own units'),
    ("dt = 0.01", "dt = 0.01: a csv record states its own dt"),
])
def test_units_and_dt_only_for_single_columns(tmp_path, extra, message):
    with pytest.raises(ScenarioError, match=message):
        load(write(tmp_path, GOOD.replace('record = "records/elcentro_1940_ns.csv"',
                                          f'record = "records/elcentro_1940_ns.csv"\n{extra}')))


def test_an_empty_case_list_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match=r"give at least one \[\[case\]\]"):
        load(write(tmp_path, "case = []\n" + GOOD))

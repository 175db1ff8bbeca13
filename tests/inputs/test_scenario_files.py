"""Scenario files as `isofmu.inputs.scenario.load` reads them: the default scenario, derived model
keys,
synthetic ground motions, windows and scaling of a record, and one clear line (exit code 2
through `isofmu run`) for each kind of bad file."""

import math

import numpy as np
import pytest

from helpers import GOOD_SCENARIO as GOOD
from helpers import isofmu_run as isofmu
from helpers import write_scenario as write
from isofmu.inputs.scenario import ScenarioError, load
from reference import TABLE_22_2


def test_default_scenario_is_el_centro():
    from isofmu.inputs.scenario import DEFAULT_SCENARIO
    assert DEFAULT_SCENARIO.name == "elcentro_isolated_vs_fixed.toml"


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
    p = TABLE_22_2
    m_e = p["equipment.mass"]
    w_s = math.sqrt(p["structure.stiffness"] / p["structure.mass"])
    assert a["equipment.stiffness"] == pytest.approx(m_e * (0.2 * w_s) ** 2, rel=1e-12)
    assert a["equipment.damping"] == pytest.approx(2 * 0.02 * math.sqrt(
        a["equipment.stiffness"] * m_e), rel=1e-12)
    assert a["bearing.damping"] == pytest.approx(2 * 0.1 * math.sqrt(
        p["bearing.stiffness"] * p["base.mass"]), rel=1e-12)
    # a case's direct stiffness overrides the model's ratio; the damping ratio follows it
    assert b["equipment.stiffness"] == 1.0e5
    assert b["equipment.damping"] == pytest.approx(2 * 0.02 * math.sqrt(1.0e5 * m_e))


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


def test_window_scaling_and_padding(tmp_path, elcentro):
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
    _, a = elcentro
    assert s.motion.accel[0] == pytest.approx(2.0 * a[50])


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
    # before (issue 20): accepted, the CSV had the column twice, the figure was listed twice
    (GOOD.replace('stop_time = 1.0', 'outputs = ["base.displacement", "structure.acceleration",'
                  ' "base.displacement"]'),
     '[simulation] outputs: "base.displacement" is listed twice'),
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


def test_scenario_error_is_a_single_line(tmp_path):
    with pytest.raises(ScenarioError) as err:
        load(write(tmp_path, GOOD + '[model]\n"equipment.mass" = nan\n'))
    assert "\n" not in str(err.value) and "equipment.mass = nan" in str(err.value)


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

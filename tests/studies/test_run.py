"""`isofmu run`: every shipped scenario meets its expectations (--check), El Centro against an
independent reference, the outputs it writes, the bounds typed into the harmonic scenarios,
and what a failed run leaves behind."""

import hashlib
import json
import math
from pathlib import Path

import numpy as np
import pytest

from helpers import ELCENTRO_SCENARIO, GOOD_SCENARIO as GOOD, GROUPS, SCENARIOS
from helpers import isofmu_run as isofmu
from helpers import write_scenario as write
from isofmu import output as output_module
from reference import HANDBOOK_PGA, TABLE_22_2, damped_transmissibility, mck, zoh_response


SHIPPED = sorted(SCENARIOS.glob("*.toml"))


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
    assert isofmu(ELCENTRO_SCENARIO, "--quiet", "--out", out, "--fmu", fmu_path) == 0
    return out, json.loads((out / "summary.json").read_text())


def reference(a, fixed_base):
    """scipy-expm response to a (the record scaled to the Handbook's PGA), held over each
    step."""
    M, K, C = mck(fixed_base=fixed_base)
    x, v, acc = zoh_response(M, K, C, a[:-1], 0.02)
    k_s, c_s = TABLE_22_2["structure.stiffness"], TABLE_22_2["structure.damping"]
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
def test_elcentro_peaks_match_independent_reference(elcentro_run, elcentro_scaled, case,
                                                    fixed_base):
    out, summary = elcentro_run
    t, ref = reference(elcentro_scaled[1], fixed_base)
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
    assert g["pga_m_s2"] == pytest.approx(HANDBOOK_PGA, rel=1e-12)
    assert g["scale_factor"] == pytest.approx(HANDBOOK_PGA / 3.417, rel=1e-12)
    assert g["dt_s"] == pytest.approx(0.02) and g["duration_s"] == pytest.approx(53.76)
    assert s["simulation"]["step_s"] == 0.02 and s["simulation"]["steps"] == 2688
    assert s["fmu"]["guid"].startswith("{") and s["fmu"]["version"] == "0.1.0"
    iso, fixed = s["cases"]["isolated"], s["cases"]["fixed base"]
    assert iso["integrator"] == "exact" and iso["substeps"] == 1
    assert iso["parameters"]["fixed_base"] is False and fixed["parameters"]["fixed_base"] is True
    assert iso["parameters"]["bearing.stiffness"] == TABLE_22_2["bearing.stiffness"]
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
    assert isofmu(ELCENTRO_SCENARIO, "--quiet", "--out", tmp_path, "--fmu", fmu_path) == 0
    for name, xlabel, ylabel, title, lines in labels:
        assert xlabel == "time [s]" and title, name
        assert "[" in ylabel and "]" in ylabel, name
        assert lines == (1 if name == "ground_motion.png" else 2), name  # cases overlaid
    assert ("structure.acceleration.png", "time [s]", "structure.acceleration [m/s2]") in \
        [lab[:3] for lab in labels]


@pytest.mark.parametrize("name", ["harmonic_equipment_resonance", "harmonic_isolation_resonance"])
def test_harmonic_bounds_hold_the_damped_frequency_response(name):
    """The shipped bounds (typed into the files) contain the damped steady state computed here
    from the file's own numbers, and are at most +-1.5 % wide around it (or, for the structure
    at the equipment frequency, only an upper bound that eq. 22.22 says tends to zero)."""
    import tomllib
    data = tomllib.loads((SCENARIOS / f"{name}.toml").read_text())
    p = dict(TABLE_22_2)
    for group, (k, m, c) in GROUPS.items():
        zeta = data.get("model", {}).get(group, {}).get("damping_ratio")
        if zeta is not None:
            p[c] = 2 * zeta * math.sqrt(p[k] * p[m])
    w, amp = data["ground_motion"]["frequency"], data["ground_motion"]["amplitude"]
    frf = dict(zip(["equipment.acceleration", "structure.acceleration", "base.acceleration"],
                   damped_transmissibility(w, p) * amp))
    for e in data["expect"]:
        expected = frf[e["output"]]
        lo, hi = e.get("min", -math.inf), e["max"]
        assert lo <= expected <= hi, (e, expected)
        if "min" in e:
            assert hi - lo <= 0.03 * expected, e
        else:
            assert expected < 0.05 * frf["equipment.acceleration"], e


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

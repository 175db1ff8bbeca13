"""`isofmu run`: every shipped scenario meets its expectations (--check), El Centro against an
independent reference, the outputs it writes, the bounds typed into the harmonic scenarios,
and what a failed run leaves behind."""

import hashlib
import json
import math

import numpy as np
import pytest

from helpers import ELCENTRO, GOOD_SCENARIO as GOOD, GROUPS, SCENARIOS
from helpers import elcentro_run, reference_outputs  # noqa: F401 (elcentro_run: a fixture)
from helpers import isofmu_run as isofmu
from helpers import write_scenario as write
from reference import (HANDBOOK_PGA, TABLE_22_2, damped_transmissibility, foh_response, mck,
                       zoh_response)


SHIPPED = sorted(SCENARIOS.glob("*.toml"))


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_scenario_meets_its_expectations(path, fmu_path, tmp_path, capsys):
    assert isofmu(path, "--check", "--quiet", "--out", tmp_path, "--fmu", fmu_path) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["expectations"] and all(e["passed"] for e in summary["expectations"])
    assert all(e["why"] for e in summary["expectations"])
    assert "FAIL" not in capsys.readouterr().out


@pytest.mark.parametrize("case,fixed_base", [("isolated", False), ("fixed base", True)])
def test_elcentro_peaks_match_independent_reference(elcentro_run, elcentro_scaled, case,
                                                    fixed_base):
    out, summary = elcentro_run
    t, ref = reference_outputs(elcentro_scaled[1], fixed_base)
    del ref["structure.drift"]  # not among the default scenario's outputs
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
    assert s["simulation"]["input_hold"] == "linear"
    assert s["fmu"]["guid"].startswith("{") and s["fmu"]["version"] == "0.1.0"
    iso, fixed = s["cases"]["isolated"], s["cases"]["fixed base"]
    assert iso["integrator"] == "exact" and iso["substeps"] == 1
    assert iso["parameters"]["fixed_base"] is False and fixed["parameters"]["fixed_base"] is True
    assert iso["parameters"]["bearing.stiffness"] == TABLE_22_2["bearing.stiffness"]
    # Fig. 22.11: isolation removes most of the structural acceleration
    assert iso["peaks"]["structure.acceleration"]["peak"] < \
        0.3 * fixed["peaks"]["structure.acceleration"]["peak"]


# -- steps, samples and the input hold ---------------------------------------------------------

STEPPED = """
[scenario]
name = "stepped"
[ground_motion]
record = "{record}"
scale_to_pga = 3.4155
[simulation]
{simulation}
outputs = ["structure.acceleration", "equipment.acceleration", "base.displacement"]
"""


def stepped_run(tmp_path, fmu_path, simulation, stop=20.0):
    """Exit code and summary of an El Centro run to ``stop`` (None: the record's end, by
    default) with these [simulation] lines."""
    path = tmp_path / "stepped.toml"
    if stop is not None:
        simulation += f"\nstop_time = {stop}"
    path.write_text(STEPPED.format(record=ELCENTRO.as_posix(), simulation=simulation))
    out = tmp_path / "out"
    code = isofmu(path, "--quiet", "--out", out, "--fmu", fmu_path)
    summary = json.loads((out / "summary.json").read_text()) if code == 0 else None
    return code, summary


def peaks_of(summary):
    return {o: p["peak"] for o, p in summary["cases"]["default"]["peaks"].items()}


def test_a_step_that_would_drop_samples_is_refused(tmp_path, fmu_path, capsys):
    code, _ = stepped_run(tmp_path, fmu_path, "step = 0.08")
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert "step = 0.08" in err and "dt = 0.02" in err and "resample = true" in err


def test_a_divisor_of_dt_gives_the_same_exact_response(tmp_path, fmu_path, elcentro_scaled):
    """The first-order hold is exact at any divisor of the record's dt: at 0.01 s every other
    point is scipy's expm response to the interpolated record at its samples, to 1e-9."""
    code, fine = stepped_run(tmp_path, fmu_path, "step = 0.01")
    assert code == 0 and fine["simulation"]["steps"] == 2000
    t, a = elcentro_scaled
    keep = t <= 20.0 + 1e-9
    M, K, C = mck()
    x, _, acc = foh_response(M, K, C, a[keep], 0.02)
    ref = {"structure.acceleration": acc[:, 1], "equipment.acceleration": acc[:, 0],
           "base.displacement": x[:, 2]}
    data = np.loadtxt(tmp_path / "out" / "default.csv", delimiter=",", skiprows=1)
    assert data[1, 0] == 0.01 and len(data) == 2001
    for j, name in enumerate(["structure.acceleration", "equipment.acceleration",
                              "base.displacement"], start=1):
        peak = np.max(np.abs(ref[name]))
        assert np.max(np.abs(data[::2, j] - ref[name])) <= 1e-9 * peak, name
        assert peaks_of(fine)[name] >= peak * (1 - 1e-12)  # the finer grid sees more


def test_resampling_is_explicit_and_recorded(tmp_path, fmu_path, capsys):
    """resample = true: the record at the step by linear interpolation, said in summary.json;
    the default stop time is the last resampled sample (53.75 s: 53.76 is no whole number of
    0.05 s steps), with no complaint about a stop_time nobody set."""
    code, s = stepped_run(tmp_path, fmu_path, "step = 0.05\nresample = true", stop=None)
    assert code == 0, capsys.readouterr().err
    r = s["ground_motion"]["resampled"]
    assert (r["from_dt_s"], r["to_dt_s"]) == (0.02, 0.05) and "linear" in r["method"]
    assert r["samples"] == 1076 and r["pga_m_s2"] < HANDBOOK_PGA  # the PGA sample is skipped
    assert any("resampled from dt = 0.02 s to 0.05 s" in n for n in s["ground_motion"]["notes"])
    assert s["simulation"]["stop_time_s"] == pytest.approx(53.75)
    assert s["simulation"]["steps"] == 1075


def test_the_zero_order_hold_is_kept_for_co_simulation_studies(tmp_path, fmu_path,
                                                               elcentro_scaled):
    """input_hold = "zero": what a master that sends no slope gets (scipy expm of the record
    held over each step)."""
    code, s = stepped_run(tmp_path, fmu_path, 'input_hold = "zero"')
    assert code == 0 and s["simulation"]["input_hold"] == "zero"
    t, a = elcentro_scaled
    n = int(round(20.0 / 0.02))
    M, K, C = mck()
    x, _, acc = zoh_response(M, K, C, a[:n], 0.02)
    ref = {"structure.acceleration": acc[:, 1], "equipment.acceleration": acc[:, 0],
           "base.displacement": x[:, 2]}
    for name, got in peaks_of(s).items():
        assert got == pytest.approx(np.max(np.abs(ref[name])), rel=1e-9), name


def test_figures_exist_as_svg_and_png_and_are_not_blank(elcentro_run):
    """The figures of the run (their content: tests/studies/test_figures.py): the ground
    motion, one per output, the equipment against the structure (Fig. 22.13) and, when the
    summary has spectra, the floor spectra; each as SVG and PNG."""
    import matplotlib.image as mpimg
    out, summary = elcentro_run
    stems = {"ground_motion", "equipment_vs_structure"} | set(summary["outputs"])
    if "spectra" in summary:
        stems.add("floor_spectra")
    assert {p.stem for p in out.glob("*.png")} == {p.stem for p in out.glob("*.svg")} == stems
    for p in out.glob("*.png"):
        img = mpimg.imread(p)
        assert p.stat().st_size > 10_000 and img.shape[0] > 300 and img.shape[1] > 800
        assert np.std(img[..., :3]) > 0.05  # not a blank canvas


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

"""Response spectra (isofmu.analysis.spectra) and the engineering quantities of isofmu run
(isofmu.results.engineering): against a closed form, an independent Nigam-Jennings implementation
(eqsig, PyPI), a direct matrix-exponential loop (scipy), the PGA limit, and the FMU's own
series re-derived from the CSVs."""

import json
import math

import numpy as np
import pytest
from scipy.linalg import expm

from helpers import ELCENTRO_SCENARIO, coarse_sweep
from helpers import elcentro_run as run  # noqa: F401 (the fixture, under this module's name)
from helpers import isofmu_run as isofmu
from helpers import write_scenario as write
from isofmu.analysis import spectra
from reference import HANDBOOK_PGA, TABLE_22_2

eqsig = pytest.importorskip("eqsig")

G = 9.80665


def ramp_response(t, r, period, zeta):
    """u(t) of u'' + 2 zeta w u' + w^2 u = -r t from rest: the particular solution
    -(r/w^2)(t - 2 zeta/w) plus the free vibration that cancels it at t = 0."""
    w = 2 * np.pi / period
    wd = w * np.sqrt(1 - zeta**2)
    c1 = -2 * zeta * r / w**3
    c2 = (r / w**2 + zeta * w * c1) / wd
    return (-(r / w**2) * (t - 2 * zeta / w) +
            np.exp(-zeta * w * t) * (c1 * np.cos(wd * t) + c2 * np.sin(wd * t)))


@pytest.mark.parametrize("zeta", [0.0, 0.02, 0.05, 0.2])
def test_ramp_input_equals_the_closed_form(zeta):
    """A ramp is linear between any samples: the exact map must give the closed form at
    every sample, whatever the step (also steps longer than the period)."""
    h, n, r = 0.05, 400, 0.7
    t = np.arange(n) * h
    periods = np.array([0.02, 0.1, 0.5, 1.0, 3.0, 10.0])
    s = spectra.response_spectra(r * t, h, periods, [zeta])
    expected = [np.max(np.abs(ramp_response(t, r, T, zeta))) for T in periods]
    np.testing.assert_allclose(s.sd[0], expected, rtol=1e-9)


def test_elcentro_equals_eqsig_nigam_jennings(elcentro_scaled):
    t, a = elcentro_scaled
    h = t[1] - t[0]
    periods = spectra.default_periods()
    s = spectra.response_spectra(a, h, periods, [0.02, 0.05, 0.10])
    for d, zeta in enumerate(s.dampings):
        sd, psv, psa = eqsig.sdof.pseudo_response_spectra(a, h, periods, zeta)[:3]
        np.testing.assert_allclose(s.sd[d], sd, rtol=1e-6)
        np.testing.assert_allclose(s.psv[d], psv, rtol=1e-6)
        np.testing.assert_allclose(s.psa[d], (2 * np.pi / periods) ** 2 * sd, rtol=1e-6)


def test_equals_a_direct_matrix_exponential_loop(elcentro_scaled):
    """The filter form (scipy lfilter with its start state) against the state recursion
    z_{n+1} = E_zz z_n + E_za a_n + E_zr (a_{n+1} - a_n)/h run step by step, started at
    rest also for a record whose first sample is not zero."""
    t, a = elcentro_scaled
    a = a[:600] + 1.3  # non-zero at t = 0
    h = t[1] - t[0]
    for period, zeta in [(0.05, 0.05), (0.7, 0.02), (10.0, 0.05)]:
        w = 2 * np.pi / period
        m = np.zeros((4, 4))
        m[0, 1], m[1, 0], m[1, 1], m[1, 2], m[2, 3] = 1, -w * w, -2 * zeta * w, -1, 1
        e = expm(m * h)
        z, peak = np.zeros(2), 0.0
        for k in range(len(a) - 1):
            z = e[:2, :2] @ z + e[:2, 2] * a[k] + e[:2, 3] * (a[k + 1] - a[k]) / h
            peak = max(peak, abs(z[0]))
        s = spectra.response_spectra(a, h, [period], [zeta])
        assert s.sd[0, 0] == pytest.approx(peak, rel=1e-11)


def test_many_series_at_once_equal_one_by_one(elcentro_scaled):
    _, a = elcentro_scaled
    stack = np.vstack([a, 0.5 * a, -a[::-1]])
    together = spectra.response_spectra(stack, 0.02, dampings=[0.05]).sd
    for i, series in enumerate(stack):
        alone = spectra.response_spectra(series, 0.02, dampings=[0.05]).sd
        np.testing.assert_allclose(together[i], alone, rtol=1e-13)


def test_zero_period_limit_is_the_pga(elcentro_scaled):
    _, a = elcentro_scaled
    s = spectra.response_spectra(a, 0.02, [1e-4], [0.05])
    assert s.psa[0, 0] == pytest.approx(HANDBOOK_PGA, rel=1e-3)


@pytest.mark.parametrize("zeta", [0.05, 0.5, 0.99])
@pytest.mark.parametrize("period", [1e-6, 1e-4])
def test_a_damped_oscillator_far_stiffer_than_the_step_is_its_quasi_static_limit(
        elcentro_scaled, period, zeta):
    """Before: nan (exit 0 in a run) once exp(-2 zeta w h), the filter's det, underflowed to 0
    (T = 1e-4 s, zeta = 0.5, h = 0.02 s). Closed form: with the transient gone (exp(-zeta w h)
    < 1e-27), an input linear over each step of slope s_n = (a_n - a_{n-1})/h gives the
    particular solution u_n = -(a_n - 2 zeta s_n/w)/w^2, so PSa = max |a_n - 2 zeta s_n/w|
    (the first sample: at rest, u_0 = 0)."""
    _, a = elcentro_scaled
    h = 0.02
    w = 2 * np.pi / period
    s = spectra.response_spectra(a, h, [period], [zeta])
    assert np.isfinite(s.sd).all()
    expected = np.max(np.abs(a[1:] - 2 * zeta * np.diff(a) / (h * w)))
    assert s.psa[0, 0] == pytest.approx(expected, rel=1e-11)


def test_periods_beyond_the_limits_are_refused(tmp_path, fmu_path, capsys):
    """Before: periods = [1e-300, 1e300] ran (exit 0) and wrote nan in every column at 1e-300
    s (w^2 overflows). The limits 1e-6 .. 1e6 s hold both forms; at them the spectrum is its
    limit (PSa -> PGA; Sd -> the largest ground displacement, which undamped at 1e6 s it
    reaches to 1e-7: El Centro integrated twice as a record linear between samples)."""
    base = ELCENTRO_SCENARIO.read_text().replace(
        'record = "', f'record = "{ELCENTRO_SCENARIO.parent.parent}/').replace(
        "[simulation]", "[simulation]\nstop_time = 0.2", 1)
    for bad, words in [("periods = [1e-300, 1e300]", "periods = 1e-300: must be between "
                        "1e-06 and 1e+06 s"),
                       ("periods = [0.1, 1e300]", "periods = 1e+300: must be between"),
                       ("periods = { min = 1e-7, max = 1 }", "periods min = 1e-07: must be "
                        "between 1e-06 and 1e+06 s"),
                       ("periods = { min = 1, max = 2e6 }", "periods max = 2000000.0: must be"),
                       ("periods = [" + ", ".join(f"{k / 100:g}" for k in range(1, 10_002))
                        + "]",
                        "[spectra] periods: 10001 periods: at most 10000")]:
        path = write(tmp_path, base + f"\n[spectra]\n{bad}\n")
        assert isofmu(path, "--quiet", "--out", tmp_path / "bad", "--fmu", fmu_path) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0] and "[spectra]" in err[0], err
        assert not (tmp_path / "bad").exists()
    _, a = np.loadtxt(ELCENTRO_SCENARIO.parent.parent / "records" / "elcentro_1940_ns.csv",
                      delimiter=",", skiprows=1).T
    h = 0.02
    v = np.concatenate([[0.0], np.cumsum((a[1:] + a[:-1]) / 2 * h)])
    d = np.concatenate([[0.0], np.cumsum(v[:-1] * h + (2 * a[:-1] + a[1:]) / 6 * h * h)])
    s = spectra.response_spectra(a, h, list(spectra.PERIOD_LIMITS), [0.0, 0.05])
    assert s.psa[:, 0] == pytest.approx(np.abs(a).max(), rel=1e-6)
    assert s.sd[0, 1] == pytest.approx(np.abs(d).max(), rel=1e-7)  # undamped: no drift


def test_broadened_demand_is_the_largest_ordinate_of_the_band():
    s = spectra.Spectra(np.array([0.8, 0.9, 1.0, 1.1, 1.2]), np.array([0.05]),
                        np.array([[5.0, 1.0, 1.0, 1.0, 9.0]]) / (2 * np.pi / 1.0) ** 2)
    # PSa = w^2 Sd with the periods above: only the band 0.85..1.15 s counts
    band = s.psa[0, 1:4]
    assert spectra.demand_at(s, 1.0, 0.15)[0] == pytest.approx(band.max())


# -- isofmu run: spectra, demand, engineering quantities ------------------------------------

def _csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1)


@pytest.mark.parametrize("case", ["isolated", "fixed base"])
def test_floor_spectrum_and_demand_equal_eqsig_of_the_floor_history(run, case):
    """The floor (structure) spectrum of summary.json and its CSV equal eqsig's spectrum of
    the structure's absolute acceleration written in the case's CSV; the demand at
    T_e = 2 pi sqrt(m_e/k_e) is the largest PSa within +-15 %."""
    out, summary = run
    header, data = _csv(out / f"{case.replace(' ', '_')}.csv")
    floor = data[:, header.index("structure.acceleration [m/s2]")]
    periods = np.array(summary["spectra"]["periods_s"])
    sd = eqsig.sdof.pseudo_response_spectra(floor, 0.02, periods, 0.05)[0]
    entry = summary["cases"][case]
    np.testing.assert_allclose(entry["spectra"]["structure"]["sd_m"][0], sd, rtol=1e-6)
    sheader, sdata = _csv(out / f"spectra_{case.replace(' ', '_')}.csv")
    np.testing.assert_allclose(sdata[:, sheader.index("structure 5% Sd [m]")], sd, rtol=1e-6)
    t_e = 2 * math.pi * math.sqrt(TABLE_22_2["equipment.mass"] /
                                  TABLE_22_2["equipment.stiffness"])
    demand = entry["spectral_demand"]
    assert demand["period_s"] == pytest.approx(t_e, rel=1e-12)
    band = np.linspace(0.85 * t_e, 1.15 * t_e, 301)
    psa = (2 * np.pi / band) ** 2 * eqsig.sdof.pseudo_response_spectra(floor, 0.02, band,
                                                                        0.05)[0]
    assert demand["psa_m_s2"][0] == pytest.approx(psa.max(), rel=2e-3)  # 61 vs 301 periods
    assert demand["psa_m_s2"][0] <= psa.max() * (1 + 1e-6)


def test_ground_spectrum_is_that_of_the_record(run, elcentro_scaled):
    _, summary = run
    _, a = elcentro_scaled
    periods = np.array(summary["spectra"]["periods_s"])
    sd = eqsig.sdof.pseudo_response_spectra(a, 0.02, periods, 0.05)[0]
    for case in summary["cases"].values():
        np.testing.assert_allclose(case["spectra"]["ground"]["sd_m"][0], sd, rtol=1e-6)


def test_isolation_lowers_the_floor_demand_at_the_equipment_period(run):
    """Sec. 22.3.4: isolation cuts the structure's response about fourfold; the floor demand
    at the equipment's period falls with it."""
    _, summary = run
    iso = summary["cases"]["isolated"]["spectral_demand"]["psa_m_s2"][0]
    fixed = summary["cases"]["fixed base"]["spectral_demand"]["psa_m_s2"][0]
    assert iso < 0.3 * fixed


def test_engineering_quantities_from_the_case_histories(run):
    """V/W and F_b/W, signed extremes with times, and the reduction ratios, recomputed from
    the written series and Table 22.2's masses."""
    out, summary = run
    w_above = G * (TABLE_22_2["structure.mass"] + TABLE_22_2["equipment.mass"])
    w_all = w_above + G * TABLE_22_2["base.mass"]
    header, data = _csv(out / "isolated.csv")
    t = data[:, 0]
    shear = data[:, header.index("structure.base_shear [N]")]
    eng = summary["cases"]["isolated"]["engineering"]
    assert eng["base_shear_coefficient"]["max"] == pytest.approx(shear.max() / w_above,
                                                                 rel=1e-12)
    assert eng["base_shear_coefficient"]["min_time_s"] == t[np.argmin(shear)]
    assert 0.0 < eng["bearing_force_over_weight"]["peak"] < 1.0
    assert "bearing_force_over_weight" not in summary["cases"]["fixed base"]["engineering"]
    ext = summary["cases"]["isolated"]["extremes"]["base.displacement"]
    x_b = data[:, header.index("base.displacement [m]")]
    assert (ext["max"], ext["min"]) == (x_b.max(), x_b.min())
    assert ext["max_time_s"] == t[np.argmax(x_b)]
    ratios = summary["reduction"]
    assert ratios["reference"] == "fixed base"
    peaks = summary["cases"]
    for o in peaks["isolated"]["peaks"]:
        if o != "base.displacement":
            assert ratios["isolated"][o] == (peaks["isolated"]["peaks"][o]["peak"] /
                                             peaks["fixed base"]["peaks"][o]["peak"])
    assert ratios["isolated"]["structure.drift"] == pytest.approx(
        peaks["isolated"]["engineering"]["structure.drift"]["peak"] /
        peaks["fixed base"]["engineering"]["structure.drift"]["peak"], rel=1e-15)
    assert "base.displacement" not in ratios["isolated"]  # zero with a fixed base
    assert 0.2 < ratios["isolated"]["structure.acceleration"] < 0.3  # sec. 22.3.4: ~1/4


def test_modal_table_in_the_summary(run):
    _, summary = run
    modal = summary["cases"]["isolated"]["modal"]
    assert sum(modal["effective_mass_kg"]) == pytest.approx(
        TABLE_22_2["equipment.mass"] + TABLE_22_2["structure.mass"] + TABLE_22_2["base.mass"],
        rel=1e-12)
    assert len(summary["cases"]["fixed base"]["modal"]["periods_s"]) == 2


def test_spectra_settings_and_their_errors(tmp_path, fmu_path, capsys):
    base = ELCENTRO_SCENARIO.read_text().replace(
        'record = "', f'record = "{ELCENTRO_SCENARIO.parent.parent}/')
    ok = base + "\n[spectra]\ndamping = [0.02, 0.05]\nperiods = { min = 0.05, max = 5, count = 20 }\n"
    path = write(tmp_path, ok)
    assert isofmu(path, "--quiet", "--out", tmp_path / "out", "--fmu", fmu_path) == 0
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["spectra"]["damping"] == [0.02, 0.05]
    assert len(summary["cases"]["isolated"]["spectra"]["structure"]["psa_m_s2"][1]) == 20
    for bad, words in [("damping = [1.5]", "damping[0] = 1.5"),
                       ("damping = 0.05", "non-empty list"),
                       ("periods = { min = 2, max = 1 }", "greater than min"),
                       ("periods = [0.5, 0.2]", "must increase"),
                       ("broadening = 1.2", "below 1"),
                       ("dampng = [0.05]", 'did you mean "damping"')]:
        path = write(tmp_path, base + f"\n[spectra]\n{bad}\n")
        assert isofmu(path, "--quiet", "--out", tmp_path / "bad", "--fmu", fmu_path) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0] and "[spectra]" in err[0], err


def test_sweep_reports_the_floor_demand_as_a_value(tmp_path, fmu_path, capsys):
    """floor.spectral_demand in a sweep's outputs: per point the broadened floor PSa at that
    point's equipment period T_e = 2 pi/(ratio w_s), equal to eqsig's spectrum of the floor
    history of an isofmu run of the same point, over the same band."""
    import csv

    from isofmu.cli import main
    sweep = coarse_sweep(tmp_path, count=3)
    text = sweep.read_text().replace('outputs = ["equipment.acceleration"',
                                     'outputs = ["floor.spectral_demand", "equipment.acceleration"')
    assert "floor.spectral_demand" in text
    sweep.write_text(text)
    assert main(["sweep", str(sweep), "--quiet", "--workers", "1", "--out",
                 str(tmp_path / "sw"), "--fmu", str(fmu_path)]) == 0
    row = list(csv.DictReader(open(tmp_path / "sw" / "sweep.csv")))[1]
    ratio = float(row["equipment.frequency_ratio"])
    single = text.split("[sweep]")[0].replace(
        'outputs = ["floor.spectral_demand", "equipment.acceleration"',
        'outputs = ["equipment.acceleration"').replace(
        "[model]\n", f"[model]\nequipment.frequency_ratio = {ratio!r}\n")
    path = write(tmp_path, single, name="point.toml")
    assert isofmu(path, "--quiet", "--out", tmp_path / "point", "--fmu", fmu_path) == 0
    header, data = _csv(tmp_path / "point" / "isolated.csv")
    floor = data[:, header.index("structure.acceleration [m/s2]")]
    w_s = math.sqrt(TABLE_22_2["structure.stiffness"] / TABLE_22_2["structure.mass"])
    t_e = 2 * math.pi / (ratio * w_s)
    band = np.union1d(np.linspace(0.85 * t_e, 1.15 * t_e, 61), [t_e])
    psa = (2 * np.pi / band) ** 2 * eqsig.sdof.pseudo_response_spectra(floor, 0.02, band,
                                                                        0.05)[0]
    assert float(row["floor.spectral_demand [m/s2]"]) == pytest.approx(psa.max(), rel=1e-6)
    # a single run cannot report it as a peak: one line, exit 2
    bad = write(tmp_path, text.split("[sweep]")[0], name="nosweep.toml")
    assert isofmu(bad, "--quiet", "--out", tmp_path / "x", "--fmu", fmu_path) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is a sweep value" in err[0]


def test_a_case_named_like_another_cases_spectra_file_is_refused(tmp_path, fmu_path, capsys):
    from helpers import GOOD_SCENARIO
    cases = '[[case]]\nname = "x"\n[[case]]\nname = "spectra_x"\n'
    path = write(tmp_path, GOOD_SCENARIO.replace("stop_time = 1.0", "stop_time = 0.1") + cases)
    assert isofmu(path, "--quiet", "--out", tmp_path / "out", "--fmu", fmu_path) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "spectra_x.csv" in err[0], err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("case,fixed_base", [("isolated", False), ("fixed base", True)])
def test_drift_and_deformation_extremes(run, elcentro_scaled, case, fixed_base):
    """The storey drift x_s - x_b and the equipment's deformation x_e - x_s in summary.json
    against scipy's expm response of eq. 22.11 to the interpolated record."""
    from reference import foh_response, mck
    _, summary = run
    _, a = elcentro_scaled
    x = foh_response(*mck(fixed_base=fixed_base), a, 0.02)[0]
    drift = x[:, 1] - (0.0 if fixed_base else x[:, 2])
    deformation = x[:, 0] - x[:, 1]
    eng = summary["cases"][case]["engineering"]
    for name, y in (("structure.drift", drift), ("equipment.deformation", deformation)):
        scale = np.max(np.abs(y))
        assert eng[name]["max"] == pytest.approx(y.max(), abs=1e-9 * scale)
        assert eng[name]["min"] == pytest.approx(y.min(), abs=1e-9 * scale)
        assert eng[name]["peak"] == pytest.approx(scale, rel=1e-9)
        assert eng[name]["unit"] == "m"

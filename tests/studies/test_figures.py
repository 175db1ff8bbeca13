"""The figures of `isofmu run` and `isofmu sweep` (issue 12, section 3), read from the matplotlib
figures as they are saved: panels per case on shared axes (Figs. 22.11-22.13), no panel for what
a fixed base does not have, human labels, display units, SVG + PNG at >= 150 dpi, the Fig. 22.14
sweep with plain log ticks, one axis per unit and the fixed-base reference. The plotted data and
the marked values are compared with the independent scipy references (tests/reference.py), not
with the run's own numbers."""

import json
import math
import re
import tomllib
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from helpers import ELCENTRO, ELCENTRO_SCENARIO, coarse_sweep
from helpers import isofmu_run as isofmu
from helpers import write_scenario
from isofmu import cli
from isofmu.results import figures
from reference import HANDBOOK_PGA, TABLE_22_2, foh_response, mck

G = 9.80665


def snapshot(fig):
    """What a reader sees of a figure: per axes its titles, labels, limits, ticks and lines."""
    axes = []
    for ax in fig.axes:
        ticks = [t for t in ax.get_xticks() if ax.get_xlim()[0] <= t <= ax.get_xlim()[1]]
        axes.append({
            "left": ax.get_title(loc="left"), "right": ax.get_title(loc="right"),
            "ylabel": ax.get_ylabel(), "xlabel": ax.get_xlabel(), "ylim": ax.get_ylim(),
            "xscale": ax.get_xscale(), "xticks": ticks,
            "xticklabels": [t.get_text() for t in ax.get_xticklabels()
                            if ax.get_xlim()[0] <= t.get_position()[0] <= ax.get_xlim()[1]],
            "lines": [{"x": np.asarray(ln.get_xdata(), float),
                       "y": np.asarray(ln.get_ydata(), float), "label": ln.get_label(),
                       "ls": ln.get_linestyle(), "marker": ln.get_marker()}
                      for ln in ax.get_lines()],
            "legend": [t.get_text() for t in ax.get_legend().get_texts()]
            if ax.get_legend() else [],
            "spans": [tuple(p.get_bbox().intervalx) for p in ax.patches]})
    return {"suptitle": fig._suptitle.get_text() if fig._suptitle else "",
            # one line as read (a long label is wrapped to the panels' height)
            "supylabel": fig._supylabel.get_text().replace("\n", " ") if fig._supylabel else "",
            "legend": [t.get_text() for lg in fig.legends for t in lg.get_texts()],
            "axes": axes}


@pytest.fixture
def spy(monkeypatch):
    """{file stem: snapshot} of every figure saved while the fixture is active."""
    seen = {}
    real = figures.save

    def save(fig, out_dir, stem):
        seen[stem] = snapshot(fig)
        return real(fig, out_dir, stem)
    monkeypatch.setattr(figures, "save", save)
    monkeypatch.setattr(figures, "WORKERS", 1)  # snapshots taken here, not in forked workers
    return seen


@pytest.fixture(scope="module")
def elcentro_figures(fmu_path, tmp_path_factory):
    """The default scenario's run: its folder and the snapshots of its figures."""
    out = tmp_path_factory.mktemp("figures")
    with pytest.MonkeyPatch.context() as mp:
        seen = {}
        real = figures.save
        mp.setattr(figures, "WORKERS", 1)  # snapshots taken here, not in forked workers
        mp.setattr(figures, "save",
                   lambda fig, d, stem: (seen.__setitem__(stem, snapshot(fig)),
                                         real(fig, d, stem))[1])
        assert isofmu(ELCENTRO_SCENARIO, "--quiet", "--out", out, "--fmu", fmu_path,
                      "--figures", "all") == 0
    return out, seen


def reference_series(a, fixed_base, p=TABLE_22_2):
    """scipy expm of the record linear between samples (tests/reference.py)."""
    M, K, C = mck(p, fixed_base=fixed_base)
    x, v, acc = foh_response(M, K, C, a, 0.02)
    out = {"structure.acceleration": acc[:, 1], "equipment.acceleration": acc[:, 0]}
    out["base.displacement"] = np.zeros(len(x)) if fixed_base else x[:, 2]
    k_s, c_s = p["structure.stiffness"], p["structure.damping"]
    out["structure.base_shear"] = (k_s * x[:, 1] + c_s * v[:, 1] if fixed_base else
                                   k_s * (x[:, 1] - x[:, 2]) + c_s * (v[:, 1] - v[:, 2]))
    return out


def number_in(text, after):
    """The number following ``after`` in a title ('peak 1.9498 m/s² at 5.74 s')."""
    m = re.search(re.escape(after) + r"\s*(-?[0-9.]+(?:e[+-]?\d+)?)", text)
    assert m, (after, text)
    return float(m.group(1))


def test_each_output_has_a_panel_per_case_on_shared_axes(elcentro_figures):
    """Figs. 22.11-22.12: the cases in separate panels, stacked, with the same y-limits; the
    title says the scenario's description, the label what the value is and its unit."""
    _, seen = elcentro_figures
    description = tomllib.loads(ELCENTRO_SCENARIO.read_text())["scenario"]["description"]
    for stem in ("structure.acceleration", "equipment.acceleration", "base.acceleration",
                 "structure.base_shear"):
        f = seen[stem]
        assert [a["left"] for a in f["axes"]] == ["(a) isolated", "(b) fixed base"], stem
        assert f["axes"][0]["ylim"] == f["axes"][1]["ylim"], stem
        assert description in f["suptitle"] and "elcentro_isolated_vs_fixed" not in f["suptitle"]
        assert f["axes"][-1]["xlabel"] == "Time [s]" and f["axes"][0]["xlabel"] == ""
    assert seen["structure.acceleration"]["supylabel"] == \
        "Structure absolute acceleration [m/s²]"
    assert seen["equipment.acceleration"]["supylabel"] == \
        "Equipment absolute acceleration [m/s²]"
    assert "[kN]" in seen["structure.base_shear"]["supylabel"]  # forces for people: kN


def test_a_fixed_base_gets_no_panel_for_base_motion(elcentro_figures):
    """The fixed base's base mat does not move (eq. 22.14): no flat zero panel, no 'peak 0'."""
    _, seen = elcentro_figures
    f = seen["base.displacement"]
    assert [a["left"] for a in f["axes"]] == ["(a) isolated"]
    assert "relative to the ground" in f["supylabel"]
    assert not any("peak 0 " in a["right"] for s in seen.values() for a in s["axes"])


@pytest.mark.parametrize("case,fixed_base", [("isolated", False), ("fixed base", True)])
def test_panels_plot_and_state_the_reference_response(elcentro_figures, elcentro_scaled, case,
                                                      fixed_base):
    """The trace of each panel is scipy's response of that case (1e-9 of its peak), and the
    peak written above it is the reference peak to the 5 digits shown, at its time."""
    _, seen = elcentro_figures
    ref = reference_series(elcentro_scaled[1], fixed_base)
    t = elcentro_scaled[0]
    scale = {"structure.base_shear": 1e-3}  # kN
    for name in ("structure.acceleration", "equipment.acceleration", "structure.base_shear"):
        ax = next(a for a in seen[name]["axes"] if a["left"].endswith(case))
        trace = ax["lines"][0]
        expected = ref[name] * scale.get(name, 1.0)
        peak = np.max(np.abs(expected))
        assert np.max(np.abs(trace["y"] - expected)) <= 1e-9 * peak, name
        assert number_in(ax["right"], "peak") == pytest.approx(peak, rel=1e-4), name
        assert number_in(ax["right"], "at") == pytest.approx(t[np.argmax(np.abs(expected))],
                                                             abs=1e-9)


def test_equipment_against_structure_as_fig_22_13(elcentro_figures, elcentro_scaled):
    """One panel per case holds the equipment's and the structure's absolute accelerations in
    two line styles (they nearly coincide: both must stay visible); the legend is outside."""
    _, seen = elcentro_figures
    f = seen["equipment_vs_structure"]
    assert [a["left"] for a in f["axes"]] == ["(a) isolated", "(b) fixed base"]
    assert f["axes"][0]["ylim"] == f["axes"][1]["ylim"]
    assert f["legend"] == ["Structure absolute acceleration", "Equipment absolute acceleration"]
    for ax, fixed in zip(f["axes"], (False, True)):
        ref = reference_series(elcentro_scaled[1], fixed)
        (s, e) = ax["lines"]
        assert s["ls"] != e["ls"]
        for line, name in ((s, "structure.acceleration"), (e, "equipment.acceleration")):
            peak = np.max(np.abs(ref[name]))
            assert np.max(np.abs(line["y"] - ref[name])) <= 1e-9 * peak


def test_ground_motion_title_and_pga(elcentro_figures):
    """The record's line (here its file: the CSV has no event header), the PGA as run with the
    same 5 digits as everywhere, in g as well, and the scaling."""
    _, seen = elcentro_figures
    f = seen["ground_motion"]
    assert f["suptitle"].startswith("Ground motion: elcentro_1940_ns.csv")
    right = f["axes"][0]["right"]
    assert f"PGA {HANDBOOK_PGA:.4f} m/s²" in right and "at 2.14 s" in right
    assert number_in(right, "(") == pytest.approx(HANDBOOK_PGA / G, rel=1e-4)
    assert number_in(right, "scaled by") == pytest.approx(HANDBOOK_PGA / 3.417, rel=1e-4)


def test_floor_spectra_mark_the_periods_and_the_broadened_demand(elcentro_figures):
    """The structure's (floor) PSa per case over the ground's on a log period axis 0.01-10 s
    with plain ticks; the equipment period 2 pi/w_e (Table 22.2), the isolated and the fixed
    fundamental periods (scipy's eigenvalues of eq. 22.11/22.14) marked; the band +-15 % of
    T_e shaded, each case's demand the largest floor ordinate inside it (isofmu.results.engineering
    reads it on a denser grid: at least the drawn curve's largest value there)."""
    import scipy.linalg
    _, seen = elcentro_figures
    (ax,) = seen["floor_spectra"]["axes"]
    assert ax["xscale"] == "log"
    assert ax["xticklabels"] == ["0.01", "0.02", "0.05", "0.1", "0.2", "0.5", "1", "2", "5",
                                 "10"]
    t_e = 2 * math.pi / math.sqrt(TABLE_22_2["equipment.stiffness"] /
                                  TABLE_22_2["equipment.mass"])
    t_1 = [2 * math.pi / math.sqrt(scipy.linalg.eigh(*mck(fixed_base=f)[1::-1],
                                                     eigvals_only=True)[0])
           for f in (False, True)]
    marks = sorted(ln["x"][0] for ln in ax["lines"] if ln["ls"] == ":" and
                   len(ln["x"]) == 2 and ln["x"][0] == ln["x"][1])
    assert marks == pytest.approx(sorted([t_e] + t_1), rel=1e-9)
    lines = {ln["label"]: ln for ln in ax["lines"]}
    ground = lines["ground"]
    assert ground["x"][0] == pytest.approx(0.01) and ground["x"][-1] == pytest.approx(10.0)
    assert ground["y"][0] == pytest.approx(HANDBOOK_PGA, rel=0.01)  # zero-period limit
    floors = [lines[f"structure (floor), {c}"] for c in ("isolated", "fixed base")]
    assert floors[0]["ls"] != floors[1]["ls"]
    assert ax["spans"] == [pytest.approx((0.85 * t_e, 1.15 * t_e), rel=1e-9)]
    demand = []
    for case, floor in zip(("isolated", "fixed base"), floors):
        bar = next(ln for label, ln in lines.items()
                   if label.startswith(f"demand at $T_e$, {case}:"))
        band = (floor["x"] >= 0.85 * t_e) & (floor["x"] <= 1.15 * t_e)
        # the demand is read on a denser grid of the band than the curve is drawn on
        assert floor["y"][band].max() * (1 - 1e-12) <= bar["y"][0] <= \
            floor["y"][band].max() * 1.005
        assert number_in(bar["label"], ":") == pytest.approx(bar["y"][0], rel=1e-4)
        demand.append(bar["y"][0])
    assert demand[0] < 0.3 * demand[1]  # isolation lowers what the equipment's floor demands


def test_record_event_and_station_make_the_title():
    info = {"record": {"event": "Imperial Valley-02", "date": "5/19/1940",
                       "station": "El Centro Array #9", "component": "180",
                       "file": "/x/RSN6_IMPVALL.I_I-ELC180.AT2"}}
    assert figures.record_title(info) == \
        "Imperial Valley-02, 5/19/1940, El Centro Array #9, 180"


def test_every_figure_is_svg_and_png_at_150_dpi_or_more(elcentro_figures):
    from PIL import Image
    out, seen = elcentro_figures
    svgs = {p.stem for p in out.glob("*.svg")}
    pngs = {p.stem for p in out.glob("*.png")}
    assert svgs == pngs == set(seen)
    summary = json.loads((out / "summary.json").read_text())
    assert {f"{s}.{x}" for s in seen for x in ("svg", "png")} <= set(summary["files"])
    for stem in svgs:
        root = ET.parse(out / f"{stem}.svg").getroot()
        assert root.tag.endswith("svg"), stem
        with Image.open(out / f"{stem}.png") as im:
            assert min(im.info["dpi"]) >= 150, stem
            assert im.size[0] >= 7.5 * 150 and im.size[1] >= 2.5 * 150, stem
            assert np.std(np.asarray(im.convert("L"))) > 5, stem  # not a blank canvas


UNITS = """
[scenario]
name = "units"
description = "Four seconds of El Centro, shown in g and MN"
[ground_motion]
record = "{record}"
[simulation]
stop_time = 4.0
outputs = ["structure.acceleration", "structure.base_shear"]
[report]
units = {{ acceleration = "g", force = "MN" }}
"""


def test_display_units_for_people_csv_stays_si(tmp_path, fmu_path, spy, capsys):
    """[report] units: figures and the terminal table in g and MN; the CSV in m/s2 and N."""
    path = write_scenario(tmp_path, UNITS.format(record=ELCENTRO.as_posix()))
    out = tmp_path / "out"
    assert isofmu(path, "--quiet", "--out", out, "--fmu", fmu_path) == 0
    table = capsys.readouterr().out
    t, a = np.loadtxt(ELCENTRO, delimiter=",", skiprows=1, unpack=True)
    ref = reference_series(a[:201], fixed_base=False)
    csv = np.loadtxt(out / "default.csv", delimiter=",", skiprows=1)
    header = (out / "default.csv").read_text().splitlines()[0]
    assert header == "time [s],structure.acceleration [m/s2],structure.base_shear [N]"
    peak_a = np.max(np.abs(ref["structure.acceleration"]))
    peak_v = np.max(np.abs(ref["structure.base_shear"]))
    assert np.max(np.abs(csv[:, 1] - ref["structure.acceleration"])) <= 1e-9 * peak_a
    assert np.max(np.abs(csv[:, 2] - ref["structure.base_shear"])) <= 1e-9 * peak_v
    acc, shear = spy["structure.acceleration"], spy["structure.base_shear"]
    assert acc["supylabel"] == "Structure absolute acceleration [g]"
    assert shear["supylabel"].endswith("[MN]")
    assert np.max(np.abs(acc["axes"][0]["lines"][0]["y"] - ref["structure.acceleration"] / G)) \
        <= 1e-9 * peak_a / G
    assert number_in(shear["axes"][0]["right"], "peak") == pytest.approx(peak_v / 1e6, rel=1e-4)
    assert "[g]" in spy["ground_motion"]["axes"][0]["ylabel"]
    row = next(line for line in table.splitlines() if "structure.acceleration" in line)
    assert float(row.split()[2]) == pytest.approx(peak_a / G, rel=1e-4) and " g " in row
    row = next(line for line in table.splitlines() if "structure.base_shear" in line)
    assert float(row.split()[2]) == pytest.approx(peak_v / 1e6, rel=1e-4) and " MN " in row
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cases"]["default"]["peaks"]["structure.acceleration"]["unit"] == "m/s2"


@pytest.mark.parametrize("line,names", [
    ('units = { acceleration = "furlong" }', ("[report] units acceleration = 'furlong'",
                                             "must be one of")),
    ('units = { speed = "g" }', ('unknown key "speed"',)),
    ('units = "g"', ("[report] units = 'g'", "expected a table")),
    ('unit = { force = "kN" }', ('unknown key "unit"', 'did you mean "units"')),
])
def test_bad_report_units_are_one_line(tmp_path, fmu_path, capsys, line, names):
    text = UNITS.format(record=ELCENTRO.as_posix()).split("[report]")[0] + f"[report]\n{line}\n"
    path = write_scenario(tmp_path, text)
    assert isofmu(path, "--quiet", "--out", tmp_path / "o", "--fmu", fmu_path) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and "Traceback" not in err
    for n in names:
        assert n in err, err
    assert not (tmp_path / "o").exists()


# -- sweeps (Fig. 22.14) -------------------------------------------------------------------------

def test_fig_22_14_sweep_ticks_label_and_fixed_base_reference(tmp_path, fmu_path, spy,
                                                              elcentro_scaled):
    """Log axis with 0.1, 0.2, 0.5, 1, 2, 5, 10; a y-label saying what the peak is of; dashed
    fixed-base references: the structure's peak with a fixed base (scipy expm of the sweep's own
    case, equipment damping 5 %) and the base mat's, which is the ground's PGA."""
    out = tmp_path / "sweep"
    assert cli.main(["sweep", str(coarse_sweep(tmp_path, count=5)), "--quiet", "--workers",
                     "1", "--out", str(out), "--fmu", str(fmu_path), "--figures", "all"]) == 0
    f = spy["sweep"]
    (ax,) = f["axes"]
    assert ax["xscale"] == "log"
    assert ax["xticklabels"] == ["0.1", "0.2", "0.5", "1", "2", "5", "10"]
    assert ax["xticks"] == pytest.approx([0.1, 0.2, 0.5, 1, 2, 5, 10])
    assert ax["ylabel"].startswith("Peak absolute acceleration") and "[m/s²]" in ax["ylabel"]
    p = dict(TABLE_22_2)
    p["equipment.damping"] = 2 * 0.05 * math.sqrt(p["equipment.stiffness"] * p["equipment.mass"])
    fixed = reference_series(elcentro_scaled[1], True, p)
    dashed = {ln["label"].split(":")[1].strip(): ln["y"][0] for ln in ax["lines"]
              if ln["label"].startswith("fixed base") and len(set(ln["y"])) == 1}
    structure = next(v for k, v in dashed.items() if k.startswith("structure"))
    assert structure == pytest.approx(np.max(np.abs(fixed["structure.acceleration"])), rel=1e-9)
    base = next(v for k, v in dashed.items() if k.startswith("base mat"))
    assert base == pytest.approx(HANDBOOK_PGA, rel=1e-9)
    # the equipment's own fixed-base peak depends on the swept w_e: no line claims it
    assert not any(k.startswith("equipment") for k in dashed)
    assert {p.name for p in out.iterdir()} >= {"sweep.svg", "sweep.png", "sweep.csv"}


TWO_UNITS = """
[scenario]
name = "two"
description = "Two parameters, two units"
[ground_motion]
record = "{record}"
scale_to_pga = 3.4155
[simulation]
stop_time = 10.0
outputs = ["equipment.acceleration", "base.displacement"]
[sweep]
equipment.frequency_ratio = {{ spacing = "log", from = 0.2, to = 5.0, count = 3 }}
"bearing.stiffness" = [2.0e6, 3.0e6]
"""


def test_a_sweep_never_mixes_units_on_one_axis(tmp_path, fmu_path, spy):
    """One axis per unit (m/s2 above, m below), each curve on the axis of its unit, one curve
    per value of the second parameter in its own line style."""
    path = write_scenario(tmp_path, TWO_UNITS.format(record=ELCENTRO.as_posix()))
    assert cli.main(["sweep", str(path), "--quiet", "--workers", "1", "--out",
                     str(tmp_path / "o"), "--fmu", str(fmu_path)]) == 0
    axes = spy["sweep"]["axes"]
    assert len(axes) == 2
    assert "[m/s²]" in axes[0]["ylabel"] and "[m]" in axes[1]["ylabel"]
    for ax, word in zip(axes, ("acceleration", "displacement")):
        curves = [ln for ln in ax["lines"] if len(ln["x"]) == 3]
        assert len(curves) == 2 and all(word in ln["label"] for ln in curves)
        assert curves[0]["ls"] != curves[1]["ls"]
        assert {ln["label"].rsplit("(", 1)[1] for ln in curves} == \
            {"bearing.stiffness = 2e+06)", "bearing.stiffness = 3e+06)"}
    assert spy["sweep"]["suptitle"].endswith("Two parameters, two units")


def test_names_for_people_say_absolute_or_relative():
    from isofmu.results.units import label, name, DEFAULT
    assert name("equipment.acceleration") == "Equipment absolute acceleration"
    assert name("base.displacement") == "Base mat displacement relative to the ground"
    assert name("structure.velocity") == "Structure velocity relative to the ground"
    assert label("bearing.force", "N", DEFAULT) == "Bearing force into the foundation [kN]"

"""``report.html``: one self-contained page of a run's results for an engineer's file.

Written from ``summary.json``'s content and the figure files beside it (so ``isofmu report
RESULTS_DIR`` makes it again from a results folder): the scenario, the ground motion, the modal
table per case (eq. 22.12), the peaks with the isolated/fixed reduction ratios, the engineering
quantities (signed extremes with times, V/W, bearing force over weight), the floor spectra with
the demand at the equipment period, the figures and the ``[[expect]]`` results. Figures are
inlined as base64 data (SVG, else PNG), the style sheet is inline; the page loads nothing and
runs no script. Numbers are shown in the ``[report] units`` (``isofmu.results.units``).
"""

import base64
import html
import json
import math
import os
from pathlib import Path

from .. import __version__
from ..fmu.constants import GRAVITY as _G  # accelerations shown in g (the design section)
from . import output, units as units_module
from .figures import fundamental_period, pga_text, record_title
from .units import label, name, number

REPORT = "report.html"
#: the page may load nothing but its inline style and its data: images (a browser refuses,
#: and says so, anything else)
CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

CSS = """
body { font: 14px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif;
       color: #1d232a; margin: 0; background: #f4f5f7; }
main { max-width: 1120px; margin: 0 auto; padding: 24px 32px 48px; background: #fff; }
h1 { font-size: 22px; margin: 0 0 4px; }
h2 { font-size: 17px; margin: 32px 0 8px; padding-bottom: 4px; border-bottom: 2px solid #1f5fa8; }
h3 { font-size: 14px; margin: 18px 0 6px; }
p.sub { color: #56606b; margin: 0 0 12px; }
table { border-collapse: collapse; margin: 6px 0 12px; font-size: 13px; }
th, td { border: 1px solid #d5d9de; padding: 3px 8px; vertical-align: top; }
th { background: #eef1f5; text-align: left; font-weight: 600; }
td.n { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
table.kv th { width: 190px; }
.ok { color: #1b7a33; font-weight: 600; }
.fail { color: #b3261e; font-weight: 700; }
figure { margin: 14px 0 22px; }
figure img { width: 100%; max-width: 1000px; height: auto; border: 1px solid #e3e6ea; }
figcaption { color: #56606b; font-size: 12.5px; margin-top: 2px; }
.note { color: #56606b; font-size: 12.5px; }
code { font-size: 12.5px; }
"""


def write(folder, summary=None):
    """Write ``folder``/report.html from ``summary`` (default: the folder's summary.json) and the
    figures in the folder; returns its path."""
    folder = Path(folder)
    if summary is None:
        summary = json.loads((folder / "summary.json").read_text("utf-8"))
    else:  # as summary.json holds it (non-finite bounds as null): one report either way
        summary = json.loads(output.strict_json(summary))
    return output.write_text(folder / REPORT, render(summary, folder))


def regenerate(folder):
    """``isofmu report RESULTS_DIR``: report.html again from a results folder (its summary.json
    and figures), listed among the folder's files, under the folder's lock (output.Busy); a
    report.html there that isofmu did not write is refused (output.ForeignFiles)."""
    folder = Path(folder)
    lock = output.lock(folder)  # not while a run publishes there (issue 20)
    try:
        output.refuse_foreign(folder, [REPORT])
        path = write(folder)
        output.adopt(folder, REPORT)
    finally:
        if lock is not None:
            lock.close()
    return path


# ----------------------------------------------------------------------------------------------
# HTML helpers
# ----------------------------------------------------------------------------------------------

def _e(text):
    return html.escape(str(text), quote=True)


def _table(header, rows, numeric=(), cls=""):
    """An HTML table; cells are text (escaped) unless wrapped in Raw; columns in ``numeric``
    are right-aligned."""
    attr = f' class="{cls}"' if cls else ""
    out = [f"<table{attr}><thead><tr>"]
    out += [f"<th>{_cell(h)}</th>" for h in header] + ["</tr></thead><tbody>"]
    for row in rows:
        out.append("<tr>" + "".join(
            f'<td class="n">{_cell(c)}</td>' if i in numeric else f"<td>{_cell(c)}</td>"
            for i, c in enumerate(row)) + "</tr>")
    return "".join(out) + "</tbody></table>"


def _kv(pairs):
    return "<table class=\"kv\"><tbody>" + "".join(
        f"<tr><th>{_e(k)}</th><td>{_cell(v)}</td></tr>" for k, v in pairs) + "</tbody></table>"


class Raw(str):
    """HTML that is not escaped again."""


def _cell(value):
    return value if isinstance(value, Raw) else _e(value)


def _sci(text):
    """'5.9082e+05' as '5.9082 × 10⁵' for the page."""
    if "e" not in text or text == "—":
        return Raw(_e(text))
    mant, exp = text.split("e")
    sup = str(int(exp)).translate(str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹"))
    return Raw(f"{_e(mant)}&#8239;×&#8239;10{sup}")


def _q(units, value, si):
    """A value in display units, as page text."""
    if value is None or not math.isfinite(value):
        return Raw("—")
    u = units.pretty(si)
    return Raw(_sci(number(units.convert(value, si))) + (f"&nbsp;{_e(u)}" if u else ""))


def _figure_data(folder, stem):
    """A data: URI of the figure ``stem`` (its SVG, else its PNG), or None if neither exists."""
    for ext, mime in (("svg", "image/svg+xml"), ("png", "image/png")):
        path = folder / f"{stem}.{ext}"
        if path.is_file():
            return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"
    return None


def _figure(folder, stem, caption):
    data = _figure_data(folder, stem)
    if data is None:
        return ""
    return (f'<figure><img src="{data}" alt="{_e(caption)}"><figcaption>{_e(caption)}'
            "</figcaption></figure>")


# ----------------------------------------------------------------------------------------------
# Sections
# ----------------------------------------------------------------------------------------------

def render(summary, folder):
    units = units_module.from_dict(summary.get("report", {}).get("units"))
    folder = Path(folder)
    title = summary.get("description") or summary["scenario"]
    parts = [f"<h1>{_e(title)}</h1>",
             f'<p class="sub">isofmu {_e(__version__)} report of scenario '
             f"<code>{_e(summary['scenario'])}</code> "
             f"({_e(_relative(summary, summary.get('file', '')))})</p>"]
    if summary.get("study") == "design":  # the design study's own steps (issue 22)
        return _page(title, parts + _design(summary, folder))
    if summary.get("study") == "ida":  # incremental dynamic analysis (issue 23)
        return _page(title, parts + _ida(summary, folder))
    parts += _scenario(summary)
    if "ground_motion" in summary:
        parts += _ground_motion(summary, folder, units)
    parts += _modal(summary)
    if any("peaks" in c for c in summary["cases"].values()):
        parts += _peaks(summary, units)
        parts += _engineering(summary, units)
        parts += _equivalent_linear(summary, units)
        parts += _spectra(summary, folder, units)
        parts += _time_histories(summary, folder)
    if any("transmissibility_max_error" in c for c in summary["cases"].values()):
        parts += _frequency_response(summary, folder)
    parts += _expectations(summary)
    parts.append(f'<p class="note">Files of this run: {_e(", ".join(summary.get("files", [])))}.'
                 " Values are shown in "
                 + _e(", ".join(f"{q} {units.pretty(si)}" for q, (si, _) in
                               units_module.QUANTITIES.items() if units.unit(si) != si)
                      or "SI units") + "; the CSV files and summary.json are SI.</p>")
    return _page(title, parts)


def _page(title, parts):
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f'<meta http-equiv="Content-Security-Policy" content="{CSP}">'
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{_e(title)}</title><style>{CSS}</style></head><body><main>"
            + "\n".join(parts) + "</main></body></html>\n")


def _scenario(summary):
    fmu = summary.get("fmu", {})
    sim = summary.get("simulation", {})
    pairs = [("scenario", summary["scenario"]), ("description", summary.get("description", "")),
             ("file", _relative(summary, summary.get("file", ""))),
             ("FMU", f"{fmu.get('model_name', '')} {fmu.get('version', '')} "
                     f"(GUID {fmu.get('guid', '')})")]
    if sim:
        pairs += [("simulation", f"step {sim['step_s']:g} s, {sim['steps']} steps to "
                                 f"{sim['stop_time_s']:g} s"),
                  ("input over a step", sim.get("input", sim.get("input_hold", "")))]
    rows = []
    for cname, c in summary["cases"].items():
        over = ", ".join(f"{k} = {_toml(v)}" for k, v in c.get("overrides", {}).items()
                         if k != "integrator") or "none"  # the integrator has its column
        rows.append((cname, "fixed base (eq. 22.14)" if c["parameters"]["fixed_base"] else
                     "base-isolated (eq. 22.11)", c.get("integrator", ""), over))
    return ["<h2>Scenario</h2>", _kv(pairs),
            _table(["case", "model", "integrator", "parameters changed from Table 22.2"], rows)]


def _relative(summary, path, text=False):
    """A file as the page names it: relative to the scenario's folder (a report is sent to
    people; the absolute paths of the machine it ran on are not theirs to read, issue 20);
    the name alone where no relative path exists (another drive, or a scenario named relative
    to a folder the report does not know). ``text``: ``path`` may be a description (a synthetic
    motion's source), kept unless it is an absolute path."""
    path, scenario = str(path), str(summary.get("file", ""))
    if not path or (text and not os.path.isabs(path)):
        return path
    if os.path.isabs(path) != os.path.isabs(scenario or "."):
        return os.path.basename(path) if os.path.isabs(path) else path
    try:
        return Path(os.path.relpath(path, os.path.dirname(scenario) or ".")).as_posix()
    except ValueError:
        return os.path.basename(path)


def _toml(value):
    """A parameter value as the scenario file writes it (true, 0.05, 3000)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return number(value) if isinstance(value, float) else str(value)


def _ground_motion(summary, folder, units):
    g = summary["ground_motion"]
    rec = g.get("record") or {}
    pairs = [("record", record_title(g))]
    if rec:
        pairs += [("file", f"{_relative(summary, rec['file'])} ({rec['unit']}, "
                           f"dt {rec['dt_s']:g} s, "
                           f"{rec['npts']} points)"),
                  ("PGA of the file", Raw(f"{_q(units, rec['pga_m_s2'], 'm/s2')} at "
                                          f"{rec['pga_time_s']:.2f} s"))]
    else:
        pairs.append(("source", _relative(summary, g.get("source", ""), text=True)))
    pairs += [("as run", pga_text(g, units)),
              ("scale factor", number(g.get("scale_factor", 1.0))),
              ("duration, dt", f"{g['duration_s']:g} s, dt {g['dt_s']:g} s, "
                               f"{g.get('samples', '')} samples")]
    pairs += [("note", n) for n in g.get("notes", [])]
    return ["<h2>Ground motion</h2>", _kv(pairs),
            _figure(folder, "ground_motion", "Ground acceleration as the FMU saw it "
                    "(cf. Fig. 22.10); the PGA circled.")]


def modal_of(entry):
    """A case's modes as summary.json's ``modal`` gives them, or from eq. 22.12
    (isofmu.analysis.model)
    for a summary written without them."""
    if entry.get("modal"):
        return entry["modal"]
    from ..analysis.model import modes
    w, shapes, gamma, mass = modes(entry["parameters"])
    return {"frequencies_rad_s": w.tolist(), "periods_s": [2 * math.pi / x for x in w],
            "participation": gamma.tolist(), "effective_mass_kg": mass.tolist(),
            "shapes": shapes.tolist()}


def _modal(summary):
    parts = ["<h2>Modes (eq. 22.12)</h2>"]
    for cname, c in summary["cases"].items():
        m = modal_of(c)
        # (a sliding bearing that never slipped held its base: fixed-base modes, 2 of them)
        fixed = bool(c["parameters"]["fixed_base"]) or len(m["frequencies_rad_s"]) == 2
        dofs = ["equipment", "structure"] + ([] if fixed else ["base"])
        total = sum(m["effective_mass_kg"])
        rows = []
        for i, w in enumerate(m["frequencies_rad_s"]):
            shape = ", ".join(f"{x:.3f}" for x in m["shapes"][i])
            rows.append((i + 1, number(w), number(w / (2 * math.pi)), number(m["periods_s"][i]),
                         f"({shape})", _sci(number(m["participation"][i], 4)),
                         _sci(number(m["effective_mass_kg"][i])),
                         f"{m['effective_mass_kg'][i] / total:.2%}" if total else "—"))
        parts.append(f"<h3>{_e(cname)}: {'fixed base' if fixed else 'base-isolated'}, "
                     f"{len(rows)} modes</h3>")
        parts.append(_table(["mode", "ω [rad/s]", "f [Hz]", "T [s]",
                             f"shape ({', '.join(dofs)})", "participation Γ",
                             "effective mass [kg]", "of the total"], rows,
                            numeric={0, 1, 2, 3, 5, 6, 7}))
        parts.append(f'<p class="note">The effective masses sum to {_sci(number(total))} kg, '
                     "the moving masses (" + " + ".join(dofs) + ").</p>")
        bearing = m.get("bearing") or {}
        if bearing.get("law", "linear") != "linear":  # which k_b a nonlinear law's modes use
            parts.append(f'<p class="note">The {_e(bearing["law"])} bearing is nonlinear; '
                         f'these modes use {_e(bearing["basis"])}'
                         + (f': k_b = {_sci(number(bearing["stiffness_N_m"]))} N/m'
                            if bearing.get("stiffness_N_m") else "") + ".</p>")
    return parts


def _peaks(summary, units):
    cases = list(summary["cases"])
    reduction = summary.get("reduction") or {}
    ref = reduction.get("reference")
    ratio_cases = [c for c in cases if c != ref and c in reduction]
    header = ["output"] + [f"{c}: peak |·|" for c in cases] + \
        [f"{c} / {ref}" for c in ratio_cases]
    rows = []
    for o in summary["outputs"]:
        row = [label(o, summary["units"][o], units)]
        for c in cases:
            pk = summary["cases"][c]["peaks"].get(o)
            row.append(Raw(f"{_q(units, pk['peak'], pk['unit'])} at {pk['time_s']:.2f} s"
                           if pk and pk["peak"] else "—"))
        for c in ratio_cases:
            r = reduction[c].get(o)
            row.append("—" if r is None or not math.isfinite(r) else f"{r:.3f}")
        rows.append(row)
    note = (f"Reduction ratio: the case's peak over the peak of <b>{_e(ref)}</b> (below 1: "
            "isolation reduces it). — : the case does not have the quantity (a fixed base has "
            "no base-mat motion or bearing force)." if ref else
            "— : the case does not have the quantity.")
    return ["<h2>Peaks</h2>",
            _table(header, rows, numeric=set(range(1, len(header)))),
            f'<p class="note">{note}</p>']


def _engineering(summary, units):
    cases = summary["cases"]
    if not any("extremes" in c or "engineering" in c for c in cases.values()):
        return []
    parts = ["<h2>Engineering quantities</h2>",
             '<p class="note">Signed extremes with their times. Storey drift is x<sub>s</sub> − '
             "x<sub>b</sub>, equipment deformation x<sub>e</sub> − x<sub>s</sub> (the mounting's "
             "stretch); V/W is the base shear over the weight above the base mat, the bearing "
             "force over the weight it carries.</p>"]
    reduction = summary.get("reduction") or {}
    ref = reduction.get("reference")
    ratios = {"base_shear_coefficient": "Base shear coefficient V/W",
              "bearing_force_over_weight": "Bearing force / weight"}
    for cname, c in cases.items():
        ratio = reduction.get(cname) if cname != ref else None
        rows = []
        # the outputs' extremes, then the engineering quantities (drift, deformation, V/W,
        # F_b/W: whatever the summary has), skipping what the case does not have
        quantities = list(c.get("extremes", {}).items()) + \
            [(k, x) for k, x in c.get("engineering", {}).items()
             if k not in c.get("extremes", {})]
        for key, x in quantities:
            if not isinstance(x, dict) or not (x.get("max") or x.get("min")):
                continue  # a fixed base has no base-mat motion or bearing force
            if key in ratios or "." not in key:  # a ratio of forces: no unit
                text = f"{ratios.get(key, key.replace('_', ' '))} [1]"
                hi, lo = number(x["max"]), number(x["min"])
            else:
                text = label(key, x["unit"], units)
                hi, lo = _q(units, x["max"], x["unit"]), _q(units, x["min"], x["unit"])
            if key in c.get("engineering", {}) and x.get("description"):
                text += f": {x['description'].split(': ', 1)[-1]}"  # what over what
            row = [text, Raw(f"{hi} at {x['max_time_s']:.2f} s"),
                   Raw(f"{lo} at {x['min_time_s']:.2f} s")]
            if ratio is not None:
                r = ratio.get(key)
                row.append("—" if r is None or not math.isfinite(r) else f"{r:.3f}")
            rows.append(row)
        if rows:
            header = ["quantity", "maximum", "minimum"] + \
                ([f"peak / {ref}'s"] if ratio is not None else [])
            parts += [f"<h3>{_e(cname)}</h3>",
                      _table(header, rows, numeric=set(range(1, len(header))))]
    return parts


def _equivalent_linear(summary, units):
    """Every nonlinear case's equivalent linear bearing (summary.json ``equivalent_linear``):
    the design beta_eff (the law's loop at D, eq. 17.8-2) as the headline, the record's
    peak-cycle ratio beside it under its own name."""
    rows = []
    for cname, c in summary["cases"].items():
        eq = c.get("equivalent_linear")
        if not eq or "effective_stiffness_N_m" not in eq:
            continue
        d = (abs(eq["max_displacement_m"]) + abs(eq["min_displacement_m"])) / 2
        rows.append([cname, eq["law"], _q(units, d, "m"),
                     Raw(f"{_q(units, eq['force_at_max_N'], 'N')} / "
                         f"{_q(units, eq['force_at_min_N'], 'N')}"),
                     _sci(f"{eq['effective_stiffness_N_m']:.4g}"),
                     f"{eq['effective_period_s']:.3g}", f"{eq['effective_damping']:.3f}",
                     f"{eq['peak_cycle_damping']:.3f}"])
    if not rows:
        return []
    header = ["case", "law", "D = (|D+| + |D−|)/2", "F+ / F− at D+ / D−", "k_eff [N/m]",
              "T_eff [s]", "β_eff (design, at D)", "record's peak cycle"]
    return ["<h2>Equivalent linear bearing (ASCE 7-16 ch. 17)</h2>",
            _table(header, rows, numeric=set(range(2, len(header)))),
            '<p class="note">k<sub>eff</sub> = (|F+| + |F−|)/(|D+| + |D−|) (eq. 17.8-1), '
            "F± the bearing's force without c<sub>b</sub>v<sub>b</sub> as it arrives at D±; "
            "T<sub>eff</sub> = 2π√(W/(g k<sub>eff</sub>)), superstructure rigid. "
            "β<sub>eff</sub> is the design value: eq. 17.8-2 for the law's own loop at D (4Q<sub>d</sub>(D − "
            "D<sub>y</sub>) over 2π k<sub>eff</sub> D², Bouc–Wen its steady cycle), viscous "
            "c<sub>b</sub> not included. The last column is not a code value: the energy of "
            "the record's one cycle through the peak over (π/2) k<sub>eff</sub> (|D+| + "
            "|D−|)² of the whole record (eqs. 17.8-1/2 are prototype-test formulas at one "
            "amplitude; a record has no one cycle).</p>"]


def _spectra(summary, folder, units):
    spec = summary.get("spectra")
    if not spec:
        return []
    parts = ["<h2>Floor response spectra</h2>",
             f'<p class="note">Damping {", ".join(f"{d:.0%}" for d in spec["damping"])}, '
             f"broadening ±{spec.get('broadening', 0.15):.0%}. Method: "
             f"{_e(spec.get('method', ''))}.</p>"]
    rows = []
    for cname, c in summary["cases"].items():
        dem = c.get("spectral_demand")
        if not dem:
            continue
        for i, d in enumerate(spec["damping"]):
            rows.append((cname, dem.get("level", "structure"), number(dem["period_s"]),
                         f"{d:.0%}", _q(units, dem["psa_at_period_m_s2"][i], "m/s2")
                         if "psa_at_period_m_s2" in dem else "—",
                         _q(units, dem["psa_m_s2"][i], "m/s2")))
    if rows:
        parts.append(_table(["case", "floor", "T_e [s]", "damping", "PSa at T_e",
                             "broadened demand"], rows, numeric={2, 3, 4, 5}))
    periods = []
    for cname, c in summary["cases"].items():
        periods.append((cname, fundamental_period(c)))
    parts.append('<p class="note">Fundamental periods: ' + _e("; ".join(
        f"{c} {number(t, 4)} s" for c, t in periods)) + ".</p>")
    parts.append(_figure(folder, "floor_spectra", "Pseudo-spectral acceleration of the "
                         "structure (the floor carrying the equipment) per case over the "
                         "ground's; the equipment, isolated and fixed-base periods marked, the "
                         "broadened demand at the equipment period shaded."))
    return parts


def _time_histories(summary, folder):
    parts = ["<h2>Time histories</h2>",
             _figure(folder, "equipment_vs_structure", "Equipment and structure absolute "
                     "accelerations of each case (cf. Fig. 22.13): the equipment dashed over "
                     "the structure.")]
    for o in summary["outputs"]:
        parts.append(_figure(folder, output.file_name(o), f"{name(o)}: one panel per case, "
                             "same axes (cf. Figs. 22.11-22.12); the peak circled."))
    return parts


def _frequency_response(summary, folder):
    rows = [(c, o, f"{err:.3e}") for c, entry in summary["cases"].items()
            for o, err in entry.get("transmissibility_max_error", {}).items()]
    parts = ["<h2>Steady-state transmissibility</h2>",
             _table(["case", "output", "max |FMU / damped FRF − 1|"], rows, numeric={2})]
    for o in summary["outputs"]:
        parts.append(_figure(folder, output.file_name(o), f"{name(o)}: FMU steady state over "
                             "the damped FRF and the undamped closed form (eq. 22.20)."))
    return parts


def _expectations(summary):
    rows = []
    for e in summary.get("expectations", []):
        mark = Raw('<span class="ok">ok</span>' if e["passed"] else
                   '<span class="fail">FAIL</span>')
        value = "none" if e["value"] is None else number(e["value"])
        lo = "" if e["min"] is None else f"{e['min']:g}"  # as the scenario gives them
        hi = "" if e["max"] is None else f"{e['max']:g}"
        rows.append((mark, e["case"], f"{e['stat']} of {e['output']}", value,
                     f"{lo} .. {hi}", e.get("why", "")))
    if not rows:
        return []
    failed = sum(not e["passed"] for e in summary["expectations"])
    return [f"<h2>Expectations ({len(rows) - failed} of {len(rows)} met)</h2>",
            _table(["", "case", "statistic", "value (SI)", "bounds (SI)", "why"], rows,
                   numeric={3, 4})]


# ----------------------------------------------------------------------------------------------
# The design study (issue 22): one section per step
# ----------------------------------------------------------------------------------------------

_ROLE_WORDS = {"nominal": "nominal", "lower bound": "lower bound (lambda_min)",
               "upper bound": "upper bound (lambda_max)"}
_OUTPUT_WORDS = {"base.displacement": ("peak base displacement", "m", 1.0),
                 "bearing.force": ("peak bearing force", "kN", 1e3),
                 "structure.base_shear": ("peak superstructure base shear", "kN", 1e3),
                 "structure.acceleration": ("peak superstructure acceleration", "g", _G),
                 "equipment.acceleration": ("peak equipment acceleration", "g", _G),
                 "floor.spectral_demand": ("floor PSa at the equipment period", "g", _G)}


def _n(value, digits=4):
    return _sci(number(value, digits)) if value is not None else Raw("—")


def _mark(passed):
    if passed is None:
        return ""
    return Raw('<span class="ok">met</span>' if passed else '<span class="fail">NOT MET</span>')


def _design(summary, folder):
    d = summary["design"]
    checks = d["checks"]
    met = sum(c["passed"] is True for c in checks)
    failed = [c for c in checks if c["passed"] is False]
    limits = [c for c in checks if c.get("governs")]
    intro = [f"<p>This page follows an isolated building's design through the code, one step a "
             f"section: the target spectrum (1), the bounding cases of the bearings (2), the "
             f"ELF displacement D<sub>M</sub> of each case (3), the suite scaled to the target "
             f"(4), the response histories of every record on every case (5), the response "
             f"beside D<sub>M</sub> and V<sub>b</sub> (6), the moat clearance (7) and the "
             f"sensitive equipment (8); the criteria with their clauses close it (9). "
             f"{summary['runs']} runs ({len(summary['records'])} records x "
             f"{len(summary['cases'])} cases) on {_e(summary['executor'])}.</p>",
             _verdict(met, failed, limits),
             f'<p class="note">{_e(d["single_component"])}</p>']
    parts = ["<h2>The study</h2>"] + intro
    parts += _design_spectrum(d, folder)
    parts += _design_bounding(summary, d)
    parts += _design_elf(d, folder)
    parts += _design_scaling(summary, d, folder)
    parts += _design_response(summary, d, folder)
    parts += _design_closed_forms(d, folder)
    parts += _design_clearance(d)
    parts += _design_equipment(d, folder)
    parts += _design_checks(checks)
    parts.append(f'<p class="note">Files of this run: {_e(", ".join(summary.get("files", [])))}'
                 ". The CSV files and summary.json are SI (accelerations in m/s², forces in "
                 "N); this page shows accelerations in g and forces in kN.</p>")
    return parts


def _verdict(met, failed, limits):
    text = f"<p><b>{met} of {met + len(failed)} criteria met</b>"
    if failed:
        text += ": not met: " + _e("; ".join(f"{c['criterion']} ({c['case'] or 'suite'})"
                                            for c in failed))
    governing = [c for c in limits if c["governs"].startswith("the lower")]
    if governing:
        text += ". Lower limits that govern: " + _e("; ".join(
            f"{c['case']}: {c['criterion'].split(': ')[-1]}, {c['governs']}"
            for c in governing))
    return text + ".</p>"


def _design_spectrum(d, folder):
    sp = d["settings"]["spectrum"]
    rows = [(k.replace("_g", " [g]").replace("_s", " [s]"), _n(v) if isinstance(v, float)
             else str(v)) for k, v in sp.items() if k not in ("level", "clause", "code")]
    rows += [("level", sp["level"]), ("clause", sp["clause"])]
    return ["<h2>1. The target spectrum</h2>",
            f"<p>{_e(d['settings']['code'])}: the 5 % damped spectrum the suite is scaled to "
            "and the code's closed forms use.</p>", _kv(rows),
            _figure(folder, "design_spectra", "The target (black), the scaled records (grey), "
                    "their mean (blue) and the required ratio x target over the scaling range "
                    "(shaded); below, the mean's excess over it in the range (step 4).")]


def _design_bounding(summary, d):
    bounding = d["settings"]["bounding"]
    parts = ["<h2>2. The bounding cases (property modification factors)</h2>"]
    if bounding:
        parts.append("<p>Each nominal bearing's properties times lambda<sub>min</sub> (lower "
                     "bound) and lambda<sub>max</sub> (upper bound), ASCE 7-16 §17.2.8.4: the "
                     "lower bound is expected to give the largest displacement, the upper "
                     "bound the largest forces and floor accelerations (step 5 checks it). A "
                     "hardening law keeps its yield displacement; a pendulum's k<sub>d</sub> = "
                     "W/R divides its radius; a slider's Q<sub>d</sub> = mu W scales mu.</p>")
        parts.append(_table(["property", "lambda_min", "lambda_max"],
                            [(k.replace("_", " "), _n(v[0]), _n(v[1]))
                             for k, v in bounding.items()], numeric={1, 2}))
    else:
        parts.append("<p>No [design] bounding: the nominal cases only.</p>")
    rows = []
    for name, c in d["cases"].items():
        pr = c["properties"]
        rows.append((name, _ROLE_WORDS[c["role"]], c["law"], _n(pr["Q_d_N"] / 1e3),
                     _n(pr["Q_d_N"] / pr["W_N"]), _n(pr["k_d_N_m"] / 1e3),
                     _n(1e3 * pr["D_y_m"]), ", ".join(f"{k} = {number(v)}" for k, v in
                                                     c["bearing"].items())))
    parts.append(_table(["case", "role", "law", "Q_d [kN]", "Q_d / W", "k_d [kN/m]",
                         "D_y [mm]", "the law's parameters"], rows, numeric={3, 4, 5, 6}))
    return parts


def _design_elf(d, folder):
    rows = []
    for name, c in d["cases"].items():
        e = c["elf"]
        rows.append((name, _n(e["T_M_s"]), f"{100 * e['beta_M']:.2f} %",
                     _n(e["damping_coefficient"]), _n(e["D_M_m"]), _n(e["k_M_N_m"] / 1e3),
                     _n(e["V_b_N"] / 1e3), _n(e["V_b_over_W"]), str(e["iterations"])))
    code = d["settings"]["code"]
    formula = ("D<sub>M</sub> = g S<sub>M1</sub> T<sub>M</sub> / (4&pi;<sup>2</sup> "
               "B<sub>M</sub>) (ASCE 7-16 eq. 17.5-1), B<sub>M</sub> from Table 17.5-1 at "
               "beta<sub>M</sub> (linear in between)" if code == "asce7-16" else
               "d<sub>dc</sub> = S<sub>e</sub>(T<sub>eff</sub>, xi<sub>eff</sub>) "
               "(T<sub>eff</sub>/2&pi;)<sup>2</sup> g, eta(xi) of EN 1998-1 eq. 3.6 "
               "(§10.9's simplified analysis)")
    return ["<h2>3. The ELF displacement D<sub>M</sub> by iteration</h2>",
            f"<p>{formula}, with T<sub>M</sub> = 2&pi; sqrt(W / (g k<sub>M</sub>)) (eq. "
            "17.5-2) and beta<sub>M</sub> = E<sub>loop</sub> / (2&pi; k<sub>M</sub> "
            "D<sub>M</sub><sup>2</sup>) (eq. 17.8-2) of the bearing's equivalent linear "
            "properties at D<sub>M</sub>: a fixed point, found by iterating from the 1 m "
            "secant. The superstructure is taken rigid on the bearings (W = (m<sub>e</sub> + "
            "m<sub>s</sub> + m<sub>b</sub>) g). V<sub>b</sub> = k<sub>M</sub> D<sub>M</sub>."
            "</p>",
            _table(["case", "T_M [s]", "beta_M", "B_M" if code == "asce7-16" else "eta",
                    "D_M [m]", "k_M [kN/m]", "V_b [kN]", "V_b / W", "iterations"], rows,
                   numeric=set(range(1, 9))),
            _figure(folder, "design_elf", "Each case's map D -> the code's displacement at "
                    "T_eff(D), beta_eff(D); D_M is where it crosses f(D) = D.")]


def _design_scaling(summary, d, folder):
    sc, r = d["scaling"], d["range"]
    records = summary["records"]
    rows = []
    for name, f in sc["factors"].items():
        info = records[name].get("record") or {}
        what = ", ".join(str(info[k]) for k in ("event", "station", "component") if k in info)
        rows.append((name, what or records[name].get("source", ""), _n(f),
                     _n(sc["pga_g"][name])))
    method = {"uniform": "one factor for the whole suite, the smallest that meets the "
                         "criterion (the records keep their relative amplitudes)",
              "shape": "each record fitted to the target's shape in ln PSa over the range, "
                       "then the smallest common uplift that meets the criterion",
              "each": "each record on its own meets the criterion, with its smallest factor"}
    pairs = [("range", Raw(f"{_n(r['low_s'])} to {_n(r['high_s'])} s: {_e(r['how'])}")),
             ("criterion", f"{'every record' if sc['method'] == 'each' else 'the mean'} of the "
                           f"5 % spectra not below {sc['ratio']:g} x the target at any of "
                           f"{len(sc['periods_s'])} log-spaced periods of the range"),
             ("factors", f"{sc['method']}: {method[sc['method']]}"),
             ("least excess", Raw(f"{100 * sc['least_margin']:.3g} % at "
                                  f"{_n(sc['governing_period_s'])} s (the governing period)")),
             ("largest excess", f"{100 * sc['largest_margin']:.3g} %"),
             ("clause", sc["clause"])]
    if sc.get("pga_margin") is not None:
        pairs.append(("mean PGA over a_g S", f"{100 * sc['pga_margin']:+.3g} %"))
    return ["<h2>4. The suite scaled to the target</h2>", _kv(pairs),
            _table(["record", "what it is", "scale factor", "PGA as scaled [g]"], rows,
                   numeric={2, 3}),
            f'<p class="note">{_e(d["single_component"])}</p>']


def _design_response(summary, d, folder):
    parts = ["<h2>5. The response histories</h2>",
             "<p>Every record on every case (the C engine where it can run them). The design "
             "value is the suite's mean (7 or more records; else the largest), EN 1998-1 "
             "4.3.3.4.3(3) and ASCE 7-16 §17.6.3.4.</p>"]
    outputs = [o for o in _OUTPUT_WORDS if o in summary["outputs"]]
    header = ["case"] + [f"{_OUTPUT_WORDS[o][0]} [{_OUTPUT_WORDS[o][1]}]" for o in outputs]
    rows = []
    for name, c in summary["cases"].items():
        st = c["statistics"]
        rows.append([name] + [Raw(f"{_n(st[o]['design'] / _OUTPUT_WORDS[o][2])} "
                                  f"(max {_n(st[o]['max'] / _OUTPUT_WORDS[o][2])})")
                              for o in outputs])
    parts.append(_table(header, rows, numeric=set(range(1, len(header)))))
    if d["governing"]:
        rows = [(g["nominal"], _OUTPUT_WORDS.get(g["output"], (g["output"],))[0],
                 g["governing"], g["expected"], _mark(g["as_expected"]))
                for g in d["governing"]]
        parts += ["<h3>Which bound governs</h3>",
                  _table(["nominal case", "output", "largest design value", "expected",
                          ""], rows)]
    parts.append('<p class="note">Every record\'s peaks: suite.csv; the statistics: '
                 "suite_statistics.csv; per case, the figures of steps 6 and 8.</p>")
    return parts


def _design_closed_forms(d, folder):
    rows = []
    limits = {(c["case"], c["quantity"]): c for c in d["checks"] if c.get("governs")}
    for name, c in d["cases"].items():
        e, resp = c["elf"], c["response"]
        disp = limits.get((name, "base.displacement"), {})
        shear = limits.get((name, "bearing.force"), {})
        rows.append((name, _n(e["D_M_m"]), _n(resp["base.displacement"]),
                     _n(c["ratios"]["displacement_over_D_M"], 3), _n(disp.get("min")),
                     disp.get("governs", "—"), _n(e["V_b_N"] / 1e3),
                     _n(resp["bearing.force"] / 1e3),
                     _n(c["ratios"]["bearing_force_over_V_b"], 3),
                     _n(None if not shear else shear["min"] / 1e3),
                     shear.get("governs", "—")))
    return ["<h2>6. The response beside the code's closed forms</h2>",
            "<p>The suite's design values over the ELF's D<sub>M</sub> and V<sub>b</sub> of the "
            "same case, and ASCE 7-16 §17.6.4's lower limits (recalled from the standard: 80 % "
            "of D'<sub>M</sub> = D<sub>M</sub> / sqrt(1 + (T/T<sub>M</sub>)<sup>2</sup>), T the "
            "fixed-base period, eq. 17.6-1; 90 % of V<sub>b</sub>). Where a response is below "
            "its limit, the limit governs and the response quantities are scaled up by the "
            "factor shown (§17.6.4.3).</p>",
            _table(["case", "D_M [m]", "RHA [m]", "RHA / D_M", "0.8 D'_M [m]", "governs",
                    "V_b [kN]", "RHA [kN]", "RHA / V_b", "0.9 V_b [kN]", "governs"], rows,
                   numeric={1, 2, 3, 4, 6, 7, 8, 9}),
            _figure(folder, "design_response", "Per case, every record's peak (dots) and the "
                    "design value (bar) beside D_M, 0.8 D'_M, the clearance, V_b and 0.9 V_b.")]


def _design_clearance(d):
    cl = d.get("clearance")
    if not cl:
        return ["<h2>7. The moat clearance</h2>", "<p>No [design] clearance given.</p>"]
    rows = [(name, _n(c["largest_m"]), f"{len(c['exceeded_by'])} of {c['records']}",
             ", ".join(c["exceeded_by"]) or "none", _n(c["D_M_m"]),
             _mark(not c["exceeded_by"] and cl["gap_m"] >= c["D_M_m"]))
            for name, c in cl["cases"].items()]
    return ["<h2>7. The moat clearance</h2>",
            f"<p>The gap {_n(cl['gap_m'])} m against every record's peak base displacement "
            "(an exceedance: the base would strike the moat wall) and against the ELF "
            "D<sub>M</sub>.</p>",
            _table(["case", "largest peak [m]", "records exceeding", "which", "D_M [m]", ""],
                   rows, numeric={1, 4})]


def _design_equipment(d, folder):
    parts = ["<h2>8. The sensitive equipment</h2>"]
    eq = d["settings"].get("equipment")
    rows = []
    fp = None
    for name, e in d["equipment"].items():
        fp = e.get("F_p") or fp
        rows.append((name, _n(e["period_s"]), _n(e["acceleration_g"]),
                     _n(e["acceleration_max_g"]), _n(e["demand_g"]), _n(e["demand_max_g"]),
                     _n(e["force_N"] / 1e3), _n(e.get("F_p_over_W_p")),
                     _n(e.get("force_over_F_p"), 3)))
    if eq and fp:
        parts.append(f"<p>ASCE 7-16 eq. 13.3-1: F<sub>p</sub> = 0.4 a<sub>p</sub> "
                     f"S<sub>DS</sub> W<sub>p</sub> (1 + 2 z/h) / (R<sub>p</sub>/I<sub>p</sub>) "
                     f"with a<sub>p</sub> = {eq['a_p']:g}, R<sub>p</sub> = {eq['R_p']:g}, "
                     f"I<sub>p</sub> = {eq['I_p']:g}, z/h = {eq['z_over_h']:g}, "
                     f"S<sub>DS</sub> = {_n(eq['S_DS'])}: {_n(fp['eq_13_3_1'] / 1e3)} kN, "
                     f"within {_n(fp['minimum'] / 1e3)} (eq. 13.3-3) to "
                     f"{_n(fp['maximum'] / 1e3)} kN (eq. 13.3-2): F<sub>p</sub> = "
                     f"{_n(fp['F_p'] / 1e3)} kN ({_e(fp['governs'])}). The response history's "
                     "force is the equipment's mass times its design peak absolute "
                     "acceleration: elastic, where F<sub>p</sub> is reduced by R<sub>p</sub>."
                     "</p>")
    elif eq:
        parts.append("<p>No S<sub>DS</sub> for ASCE 7-16's F<sub>p</sub> (an EN 1998-1 or a "
                     "user's spectrum; give [design.equipment] S_DS): the limits only.</p>")
    parts.append(_table(["case", "T_e [s]", "peak acc. [g]", "max [g]", "floor PSa at T_e "
                         "[g]", "max [g]", "force [kN]", "F_p / W_p", "force / F_p"], rows,
                        numeric=set(range(1, 9))))
    parts.append(_figure(folder, "design_equipment", "The equipment's peak absolute "
                         "acceleration and the floor's PSa at its period (broadened) per case, "
                         "beside F_p / W_p and its limits."))
    return parts


def _design_checks(checks):
    rows = []
    for c in checks:
        if c.get("governs"):
            continue
        bound = ("≥ " + number(c["min"]) if c["min"] is not None else "") + \
            (" ≤ " + number(c["max"]) if c["max"] is not None else "")
        rows.append((_mark(c["passed"]), c["criterion"], c["case"] or "suite",
                     _n(c["value"]), bound.strip(), c["clause"]))
    return ["<h2>9. The criteria</h2>",
            _table(["", "criterion", "case", "value (SI)", "required", "clause"], rows,
                   numeric={3}),
            '<p class="note">Clauses marked "recalled" are quoted from the standard as '
            "remembered, not read in it; README \"Design study\" lists what was checked "
            "against printed sources.</p>"]


# ----------------------------------------------------------------------------------------------
# Incremental dynamic analysis and fragility (issue 23)
# ----------------------------------------------------------------------------------------------

def _ida(summary, folder):
    ida = summary["ida"]
    levels = ida["levels_g"]
    if ida.get("scheme") == "hunt":
        h = ida["hunt"]
        scaled = (f"scaled by hunt-and-fill in {_e(ida['measure'])} (from "
                  f"{h['start_m_s2'] / _G:.4g} g, first step {h['step_m_s2'] / _G:.4g} g "
                  f"growing {h['growth']:.4g}x, tolerance {h['tolerance_m_s2'] / _G:.4g} g, "
                  f"at most {h['max_runs']} runs a record and case)")
    else:
        scaled = (f"scaled to {len(levels)} stripes of {_e(ida['measure'])} from "
                  f"{levels[0]:.4g} g to {levels[-1]:.4g} g")
    parts = [f"<p>{len(summary['records'])} records {scaled} through "
             f"{len(summary['cases'])} cases: {summary['runs']} runs on "
             f"{_e(summary['executor'])} in {summary['wall_time_s']:.2f} s. "
             f"{_e(ida['method'])}; the band: a bootstrap over the records "
             f"({ida['bootstrap']['samples']} draws, {ida['bootstrap']['confidence']:.0%}).</p>"]
    parts += ["<h2>Fragility</h2>"]
    rows = []
    methods = ("ida",) if ida.get("scheme") == "hunt" else ("ida", "msa")  # no stripes
    for f in summary["fragility"]:
        for method in methods:
            e = f[method]
            if "none" in e:
                rows.append((f["case"], f["limit_state"], method, "—", "—", "—", e["none"]))
                continue
            band = e.get("band")
            rows.append((f["case"], f["limit_state"], method, _n(e["median_g"]),
                         _n(e["dispersion"], 3),
                         f"{band['median_m_s2'][0] / _G:.4g} – {band['median_m_s2'][1] / _G:.4g}"
                         if band else "—", ""))
    parts.append(_table(["case", "limit state", "fit", "median θ [g]", "dispersion β",
                         "θ band [g]", "note"], rows, numeric={3, 4, 5}))
    parts.append(_figure(folder, "fragility", "Per limit state and case: the IDA closed form "
                         "(dashed) on the first exceedances found by hunt-and-fill, with its "
                         "bootstrap band (dots: the fraction of records exceeded by then)." if methods == ("ida",) else
                         "Per limit state and case: the stripes' "
                         "maximum-likelihood lognormal (solid) with its bootstrap band, the IDA "
                         "closed form (dashed), the fraction of records exceeding (dots)."))
    parts += ["<h2>IDA curves</h2>",
              _figure(folder, "ida", "Each record's peak against the intensity of its stripe, "
                      "per output and case; dashed: the capacities.")]
    parts += _expectations(summary)
    parts.append(f'<p class="note">Files of this run: {_e(", ".join(summary.get("files", [])))}; '
                 "the CSV files and summary.json are SI.</p>")
    return parts

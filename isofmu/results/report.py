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

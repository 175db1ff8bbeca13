"""Report-quality figures of every study, each written as SVG and PNG (``DPI``).

The studies compute; this module draws. Time histories follow the Handbook's Figs. 22.10-22.13:
one figure per output with one panel per case stacked on a shared time axis and the same
y-limits (the fixed-base trace never hides the isolated one), the equipment against the
structure of each case as in Fig. 22.13, human labels saying absolute or relative, display
units from ``[report] units`` (``isofmu.results.units``). A case that does not have a quantity (a
fixed
base has no base-mat motion and no bearing force: eq. 22.14) gets no panel and no legend entry.
Legends and annotations sit outside the data (panel titles, or a legend beside the axes).

Matplotlib is imported on first use (headless, Agg) so importing a study stays cheap, and a
command that draws nothing (``[report] figures = "none"``, ``--no-figures``) never imports it.
What is drawn is ``MODES``' choice, set by the driver around a study's drawing (``writing``).
"""

import contextlib
import itertools
import math

import numpy as np

from . import output
from ..fmu.constants import GRAVITY as G
from .units import SI, label, name, number, quantity

#: PNG resolution (the SVG is the vector original)
DPI = 160
WIDTH = 7.5  # inches: a report page's text width
#: line styles for curves that may coincide (cases, equipment vs structure): each visible
#: under the other
STYLES = ({"ls": "-", "lw": 1.1}, {"ls": (0, (5, 2)), "lw": 1.3}, {"ls": "-.", "lw": 1.2},
          {"ls": (0, (1, 1.5)), "lw": 1.6})
COLORS = ("#1f5fa8", "#c8501e", "#2a8c3c", "#7a3e9d", "#8c6d1f", "#333333")
TIME_LABEL = "Time [s]"


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    plt.rcParams.update({"font.size": 9, "axes.titlesize": 9, "axes.labelsize": 9,
                         "legend.fontsize": 8, "svg.hashsalt": "isofmu",
                         "axes.grid": True, "grid.alpha": 0.3, "grid.linewidth": 0.5})
    return plt


#: [report] figures / --figures: the formats every figure is written in. "lean" (the default):
#: the SVG, the vector original that report.html embeds (one rendering a figure); "all": the
#: SVG and a PNG at DPI for documents; "none": no figure, matplotlib not even imported
MODES = {"lean": ("svg",), "all": ("svg", "png"), "none": ()}
DEFAULT_MODE = "lean"
FORMATS = ("svg", "png")
_formats = [MODES["all"]]  # what ``save`` writes: ``writing`` sets it for a study's drawing


@contextlib.contextmanager
def writing(formats):
    """``save`` writes ``formats`` (a tuple of FORMATS) inside the block."""
    _formats.append(tuple(formats))
    try:
        yield
    finally:
        _formats.pop()


def published(files, formats):
    """Of a study's files, those it publishes when its figures are written in ``formats``."""
    return [f for f in files if f.rsplit(".", 1)[-1] not in FORMATS or
            f.rsplit(".", 1)[-1] in formats]


def save(fig, out_dir, stem):
    """Write ``stem``.svg and/or ``stem``.png (atomically, as ``writing`` says) and close the
    figure; returns the paths. The SVG carries no date, so a figure of the same data is the
    same file. With both formats the layout is computed once: the PNG reuses the SVG's."""
    plt = _plt()
    files = []
    try:
        for fmt in _formats[-1]:
            if fmt == "svg":
                files.append(output.atomic(out_dir / f"{stem}.svg", lambda tmp: fig.savefig(
                    tmp, format="svg", metadata={"Date": None})))
            else:  # zlib level 1: a quarter of the PNG's time for a sixth more bytes
                files.append(output.atomic(out_dir / f"{stem}.png", lambda tmp: fig.savefig(
                    tmp, format="png", dpi=DPI, pil_kwargs={"compress_level": 1})))
            fig.set_layout_engine("none")  # laid out once: the next format keeps it
        return files
    finally:
        plt.close(fig)


#: the drawing a ``drawn`` call hands to its forked workers (inherited, never pickled), and how
#: many it forks at most (1: drawn in turn in this process)
_jobs = []
WORKERS = 2


def _draw_job(i):
    fn, args = _jobs[i]
    return fn(*args)


def drawn(jobs, first=()):
    """The files of ``jobs`` [(figure function, args)] in their order (the jobs at the indices
    ``first`` started first: the slowest), drawn on up to two forked workers where
    the platform forks and has the cores: a figure costs 0.2-1 s of matplotlib (constrained
    layout, SVG), most of a plain ``isofmu run``'s time, and the figures are independent. The
    workers inherit matplotlib (imported once, here), the arguments and ``writing``'s formats;
    the files are the same bytes as drawn in turn (the SVG's hash salt is fixed)."""
    import multiprocessing
    import os
    jobs = list(jobs)
    cores = (len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else
             os.cpu_count() or 1)
    workers = min(WORKERS, len(jobs), cores)
    if workers < 2 or "fork" not in multiprocessing.get_all_start_methods():
        return [f for fn, args in jobs for f in fn(*args)]
    _plt()  # imported before the fork: each worker starts with it
    _jobs[:] = jobs
    try:
        order = list(first) + [i for i in range(len(jobs)) if i not in first]
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            done = dict(zip(order, pool.map(_draw_job, order, chunksize=1)))
        return [f for i in range(len(jobs)) for f in done[i]]
    finally:
        _jobs.clear()


def _figure(rows, height=1.75, extra=1.1, sharey=True, width=WIDTH):
    """A figure of ``rows`` stacked panels sharing the x axis; ``width`` beyond WIDTH leaves
    room for a legend beside the axes."""
    plt = _plt()
    fig, axes = plt.subplots(rows, 1, sharex=True, sharey=sharey, squeeze=False,
                             figsize=(width, extra + height * rows), layout="constrained")
    return fig, list(axes[:, 0])


def plain(text):
    """User text (case names, descriptions, record lines) shown as written: a '$' would start
    matplotlib's mathtext."""
    return str(text).replace("$", r"\$")


def wrapped(fig, text):
    """text's lines wrapped to the figure's width (about 14 characters per inch at the title
    size) rather than cut at its edges."""
    import textwrap
    width = max(40, int(fig.get_figwidth() * 14))
    return "\n".join(textwrap.fill(line, width) for line in text.split("\n"))


def _suptitle(fig, title, description):
    fig.suptitle(wrapped(fig, f"{title}\n{plain(description)}" if description else title),
                 fontsize=10)


def _symmetric(axes, values):
    """The same symmetric y-limits on every panel (Figs. 22.11-22.13 use ± axes)."""
    top = max((float(np.max(np.abs(v))) for v in values if len(v)), default=0.0)
    top = top * 1.08 if top > 0 else 1.0
    for ax in axes:
        ax.set_ylim(-top, top)


def _wrapped(text, width):
    """A y-label broken into lines of at most ``width`` characters (the height of the panels
    it spans), so it never runs off the figure."""
    import textwrap
    return "\n".join(textwrap.wrap(text, max(width, 16)))


def _letter(i):
    return f"({chr(ord('a') + i)})" if i < 26 else f"({i + 1})"


def present(series, fixed, output_name):
    """Whether a case has the output: a fixed base's base-mat motion and bearing force are
    identically zero (eq. 22.14), not a response worth a panel."""
    return not (fixed and not np.any(np.asarray(series[output_name])))


# ----------------------------------------------------------------------------------------------
# Time histories (Figs. 22.10-22.13)
# ----------------------------------------------------------------------------------------------

def record_title(info):
    """What shook, for the ground-motion figure and the report: the record's event, station
    and component line (or its file name, or the synthetic motion's description)."""
    rec = info.get("record")
    if rec:
        parts = [str(rec[k]) for k in ("event", "date", "station", "component") if rec.get(k)]
        # a PEER line often writes the date into the event ('NORTHRIDGE EQ 01/17/94 1231')
        what = ", ".join(x for i, x in enumerate(parts) if not any(x in y for y in parts[:i]))
        if what:
            return what
        return str(rec["file"]).replace("\\", "/").rsplit("/", 1)[-1]
    return info.get("description") or str(info.get("source", "ground motion"))


def pga_text(info, units=SI):
    """'PGA 3.4155 m/s² (0.34829 g) at 2.14 s': the motion as run, rounded as everywhere."""
    pga = info["pga_m_s2"]
    text = f"PGA {units.text(pga, 'm/s2')}"
    if units.unit("m/s2") != "g":
        text += f" ({number(pga / G)} g)"
    return f"{text} at {info['pga_time_s']:.2f} s"


def ground_motion(out_dir, times, ground, info, description="", units=SI):
    """Fig. 22.10: the ground acceleration as the FMU saw it, its PGA marked."""
    fig, (ax,) = _figure(1, height=2.2, extra=1.0)
    y = units.convert(np.asarray(ground), "m/s2")
    ax.plot(times, y, color="k", lw=0.7)
    i = int(np.argmax(np.abs(y)))
    ax.plot([times[i]], [y[i]], "o", ms=4, mfc="none", color=COLORS[1])
    scale = info.get("scale_factor", 1.0)
    how = f"; scaled by {number(scale)}" if scale != 1.0 else ""
    ax.set_title(f"{pga_text(info, units)}{how}; dt {info['dt_s']:g} s, "
                 f"{info['duration_s']:g} s", loc="right")
    ax.set_xlabel(TIME_LABEL)
    ax.set_ylabel(f"Ground acceleration [{units.pretty('m/s2')}]")
    _symmetric([ax], [y])
    ax.set_xlim(times[0], times[-1])
    _suptitle(fig, f"Ground motion: {plain(record_title(info))}", description)
    return save(fig, out_dir, "ground_motion")


def _peak_title(y, times, si, units):
    i = int(np.argmax(np.abs(y)))
    return f"peak {units.text(abs(float(y[i])), si)} at {times[i]:.2f} s", i


def output_panels(out_dir, times, series, cases, output_name, si, description="", units=SI):
    """One output, one panel per case that has it (``cases``: [(name, fixed_base)]), stacked,
    shared time axis and y-limits, the peak marked and stated above each panel. Returns the
    files, or [] if no case has the output."""
    shown = [(c, f) for c, f in cases if present(series[c], f, output_name)]
    if not shown:
        return []
    fig, axes = _figure(len(shown))
    values = []
    for i, ((case, _), ax) in enumerate(zip(shown, axes)):
        raw = np.asarray(series[case][output_name])
        text, k = _peak_title(raw, times, si, units)
        y = units.convert(raw, si)
        values.append(y)
        ax.plot(times, y, color=COLORS[i % len(COLORS)], lw=0.8)
        ax.plot([times[k]], [y[k]], "o", ms=3.5, mfc="none", color="k", lw=0.8)
        ax.set_title(f"{_letter(i)} {plain(case)}", loc="left", fontweight="bold")
        ax.set_title(text, loc="right")
    _symmetric(axes, values)
    axes[-1].set_xlim(times[0], times[-1])
    axes[-1].set_xlabel(TIME_LABEL)
    fig.supylabel(_wrapped(label(output_name, si, units), 24 * len(shown)), fontsize=9)
    _suptitle(fig, name(output_name), description)
    return save(fig, out_dir, output.file_name(output_name))


def equipment_vs_structure(out_dir, times, series, cases, description="", units=SI):
    """Fig. 22.13: the equipment's and the structure's absolute accelerations of each case in
    one panel (the equipment dashed over the structure, so coinciding traces both show)."""
    pair = ("structure.acceleration", "equipment.acceleration")
    if not cases or not all(o in series[cases[0][0]] for o in pair):
        return []
    fig, axes = _figure(len(cases))
    values = []
    for i, ((case, _), ax) in enumerate(zip(cases, axes)):
        peaks = []
        for j, o in enumerate(pair):
            raw = np.asarray(series[case][o])
            y = units.convert(raw, "m/s2")
            values.append(y)
            ax.plot(times, y, color=COLORS[j], **STYLES[j],
                    label=name(o) if i == 0 else None)
            peaks.append(f"{o.split('.')[0]} {units.text(float(np.max(np.abs(raw))), 'm/s2')}")
        ax.set_title(f"{_letter(i)} {plain(case)}", loc="left", fontweight="bold")
        ax.set_title("peaks: " + ", ".join(peaks), loc="right")
    _symmetric(axes, values)
    axes[-1].set_xlim(times[0], times[-1])
    axes[-1].set_xlabel(TIME_LABEL)
    fig.supylabel(f"Absolute acceleration [{units.pretty('m/s2')}]", fontsize=9)
    fig.legend(loc="outside lower center", ncol=2, frameon=False)
    _suptitle(fig, "Equipment and structure absolute accelerations (cf. Fig. 22.13)",
              description)
    return save(fig, out_dir, "equipment_vs_structure")


# ----------------------------------------------------------------------------------------------
# Floor response spectra
# ----------------------------------------------------------------------------------------------

def floor_spectra(out_dir, periods, ground, floors, marks, demand, damping, description="",
                  units=SI, band=0.15):
    """PSa of the structure (the floor carrying the equipment) per case over the ground's, on a
    log period axis; ``marks`` [(period, label)] drawn as labelled vertical lines (equipment,
    isolated, fixed-structure periods); ``demand`` (period, {case: PSa}) the broadened demand at
    the equipment period: the +-band shaded, each case's demand a short horizontal bar."""
    fig, (ax,) = _figure(1, height=3.6, extra=1.0, width=WIDTH + 2.4)
    f = units.factor("m/s2")
    ax.plot(periods, np.asarray(ground) * f, color="k", lw=1.0, label="ground")
    for i, (case, psa) in enumerate(floors.items()):
        ax.plot(periods, np.asarray(psa) * f, color=COLORS[i % len(COLORS)],
                **STYLES[(i + 1) % len(STYLES)], label=f"structure (floor), {plain(case)}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlim(periods[0], periods[-1])
    _log_ticks(ax.xaxis, periods[0], periods[-1])
    for j, (period, text) in enumerate(marks):
        ax.axvline(period, color="0.3", lw=0.9, ls=":")
        ax.annotate(text, (period, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(2, -3 - 11 * (j % 2)), textcoords="offset points", ha="left",
                    va="top", fontsize=7.5, color="0.25",
                    bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none",
                          "alpha": 0.8})
    if demand is not None:
        t_e, values = demand
        ax.axvspan((1 - band) * t_e, (1 + band) * t_e, color="0.5", alpha=0.15, lw=0,
                   label=f"$T_e$ ± {band:.0%} (peak broadening)")
        for i, (case, v) in enumerate(values.items()):
            ax.plot([(1 - band) * t_e, (1 + band) * t_e], [v * f, v * f],
                    color=COLORS[i % len(COLORS)], lw=2.4, solid_capstyle="butt",
                    label=f"demand at $T_e$, {plain(case)}: {units.text(v, 'm/s2')}")
    lo, hi = ax.get_ylim()
    _log_ticks(ax.yaxis, lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_xlabel("Period T [s]")
    ax.set_ylabel(f"Pseudo-spectral acceleration PSa [{units.pretty('m/s2')}]")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    _suptitle(fig, f"Floor response spectra ({damping:.0%} damping): structure vs ground",
              description)
    return save(fig, out_dir, "floor_spectra")


def spectra_of(out_dir, summary, description="", units=SI):
    """The floor-spectrum figure of a time-history summary (its ``spectra`` and each case's
    ``spectra``/``spectral_demand``/``modal``), or [] if it has none: the structure's PSa per
    case over the ground's at the damping nearest 5 %, the equipment period 2pi/w_e, the
    isolated fundamental period and the fixed structure's marked."""
    spec, cases = summary.get("spectra"), summary.get("cases", {})
    have = {c: e for c, e in cases.items() if "structure" in e.get("spectra", {})}
    if not spec or not have:
        return []
    dampings = list(spec["damping"])
    d = min(range(len(dampings)), key=lambda i: abs(dampings[i] - 0.05))
    periods = np.asarray(spec["periods_s"])
    first = next(iter(have.values()))
    floors = {c: e["spectra"]["structure"]["psa_m_s2"][d] for c, e in have.items()}
    marks, demand = [], None
    with_demand = {c: e["spectral_demand"] for c, e in have.items() if "spectral_demand" in e}
    if with_demand:
        t_e = next(iter(with_demand.values()))["period_s"]
        marks.append((t_e, rf"$T_e = 2\pi/\omega_e$ = {t_e:.3g} s"))
        demand = (t_e, {c: v["psa_m_s2"][d] for c, v in with_demand.items()})
    for fixed, text in ((False, "$T_1$ isolated"), (True, "$T_1$ fixed base")):
        entry = next((e for e in have.values() if bool(e["parameters"]["fixed_base"]) == fixed),
                     None)
        if entry is not None:
            t1 = fundamental_period(entry)
            marks.append((t1, f"{text} = {t1:.3g} s"))
    marks.sort()
    return floor_spectra(out_dir, periods, first["spectra"]["ground"]["psa_m_s2"][d], floors,
                         marks, demand, dampings[d], description, units,
                         spec.get("broadening", 0.15))


def fundamental_period(entry):
    """The first modal period of a case of summary.json (its ``modal``, or eq. 22.12 from its
    parameters for a summary written without it)."""
    modal = entry.get("modal")
    if modal and modal.get("periods_s"):
        return float(modal["periods_s"][0])
    from ..analysis.model import modes
    return 2 * math.pi / float(modes(entry["parameters"])[0][0])


def _log_ticks(axis, lo, hi):
    """Ticks 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10 ... within [lo, hi], written plainly
    (not 10^-1) as the Handbook's axes are."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator
    ticks = [m * 10.0 ** e for e in range(math.floor(math.log10(lo)) - 1,
                                          math.ceil(math.log10(hi)) + 1) for m in (1, 2, 5)]
    ticks = [t for t in ticks if lo * (1 - 1e-9) <= t <= hi * (1 + 1e-9)]
    axis.set_major_locator(FixedLocator(ticks))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    axis.set_minor_formatter(FuncFormatter(lambda v, _: ""))
    if len(ticks) < 2:
        axis.set_minor_locator(NullLocator())


# ----------------------------------------------------------------------------------------------
# Sweeps (Fig. 22.14) and frequency responses
# ----------------------------------------------------------------------------------------------

def sweep(out_dir, x_name, x_label, log, curves, units_of, vlines=(), markers=(),
          references=(), description="", units=SI):
    """Peaks over a swept parameter, one axis per unit (m and m/s² never share one).

    ``curves``: [(output, curve label, x, peaks, style index)]; ``units_of``: output -> SI unit;
    ``vlines``: [(x, label, style)]; ``markers``: [(x, y, si, label)]; ``references``: [(value, si,
    label, output)] drawn as dashed horizontal lines (the fixed-base reference)."""
    groups = []
    for o, *_ in curves:
        if units_of[o] not in groups:
            groups.append(units_of[o])
    fig, axes = _figure(len(groups), height=3.0, extra=1.2, sharey=False,
                         width=WIDTH + 2.8)
    outputs = list(dict.fromkeys(c[0] for c in curves))
    color = {o: COLORS[i % len(COLORS)] for i, o in enumerate(outputs)}
    for si, ax in zip(groups, axes):
        f = units.factor(si)
        mine = [c for c in curves if units_of[c[0]] == si]
        for o, text, x, y, style in mine:
            ax.plot(x, np.asarray(y) * f, color=color[o], **STYLES[style % len(STYLES)],
                    label=plain(text))
        for value, rsi, text, o in references:
            if rsi == si:
                ax.axhline(value * f, color=color.get(o, "0.3"), ls=(0, (6, 3)), lw=0.9,
                           label=f"{plain(text)}: {units.text(value, rsi)}")
        for xv, text, ls in vlines:
            ax.axvline(xv, color="k", ls=ls, lw=0.8, label=text)
        for xv, yv, msi, text in markers:
            if msi == si:
                ax.plot([xv], [yv * f], "kv", ms=6, label=text)
        words = {quantity(o) for o, *_ in mine}
        what = words.pop() if len(words) == 1 else "value"
        ax.set_ylabel(f"Peak {what} (max |·| over the run) [{units.pretty(si)}]")
        ax.set_ylim(bottom=0)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    xs = [v for c in curves for v in c[2]]
    if log:
        axes[-1].set_xscale("log")
        _log_ticks(axes[-1].xaxis, min(xs), max(xs))
    axes[-1].set_xlim(min(xs), max(xs))
    axes[-1].set_xlabel(x_label)
    _suptitle(fig, f"Peaks over {x_name}", description)
    return save(fig, out_dir, "sweep")


#: the unit of |output| / |ground acceleration| by the output's SI unit
RATIO_UNITS = {"m/s2": "1", "m": "s²", "m/s": "s", "N": "kg"}


def transmissibility(out_dir, output_name, si, curves, points, naturals, description=""):
    """Steady-state transmissibility |output| / |a_g| of one output, log-log: ``curves`` [(x,
    y, label, style index, color index)] (damped FRF, closed form), ``points`` [(x, y, label,
    color index)] (the FMU), natural frequencies dotted. A ratio of SI values: no display
    units."""
    fig, (ax,) = _figure(1, height=3.6, extra=1.0, width=WIDTH + 2.6)
    lo, hi = math.inf, 0.0
    for x, y, text, style, c in curves:
        ax.plot(x, y, color=COLORS[c % len(COLORS)], **STYLES[style % len(STYLES)],
                label=plain(text))
        finite = np.asarray(y)[np.isfinite(y) & (np.asarray(y) > 0)]
        if style == 0 and len(finite):
            lo, hi = min(lo, finite.min()), max(hi, finite.max())
    for x, y, text, c in points:
        ax.plot(x, y, "o", ms=3.5, mfc="none", color=COLORS[c % len(COLORS)],
                label=plain(text))
    ax.set_xscale("log")
    ax.set_yscale("log")
    xs = np.concatenate([np.asarray(c[0], float) for c in curves] +
                        [np.asarray(p[0], float) for p in points])
    ax.set_xlim(xs.min(), xs.max())
    _log_ticks(ax.xaxis, xs.min(), xs.max())
    if hi > 0:
        ax.set_ylim(lo / 3, hi * 3)
    for i, wn in enumerate(naturals):
        ax.axvline(wn, color="0.4", lw=0.7, ls=":",
                   label="natural frequencies" if i == 0 else None)
    ax.set_xlabel("Excitation frequency ω [rad/s]")
    ax.set_ylabel(f"|{name(output_name)}| / |ground acceleration| "
                  f"[{RATIO_UNITS.get(si, si + ' per m/s²')}]")
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    _suptitle(fig, f"Steady-state transmissibility: {name(output_name)}", description)
    return save(fig, out_dir, output.file_name(output_name))


def hysteresis(out_dir, title, loops):
    """Bearing force against base displacement, one loop per isolated case [(name, bearing.model,
    series)] (SVG and PNG)."""
    from ..fmu.laws import NAMES
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 5), layout="constrained")
    styles = ("-", "--", "-.", ":")
    for i, (case, model, s) in enumerate(loops):
        law = NAMES[model]
        ax.plot(s["base.displacement"], s["bearing.force"] / 1e3, lw=0.8,
                ls=styles[i % len(styles)],
                label=case if law in case else f"{case} ({law})")
    ax.set_title(wrapped(fig, f"{plain(title)}\n"
                              "Bearing force vs base displacement (hysteresis loops)"))
    ax.set_xlabel("Base-mat displacement relative to the ground x_b [m]")
    ax.set_ylabel("Bearing force F_b [kN]")
    ax.legend(loc="upper left", framealpha=0.9)
    return save(fig, out_dir, "hysteresis")


# -- a record suite ----------------------------------------------------------------------------

#: how each statistic is drawn: (line style, legend text)
STAT_STYLES = {"mean": ("-", "mean"), "median": ("--", "median"),
               "p84": ("-.", "84th percentile (lognormal)"), "max": (":", "maximum")}


def suite(out_dir, scenario, axes, points, peaks, stats, labels):
    """A record suite's peaks: one panel per output, panels of one unit on one scale: without a
    sweep, every record's peak per case (a colour each) with the case's statistics as lines
    across; over a sweep, the statistics against the sweep's first parameter, the records thin.
    A case whose peaks are all 0 (a fixed base's base displacement) is left out of that panel
    and said so. ``labels``: {output: (what it is, unit)}."""
    plt = _plt()
    from matplotlib.lines import Line2D
    outputs = scenario.outputs
    fig, panels = plt.subplots(len(outputs), 1, figsize=(9.5, 1.2 + 2.2 * len(outputs)),
                               sharex=True, squeeze=False)
    panels = panels[:, 0]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    draw = _plot_over_sweep if axes else _plot_records
    keys = draw(scenario, axes, points, peaks, stats, panels, colours)
    top = {}
    for ax, o in zip(panels, outputs):
        text, unit = labels[o]
        ax.set_title(text, fontsize=9, loc="left")
        ax.set_ylabel(f"[{unit}]", fontsize=8)
        highest = ax.dataLim.y1 if ax.has_data() else 0.0
        top[unit] = max(top.get(unit, 0.0), 1.08 * highest if highest > 0 else 1.0)
    for ax, o in zip(panels, outputs):  # one scale per unit: panels compare at a glance
        ax.set_ylim(0, top[labels[o][1]])
    handles = [Line2D([], [], color=c, marker="o", ls="none", label=f"{name}: each record")
               for name, c in keys]
    handles += [Line2D([], [], color="k", ls=style, label=text)
                for style, text in STAT_STYLES.values()]
    panels[0].legend(handles=handles, fontsize=7.5, loc="upper left",
                     bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                     title="statistic lines in the case's colour", title_fontsize=7.5)
    n = len(scenario.suite)
    fig.suptitle(f"{scenario.description or scenario.name}\npeaks of {n} "
                 f"record{'s' if n != 1 else ''} per case, with the suite statistics",
                 fontsize=10)
    fig.tight_layout()
    return save(fig, out_dir, "suite")


def _zero_note(ax, names):
    """Says in the panel's title which cases have only zero peaks there (not drawn)."""
    if names:
        ax.set_title(f"({', '.join(names)}: 0, not drawn)", fontsize=8, loc="right",
                     color="0.3")


def _plot_records(scenario, axes, points, peaks, stats, panels, colours):
    names = [r.name for r in scenario.suite]
    x = np.arange(len(names))
    width = 0.5 / max(len(stats), 1)
    keys = [(case, colours[k % len(colours)]) for k, (case, _, _) in enumerate(stats)]
    for j, (ax, o) in enumerate(zip(panels, scenario.outputs)):
        zero = []
        for k, (case, _, table) in enumerate(stats):
            y = [peaks[p.index][j] for p in points if p.case == case]
            if not any(y):
                zero.append(case)
                continue
            colour = keys[k][1]
            ax.plot(x + (k - (len(stats) - 1) / 2) * width, y, "o", ms=4.5, color=colour)
            for stat, (style, _) in STAT_STYLES.items():
                if table[o][stat] is not None:
                    ax.axhline(table[o][stat], color=colour, ls=style, lw=1.0)
        _zero_note(ax, zero)
        ax.grid(True, axis="y", alpha=0.3)
    ax = panels[-1]
    ax.set_xticks(x)
    if len(names) <= 30:
        ax.set_xticklabels(names, rotation=30, ha="right", fontsize=7.5)
        ax.set_xlabel("record")
    else:
        ax.set_xlabel("record (number, in the order of suite.csv)")
    return keys


def _plot_over_sweep(scenario, axes, points, peaks, stats, panels, colours):
    first = axes[0]
    rests = sorted({values[1:] for _, values, _ in stats}, key=lambda v: [str(x) for x in v])
    series = list(itertools.product([c.name for c in scenario.cases], rests))
    keys = [(case + ("" if not rest else " (" + ", ".join(
        f"{a.name} = {v:g}" for a, v in zip(axes[1:], rest)) + ")"), colours[k % len(colours)])
        for k, (case, rest) in enumerate(series)]
    for j, (ax, o) in enumerate(zip(panels, scenario.outputs)):
        zero = []
        for (case, rest), (key, colour) in zip(series, keys):
            sel = [(values[0], table) for c, values, table in stats
                   if c == case and values[1:] == rest]
            if all(t[o]["max"] == 0 for _, t in sel):
                zero.append(key)
                continue
            x = [v for v, _ in sel]
            for r in range(len(scenario.suite)):
                ax.plot(x, [peaks[p.index][j] for p in points if p.case == case and
                            p.motion == r and p.values[2:] == rest],
                        color=colour, lw=0.5, alpha=0.35)
            for stat, (style, _) in STAT_STYLES.items():
                ys = [t[o][stat] for _, t in sel]
                if all(v is not None for v in ys):
                    ax.plot(x, ys, color=colour, ls=style, lw=1.4)
        _zero_note(ax, zero)
        ax.grid(True, which="both", alpha=0.3)
        if first.log:
            ax.set_xscale("log")
    panels[-1].set_xlabel(first.name + " (each record: thin lines)")
    return keys


# ----------------------------------------------------------------------------------------------
# The design study (issue 22)
# ----------------------------------------------------------------------------------------------

#: the bounding cases' line styles and markers (their nominal case's colour)
ROLE_STYLES = {"nominal": ("-", "o"), "lower bound": ((0, (5, 2)), "v"),
               "upper bound": ("-.", "^")}


def _case_colours(roles):
    """{case: colour}: a nominal case's bounding cases (after it) share its colour."""
    out, k = {}, -1
    for case, role in roles.items():
        k += role == "nominal"
        out[case] = COLORS[max(k, 0) % len(COLORS)]
    return out


def design_spectra(out_dir, periods, target, scaled, sc, band, t_m, roles, names,
                   description, code_name):
    """(a) The target (5 %), ratio x target over the scaling range (shaded), every scaled
    record's PSa (thin) and the suite's mean, the cases' effective periods marked; (b) over the
    range, the margin of the suite's mean (or the lowest record's) over ratio x target."""
    plt = _plt()
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(WIDTH + 2.2, 7.2), layout="constrained",
                                 gridspec_kw={"height_ratios": [2.2, 1]})
    for row in scaled:
        ax.plot(periods, row, color="0.6", lw=0.6, alpha=0.8)
    ax.plot([], [], color="0.6", lw=0.6, label=f"each scaled record ({len(names)})")
    ax.plot(periods, scaled.mean(axis=0), color=COLORS[0], lw=1.8, label="suite mean")
    t = np.array([np.nan if v is None else v for v in target], dtype=float)
    ax.plot(periods, t, color="k", lw=1.4, label=f"target: {code_name}, 5 %")
    ax.plot(sc.periods, sc.required, color="k", ls=(0, (4, 2)), lw=1.2,
            label=f"{sc.ratio:g} x target over the range")
    colours = _case_colours(roles)
    for case, period in t_m.items():
        ls, _ = ROLE_STYLES[roles[case]]
        for a in (ax, bx):
            a.axvline(period, color=colours[case], ls=ls, lw=1.0)
        ax.plot([], [], color=colours[case], ls=ls, lw=1.0,
                label=f"T_M {plain(case)} = {period:.3f} s")
    for a in (ax, bx):
        a.axvspan(band[0], band[1], color="#1f5fa8", alpha=0.07)
    ax.set_xscale("log")
    _log_ticks(ax.xaxis, periods[0], periods[-1])
    ax.set_xlim(periods[0], periods[-1])
    ax.set_ylabel("PSa [g]")
    ax.set_title(f"(a) 5 % spectra of the scaled suite; scaling range {band[0]:.3g} to "
                 f"{band[1]:.3g} s shaded", loc="left")
    ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    what = "lowest record" if sc.method == "each" else "suite mean"
    bx.plot(sc.periods, 100 * sc.margin, color=COLORS[0], lw=1.5)
    bx.axhline(0.0, color="k", lw=0.8)
    g = sc.governing_period
    bx.plot([g], [100 * float(sc.margin.min())], "o", color=COLORS[1],
            label=f"governing period {g:.3f} s")
    pad = 0.08 * (sc.periods[-1] - sc.periods[0])
    bx.set_xlim(sc.periods[0] - pad, sc.periods[-1] + pad)
    bx.set_xlabel("Period [s]")
    bx.set_ylabel("excess [%]")
    bx.set_title(f"(b) {what} over {sc.ratio:g} x target, in the range ({sc.method} "
                 "factors): never below 0", loc="left")
    bx.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    _suptitle(fig, "Target spectrum and the scaled suite", description)
    return save(fig, out_dir, "design_spectra")


def design_elf(out_dir, curves, code_name):
    """The ELF iteration's map per case: D -> the code's displacement at the bearing's
    effective period and damping at D; D_M is where it meets the line f(D) = D."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(WIDTH + 2.2, 4.6), layout="constrained")
    roles = {case: c[3] for case, c in curves.items()}
    colours = _case_colours(roles)
    top = 0.0
    for case, (d, f, d_m, role) in curves.items():
        ls, marker = ROLE_STYLES[role]
        ax.plot(d, f, color=colours[case], ls=ls, lw=1.3, label=f"{plain(case)}: "
                f"D_M = {d_m:.4f} m")
        ax.plot([d_m], [d_m], marker, color=colours[case], ms=6)
        top = max(top, float(d[-1]), float(np.max(f)))
    ax.plot([0, top], [0, top], color="k", lw=0.8, label="f(D) = D")
    ax.set_xlim(0, top)
    ax.set_ylim(0, top)
    ax.set_xlabel("bearing displacement amplitude D [m]")
    ax.set_ylabel("code displacement at T_eff(D), beta_eff(D) [m]")
    ax.set_title(f"D_M by iteration ({code_name}): the fixed point of the equivalent linear "
                 "bearing", loc="left")
    ax.legend(fontsize=7.5, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    return save(fig, out_dir, "design_elf")


def _per_case(ax, scenario, points, peaks, output, roles, scale):
    """Every record's peak (dots) and the design value (a bar) per case; returns the x of
    each case."""
    j = scenario.outputs.index(output)
    colours = _case_colours(roles)
    xs = {}
    for k, case in enumerate(c.name for c in scenario.cases):
        y = np.array([peaks[p.index][j] for p in points if p.case == case]) / scale
        _, marker = ROLE_STYLES[roles[case]]
        jitter = np.linspace(-0.18, 0.18, len(y)) if len(y) > 1 else np.zeros(1)
        ax.plot(k + jitter, y, marker, color=colours[case], ms=4, alpha=0.75, ls="none")
        mean = float(np.mean(y))
        ax.plot([k - 0.3, k + 0.3], [mean, mean], color=colours[case], lw=2.2)
        xs[case] = k
    ax.set_xticks(list(xs.values()))
    ax.set_xticklabels([plain(c) for c in xs], rotation=20, ha="right", fontsize=7.5)
    ax.set_xlim(-0.6, len(xs) - 0.4)
    ax.grid(True, axis="y", alpha=0.3)
    return xs


def _ticks(ax, xs, values, style, colour, label):
    for case, x in xs.items():
        if values.get(case) is not None:
            ax.plot([x - 0.38, x + 0.38], [values[case]] * 2, color=colour, ls=style, lw=1.3)
    ax.plot([], [], color=colour, ls=style, lw=1.3, label=label)


def _headroom(ax):
    """From 0, with room above the data for the legend (in one row over it)."""
    top = ax.dataLim.y1 if ax.has_data() else 1.0
    for line in ax.get_lines():
        y = [v for v in np.asarray(line.get_ydata(), dtype=float) if np.isfinite(v)]
        top = max([top] + y)
    ax.set_ylim(0, 1.32 * top if top > 0 else 1.0)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7, loc="upper left", ncol=3, frameon=False)


def design_response(out_dir, scenario, points, peaks, d, roles):
    """The response histories beside the closed forms, per case: the peak base displacement
    with D_M, 80 % of D'_M and the clearance; the bearing force with V_b and 90 % of it; the
    base shear and the structure's acceleration (every record a dot, the mean a bar)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(WIDTH + 2.5, 7.4), layout="constrained")
    cases = d["cases"]
    ax = axes[0][0]
    xs = _per_case(ax, scenario, points, peaks, "base.displacement", roles, 1.0)
    _ticks(ax, xs, {c: e["elf"]["D_M_m"] for c, e in cases.items()}, "-", "k", "ELF D_M")
    _ticks(ax, xs, {c: 0.8 * e["D_M_reduced_m"] for c, e in cases.items()}, ":", "k",
           "0.8 D'_M (§17.6.4)")
    if d.get("clearance"):
        ax.axhline(d["clearance"]["gap_m"], color="0.4", ls="--", lw=1.0)
        ax.plot([], [], color="0.4", ls="--", lw=1.0, label="moat clearance")
    ax.set_title("(a) peak base displacement [m]", loc="left")
    ax = axes[0][1]
    xs = _per_case(ax, scenario, points, peaks, "bearing.force", roles, 1e3)
    _ticks(ax, xs, {c: e["elf"]["V_b_N"] / 1e3 for c, e in cases.items()}, "-", "k",
           "ELF V_b = k_M D_M")
    _ticks(ax, xs, {c: 0.9 * e["elf"]["V_b_N"] / 1e3 for c, e in cases.items()}, ":", "k",
           "0.9 V_b (§17.6.4)")
    ax.set_title("(b) peak bearing force [kN]", loc="left")
    ax = axes[1][0]
    _per_case(ax, scenario, points, peaks, "structure.base_shear", roles, 1e3)
    ax.set_title("(c) peak superstructure base shear [kN]", loc="left")
    ax = axes[1][1]
    _per_case(ax, scenario, points, peaks, "structure.acceleration", roles, G)
    ax.set_title("(d) peak superstructure absolute acceleration [g]", loc="left")
    for a in np.ravel(axes):
        _headroom(a)
    _suptitle(fig, "Response histories beside the ELF closed forms (dots: records; bars: the "
              "suite's design value)", scenario.description)
    return save(fig, out_dir, "design_response")


def design_equipment(out_dir, scenario, points, peaks, d, roles):
    """The equipment: its peak absolute acceleration and the floor's PSa at its period
    (broadened) per case, beside ASCE 7-16 ch. 13's F_p / W_p and the equipment's limits."""
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(WIDTH + 2.5, 4.2), layout="constrained")
    eq = d["equipment"]
    for ax, output, limit, title in (
            (axes[0], "equipment.acceleration", "acceleration_limit_g",
             "(a) equipment peak absolute acceleration [g]"),
            (axes[1], "floor.spectral_demand", "demand_limit_g",
             "(b) floor PSa at the equipment period, broadened [g]")):
        xs = _per_case(ax, scenario, points, peaks, output, roles, G)
        fp = {c: e.get("F_p_over_W_p") for c, e in eq.items()}
        if any(v is not None for v in fp.values()):
            _ticks(ax, xs, fp, "-", "k", "F_p / W_p (ASCE 7-16 eq. 13.3-1)")
        lim = {c: e.get(limit) for c, e in eq.items()}
        if any(v is not None for v in lim.values()):
            _ticks(ax, xs, lim, "--", "0.4", "equipment limit")
        ax.set_title(title, loc="left")
        _headroom(ax)
    _suptitle(fig, "The sensitive equipment (dots: records; bars: the suite's design value)",
              scenario.description)
    return save(fig, out_dir, "design_equipment")


def ida_curves(out_dir, scenario, s, curves, units):
    """IDA curves (issue 23): one panel per output (rows) and case (columns), each record's
    peaks against the intensity of its stripes (g), the limit states' capacities as vertical
    lines. ``curves``: {(case, output): [(intensities, peaks) per record]} (a record's own
    intensities: the stripes, or its hunt-and-fill runs); ``s``: the IdaSettings;
    ``units``: {output: its unit}."""
    plt = _plt()
    outputs, cases = scenario.outputs, [c.name for c in scenario.cases]
    fig, axes = plt.subplots(len(outputs), len(cases), squeeze=False, sharey=True,
                             figsize=(max(WIDTH, 2.6 * len(cases)), 1.0 + 2.0 * len(outputs)),
                             layout="constrained")
    colours = COLORS + ("#999999",)
    names = [r.name for r in scenario.suite]
    for i, o in enumerate(outputs):
        unit = units[o]
        for j, case in enumerate(cases):
            ax = axes[i][j]
            edp = curves[(case, o)]
            for r, (levels, row) in enumerate(edp):
                ax.plot(np.concatenate([[0.0], row]),
                        np.concatenate([[0.0], np.asarray(levels) / G]),
                        color=colours[r % len(colours)], lw=0.9, marker=".", ms=3,
                        label=plain(names[r]) if i == 0 and j == 0 else None)
            for ls in s.limit_states:
                if ls.output == o:
                    ax.axvline(ls.capacity, color="k", ls="--", lw=0.9)
            if i == 0:
                ax.set_title(plain(case), fontsize=8.5)
            if j == 0:
                ax.set_ylabel(f"{s.intensity} [g]", fontsize=8)
            ax.set_xlabel(f"peak {o} [{unit}]", fontsize=7.5)
            ax.tick_params(labelsize=7)
    fig.legend(loc="outside right upper", fontsize=7, title="record", title_fontsize=7)
    _suptitle(fig, f"IDA curves: {s.describe()} against each peak (dashed: capacities)",
              scenario.description)
    return save(fig, out_dir, "ida")


def fragility_curves(out_dir, scenario, s, fits):
    """Fragility curves (issue 23): one panel per limit state, per case (a colour) the stripes'
    maximum-likelihood lognormal (solid) with its bootstrap band (shaded), the IDA closed form
    (dashed) and the fraction of records exceeding at each stripe (dots)."""
    plt = _plt()
    from ..analysis import fragility
    states = [ls.name for ls in s.limit_states]
    fig, axes = plt.subplots(len(states), 1, squeeze=False, figsize=(WIDTH + 1.8,
                                                                     1.2 + 2.4 * len(states)),
                             layout="constrained")
    levels = np.asarray(s.levels)
    cases = [c.name for c in scenario.cases]
    for e in fits:
        ax = axes[states.index(e["limit_state"].name)][0]
        colour = COLORS[cases.index(e["case"]) % len(COLORS)]
        grid = e["grid"]
        if e["counts"] is not None:
            ax.plot(levels / G, e["counts"] / e["records"], "o", ms=3.5, color=colour)
        else:  # hunt-and-fill: the fraction of records whose first exceedance is below
            first = np.sort(e["first"][np.isfinite(e["first"])])
            ax.plot(first / G, np.arange(1, len(first) + 1) / e["records"], "o", ms=3.5,
                    color=colour)
        fit, band = e["msa"]
        if fit is not None:
            ax.plot(grid / G, fragility.probability(fit, grid), color=colour, lw=1.2,
                    label=f"{plain(e['case'])}: θ = {fit.median / G:.3g} g, β = "
                          f"{fit.dispersion:.2f}")
            if band is not None:
                ax.fill_between(grid / G, band.low, band.high, color=colour, alpha=0.15, lw=0)
        fit, band = e["ida"]
        if fit is not None:
            hunt = e["counts"] is None  # the closed form is the only fit: labelled, its band
            ax.plot(grid / G, fragility.probability(fit, grid), color=colour, lw=1.0,
                    ls=(0, (4, 2)),
                    label=f"{plain(e['case'])}: θ = {fit.median / G:.3g} g, β = "
                          f"{fit.dispersion:.2f}" if hunt else None)
            if hunt and band is not None:
                ax.fill_between(grid / G, band.low, band.high, color=colour, alpha=0.15, lw=0)
    for ax, name in zip(axes[:, 0], states):
        ax.set_title(plain(name), fontsize=9, loc="left")
        ax.set_ylim(-0.02, 1.02)
        ax.set_ylabel("P(exceed)", fontsize=8)
        ax.set_xlabel(f"{s.describe()} [g]", fontsize=8)
        if ax.get_legend_handles_labels()[0]:  # a limit state without any fit has no entry
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
                      borderaxespad=0)
    _suptitle(fig, "Fragility by hunt-and-fill: IDA closed form (dashed, band: bootstrap over "
              f"the records, {s.confidence:.0%}), dots: fraction of records at their first "
              "exceedance" if s.method == "hunt" else
              "Fragility: stripes' maximum likelihood (solid, band: bootstrap over the "
              f"records, {s.confidence:.0%}), IDA closed form (dashed), dots: fraction "
              "exceeding", scenario.description)
    return save(fig, out_dir, "fragility")

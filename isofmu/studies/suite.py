"""Record suites: a scenario run under every record of ``[ground_motion] records`` (issue 13).

Design and qualification are done with suites of records (EN 1998-1 and ASCE 7 ask for 7 or
more, scaled, and take the mean or the maximum response). Every record x case (x point of a
``[sweep]``, if the scenario has one) is one run; the runs go through the executor sweeps use
(``isofmu.engine.executor``: the C engine, local worker processes or a Dask cluster, every
finished run appended to ``suite.partial.csv`` at once, ``--resume`` skipping the finished
ones, a progress bar), each driven by its own record. Per case (and sweep point) the per-record
peaks give the statistics of ``isofmu.results.stats.suite_statistics``. Results: ``suite.csv``
(one row per record x case, sorted, the same whatever the executor), ``suite_statistics.csv``,
``suite.png``/``.svg`` and ``summary.json``.
"""

import csv
import io
import math

import numpy as np

from ..engine.choice import choose_engine
from ..engine.executor import fingerprint
from ..fmu.structure_interface import OUTPUTS
from ..inputs.motion import step_inputs
from ..inputs.scenario import ScenarioError
from ..packaging.fmufile import fmu_info
from ..results import engineering, figures
from ..results.engineering import unit_of
from ..results.output import write_text
from ..results.stats import CODE_MEAN_RECORDS, SUITE_STATISTICS, suite_statistics
from . import expect, sweep
from .protocol import ManyRuns, common_summary

PARTIAL = "suite.partial.csv"
FILES = ["suite.csv", "suite_statistics.csv", "suite.png", "suite.svg", "summary.json"]
#: the statistics columns of suite_statistics.csv and the terminal table, in this order
COLUMNS = ("mean", "median", "lognormal_median", "dispersion", "p84", "max", "min", "design")
DESIGN_TEXT = (f"EN 1998-1 4.3.3.4.3(3): the mean of {CODE_MEAN_RECORDS} or more records, "
               "else the maximum")


def points_of(scenario, axes):
    """Every (case, sweep point, record) run, case first, then the sweep's grid, then the
    records in the suite's order; a point's first value is its record's name."""
    points = []
    for grid in sweep.points_of(scenario, axes):
        for r, rec in enumerate(scenario.suite):
            points.append(sweep.Point(len(points), grid.case, (rec.name,) + grid.values,
                                      grid.params, r))
    return points


def motions_of(scenario):
    """[(the FMU's inputs at every step, step)] of every record (``motion.step_inputs``, as
    ``isofmu run`` gives a single record)."""
    out = []
    for rec in scenario.suite:
        n = int(round(rec.stop_time / rec.step))
        out.append((step_inputs(rec.motion, np.arange(n) * rec.step, scenario.input_hold),
                    rec.step))
    return out


def groups(scenario, axes, points):
    """[(case, sweep values, [points, one per record])] in the order of the points."""
    out, n = [], len(scenario.suite)
    for k in range(0, len(points), n):
        first = points[k]
        out.append((first.case, first.values[1:], points[k:k + n]))
    return out


def statistics(scenario, axes, points, peaks):
    """Per group (case, sweep point): {output: suite_statistics of its records' peaks}."""
    return [(case, values, {o: suite_statistics([peaks[p.index][j] for p in members])
                            for j, o in enumerate(scenario.outputs)})
            for case, values, members in groups(scenario, axes, points)]


def check_expectations(scenario, stats):
    """The scenario's [[expect]]: a statistic of a case's per-record peaks (no sweep)."""
    by_case = {case: table for case, _, table in stats}

    def value_of(e):
        return by_case[e.case][e.output][e.stat]
    return expect.check(scenario.expectations, value_of)


def _summary(scenario, info, axes, points, peaks, stats):
    s = common_summary(scenario, info)
    s["input_hold"] = scenario.input_hold
    s["ground_motion"] = dict(scenario.motion_info)
    s["records"] = {r.name: dict(r.info, step_s=r.step, stop_time_s=r.stop_time,
                                 steps=int(round(r.stop_time / r.step)))
                    for r in scenario.suite}
    s["axes"] = [{"name": a.name, "values": a.values, "spacing": "log" if a.log else "linear"}
                 for a in axes]
    s["statistics_definitions"] = dict(SUITE_STATISTICS, design=DESIGN_TEXT,
                                       peaks="max |output| of each run, from the FMU's running "
                                             "peaks where it tracks the output (every "
                                             "communication point and substep), else over "
                                             "every communication point")
    if not axes:  # per case: every record's peaks and their statistics
        for case, _, table in stats:
            entry = s["cases"][case]
            entry["peaks"] = {p.values[0]: {o: peaks[p.index][j]
                                            for j, o in enumerate(scenario.outputs)}
                              for p in points if p.case == case}
            entry["statistics"] = table
    else:
        s["statistics"] = [{"case": case, "point": dict(zip([a.name for a in axes], values)),
                            "statistics": table} for case, values, table in stats]
    return s


# ----------------------------------------------------------------------------------------------
# Files
# ----------------------------------------------------------------------------------------------

def _number(v):
    return "" if v is None else repr(float(v))


def suite_csv(scenario, axes, points, peaks):
    """One row per run: case, record, sweep values, the record's scale factor and PGA as run,
    the peaks."""
    records = {r.name: r.info for r in scenario.suite}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["case", "record"] + [a.name for a in axes] +
               ["scale factor", "PGA [m/s2]"] +
               [f"{sweep._value_name(o)} [{unit_of(o)}]" for o in scenario.outputs])
    for p in points:
        rec = records[p.values[0]]
        w.writerow([p.case, p.values[0]] + [_number(v) if isinstance(v, float) else v
                                            for v in p.values[1:]] +
                   [_number(rec["scale_factor"]), _number(rec["pga_m_s2"])] +
                   [_number(v) for v in peaks[p.index]])
    return buf.getvalue()


def statistics_csv(scenario, axes, stats):
    """One row per case (x sweep point) x output: the statistics of its records' peaks."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["case"] + [a.name for a in axes] + ["output", "unit", "records"] +
               list(COLUMNS))
    for case, values, table in stats:
        for o in scenario.outputs:
            st = table[o]
            w.writerow([case] + [_number(v) if isinstance(v, float) else v for v in values] +
                       [o, unit_of(o), st["records"]] + [_number(st[c]) for c in COLUMNS])
    return buf.getvalue()


class Suite(ManyRuns):
    """A record suite (the driver's protocol): every record x case (x sweep point) on the
    executor (isofmu.engine.executor), suite.csv and suite_statistics.csv sorted by run, the
    figure, summary.json."""

    PARTIAL, FILES, UNIT, COUNT = PARTIAL, FILES, "run", "runs"

    def __init__(self, scenario, fmu, options):
        self.scenario, self.fmu, self.options = scenario, fmu, options
        axes, sweep_expect = (sweep.axes_of(scenario) if scenario.sweep is not None
                              else ([], []))
        if sweep_expect:
            raise ScenarioError(f"{scenario.path}: [[sweep.expect]] is not available over a "
                                "suite (each point has statistics, not one peak)")
        sweep.check_options(options)
        total = (math.prod(len(a.values) for a in axes) * len(scenario.cases)
                 * len(scenario.suite))
        if total > sweep.MAX_POINTS:
            raise ScenarioError(f"{scenario.path}: {total} runs ({len(scenario.suite)} records x "
                                f"{len(scenario.cases)} case(s)" +
                                "".join(f" x {len(a.values)}" for a in axes) +
                                f"): at most {sweep.MAX_POINTS} per suite")
        self.axes = axes
        self.points = points_of(scenario, axes)
        self.engine = choose_engine(options.engine or "auto", options.workers,
                                    options.scheduler or (options.client is not None))
        self.info = fmu_info(fmu)
        self.motions = motions_of(scenario)
        self.log_axes = [sweep.Axis("record", [r.name for r in scenario.suite], False)] + axes
        self.fp = fingerprint(self.log_axes, self.points, self.motions, scenario.outputs,
                              scenario.input_hold, self.info["guid"], engine=self.engine[0])

    def compute(self, out_dir):
        scenario = self.scenario
        r = sweep.Result(*self.run_points(out_dir, sweep._header(self.log_axes,
                                                                 scenario.outputs)))
        r.stats = statistics(scenario, self.axes, self.points, r.peaks)
        return r

    def summary(self, r):
        scenario, points = self.scenario, self.points
        summary = _summary(scenario, self.info, self.axes, points, r.peaks, r.stats)
        summary.update(
            runs=len(points), computed_now=len(r.todo), resumed=len(points) - len(r.todo),
            engine=self.engine[0], engine_choice=self.engine[1],
            executor=self.executor(r.workers),
            wall_time_s=r.wall,
            expectations=check_expectations(scenario, r.stats) if not self.axes else [],
            files=self.names(), fingerprint=self.fp)
        return summary

    def write(self, folder, r, summary):
        scenario, axes = self.scenario, self.axes
        return [write_text(folder / "suite.csv", suite_csv(scenario, axes, self.points,
                                                           r.peaks)),
                write_text(folder / "suite_statistics.csv",
                           statistics_csv(scenario, axes, r.stats))]

    def draw(self, folder, r, summary):
        return figures.suite(folder, self.scenario, self.axes, self.points, r.peaks, r.stats,
                             {o: label(o) for o in self.scenario.outputs})

    @staticmethod
    def table(s):
        return format_summary(s)


def label(output):
    """('peak absolute equipment acceleration', 'm/s²'): the output's name in words, with what
    the interface table says it is measured against (absolute, relative to the ground)."""
    if output in engineering.SWEEP_METRICS:
        return ("floor PSa at the equipment period (broadened)",
                unit_of(output).replace("s2", "s²"))
    var = next(v for v in OUTPUTS if v.name == output)
    body, quantity = output.rsplit(".", 1)
    what = f"{body.replace('_', ' ')} {quantity.replace('_', ' ')}"
    if "absolute" in var.description:
        what = "absolute " + what
    elif "relative to the ground" in var.description:
        what += " relative to the ground"
    return f"peak {what}", unit_of(output).replace("s2", "s²")


# ----------------------------------------------------------------------------------------------
# Terminal
# ----------------------------------------------------------------------------------------------

def format_summary(s):
    if s.get("already_complete"):
        return (f"suite {s['scenario']} is complete: its {s['runs']} runs were run and "
                f"published before (fingerprint {s['fingerprint']}); nothing rerun")
    n = len(s["records"])
    lines = [f"suite {s['scenario']}: {n} records x {len(s['cases'])} case(s)"
             + "".join(f" x {len(a['values'])} {a['name']}" for a in s["axes"]) +
             f" = {s['runs']} runs ({s['computed_now']} run now, {s['resumed']} resumed) in "
             f"{s['wall_time_s']:.2f} s on {s['executor']}",
             f"design value: {DESIGN_TEXT}"]
    head = f"{'case':18s} {'output':24s} {'unit':5s}" + "".join(
        f" {c if c != 'lognormal_median' else 'ln median':>10s}" for c in COLUMNS)
    if not s["axes"]:
        lines.append(head)
        for case, entry in s["cases"].items():
            for o, st in entry["statistics"].items():
                lines.append(f"{case:18s} {o:24s} {unit_of(o):5s}" + "".join(
                    f" {st[c]:10.4g}" if st[c] is not None else f" {'-':>10s}"
                    for c in COLUMNS))
    else:
        lines.append("statistics per sweep point: suite_statistics.csv")
    return "\n".join(lines + expect.table_lines(s["expectations"]))


"""``isofmu sweep``: a scenario run over a grid of parameter values, in parallel.

Every point is a full FMU run. Local worker processes each instantiate the FMU once and reset it
between points (fmpy's efficient-loop pattern); ``--scheduler`` runs the same points on a Dask
distributed cluster, with the FMU file shipped to the workers. Finished points are appended to
``sweep.partial.csv`` as they complete, so an interrupted sweep keeps them and ``--resume``
skips them; the final ``sweep.csv`` is written sorted by point, so it is the same whatever the
executor.
"""

import csv
from dataclasses import dataclass
import io
import itertools
import math

import numpy as np

from ..analysis import model
from ..engine.choice import choose_engine
from ..engine.executor import MAX_WORKERS, WORKERS_PER_CPU, Point, fingerprint, row
from ..inputs.checker import Checker, flatten
from ..inputs.motion import step_inputs
from ..inputs.parameters import (DERIVED, MODEL_KEYS, PARAMETERS, model_layer,
                                 resolve_parameters)
from ..inputs.scenario import ScenarioError
from ..fmu.structure_interface import OUTPUT_NAMES
from ..packaging.fmufile import fmu_info
from ..results import engineering
from ..results.engineering import unit_of
from ..results.output import write_text
from . import expect
from .protocol import ManyRuns

PARTIAL = "sweep.partial.csv"
FILES = ["sweep.csv", "sweep.svg", "sweep.png", "summary.json"]
#: Most points of one sweep (grid points times cases): beyond this the grid, its rows and its
#: results would take minutes to set up and gigabytes to hold before the first point runs.
MAX_POINTS = 100_000


@dataclass
class Axis:
    name: str
    values: list
    log: bool


# ----------------------------------------------------------------------------------------------
# Definition
# ----------------------------------------------------------------------------------------------

SWEEP_EXPECT_STATS = {"argmax", "max", "first_crossing"}


def axes_of(scenario):
    """The [sweep] table: parameter name -> list, or {spacing = log/linear, from, to, count}."""
    chk = Checker(scenario.path)
    table = flatten(dict(scenario.sweep or {}), keep=_is_axis_spec)
    if not table:
        raise chk.error("[sweep]", "missing: a sweep needs at least one parameter")
    expect = table.pop("expect", [])
    axes = []
    for name, spec in table.items():
        where = f"[sweep] {name}"
        if name not in MODEL_KEYS:
            chk.keys({name: 0}, "[sweep]", MODEL_KEYS)
        if isinstance(spec, dict):
            chk.keys(spec, where, {"from", "to", "count", "spacing"},
                     required=("from", "to", "count"))
            var = PARAMETERS.get(name)
            if var is not None and var.type != "Real":
                raise chk.error(where, "a {from, to, count} range needs a real-valued "
                                f"parameter; give {name} a list of values")
            spacing = chk.string(spec, where, "spacing", "linear", choices={"log", "linear"})
            lo = chk.number(spec, where, "from", positive=spacing == "log")
            hi = chk.number(spec, where, "to", positive=spacing == "log")
            count = chk.integer(spec, where, "count", 2, minimum=1, maximum=MAX_POINTS)
            if hi < lo:
                raise chk.error(f"{where} to = {hi!r}", f"must not be below from = {lo!r}")
            values = (np.geomspace(lo, hi, count) if spacing == "log"
                      else np.linspace(lo, hi, count)).tolist()
            axes.append(Axis(name, values, spacing == "log"))
        elif isinstance(spec, list) and spec:
            values = [model_layer(chk, {name: v}, where)[name] for v in spec]
            axes.append(Axis(name, values, False))
        else:
            raise chk.error(f"{where} = {spec!r}", "expected a list of values or a table "
                            "{from, to, count, spacing}")
    names = {a.name for a in axes}
    for derived, direct in DERIVED.items():
        if derived in names and direct in names:
            raise chk.error("[sweep]", f'give "{derived}" or "{direct}", not both (both set '
                            f"{direct})")
    total = math.prod(len(a.values) for a in axes) * len(scenario.cases)
    if total > MAX_POINTS:
        raise chk.error("[sweep]", f"{total} points ({' x '.join(str(len(a.values)) for a in axes)}"
                        f" x {len(scenario.cases)} case(s)): at most {MAX_POINTS} per sweep")
    return axes, _sweep_expectations(chk, scenario, axes, expect)


def _is_axis_spec(name, table):
    """TOML dotted keys nest: equipment.frequency_ratio = {from = ...} arrives as
    {"equipment": {"frequency_ratio": {...}}}; flattening stops at an axis specification (and
    at the [[sweep.expect]] tables)."""
    return bool({"from", "to", "count", "spacing"} & set(table)) or name == "expect"


def _sweep_expectations(chk, scenario, axes, raw):
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list):
        raise chk.error(f"[sweep] expect = {raw!r}", "expectations must be written as "
                        "[[sweep.expect]] tables")
    out = []
    for i, e in enumerate(raw, start=1):
        where = f"[[sweep.expect]] #{i}"
        if not isinstance(e, dict):
            raise chk.error(where, "expected a table")
        chk.keys(e, where, {"case", "output", "stat", "other", "min", "max", "why"},
                 required=("output", "stat"))
        stat = chk.string(e, where, "stat", choices=SWEEP_EXPECT_STATS)
        if len(axes) != 1:
            raise chk.error(where, f"stat {stat!r} needs a sweep over one parameter")
        case = chk.string(e, where, "case", scenario.cases[0].name)
        if case not in {c.name for c in scenario.cases}:
            raise chk.error(f"{where} case = {case!r}", "no such case")
        output = chk.string(e, where, "output")
        if output not in scenario.outputs:
            raise chk.error(f"{where} output = {output!r}", "is not in [simulation] outputs")
        other = None
        if stat == "first_crossing":
            other = chk.string(e, where, "other")
            if other not in scenario.outputs:
                raise chk.error(f"{where} other = {other!r}", "is not in [simulation] outputs")
        if "min" not in e and "max" not in e:
            raise chk.error(where, 'give "min", "max" or both')
        out.append({"case": case, "output": output, "stat": stat, "other": other,
                    "min": chk.number(e, where, "min") if "min" in e else -math.inf,
                    "max": chk.number(e, where, "max") if "max" in e else math.inf,
                    "why": chk.string(e, where, "why", "")})
    return out


def points_of(scenario, axes):
    """Every (grid point, case), with its parameters resolved and validated up front."""
    chk = Checker(scenario.path)
    points = []
    grid = list(itertools.product(*[a.values for a in axes]))
    for case in scenario.cases:
        for values in grid:
            layer = {a.name: v for a, v in zip(axes, values)}
            where = "[sweep] point " + ", ".join(f"{k} = {v:.6g}" if isinstance(v, float)
                                                 else f"{k} = {v!r}" for k, v in layer.items())
            params, _ = resolve_parameters(chk, [("[case]", case.overrides), (where, layer)])
            points.append(Point(len(points), case.name, tuple(values), params))
    return points


# ----------------------------------------------------------------------------------------------
# Results
# ----------------------------------------------------------------------------------------------

def _header(axes, outputs):
    return (["point", "case"] + [a.name for a in axes] +
            [f"{_value_name(o)} [{unit_of(o)}]" for o in outputs])


def _value_name(output):
    return output if output in engineering.SWEEP_METRICS else f"peak {output}"


def findings(scenario, axes, points, peaks):
    """For a one-parameter sweep: where each output peaks, and the first crossing of the
    equipment curve with the structure's; the design quantities of eq. 22.13/22.26."""
    out = {}
    if len(axes) != 1:
        return out
    for case in scenario.cases:
        idx = [p.index for p in points if p.case == case.name]
        x = np.array([points[i].values[0] for i in idx], dtype=float)
        y = {o: np.array([peaks[i][j] for i in idx]) for j, o in enumerate(scenario.outputs)}
        entry = {}
        for o in scenario.outputs:
            k = int(np.argmax(y[o]))
            entry[o] = {"argmax": float(x[k]), "max": float(y[o][k])}
        out[case.name] = entry
        if axes[0].name == "equipment.frequency_ratio":
            p = points[idx[0]].params
            entry["critical_frequency_ratio"] = model.calculated(p)["critical_frequency_ratio"]
            entry["tuning_frequency_ratio"] = model.tuning_frequency_ratio(p)
            if {"equipment.acceleration", "structure.acceleration"} <= set(y):
                entry["equipment_below_structure_up_to"] = first_crossing(
                    x, y["equipment.acceleration"], y["structure.acceleration"], axes[0].log)
    return out


def first_crossing(x, y, other, log):
    """Smallest x where y - other changes sign (interpolated linearly, in log x if log)."""
    d = y - other
    for i in range(len(x) - 1):
        if d[i] == 0:
            return float(x[i])
        if d[i] * d[i + 1] < 0:
            u = [math.log(x[i]), math.log(x[i + 1])] if log else [x[i], x[i + 1]]
            f = d[i] / (d[i] - d[i + 1])
            v = u[0] + f * (u[1] - u[0])
            return float(math.exp(v) if log else v)
    return None


def check(expectations, axes, points, peaks, outputs):
    rows = []
    for e in expectations:
        idx = [p.index for p in points if p.case == e["case"]]
        x = np.array([points[i].values[0] for i in idx], dtype=float)
        y = np.array([peaks[i][outputs.index(e["output"])] for i in idx])
        if e["stat"] == "argmax":
            value = float(x[int(np.argmax(y))])
        elif e["stat"] == "max":
            value = float(np.max(y))
        else:
            other = np.array([peaks[i][outputs.index(e["other"])] for i in idx])
            value = first_crossing(x, y, other, axes[0].log)
        passed = value is not None and e["min"] <= value <= e["max"]
        rows.append(dict(e, value=value, passed=bool(passed)))
    return rows


def fixed_base_peaks(scenario, case):
    """max |output| of every FMU output of the scenario with the case's own parameters (the
    swept ones at their unswept values) on a fixed base: the dashed reference of the sweep
    figure.
    One run of the kernel's stepper in Python (a few ms: the run is a few thousand steps)."""
    from ..fmu import kernel, model as fmu_model
    p = dict(case.params, fixed_base=True)
    n = int(round(scenario.stop_time / scenario.step))
    rows = np.asarray(step_inputs(scenario.motion, np.arange(n) * scenario.step,
                                  scenario.input_hold)).reshape(n, -1).tolist()
    step = fmu_model.Model(p).stepper(scenario.step)
    buf, top = [0.0] * kernel.N_OUTPUTS, np.zeros(kernel.N_OUTPUTS)
    index = {name: i for i, name in enumerate(OUTPUT_NAMES)}
    for inputs in rows:
        step(buf, 0, inputs[0], inputs[1] if len(inputs) > 1 else 0.0)
        top = np.maximum(top, np.abs(buf))
    return {o: float(top[index[o]]) for o in scenario.outputs if o in index}


def plot(scenario, axes, points, peaks, found, out_dir):
    """The figure of the sweep (isofmu.results.figures.sweep): the peaks over the first axis, a
    curve
    per output, case and value of the other axes; one axis per unit. The dashed fixed-base
    reference is the same output's peak with a fixed base at the case's own parameters, for
    the outputs the swept parameters do not belong to (an equipment parameter swept: the
    structure's line is the equipment's rigid limit, ω_e >> ω_s, Fig. 22.14's right end)."""
    from ..results import figures
    from ..results.units import body, name
    first, outputs = axes[0], scenario.outputs
    others = list(itertools.product(*[a.values for a in axes[1:]])) or [()]
    curves = []
    for c, case in enumerate(scenario.cases):
        for r, rest in enumerate(others):
            sel = [p for p in points if p.case == case.name and tuple(p.values[1:]) == rest]
            x = [p.values[0] for p in sel]
            for j, o in enumerate(outputs):
                text = name(o) if len(scenario.cases) == 1 else f"{case.name}: {name(o)}"
                if rest:
                    text += " (" + ", ".join(f"{a.name} = {v:g}" for a, v in
                                             zip(axes[1:], rest)) + ")"
                curves.append((o, text, x, [peaks[p.index][j] for p in sel],
                               c * len(others) + r))
    swept = {a.name.split(".")[0] for a in axes}
    references = []
    for case in scenario.cases:
        if case.params["fixed_base"]:
            continue
        fixed = fixed_base_peaks(scenario, case)
        for o in outputs:
            if o.split(".")[0] in swept or not fixed.get(o):  # a sweep value has none
                continue
            text = f"fixed base: {body(o).lower()}"
            if o == "structure.acceleration" and "equipment" in swept:
                text += " (= the equipment's rigid limit)"
            elif o == "base.acceleration":
                text += " = ground (PGA)"
            if len(scenario.cases) > 1:
                text = f"{case.name}, {text}"
            references.append((fixed[o], unit_of(o), text, o))
    entry = next(iter(found.values()), {})
    vlines = [(entry[key], f"{text} = {entry[key]:.3f}", style)
              for key, style, text in (("critical_frequency_ratio", "--",
                                        "critical ratio (eq. 22.26)"),
                                       ("tuning_frequency_ratio", ":",
                                        r"tuning $\omega_1/\omega_s$ (eq. 22.13)"))
              if key in entry]
    markers = []
    crossing = entry.get("equipment_below_structure_up_to")
    if crossing is not None and len(scenario.cases) == 1 and len(axes) == 1:
        sel = [p for p in points if p.case == scenario.cases[0].name]
        ys = np.interp(math.log(crossing) if first.log else crossing,
                       [math.log(p.values[0]) if first.log else p.values[0] for p in sel],
                       [peaks[p.index][outputs.index("structure.acceleration")] for p in sel])
        markers.append((crossing, float(ys), "m/s2",
                        f"equipment drops below structure at {crossing:.3f}"))
    ratio = first.name == "equipment.frequency_ratio"
    x_label = r"Equipment frequency ratio $\omega_e/\omega_s$" if ratio else first.name
    over = r"$\omega_e/\omega_s$" if ratio and len(axes) == 1 else \
        ", ".join(a.name for a in axes)
    return figures.sweep(out_dir, over, x_label, first.log, curves,
                         {o: unit_of(o) for o in outputs}, vlines, markers, references,
                         scenario.description or scenario.name, scenario.report_units)


class Result:
    """The values of every point {index: values}, the points run now, the local workers used,
    the wall time in s."""

    def __init__(self, peaks, todo, workers, wall):
        self.peaks, self.todo, self.workers, self.wall = peaks, todo, workers, wall


def check_options(options):
    """--workers within what the machine takes."""
    if options.workers is not None and options.workers > MAX_WORKERS:
        raise ScenarioError(f"--workers {options.workers}: at most {MAX_WORKERS} on this "
                            f"machine ({WORKERS_PER_CPU} per CPU)")


class Sweep(ManyRuns):
    """``isofmu sweep`` (the driver's protocol): every point of the grid x case, on the
    executor (isofmu.engine.executor), sweep.csv sorted by point, the figure, summary.json."""

    PARTIAL, FILES, UNIT, COUNT = PARTIAL, FILES, "point", "points"

    def __init__(self, scenario, fmu, options):
        if scenario.frequency_response is not None:
            raise ScenarioError(f"{scenario.path}: [sweep] works on time-history scenarios, "
                                "not on a [frequency_response]")
        self.scenario, self.fmu, self.options = scenario, fmu, options
        self.axes, self.expectations = axes_of(scenario)
        check_options(options)
        self.points = points_of(scenario, self.axes)
        self.engine = choose_engine(options.engine or "auto", options.workers,
                                    options.scheduler or (options.client is not None))
        self.info = fmu_info(fmu)
        self.n = int(round(scenario.stop_time / scenario.step))
        accel = step_inputs(scenario.motion, np.arange(self.n) * scenario.step,
                            scenario.input_hold)
        self.motions = [(accel, scenario.step)]
        self.fp = fingerprint(self.axes, self.points, self.motions, scenario.outputs,
                              scenario.input_hold, self.info["guid"], scenario.spectra,
                              self.engine[0])

    def compute(self, out_dir):
        return Result(*self.run_points(out_dir, _header(self.axes, self.scenario.outputs)))

    def summary(self, r):
        scenario, axes, points = self.scenario, self.axes, self.points
        return {
            "scenario": scenario.name, "file": str(scenario.path), "fmu": self.info,
            "axes": [{"name": a.name, "values": a.values,
                      "spacing": "log" if a.log else "linear"} for a in axes],
            "cases": [c.name for c in scenario.cases], "outputs": scenario.outputs,
            "points": len(points), "computed_now": len(r.todo),
            "resumed": len(points) - len(r.todo),
            "engine": self.engine[0], "engine_choice": self.engine[1],
            "executor": self.executor(r.workers),
            "wall_time_s": r.wall, "steps_per_point": self.n, "step_s": scenario.step,
            "input_hold": scenario.input_hold,
            "ground_motion": scenario.motion_info,
            "findings": findings(scenario, axes, points, r.peaks),
            "expectations": check(self.expectations, axes, points, r.peaks, scenario.outputs),
            "files": self.names(), "fingerprint": self.fp,
        }

    def write(self, folder, r, summary):
        """sweep.csv, sorted by point (the same whatever the executor)."""
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(_header(self.axes, self.scenario.outputs))
        for p in self.points:
            writer.writerow(row(p, r.peaks[p.index]))
        return [write_text(folder / "sweep.csv", buf.getvalue())]

    def draw(self, folder, r, summary):
        return plot(self.scenario, self.axes, self.points, r.peaks, summary["findings"], folder)

    @staticmethod
    def table(s):
        return format_summary(s)


def format_summary(s):
    if s.get("already_complete"):
        return (f"sweep {s['scenario']} is complete: its {s['points']} points were run and "
                f"published before (fingerprint {s['fingerprint']}); nothing rerun")
    lines = [f"sweep {s['scenario']}: {s['points']} points ({s['computed_now']} run now, "
             f"{s['resumed']} resumed) in {s['wall_time_s']:.2f} s on {s['executor']}"]
    for case, entry in s["findings"].items():
        for o in s["outputs"]:
            lines.append(f"  {case}: {o} is largest ({entry[o]['max']:.4g} "
                         f"{unit_of(o)}) at {s['axes'][0]['name']} = "
                         f"{entry[o]['argmax']:.4g}")
        for key in ("critical_frequency_ratio", "tuning_frequency_ratio",
                    "equipment_below_structure_up_to"):
            if key in entry and entry[key] is not None:
                lines.append(f"  {case}: {key.replace('_', ' ')} = {entry[key]:.4f}")
    return "\n".join(lines + expect.table_lines(s["expectations"]))

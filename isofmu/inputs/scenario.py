"""Scenario files (TOML): parsing and validation into a ``Scenario`` ready to run.

Every problem raises ``ScenarioError`` with one line naming the file, the table/key and the
value; nothing is run before the whole file has been checked. The schema is documented in
``scenarios/README.md``.
"""

import difflib
import math
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import paths
from ..analysis import spectra
from ..analysis.model import OUTPUT_UNITS, PEAK_OUTPUTS
from ..results import engineering, figures, units
from ..results.stats import SUITE_STATISTICS
from . import motion
from .checker import Checker, ScenarioError  # noqa: F401 (ScenarioError: the API)
from .files import MissingFile, UnreadableFile, read_bytes
from .ground_motion import (MAX_SAMPLES, SuiteRecord, ground_motion, run_length, scaling_text,
                            suite_motions)
from .parameters import model_layer, resolve_parameters
from .records import Record

DEFAULT_SCENARIO = paths.SCENARIOS / "elcentro_isolated_vs_fixed.toml"
DEFAULT_OUTPUTS = ["equipment.acceleration", "structure.acceleration", "base.acceleration",
                   "base.displacement"]
@dataclass
class Case:
    name: str
    params: dict        # every FMU parameter, by FMU name
    overrides: dict     # the keys as the scenario gave them (model + case), for the summary


@dataclass
class Expectation:
    case: str
    output: str
    stat: str
    low: float
    high: float
    after: float
    why: str


@dataclass
class FrequencyResponse:
    frequencies: np.ndarray   # rad/s
    amplitude: float          # m/s2
    settle: float             # s before measuring
    measure: float            # s of steady state fitted
    points_per_period: int
    max_step: float


@dataclass
class Scenario:
    path: Path
    name: str
    description: str
    cases: list
    outputs: list
    step: float
    stop_time: float
    motion: Record = None
    motion_info: dict = field(default_factory=dict)
    expectations: list = field(default_factory=list)
    frequency_response: FrequencyResponse = None
    sweep: dict = None        # the raw [sweep] table; isofmu.studies.sweep validates it
    input_hold: str = "linear"  # motion.HOLDS: the input's shape over a communication step
    spectra: "SpectraSettings" = None  # [spectra]: the response spectra of a time history
    warnings: list = field(default_factory=list)  # one line each, said on stderr by load
    #: [report] units: what people read (isofmu.results.units)
    report_units: units.Units = units.DEFAULT
    #: [report] figures: which figures are written (isofmu.results.figures.MODES)
    figures: str = figures.DEFAULT_MODE
    #: a record suite ([ground_motion] records): one SuiteRecord per file, run by
    # isofmu.studies.suite;
    #: motion is then None and step, stop_time 0 (each record has its own)
    suite: list = None
    #: [design]: the isolation engineer's study of the suite (isofmu.inputs.design, run by
    #: isofmu.studies.design)
    design: object = None
    #: [ida]: an incremental dynamic analysis of the suite (isofmu.inputs.ida, run by
    #: isofmu.studies.ida)
    ida: object = None


# ----------------------------------------------------------------------------------------------
# The whole file
# ----------------------------------------------------------------------------------------------
# Response spectra
# ----------------------------------------------------------------------------------------------

@dataclass
class SpectraSettings:
    dampings: list
    periods: np.ndarray
    broadening: float


SPECTRA_KEYS = {"damping", "periods", "broadening"}
PERIOD_RANGE_KEYS = {"min", "max", "count"}


def _period(chk, table, where, key, default=None):
    """A period in s within spectra.PERIOD_LIMITS (why there: its comment)."""
    value = chk.number(table, where, key, default, positive=True)
    why = spectra.period_problem(value)
    if why is not None:
        raise chk.error(f"{where} {key} = {table.get(key, value)!r}", why)
    return value


def _short(values, n=6):
    """A long list in a message: its first entries and how many there are."""
    return repr(values) if len(values) <= n else f"[{', '.join(map(repr, values[:n]))}, ...] " \
        f"({len(values)} entries)"


def spectra_settings(chk, table):
    """[spectra]: damping = [0.05] (ratios in (0, 1)), periods = {min = 0.01, max = 10,
    count = 200} (log-spaced) or a list of periods in s, broadening = 0.15 (ASCE 4)."""
    where = "[spectra]"
    chk.keys(table, where, SPECTRA_KEYS)
    damping = table.get("damping", list(spectra.DEFAULT_DAMPING))
    if not isinstance(damping, list) or not damping:
        raise chk.error(f"{where} damping = {damping!r}", "expected a non-empty list of "
                        "damping ratios, e.g. [0.02, 0.05]")
    for i, value in enumerate(damping):
        zeta = chk.number({"damping": value}, where, "damping")
        if not 0.0 <= zeta < 1.0:
            raise chk.error(f"{where} damping[{i}] = {value!r}", "must be in [0, 1) "
                            "(an underdamped oscillator)")
    periods = table.get("periods", {})
    if isinstance(periods, dict):
        pw = f"{where} periods"
        chk.keys(periods, pw, PERIOD_RANGE_KEYS)
        lo = _period(chk, periods, pw, "min", spectra.DEFAULT_PERIODS[0])
        hi = _period(chk, periods, pw, "max", spectra.DEFAULT_PERIODS[1])
        count = chk.integer(periods, pw, "count", spectra.DEFAULT_PERIODS[2], minimum=2,
                            maximum=spectra.MAX_PERIODS)
        if hi <= lo:
            raise chk.error(f"{pw} max = {hi!r}", f"must be greater than min = {lo!r}")
        grid = spectra.default_periods(lo, hi, count)
    elif isinstance(periods, list) and periods:
        if len(periods) > spectra.MAX_PERIODS:
            raise chk.error(f"{where} periods", f"{len(periods)} periods: at most "
                            f"{spectra.MAX_PERIODS}")
        grid = np.array([_period(chk, {"periods": v}, where, "periods") for v in periods])
        if np.any(np.diff(grid) <= 0):
            raise chk.error(f"{where} periods = {_short(periods)}", "must increase")
    else:
        raise chk.error(f"{where} periods = {periods!r}", "expected {min, max, count} or a "
                        "non-empty list of periods in s")
    broadening = chk.number(table, where, "broadening", spectra.BROADENING, minimum=0.0)
    if broadening >= 1.0:
        raise chk.error(f"{where} broadening = {broadening!r}", "must be below 1 (a "
                        "fraction of the period, 0.15 = +-15 %)")
    return SpectraSettings([float(d) for d in damping], grid, broadening)


# ----------------------------------------------------------------------------------------------

TOP_KEYS = {"scenario", "model", "ground_motion", "simulation", "case", "expect",
            "frequency_response", "sweep", "spectra", "report", "design", "ida"}
SIMULATION_KEYS = {"stop_time", "step", "integrator", "substeps", "outputs", "input_hold",
                   "resample"}
EXPECT_KEYS = {"case", "output", "stat", "min", "max", "after", "why"}
STATS = {"peak", "peak_time", "rms", "steady_amplitude", "transmissibility_max_error"}


def _say(line):
    print(f"isofmu: warning: {line}", file=sys.stderr)


def load(path, warn=_say):
    """Parse and validate a scenario file; its warnings (``Scenario.warnings``: a record's
    implausible PGA, a shifted time column) are each given to ``warn`` once the whole file is
    valid, so a refused file gives its one error line only."""
    path = Path(path)
    data = _read_toml(path)
    try:
        scenario = _load(path, data)
    except RecursionError:  # a value nested thousands deep, in a message's repr or a walk
        raise ScenarioError(f"{path}: tables or keys nested too deeply") from None
    for line in scenario.warnings:
        if warn is not None:
            warn(line)
    return scenario


def _load(path, data):
    chk = Checker(path)
    chk.keys(data, "top level", TOP_KEYS)
    name, description = _meta(chk, data, path)
    model = model_layer(chk, chk.table(data, "top level", "model"), "[model]")
    sim = chk.table(data, "top level", "simulation")
    chk.keys(sim, "[simulation]", SIMULATION_KEYS)
    sim_params = model_layer(chk, {k: sim[k] for k in ("integrator", "substeps") if k in sim},
                             "[simulation]")
    outputs = _outputs(chk, sim)
    cases = _cases(chk, data, [("[simulation]", sim_params), ("[model]", model)])
    if "frequency_response" in data:
        scenario = _frequency_response_scenario(chk, data, path, name, description, cases,
                                                outputs)
    else:
        scenario = _time_history_scenario(chk, data, sim, path, name, description, cases,
                                          outputs)
    scenario.input_hold = chk.string(sim, "[simulation]", "input_hold", "linear",
                                     choices=set(motion.HOLDS))
    if "sweep" in data:
        scenario.sweep = chk.table(data, "top level", "sweep")
    if scenario.motion is not None or scenario.suite is not None:
        scenario.spectra = spectra_settings(chk, chk.table(data, "top level", "spectra", {}))
    if "design" in data:
        from . import design
        scenario.design = design.settings(chk, data["design"], scenario)
    if "ida" in data:
        from . import ida
        scenario.ida = ida.settings(chk, data["ida"], scenario)
    scenario.expectations = _expectations(chk, data, scenario)
    report = chk.table(data, "top level", "report")
    scenario.report_units = units.parse(chk, report)
    scenario.figures = chk.string(report, "[report]", "figures", figures.DEFAULT_MODE,
                                  choices=set(figures.MODES))
    if scenario.motion is not None:
        scenario.warnings = list(scenario.motion.warnings)
    for rec in scenario.suite or ():
        scenario.warnings += rec.motion.warnings
    return scenario


#: a scenario file is a page of TOML; one beyond this is not one (issue 20: /dev/zero as the
#: scenario was read until memory ran out)
MAX_SCENARIO_BYTES = 4 * 2**20


def _read_toml(path):
    try:
        # utf-8-sig: a BOM (Windows editors write one) is not TOML but means nothing
        return tomllib.loads(read_bytes(path, MAX_SCENARIO_BYTES, "scenario file")
                             .decode("utf-8-sig"))
    except MissingFile:
        raise ScenarioError(f"{path}: no such scenario file") from None
    except UnreadableFile as err:
        raise ScenarioError(f"{path}: {err}") from None
    except UnicodeDecodeError as err:
        raise ScenarioError(f"{path}: cannot be read ({err})") from None
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{path}: invalid TOML: {err}") from None
    except RecursionError:
        raise ScenarioError(f"{path}: invalid TOML: arrays or tables nested too deeply") from None


def _meta(chk, data, path):
    """(name, description) of the [scenario] table; the name becomes the results folder."""
    meta = chk.table(data, "top level", "scenario")
    chk.keys(meta, "[scenario]", {"name", "description"})
    if "name" in meta:
        name = chk.string(meta, "[scenario]", "name")
        if not _folder_name_ok(name):
            raise chk.error(f"[scenario] name = {name!r}", "must be usable as a folder name")
    else:  # from the file name: '.hidden.toml' gives 'hidden'
        name = path.stem.lstrip(".")
        if not _folder_name_ok(name):
            raise chk.error("[scenario]", f"the file name {path.name!r} gives no usable "
                            "results folder name; set [scenario] name")
    return name, chk.string(meta, "[scenario]", "description", "")


def _folder_name_ok(name):
    """A results folder name: not empty, no path separators, wildcards, control characters
    (NUL made mkdir raise) and not hidden ('.', '..', '.x')."""
    return bool(name) and name.isprintable() and not name.startswith(".") and \
        not any(c in name for c in '/\\:*?"<>|')


def _did_you_mean(output):
    close = difflib.get_close_matches(output, sorted(OUTPUT_UNITS) +
                                      sorted(engineering.SWEEP_METRICS), n=1)
    return f' (did you mean "{close[0]}"?)' if close else ""


def _outputs(chk, sim):
    outputs = sim.get("outputs", DEFAULT_OUTPUTS)
    if not (isinstance(outputs, list) and outputs and all(isinstance(o, str) for o in outputs)):
        raise chk.error(f"[simulation] outputs = {outputs!r}", "expected a list of output names")
    for i, o in enumerate(outputs):
        if o not in OUTPUT_UNITS and o not in engineering.SWEEP_METRICS:
            raise chk.error("[simulation] outputs", f'unknown output "{o}"{_did_you_mean(o)}')
        # twice would be a CSV column and a figure twice (issue 20); it also bounds the list
        if o in outputs[:i]:
            raise chk.error("[simulation] outputs", f'"{o}" is listed twice')
    return list(outputs)


def _cases(chk, data, layers):
    """The [[case]] tables (one default case if there are none), each resolved over the
    [simulation] and [model] ``layers``."""
    raw_cases = data.get("case", [{"name": "default"}])
    if not isinstance(raw_cases, list) or not all(isinstance(c, dict) for c in raw_cases):
        raise chk.error("[[case]]", "cases must be written as [[case]] tables")
    if not raw_cases:
        raise chk.error("case = []", "give at least one [[case]] (or none: one default case)")
    cases, seen = [], set()
    for i, raw in enumerate(raw_cases, start=1):
        raw = dict(raw)
        where = f"[[case]] #{i}"
        if "name" not in raw:
            raise chk.error(where, 'missing required key "name"')
        cname = chk.string(raw, where, "name")
        if cname in seen:
            raise chk.error(f"{where} name = {cname!r}", "duplicate case name")
        seen.add(cname)
        where = f'[[case]] "{cname}"'
        raw.pop("name")
        raw.pop("description", None)
        layer = model_layer(chk, raw, where)
        params, merged = resolve_parameters(chk, layers + [(where, layer)])
        cases.append(Case(cname, params, merged))
    return cases


def _frequency_response_scenario(chk, data, path, name, description, cases, outputs):
    fr = frequency_response(chk, chk.table(data, "top level", "frequency_response"))
    if "ground_motion" in data:
        raise chk.error("[ground_motion]", "a [frequency_response] scenario makes its own "
                        "harmonic motions; remove [ground_motion]")
    peaks = [o for o in outputs if o in PEAK_OUTPUTS]
    if peaks:
        raise chk.error("[simulation] outputs", f"{peaks[0]} has no steady-state amplitude; "
                        "a [frequency_response] takes the displacements, velocities, "
                        "accelerations and forces")
    return Scenario(path, name, description, cases, outputs, step=0.0,
                    stop_time=fr.settle + fr.measure, frequency_response=fr)


def _time_history_scenario(chk, data, sim, path, name, description, cases, outputs):
    if "ground_motion" not in data:
        raise chk.error("top level", "missing [ground_motion] table")
    table = chk.table(data, "top level", "ground_motion")
    if "records" in table:
        return _suite_scenario(chk, table, sim, path, name, description, cases, outputs)
    rec, info, pad = ground_motion(chk, table, cases)
    rec, step, stop = run_length(chk, sim, rec, info, pad)
    return Scenario(path, name, description, cases, outputs, step, stop, rec, info)


def _suite_scenario(chk, table, sim, path, name, description, cases, outputs):
    """A scenario over a record suite: every record with its own step and stop time (the
    [simulation] ones if given, checked against each record)."""
    motions, pad = suite_motions(chk, table, cases)
    suite = []
    for label, rec, info in motions:
        rec, step, stop = run_length(chk, sim, rec, info, pad, f" {label}")
        suite.append(SuiteRecord(label, rec, info, step, stop))
    entries = table["records"]
    info = {"type": "suite", "records": [r.name for r in suite],
            "entries": [entries] if isinstance(entries, str) else list(entries),
            "scaling": scaling_text(table), "pad_zeros": pad}
    return Scenario(path, name, description, cases, outputs, 0.0, 0.0, None, info, suite=suite)


def _expectations(chk, data, scenario):
    """The [[expect]] tables; a statistic the scenario's study cannot give is refused here,
    not after the run, so a refused scenario runs and writes nothing."""
    raw_expect = data.get("expect", [])
    if isinstance(raw_expect, dict):
        raw_expect = [raw_expect]
    if not isinstance(raw_expect, list) or not all(isinstance(e, dict) for e in raw_expect):
        raise chk.error("[[expect]]", "expectations must be written as [[expect]] tables")
    return [_expectation(chk, f"[[expect]] #{i}", e, scenario)
            for i, e in enumerate(raw_expect, start=1)]


def _expectation(chk, where, e, scenario):
    fr = scenario.frequency_response
    names = [c.name for c in scenario.cases]
    chk.keys(e, where, EXPECT_KEYS, required=("output",))
    case = chk.string(e, where, "case", names[0])
    if case not in names:
        raise chk.error(f"{where} case = {case!r}", f"no such case (cases: {sorted(names)})")
    output = chk.string(e, where, "output")
    if output not in OUTPUT_UNITS:
        raise chk.error(f"{where} output = {output!r}", f"unknown output{_did_you_mean(output)}")
    if output not in scenario.outputs:
        raise chk.error(f"{where} output = {output!r}", "is not in [simulation] outputs")
    if scenario.ida is not None:  # a fragility fit of the limit state on the output
        from .ida import expectation_stat
        stat = expectation_stat(chk, where, e, scenario)
    elif scenario.suite is not None:  # a statistic over the suite's per-record peaks
        stat = chk.string(e, where, "stat", "mean", choices=set(SUITE_STATISTICS))
        if "after" in e:
            raise chk.error(f"{where} after = {e['after']!r}", "a suite's expectations are "
                            "statistics of whole-run peaks; remove after")
        if scenario.sweep is not None:
            raise chk.error(where, "a suite over a [sweep] has no [[expect]]; use one of "
                            "the sweep's points as a suite scenario of its own")
    else:
        stat = chk.string(e, where, "stat", "peak", choices=STATS)
    if fr is not None and stat != "transmissibility_max_error":
        raise chk.error(f"{where} stat = {stat!r}", "a [frequency_response] scenario "
                        "supports 'transmissibility_max_error' only")
    if fr is None and stat == "transmissibility_max_error":
        raise chk.error(f"{where} stat = {stat!r}", "needs a [frequency_response]")
    if stat == "steady_amplitude" and "frequency_rad_s" not in scenario.motion_info:
        raise chk.error(f"{where} stat = {stat!r}", "needs a harmonic [ground_motion]")
    if ("min" not in e) and ("max" not in e):
        raise chk.error(where, 'give "min", "max" or both')
    low = chk.number(e, where, "min", -math.inf) if "min" in e else -math.inf
    high = chk.number(e, where, "max", math.inf) if "max" in e else math.inf
    if low > high:
        raise chk.error(f"{where} min = {low!r}", f"is above max = {high!r}")
    after = chk.number(e, where, "after", 0.0, minimum=0.0)
    why = chk.string(e, where, "why", "")
    return Expectation(case, output, stat, low, high, after, why)


def harmonic_steps(fr, omega):
    """Steps of a frequency-response run at omega: points_per_period a period, at most
    max_step long, a whole number of them over settle + measure. Inf if the period is too
    short for a float step (what scenario.load refuses)."""
    duration = fr.settle + fr.measure
    h = min(fr.max_step, 2 * math.pi / omega / fr.points_per_period)
    if not h > 0 or not math.isfinite(duration / h):
        return math.inf
    return max(int(math.ceil(duration / h)), 1)


def frequency_response(chk, table):
    where = "[frequency_response]"
    chk.keys(table, where, {"frequencies", "amplitude", "settle", "measure",
                            "points_per_period", "max_step"}, required=("frequencies",))
    freqs = table["frequencies"]
    if isinstance(freqs, dict):
        fw = f"{where[:-1]}.frequencies]"
        chk.keys(freqs, fw, {"from", "to", "count", "spacing"}, required=("from", "to", "count"))
        lo = chk.number(freqs, fw, "from", positive=True)
        hi = chk.number(freqs, fw, "to", positive=True)
        count = chk.integer(freqs, fw, "count", 2, minimum=2, maximum=MAX_SAMPLES)
        spacing = chk.string(freqs, fw, "spacing", "log", choices={"log", "linear"})
        if hi <= lo:
            raise chk.error(f"{fw} to = {hi!r}", f"must be above from = {lo!r}")
        values = np.geomspace(lo, hi, count) if spacing == "log" else np.linspace(lo, hi, count)
    elif isinstance(freqs, list) and freqs:
        values = np.array([chk.number({"frequencies": f}, where, "frequencies", positive=True)
                           for f in freqs])
    else:
        raise chk.error(f"{where} frequencies = {freqs!r}",
                        "expected a list of rad/s or a table {from, to, count, spacing}")
    fr = FrequencyResponse(
        values, chk.number(table, where, "amplitude", 1.0, positive=True),
        chk.number(table, where, "settle", 150.0, positive=True),
        chk.number(table, where, "measure", 10.0, positive=True),
        chk.integer(table, where, "points_per_period", 50, minimum=8, maximum=MAX_SAMPLES),
        chk.number(table, where, "max_step", 0.02, positive=True))
    duration = fr.settle + fr.measure
    for omega in values:  # the steps of each run, as the study makes them
        steps = harmonic_steps(fr, float(omega))
        if not steps <= MAX_SAMPLES:
            raise chk.error(f"{where} frequencies",
                            f"the run at {float(omega)!r} rad/s needs {steps:.3g} steps "
                            f"(settle + measure = {duration!r} s); at most {MAX_SAMPLES:,} are "
                            "supported")
    return fr

"""The ``[ida]`` table of a scenario (issue 23): an incremental dynamic analysis of the suite's
records. The intensity measure (PSa at a period and damping, or PGA), the stripes (the
intensity levels every record is scaled to), the limit states (an output and its capacity)
and the fragility fit's bootstrap. Checked whole before anything runs; every problem is one
ScenarioError line naming the file, the key and the value. The study that runs it is
isofmu.studies.ida.

    [ida]
    intensity = "PSa"                # or "PGA"
    period = 2.5                     # s (PSa only)
    damping = 0.05                   # of the PSa oscillator (default 0.05)
    levels = { min = "0.05 g", max = "1.0 g", count = 20 }   # or a list ["0.1 g", 1.5, ...]
    # or, instead of levels, per record hunt-and-fill (Vamvatsikos & Cornell 2002, 2004):
    # method = "hunt"
    # hunt = { start = "0.05 g", step = "0.05 g", growth = 1.5, tolerance = "0.01 g",
    #          max_runs = 12 }
    [[ida.limit_state]]
    output = "equipment.acceleration"
    capacity = "0.5 g"               # in the output's unit, or an acceleration with a unit
    [ida.fragility]
    bootstrap = 500                  # draws of the records with replacement
    confidence = 0.90
    seed = 1
"""

from dataclasses import dataclass, field

import numpy as np

from ..fmu.constants import GRAVITY as G
from ..results.engineering import SWEEP_METRICS, unit_of
from .ground_motion import MAX_ACCELERATION, pga_target, require_suite_to_scale

KEYS = {"intensity", "period", "damping", "levels", "limit_state", "fragility", "method",
        "hunt"}
METHODS = {"stripes", "hunt"}
HUNT_KEYS = {"start", "step", "growth", "tolerance", "max_runs"}
#: the most runs hunt-and-fill spends on one record and case
MAX_HUNT_RUNS = 200
INTENSITIES = {"psa": "PSa", "pga": "PGA"}
LEVEL_KEYS = {"min", "max", "count", "spacing"}
LIMIT_KEYS = {"name", "output", "capacity"}
FRAGILITY_KEYS = {"bootstrap", "confidence", "seed"}
#: the most stripes (each is a run of every record and case)
MAX_LEVELS = 1000
MAX_BOOTSTRAP = 100_000
#: an [[expect]] of an IDA: the median (m/s2) or dispersion of a fit (Baker 2015's closed form
#: "ida" or the stripes' maximum likelihood "msa") of the first limit state on its output
EXPECT_STATS = {"ida_median", "ida_dispersion", "msa_median", "msa_dispersion"}


@dataclass
class LimitState:
    name: str
    output: str
    capacity: float     # in the output's SI unit (isofmu.results.engineering.unit_of)


@dataclass
class HuntSettings:
    """Hunt-and-fill (isofmu.analysis.hunt_fill): the first intensity, the first step of the
    hunt and its growth factor, the fill's tolerance (the bracket's width), the run budget."""
    start: float        # m/s2
    step: float         # m/s2
    growth: float       # each hunt step this many times the one before (>= 1)
    tolerance: float    # m/s2
    max_runs: int       # per record and case


@dataclass
class IdaSettings:
    intensity: str      # "PSa" or "PGA"
    period: float       # s (PSa)
    damping: float
    levels: list        # m/s2, increasing
    limit_states: list = field(default_factory=list)
    bootstrap: int = 500
    confidence: float = 0.90
    seed: int = 1
    method: str = "stripes"
    hunt: object = None  # HuntSettings where method = "hunt"

    def describe(self):
        """The intensity measure in words."""
        if self.intensity == "PGA":
            return "PGA"
        return f"PSa(T = {self.period:.4g} s, zeta = {self.damping:.4g})"


def settings(chk, table, scenario):
    """The [ida] table of ``scenario`` (a suite: the records it scales)."""
    where = "[ida]"
    if not isinstance(table, dict):
        raise chk.error(where, "must be a table")
    method = chk.string(table, where, "method", "stripes", choices=METHODS)
    chk.keys(table, where, KEYS, required=("levels", "limit_state") if method == "stripes"
             else ("hunt", "limit_state"))
    other = "hunt" if method == "stripes" else "levels"
    if other in table:
        raise chk.error(f"{where} {other}", f'is not for method = "{method}"; remove it')
    require_suite_to_scale(chk, where, scenario, "an IDA", "its [ida] levels")
    for other in ("sweep", "design"):
        if getattr(scenario, other, None) is not None:
            raise chk.error(f"[{other}]", "an [ida] study runs its own stripes; remove "
                            f"[{other}]")
    kind = chk.string(table, where, "intensity", "PSa")
    if kind.lower() not in INTENSITIES:
        raise chk.error(f"{where} intensity = {kind!r}", 'expected "PSa" or "PGA"')
    kind = INTENSITIES[kind.lower()]
    period = damping = 0.0
    if kind == "PSa":
        period = chk.number(table, where, "period", positive=True)
        damping = chk.number(table, where, "damping", 0.05, minimum=0.0)
        if damping >= 1.0:
            raise chk.error(f"{where} damping = {damping!r}", "must be below 1 (a fraction of "
                            "critical)")
    else:
        for key in ("period", "damping"):
            if key in table:
                raise chk.error(f"{where} {key}", 'is for intensity = "PSa" only')
    if method == "hunt":
        s = IdaSettings(kind, period, damping, [], method=method,
                        hunt=_hunt(chk, table, where))
    else:
        s = IdaSettings(kind, period, damping, _levels(chk, table, where))
    s.limit_states = _limit_states(chk, table["limit_state"], scenario)
    frag = chk.table(table, where, "fragility", {})
    fw = "[ida.fragility]"
    chk.keys(frag, fw, FRAGILITY_KEYS)
    s.bootstrap = chk.integer(frag, fw, "bootstrap", 500, minimum=0, maximum=MAX_BOOTSTRAP)
    s.confidence = chk.number(frag, fw, "confidence", 0.90, positive=True)
    if s.confidence >= 1.0:
        raise chk.error(f"{fw} confidence = {s.confidence!r}", "must be below 1, e.g. 0.90")
    s.seed = chk.integer(frag, fw, "seed", 1, minimum=0)
    return s


#: the hunt's step grows at most this much a run (Vamvatsikos & Cornell grow it by a few tens of
#: per cent; 10 already passes any capacity in a few runs)
MAX_GROWTH = 10.0


def _hunt(chk, table, where):
    at = f"{where} hunt"
    raw = chk.table(table, where, "hunt", {})
    chk.keys(raw, at, HUNT_KEYS, required=("start", "step", "tolerance"))
    start = _acceleration(chk, raw, at, "start")
    step = _acceleration(chk, raw, at, "step")
    growth = chk.number(raw, at, "growth", 1.0, positive=True)
    if not 1.0 <= growth <= MAX_GROWTH:
        raise chk.error(f"{at} growth = {growth!r}", f"must be from 1 to {MAX_GROWTH:g} (each "
                        "hunt step this many times the one before)")
    tolerance = _acceleration(chk, raw, at, "tolerance")
    max_runs = chk.integer(raw, at, "max_runs", 20, minimum=2, maximum=MAX_HUNT_RUNS)
    return HuntSettings(start, step, growth, tolerance, max_runs)


def expectation_stat(chk, where, e, scenario):
    """The stat of an [[expect]] of an IDA scenario (EXPECT_STATS), whose output must carry a
    limit state."""
    stat = chk.string(e, where, "stat", None, choices=EXPECT_STATS)
    if "after" in e:
        raise chk.error(f"{where} after = {e['after']!r}", "an IDA's expectations are of its "
                        "fragility fits; remove after")
    if not any(ls.output == e["output"] for ls in scenario.ida.limit_states):
        raise chk.error(f"{where} output = {e['output']!r}", "has no [[ida.limit_state]]")
    if scenario.ida.method == "hunt" and stat.startswith("msa"):
        raise chk.error(f"{where} stat = {stat!r}", 'hunt-and-fill has no stripes to fit; '
                        'use "ida_median" or "ida_dispersion"')
    return stat


def _acceleration(chk, table, where, key):
    """A positive acceleration in m/s2: a number or a string with a unit ("0.4 g"), at most
    ground_motion.MAX_ACCELERATION (the bound every scaled record keeps)."""
    value, at = pga_target(chk, table, where, key)
    if value > MAX_ACCELERATION:
        raise chk.error(at, f"must be at most {MAX_ACCELERATION:.0e} m/s2 "
                        f"({MAX_ACCELERATION / G:.3g} g)")
    return value


def _levels(chk, table, where):
    raw = table["levels"]
    at = f"{where} levels"
    if isinstance(raw, list):
        if not raw:
            raise chk.error(f"{at} = []", "expected at least one level")
        levels = [_acceleration(chk, {"level": v}, f"{at}[{i}]", "level")
                  for i, v in enumerate(raw)]
    elif isinstance(raw, dict):
        chk.keys(raw, at, LEVEL_KEYS, required=("min", "max", "count"))
        lo = _acceleration(chk, raw, at, "min")
        hi = _acceleration(chk, raw, at, "max")
        count = chk.integer(raw, at, "count", None, minimum=1, maximum=MAX_LEVELS)
        spacing = chk.string(raw, at, "spacing", "linear", choices={"linear", "log"})
        if not hi > lo and count > 1:
            raise chk.error(f"{at} max = {raw['max']!r}", f"must exceed min = {raw['min']!r}")
        levels = list(np.geomspace(lo, hi, count) if spacing == "log" else
                      np.linspace(lo, hi, count)) if count > 1 else [lo]
        levels = [float(v) for v in levels]
    else:
        raise chk.error(f"{at} = {raw!r}", 'expected a list of accelerations or a table '
                        '{ min = "0.05 g", max = "1 g", count = 20 }')
    if len(levels) > MAX_LEVELS:
        raise chk.error(at, f"{len(levels)} levels: at most {MAX_LEVELS}")
    if any(b <= a for a, b in zip(levels, levels[1:])):
        raise chk.error(f"{at} = {raw!r}", "must increase strictly")
    return levels


def _limit_states(chk, raw, scenario):
    where = "[[ida.limit_state]]"
    if isinstance(raw, dict):
        raw = [raw]
    if not isinstance(raw, list) or not raw or not all(isinstance(x, dict) for x in raw):
        raise chk.error(where, 'expected one or more tables { output = "...", capacity = ... }')
    out, names = [], set()
    for k, table in enumerate(raw):
        at = f"{where} {k + 1}"
        chk.keys(table, at, LIMIT_KEYS, required=("output", "capacity"))
        output = chk.string(table, at, "output")
        if output in SWEEP_METRICS or output not in scenario.outputs:
            peaks = ", ".join(o for o in scenario.outputs if o not in SWEEP_METRICS)
            raise chk.error(f"{at} output = {output!r}", "must be a peak output of "
                            f"[simulation] outputs ({peaks})")
        cap = table["capacity"]
        if isinstance(cap, str) and unit_of(output) == "m/s2":
            capacity = _acceleration(chk, table, at, "capacity")
        else:
            capacity = chk.number(table, at, "capacity", positive=True)
        name = chk.string(table, at, "name", f"{output} > {_shown(capacity, output)}")
        if name in names:
            raise chk.error(f"{at} name = {name!r}", "is given twice")
        names.add(name)
        out.append(LimitState(name, output, float(capacity)))
    return out


def _shown(value, output):
    unit = unit_of(output)
    if unit == "m/s2":
        return f"{value / G:.4g} g"
    return f"{value:.4g} {unit}"


def record_intensity(s, rec):
    """The intensity measure of one record as the suite holds it (m/s2): PGA, or PSa of the
    oscillator (isofmu.analysis.spectra, the record linear between samples)."""
    if s.intensity == "PGA":
        return float(rec.pga)
    from ..analysis import spectra
    return float(spectra.response_spectra(rec.accel, rec.dt, [s.period],
                                          [s.damping]).psa[0, 0])


"""The ``[design]`` table of a scenario (issue 22): the code, its target spectrum, the suite's
scaling rule and period range, the property modification factors of the bounding analysis,
the moat clearance and the equipment's checks. Checked whole before anything runs; every
problem is one ScenarioError line naming the file, the key and the value. The study that runs
it is isofmu.studies.design."""

import math
import re
from dataclasses import dataclass, field

from ..analysis import codes
from ..fmu import laws
from ..fmu.constants import GRAVITY as G
from .ground_motion import find_file, pga_target, require_suite_to_scale, search_folders

KEYS = {"code", "spectrum", "scaling", "bounding", "clearance", "equipment"}
CODES = ("asce7-16", "ec8")
ASCE_KEYS = {"S_MS", "S_M1", "S_DS", "S_D1", "S_S", "S_1", "F_a", "F_v", "T_L"}
EC8_KEYS = {"type", "ground", "a_gR", "importance", "importance_class"}
FILE_KEYS = {"file", "units"}
#: EN 1998-1 §4.2.5 recommended importance factors of the classes I .. IV
IMPORTANCE = {"I": 0.8, "II": 1.0, "III": 1.2, "IV": 1.4}
SCALING_KEYS = {"method", "range", "range_s", "ratio", "periods", "zero_period"}
EQUIPMENT_KEYS = {"a_p", "R_p", "I_p", "z_over_h", "S_DS", "acceleration_limit",
                  "demand_limit"}
#: the most periods of the scaling grid
MAX_PERIODS = 2000

#: each code's rule for the suite's scaling: the range (multiples of the isolated period: the
#: low end of the upper-bound case's, the high end of the lower-bound case's), the ratio, the
#: least records, whether the mean PGA must reach a_g S, the clause
RULES = {
    "asce7-16": {
        "range": (0.75, 1.25), "ratio": 1.0, "records": 7, "zero_period": False,
        "clause": "ASCE/SEI 7-16 §17.3 (recalled, not checked against the printed standard): "
                  "at least 7 pairs of MCE_R motions scaled with one factor a pair so that the "
                  "average of their SRSS spectra does not fall below the target from 0.75 T_M "
                  "(upper-bound properties) to 1.25 T_M (lower-bound properties)",
        "period": "T_M"},
    "ec8": {
        "range": (0.2, 2.0), "ratio": 0.9, "records": 3, "zero_period": True,
        "clause": "EN 1998-1 §3.2.3.1.2(4): at least 3 accelerograms; the mean of their "
                  "zero-period ordinates at least a_g S; in 0.2 T_1 .. 2 T_1 no value of their "
                  "mean 5 % spectrum below 90 % of the elastic spectrum (T_1: the isolated "
                  "period T_eff, §10)",
        "period": "T_eff"},
}
SINGLE_COMPONENT = ("The codes scale pairs of horizontal components (their SRSS or maximum-"
                    "direction spectra); this model has one horizontal direction, so the tool "
                    "scales single components and applies the ratio to the mean of their own "
                    "5 % spectra. A 1.0 x SRSS rule is about 0.71 x a single-component rule "
                    "for components alike, so this is the stricter reading.")


@dataclass
class DesignSettings:
    code: str
    target: object                 # codes.Asce7, codes.Ec8 or codes.UserSpectrum
    method: str
    range_multiples: tuple = None  # (low, high) of the isolated period, or
    range_s: tuple = None          # (low, high) in s
    ratio: float = 1.0
    periods: int = 100
    zero_period: bool = False
    bounding: dict = field(default_factory=dict)   # property -> (lambda_min, lambda_max)
    clearance: float = None        # m
    equipment: dict = None
    rule: dict = None

    def describe(self):
        return {"code": self.code, "spectrum": self.target.describe(),
                "scaling": {"method": self.method, "ratio": self.ratio,
                            "range": ({"multiples_of": self.rule["period"],
                                       "low": self.range_multiples[0],
                                       "high": self.range_multiples[1]}
                                      if self.range_multiples else
                                      {"seconds": list(self.range_s)}),
                            "periods": self.periods, "zero_period": self.zero_period,
                            "records_required": self.rule["records"],
                            "clause": self.rule["clause"],
                            "single_component": SINGLE_COMPONENT},
                "bounding": {k: list(v) for k, v in self.bounding.items()},
                "clearance_m": self.clearance, "equipment": self.equipment}


def settings(chk, table, scenario):
    """The [design] table of ``scenario`` (a suite: the records are what it scales)."""
    where = "[design]"
    if not isinstance(table, dict):
        raise chk.error(where, "must be a table")
    chk.keys(table, where, KEYS, required=("code", "spectrum"))
    require_suite_to_scale(chk, where, scenario, "a design study", "its [design] scaling")
    if scenario.sweep is not None:
        raise chk.error("[sweep]", "a [design] study runs its own cases (nominal, lower and "
                        "upper bound); remove [sweep]")
    for case in scenario.cases:
        if case.params["fixed_base"]:
            raise chk.error(f'[[case]] "{case.name}" fixed_base = true', "a design study is of "
                            "the isolation system: every case needs its bearings")
    code = chk.string(table, where, "code", choices=set(CODES))
    rule = RULES[code]
    target = _spectrum(chk, chk.table(table, where, "spectrum"), code)
    s = DesignSettings(code, target, "uniform", rule=rule)
    _scaling(chk, chk.table(table, where, "scaling"), s, rule)
    s.bounding = _bounding(chk, chk.table(table, where, "bounding"), scenario)
    if "clearance" in table:
        s.clearance = _length(chk, table, where, "clearance")
    if "equipment" in table:
        s.equipment = _equipment(chk, chk.table(table, where, "equipment"), target)
    return s


def _spectrum(chk, spec, code):
    where = "[design.spectrum]"
    if "file" in spec:
        chk.keys(spec, where, FILE_KEYS)
        return _user_spectrum(chk, spec, where)
    if code == "asce7-16":
        chk.keys(spec, where, ASCE_KEYS | FILE_KEYS, required=("T_L",))
        return _asce(chk, spec, where)
    chk.keys(spec, where, EC8_KEYS | FILE_KEYS, required=("type", "ground", "a_gR"))
    kind = spec["type"]
    if kind not in (1, 2) or isinstance(kind, bool):
        raise chk.error(f"{where} type = {kind!r}", "must be 1 (M_s > 5.5) or 2 (M_s <= 5.5), "
                        "EN 1998-1 §3.2.2.2(2)")
    ground = chk.string(spec, where, "ground", choices=set(codes.EC8_TABLES[1]))
    a_gr, _ = pga_target(chk, spec, where, "a_gR")
    if "importance" in spec and "importance_class" in spec:
        raise chk.error(where, 'give "importance" (gamma_I) or "importance_class", not both')
    if "importance_class" in spec:
        importance = IMPORTANCE[chk.string(spec, where, "importance_class",
                                           choices=set(IMPORTANCE))]
    else:
        importance = chk.number(spec, where, "importance", 1.0, positive=True)
    return codes.Ec8(kind, ground, a_gr / G, importance)


def _asce(chk, spec, where):
    t_l = chk.number(spec, where, "T_L", positive=True)
    given = [pair for pair in (("S_MS", "S_M1"), ("S_DS", "S_D1"), ("S_S", "S_1"))
             if any(k in spec for k in pair)]
    if len(given) != 1:
        raise chk.error(where, "give one pair: S_MS and S_M1 (MCE_R), S_DS and S_D1 (design) "
                        "or S_S, S_1 with F_a, F_v (mapped, eqs. 11.4-1 and 11.4-2)")
    a, b = given[0]
    x = chk.number(spec, where, a, positive=True)
    y = chk.number(spec, where, b, positive=True)
    if a == "S_S":
        x *= chk.number(spec, where, "F_a", positive=True)  # eq. 11.4-1
        y *= chk.number(spec, where, "F_v", positive=True)  # eq. 11.4-2
    elif "F_a" in spec or "F_v" in spec:
        raise chk.error(where, "F_a and F_v go with S_S and S_1 only")
    return codes.Asce7.from_design(x, y, t_l) if a == "S_DS" else codes.Asce7(x, y, t_l)


_NUMBER = re.compile(r"^[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?$")


def _user_spectrum(chk, spec, where):
    """A CSV of (period s, PSa): an optional header line, then two numbers a line (comma,
    semicolon or blanks), periods increasing; ``units`` of the PSa: "g" (default) or "m/s2"."""
    name = chk.string(spec, where, "file")
    units = chk.string(spec, where, "units", "g", choices={"g", "m/s2"})
    at = f"{where} file = {name!r}"
    path = find_file(chk.path, name)
    if path is None:
        folders = ", ".join(str(f) for f in search_folders(chk.path))
        raise chk.error(at, f"no such file in any of the folders searched: {folders}")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise chk.error(at, f"cannot be read ({getattr(err, 'strerror', None) or err})") \
            from None
    periods, values = [], []
    for n, line in enumerate(text.splitlines(), start=1):
        cells = [c for c in re.split(r"[,;\s]+", line.strip()) if c]
        if not cells:
            continue
        if not all(_NUMBER.match(c) for c in cells):
            if not periods and n == 1:
                continue  # the header
            raise chk.error(at, f"line {n}: {line.strip()[:60]!r} is not two numbers")
        if len(cells) != 2:
            raise chk.error(at, f"line {n}: expected period and PSa, got {len(cells)} values")
        t, sa = float(cells[0]), float(cells[1])
        if not (math.isfinite(t) and math.isfinite(sa) and t > 0 and sa > 0):
            raise chk.error(at, f"line {n}: period and PSa must be positive and finite")
        if periods and t <= periods[-1]:
            raise chk.error(at, f"line {n}: the periods must increase ({t:g} s after "
                            f"{periods[-1]:g} s)")
        periods.append(t)
        values.append(sa if units == "g" else sa / G)
    if len(periods) < 2:
        raise chk.error(at, "needs at least two (period, PSa) points")
    return codes.UserSpectrum(tuple(periods), tuple(values), str(path))


def _scaling(chk, table, s, rule):
    where = "[design.scaling]"
    chk.keys(table, where, SCALING_KEYS)
    s.method = chk.string(table, where, "method", "uniform", choices={"uniform", "shape",
                                                                     "each"})
    if "range" in table and "range_s" in table:
        raise chk.error(where, 'give "range" (multiples of the isolated period) or "range_s" '
                        "(seconds), not both")
    key = "range_s" if "range_s" in table else "range"
    pair = table.get(key, list(rule["range"]))
    if not (isinstance(pair, list) and len(pair) == 2):
        raise chk.error(f"{where} {key} = {pair!r}", "expected [low, high]")
    lo = chk.number({key: pair[0]}, where, key, positive=True)
    hi = chk.number({key: pair[1]}, where, key, positive=True)
    if hi <= lo:
        raise chk.error(f"{where} {key} = {pair!r}", "the high end must be above the low end")
    if key == "range_s":
        s.range_s = (lo, hi)
    else:
        s.range_multiples = (lo, hi)
    s.ratio = chk.number(table, where, "ratio", rule["ratio"], positive=True)
    s.periods = chk.integer(table, where, "periods", 100, minimum=2, maximum=MAX_PERIODS)
    zero = table.get("zero_period", rule["zero_period"] and isinstance(s.target, codes.Ec8))
    if not isinstance(zero, bool):
        raise chk.error(f"{where} zero_period = {zero!r}", "expected true or false")
    if zero and not isinstance(s.target, codes.Ec8):
        raise chk.error(f"{where} zero_period = true", "the zero-period rule (mean PGA >= "
                        "a_g S) needs an EN 1998-1 spectrum")
    s.zero_period = zero


def _bounding(chk, table, scenario):
    """{property: (lambda_min, lambda_max)}: 0 < min <= 1 <= max, each property one that every
    case's bearing law has (laws.Law.properties)."""
    where = "[design.bounding]"
    chk.keys(table, where, set(laws.PROPERTIES))
    out = {}
    for key, pair in table.items():
        at = f"{where} {key} = {pair!r}"
        if not (isinstance(pair, list) and len(pair) == 2):
            raise chk.error(at, "expected [lambda_min, lambda_max]")
        lo = chk.number({key: pair[0]}, where, key, positive=True)
        hi = chk.number({key: pair[1]}, where, key, positive=True)
        if not lo <= 1.0 <= hi:
            raise chk.error(at, "needs lambda_min <= 1 <= lambda_max (ASCE 7-16 §17.2.8.4)")
        for case in scenario.cases:
            law = laws.law_of(case.params)
            if key not in law.properties:
                raise chk.error(at, f'case "{case.name}" has the {law.name} bearing, which has '
                                f"no {key} (it has {', '.join(law.properties)})")
        out[key] = (lo, hi)
    return out


def _length(chk, table, where, key):
    """A length in m: a number, or a string "0.45 m", "450 mm", "45 cm"."""
    value = table[key]
    if isinstance(value, str):
        m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*(m|cm|mm)\s*", value)
        if not m or not float(m.group(1)) > 0:
            raise chk.error(f"{where} {key} = {value!r}", 'expected a positive length, e.g. '
                            '0.45 (m) or "450 mm"')
        return float(m.group(1)) * {"m": 1.0, "cm": 0.01, "mm": 0.001}[m.group(2)]
    return chk.number(table, where, key, positive=True)


def _equipment(chk, table, target):
    """ASCE 7-16 ch. 13's inputs (a_p, R_p, I_p, z/h; S_DS from an ASCE 7 spectrum or given)
    and the equipment's own limits (m/s2 or with a unit)."""
    where = "[design.equipment]"
    chk.keys(table, where, EQUIPMENT_KEYS)
    out = {"a_p": chk.number(table, where, "a_p", 1.0, positive=True),
           "R_p": chk.number(table, where, "R_p", 2.5, positive=True),
           "I_p": chk.number(table, where, "I_p", 1.0, positive=True),
           "z_over_h": chk.number(table, where, "z_over_h", 1.0, minimum=0.0)}
    if out["z_over_h"] > 1.0:
        raise chk.error(f"{where} z_over_h = {out['z_over_h']!r}", "must be in [0, 1] "
                        "(z/h of ASCE 7-16 eq. 13.3-1)")
    if "S_DS" in table:
        out["S_DS"] = chk.number(table, where, "S_DS", positive=True)
    elif isinstance(target, codes.Asce7):
        out["S_DS"] = target.S_DS
    else:
        out["S_DS"] = None  # F_p needs S_DS: an EN 1998-1 or user spectrum does not give it
    for key in ("acceleration_limit", "demand_limit"):
        out[key] = pga_target(chk, table, where, key)[0] if key in table else None
    return out

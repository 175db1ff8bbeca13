"""Units and names for people: what tables, figures and the report show, where the FMU, the
CSVs and summary.json stay SI (the interface table's units).

A scenario may choose display units per quantity,

    [report]
    units = { acceleration = "g", force = "kN", length = "mm" }

and everything a person reads (the terminal table, the figures, report.html) converts to them;
nothing written for programs does (CSVs and summary.json stay SI). Without it: SI, forces in kN
(``DEFAULT``). The quantity of a value is found from its SI unit (m/s2 is an
acceleration, N a force, m a length, m/s a velocity), so every output, new ones included, gets
its display unit without being listed here.
"""

import math
from dataclasses import dataclass, field

from ..fmu.constants import GRAVITY as G

#: quantity -> its SI unit (as the interface table writes it) and the display units offered,
#: each with the factor from SI to it
QUANTITIES = {
    "acceleration": ("m/s2", {"m/s2": 1.0, "g": 1.0 / G, "cm/s2": 100.0}),
    "force": ("N", {"N": 1.0, "kN": 1e-3, "MN": 1e-6}),
    "length": ("m", {"m": 1.0, "cm": 100.0, "mm": 1000.0}),
    "velocity": ("m/s", {"m/s": 1.0, "cm/s": 100.0, "mm/s": 1000.0}),
}
#: SI unit -> quantity
QUANTITY_OF = {si: q for q, (si, _) in QUANTITIES.items()}
#: how units are printed for people (the interface table's ASCII spelling otherwise)
PRETTY = {"m/s2": "m/s²", "cm/s2": "cm/s²", "m/s3": "m/s³", "N.s/m": "N·s/m", "1": ""}
#: significant digits of every number shown to people (tables, figures, report): one rounding
DIGITS = 5


@dataclass(frozen=True)
class Units:
    """The display unit chosen per quantity (SI where none was chosen)."""
    chosen: dict = field(default_factory=dict)

    def unit(self, si):
        """Display unit of a value whose SI unit is ``si`` (unchanged if not a known one)."""
        q = QUANTITY_OF.get(si)
        return self.chosen.get(q, si) if q else si

    def factor(self, si):
        q = QUANTITY_OF.get(si)
        return QUANTITIES[q][1][self.unit(si)] if q else 1.0

    def convert(self, value, si):
        """``value`` (SI, a number or a numpy array) in the display unit."""
        return value * self.factor(si)

    def pretty(self, si):
        u = self.unit(si)
        return PRETTY.get(u, u)

    def text(self, value, si, digits=DIGITS):
        """'1.9498 m/s²': the value converted and rounded as everywhere else."""
        u = self.pretty(si)
        return f"{number(self.convert(value, si), digits)}{' ' + u if u else ''}"

    def as_dict(self):
        """Every quantity's display unit, for summary.json (``[report] units``)."""
        return {q: self.chosen.get(q, si) for q, (si, _) in QUANTITIES.items()}


SI = Units()
#: what people read unless [report] units says otherwise: SI, but forces in kN (the
#: Handbook's building has base shears of 10^5-10^6 N)
DEFAULT = Units({"force": "kN"})


def from_dict(d):
    """The Units of ``as_dict()`` (summary.json), unknown entries ignored (a summary of an
    older or newer version still renders); SI if there are none."""
    if not isinstance(d, dict):
        return SI
    return Units({q: u for q, u in d.items() if q in QUANTITIES and u in QUANTITIES[q][1]})


def parse(chk, table):
    """The [report] table of a scenario (``chk``: isofmu.inputs.checker.Checker of its file) ->
    Units;
    a bad key or unit is one line naming file, key and value."""
    chk.keys(table, "[report]", {"units", "figures"})  # figures: isofmu.inputs.scenario
    units = table.get("units", {})
    if not isinstance(units, dict):
        raise chk.error(f"[report] units = {units!r}", "expected a table, e.g. { acceleration "
                        '= "g", force = "kN" }')
    chk.keys(units, "[report] units", set(QUANTITIES))
    chosen = dict(DEFAULT.chosen)
    for q, (_, offered) in QUANTITIES.items():
        if q in units:
            chosen[q] = chk.string(units, "[report] units", q, choices=set(offered))
    return Units(chosen)


def number(value, digits=DIGITS):
    """``value`` rounded to ``digits`` significant digits, trailing zeros dropped as %g does
    (3.417, 0.5, 2538): fixed notation from 1e-3 to 1e5, else scientific (5.9082e+05); 0 as
    '0', non-finite as '—'."""
    if value is None or not math.isfinite(value):
        return "—"
    if value == 0:
        return "0"
    e = math.floor(math.log10(abs(float(f"{value:.{digits - 1}e}"))))  # after rounding
    if -3 <= e < 5:
        text = f"{value:.{max(digits - 1 - e, 0)}f}"
        return text.rstrip("0").rstrip(".") if "." in text else text
    return f"{value:.{digits}g}"


#: what an output's last word means for a person: the FMU's displacements and velocities are
#: relative to the ground, its accelerations absolute (eq. 22.11, interface table)
_QUANTITY_WORDS = {
    "acceleration": "absolute acceleration",
    "peak_acceleration": "peak absolute acceleration (running)",
    "displacement": "displacement relative to the ground",
    "peak_displacement": "peak displacement relative to the ground (running)",
    "velocity": "velocity relative to the ground",
    "force": "force into the foundation",
    "drift": "drift (relative to the base mat)",
    "deformation": "mounting deformation (relative to the structure)",
}
_BODIES = {"structure": "Structure", "equipment": "Equipment", "base": "Base mat",
           "bearing": "Bearing"}


def quantity(output):
    """What an output is, without its body: 'absolute acceleration', 'base shear'."""
    what = output.partition(".")[2]
    if what == "base_shear":
        return "base shear"
    return _QUANTITY_WORDS.get(what, what.replace("_", " "))


def body(output):
    """The body an output belongs to, for people: 'Structure', 'Base mat'."""
    b = output.partition(".")[0]
    return _BODIES.get(b, b.capitalize())


def name(output):
    """'Equipment absolute acceleration' for equipment.acceleration: the body and what the
    value is, relative or absolute."""
    if output.partition(".")[2] == "base_shear":
        return "Base shear (superstructure on base mat)"
    return f"{body(output)} {quantity(output)}"


def label(output, si, units=SI):
    """An axis or column label with the display unit: 'Equipment absolute acceleration [g]'."""
    u = units.pretty(si)
    return f"{name(output)} [{u}]" if u else name(output)

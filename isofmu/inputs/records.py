"""Ground-motion record readers: our CSV layout, PEER NGA ``.AT2`` files and a bare column.

Every reader returns a ``Record`` in SI units (m/s2) on a uniform time grid starting at the
first sample, or raises ``RecordError`` whose message names the file and the line.
"""

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..results import output
from .files import MissingFile, UnreadableFile, kind_problem, read_bytes

from ..fmu.constants import GRAVITY as G  # m/s2 per g: standard gravity, declared once
#: acceleration units of a record file -> factor to m/s2
ACCELERATION_UNITS = {"m/s2": 1.0, "g": G, "cm/s2": 0.01, "mm/s2": 0.001, "gal": 0.01}
CSV_HEADER = "time_s,accel_m_s2"
#: a record file may hold at most this many bytes and samples (issue 20: /dev/zero was read
#: until the OOM killer came): 4 million samples are 5.5 h at 200 Hz, 64 MiB holds them in
#: the AT2 layout (15 characters a value); the cap bounds memory (about 0.1 GB of floats)
MAX_RECORD_BYTES = 64 * 2**20
MAX_RECORD_SAMPLES = 4_000_000
#: a CSV header longer than this is no header (a column name of a megabyte)
MAX_HEADER_CHARS = 1000
#: a message quotes at most this many characters of what it refuses (middle elided)
_MESSAGE_CHARS = 1000
_DT_RTOL = 1e-6  # a sample interval may differ from the first by this much (print rounding)
#: a record's PGA outside these bounds (in g) is warned about: above, no earthquake shook the
#: ground that hard (cm/s2 read as m/s2 lands there); below, values in g labelled m/s2 or
#: cm/s2 (El Centro in g read as m/s2: 0.035 g) land there
PLAUSIBLE_PGA_G = (0.05, 5.0)
# a unit as files write it: m/s2, m/s/s, m/sec/sec, m/s^2, m/s**2, m_s2, cm/s2, mm/s2, gal, g
_UNIT = re.compile(r"^(m|cm|mm)[/_](s|sec)(?:[/_](s|sec)|\^?2|\*\*2|²)$")


def parse_unit(text):
    """The canonical acceleration unit (a key of ``ACCELERATION_UNITS``) a file or scenario
    names in any of the spellings records use, or None: one table of spellings for AT2 headers,
    CSV headers and the scenario's ``units``."""
    t = str(text).strip().rstrip(".,;:").lower().replace(" ", "")
    if t in ("g", "gal", "gals"):
        return "gal" if t.startswith("gal") else "g"
    m = _UNIT.match(t)
    return f"{m.group(1)}/s2" if m else None


def unit_names():
    """The units a message lists as accepted."""
    return "m/s2 (or m/s/s), cm/s2, mm/s2, gal, g"


def one_line(text):
    """``text`` with every character that would break or garble a one-line message (newlines,
    other control and separator characters) written as its escape sequence."""
    text = str(text)
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode("ascii")
                   for c in text)


class RecordError(ValueError):
    """A record file that cannot be read; the message is 'file:line: what is wrong' (one line)."""

    def __init__(self, path, line, message):
        where = f"{path}:{line}" if line else f"{path}"
        message = one_line(message)
        if len(message) > _MESSAGE_CHARS:  # a quoted line of a megabyte: keep both ends
            half = _MESSAGE_CHARS // 2
            message = f"{message[:half]}...{message[-half:]}"
        super().__init__(one_line(f"{where}: ") + message)

    def __reduce__(self):  # picklable although __init__ takes three arguments (sweep workers)
        return _record_error, (str(self),)


def _record_error(text):
    err = RecordError.__new__(RecordError)
    ValueError.__init__(err, text)
    return err


@dataclass
class Record:
    time: np.ndarray      # s, uniform, starting at time[0]
    accel: np.ndarray     # m/s2
    dt: float
    source: str
    units: str = "m/s2"   # units of the file
    description: str = ""
    scale: float = 1.0    # factor applied to the file's values (after unit conversion)
    notes: list = field(default_factory=list)
    #: what the file says of itself (event, date, station, component, quantity, npts)
    metadata: dict = field(default_factory=dict)
    #: notes the user must see at once (stderr), not only in summary.json
    warnings: list = field(default_factory=list)

    @property
    def duration(self):
        return float(self.time[-1] - self.time[0])

    @property
    def pga(self):
        return float(np.max(np.abs(self.accel)))

    @property
    def pga_time(self):
        """The time of the first sample at the PGA (s)."""
        return float(self.time[int(np.argmax(np.abs(self.accel)))])

    def scaled(self, factor):
        return replace(self, accel=self.accel * factor, scale=self.scale * factor,
                       notes=list(self.notes), warnings=list(self.warnings))

    def window(self, start=None, end=None):
        """The samples with start <= t <= end, time re-based to start at 0."""
        t0 = self.time[0] if start is None else start
        t1 = self.time[-1] if end is None else end
        keep = (self.time >= t0 - 1e-9 * self.dt) & (self.time <= t1 + 1e-9 * self.dt)
        if keep.sum() < 2:
            raise RecordError(self.source, 0, f"time window [{t0}, {t1}] s holds fewer than "
                              "two samples")
        t = self.time[keep]
        return replace(self, time=t - t[0], accel=self.accel[keep],
                       notes=self.notes + [f"window {t0}..{t1} s"],
                       warnings=list(self.warnings))


#: a number as records write it: Python's float() also takes '1_000', '١' (Arabic-Indic
#: digits) and surrounding whitespace, which no record format means
#: (one way to match each number: '[0-9]+\.?[0-9]*' split a run of digits two ways, and a
#: megabyte of digits ending in a letter took hours to refuse)
_NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_NON_FINITE = re.compile(r"[+-]?(?:nan|inf|infinity)", re.I)


def _number(path, lineno, text):
    text = text.strip()
    if _NON_FINITE.fullmatch(text):
        raise RecordError(path, lineno, f"value {text!r} is not finite")
    if not _NUMBER.fullmatch(text):
        raise RecordError(path, lineno, f"{text!r} is not a number")
    value = float(text)
    if not math.isfinite(value):
        raise RecordError(path, lineno, f"value {text!r} is not finite")
    return value


class _Lines(list):
    """The lines of a file, numbered as the file numbers them; ``ends_with_break`` says
    whether the last line was terminated (a file torn inside its last number is not)."""
    ends_with_break = True


def _split_lines(data):
    """The lines of ``data`` (bytes): \r\r\n (PEER files written through a text-mode layer
    twice), \r\n, \n or a lone \r each one line break. str.splitlines() would also split at
    \x0b, \x1c, \u2028, ... and turn \r\r\n into two breaks, so line numbers in messages would
    not be the file's. Split at \n first, then at lone \r: linear (the regular expression
    '\r*\n|\r' backtracked quadratically over a run of lone \r)."""
    pieces = data.split(b"\n")
    lines = []
    for i, piece in enumerate(pieces):
        if i < len(pieces) - 1:
            piece = piece.rstrip(b"\r")  # the \r's before a \n belong to its break
        lines.extend(piece.split(b"\r"))
    return lines


def _decode(raw):
    """A line as text: UTF-8, else Latin-1 (a Windows editor's 'é' in a station name must not
    make a record unreadable; values are checked strictly by ``_number``, so a non-ASCII byte
    in one is refused by its line)."""
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


def _lines(path):
    """The lines of a record file: a regular file of at most MAX_RECORD_BYTES bytes and
    MAX_RECORD_SAMPLES lines (plus an AT2 header), else RecordError."""
    path = Path(path)
    try:
        data = read_bytes(path, MAX_RECORD_BYTES, "record file")
    except MissingFile:
        raise RecordError(path, 0, "no such file") from None
    except UnreadableFile as err:
        raise RecordError(path, 0, str(err)) from None
    if data.startswith(b"\xef\xbb\xbf"):  # a UTF-8 BOM (Windows editors write one)
        data = data[3:]
    raw = _split_lines(data)
    if len(raw) > MAX_RECORD_SAMPLES + 4:
        raise RecordError(path, 0, f"holds {len(raw) - (raw[-1] == b''):,} lines, more than "
                          f"the {MAX_RECORD_SAMPLES:,} samples a record may hold")
    lines = _Lines(_decode(line) for line in raw)
    lines.ends_with_break = not data or data[-1:] in (b"\n", b"\r")
    if lines and lines[-1] == "":
        lines.pop()
    return lines


def _digits(token):
    return sum(c.isdigit() for c in token)


def _check_torn(path, lines, lineno, tokens):
    """A file that does not end with a line break may have been cut inside its last number
    ('0.4900000E-01' -> '0.4900000E-0' reads as 0.49 g): refuse a last value with fewer
    digits than every other value has."""
    if lines.ends_with_break or len(tokens) < 2:
        return
    usual = min(_digits(t) for t in tokens[:-1])
    if _digits(tokens[-1]) < usual:
        raise RecordError(path, lineno, f"the last value {tokens[-1]!r} has fewer digits than "
                          f"every other ({usual}) and the file ends without a line break "
                          "(truncated?)")


def plausibility_warnings(rec):
    """Warnings (one line each) for a record whose PGA is implausible for a ground motion,
    which is what a wrong unit gives (too large for cm/s2 read as m/s2, too small for g read
    as m/s2)."""
    pga = rec.pga
    low, high = PLAUSIBLE_PGA_G
    where = f"{rec.source}: PGA {pga:.4g} m/s2 ({pga / G:.3g} g, file unit {rec.units})"
    if pga > high * G:
        return [f"{where} exceeds a plausible {high:g} g: are the values in another unit "
                "(cm/s2 or gal read as m/s2 or g)?"]
    if 0 < pga < low * G and rec.units != "g":
        return [f"{where} is below {low:g} g: if the values are in g, declare it "
                "(units = \"g\", or a header naming g)"]
    return []


def _check_finite(path, line, accel, dt, what):
    """The values in m/s2 and the time grid must be finite (a unit or scale factor can overflow
    values that were finite in the file)."""
    if not np.all(np.isfinite(accel)):
        i = int(np.argmin(np.isfinite(accel)))
        raise RecordError(path, line, f"sample {i + 1} overflows when converted from {what} "
                          "to m/s2")
    if not math.isfinite(dt * (len(accel) - 1)):
        raise RecordError(path, line, f"{len(accel)} samples of dt = {dt!r} s: the duration "
                          "is not finite")


def _check_uniform(path, time, first_line):
    if len(time) < 2:
        raise RecordError(path, 0, f"holds {len(time)} sample(s); a record needs at least two")
    with np.errstate(over="ignore", invalid="ignore"):
        steps = np.diff(time)
    dt = steps[0]
    if not dt > 0:
        raise RecordError(path, first_line + 1, f"time does not increase ({time[0]} -> {time[1]})")
    if not np.all(np.isfinite(steps)):
        raise RecordError(path, first_line + 1, f"time step {time[0]} -> {time[1]} is not finite")
    bad = np.nonzero(np.abs(steps - dt) > _DT_RTOL * max(dt, 1e-12) + 1e-12 * abs(time[1:]))[0]
    if len(bad):
        i = int(bad[0])
        raise RecordError(path, first_line + i + 1, f"non-uniform time step: {time[i]} -> "
                          f"{time[i + 1]} (step {steps[i]:.6g} s, expected {dt:.6g} s)")
    # the nominal step: the first one without its print rounding (0.019999999999999574 -> 0.02)
    return float(f"{dt:.12g}")


_DELIMITERS = {";": "semicolon", ",": "comma", None: "whitespace"}
# a column name's unit: "accel [g]", "accel (cm/s2)", "accel_m_s2", "accel_g", or just "gal"
_BRACKETED = re.compile(r"^(.*?)\s*[\[(]\s*([^\])]*?)\s*[\])]\s*$")


def _column_unit(name):
    """(quantity name, unit or None) of a CSV column name."""
    name = name.strip()
    m = _BRACKETED.match(name)
    if m:
        return m.group(1).strip(), m.group(2)
    if parse_unit(name):  # the whole name is a unit ("gal", "g")
        return "", name
    parts = name.split("_")
    for i in range(1, len(parts)):  # accel_m_s2, acc_cm_s2, accel_g
        if parse_unit("_".join(parts[i:])):
            return "_".join(parts[:i]), "_".join(parts[i:])
    return name, None


def _csv_header(path, line, units):
    """(delimiter, unit) of a CSV header line: two columns, time (in s) and an acceleration
    whose unit the header or the scenario's ``units`` names (both: they must agree)."""
    text = line.strip()
    if len(text) > MAX_HEADER_CHARS:  # (and _BRACKETED would backtrack over it for hours)
        raise RecordError(path, 1, f"header is {len(text):,} characters long, more than a "
                          f"header of two column names ({MAX_HEADER_CHARS:,}); expected e.g. "
                          f"{CSV_HEADER!r}")
    delimiter = ";" if ";" in text else "," if "," in text else None
    cells = text.split(delimiter)
    if len(cells) != 2:
        raise RecordError(path, 1, f"header is {text!r}, expected two columns, time and "
                          f"acceleration, e.g. {CSV_HEADER!r}")
    (time_name, time_unit), (_, unit_text) = _column_unit(cells[0]), _column_unit(cells[1])
    if time_unit is None and time_name.lower().endswith("_s"):
        time_unit = "s"
    if not time_name.lower().startswith("t") or (
            time_unit is not None and time_unit.lower() not in ("s", "sec")):
        raise RecordError(path, 1, f"header is {text!r}: the first column must be the time in "
                          f"s, e.g. {CSV_HEADER!r}")
    unit = parse_unit(unit_text) if unit_text is not None else None
    if unit_text is not None and unit is None:
        raise RecordError(path, 1, f"header is {text!r}: unit {unit_text!r} unknown; use one "
                          f"of {unit_names()}")
    if unit is None and units is None:
        raise RecordError(path, 1, f"header is {text!r}, which names no acceleration unit; "
                          f"name it ({CSV_HEADER!r}, 'time [s],accel [g]') or give 'units'")
    if unit is not None and units is not None and unit != units:
        raise RecordError(path, 1, f"header {text!r} names {unit}, but units = {units!r}: a "
                          "csv record states its own units when its header names one")
    return delimiter, unit or units


def read_csv(path, units=None):
    """A CSV record: a header line naming the columns (time in s, acceleration with its unit:
    ``time_s,accel_m_s2``, ``time [s],accel [g]``, ``t;gal``, ...), then one sample a line;
    comma-, semicolon- or whitespace-separated. ``units`` (canonical, see ``parse_unit``)
    is for a header that names no unit."""
    lines = _lines(path)
    if not lines or not lines[0].strip():
        raise RecordError(path, 1, "empty file (expected the header 'time_s,accel_m_s2')")
    delimiter, unit = _csv_header(path, lines[0], units)
    t, a, tokens, last = [], [], [], 1
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split(delimiter)
        if len(cells) != 2:
            raise RecordError(path, lineno, f"expected 2 {_DELIMITERS[delimiter]}-separated "
                              f"values, found {len(cells)} ({line.strip()!r})")
        t.append(_number(path, lineno, cells[0]))
        a.append(_number(path, lineno, cells[1]))
        tokens.append(cells[1].strip())
        last = lineno
    _check_torn(path, lines, last, tokens)
    time = np.array(t)
    dt = _check_uniform(path, time, 2)
    with np.errstate(over="ignore"):
        accel = np.array(a) * ACCELERATION_UNITS[unit]
    _check_finite(path, 0, accel, dt, unit)
    notes, warnings = [], []
    if time[0] != 0.0:  # a record starts at its first sample: t = 0 there
        shifted = f"time column starts at {float(time[0])!r} s: shifted to start at 0"
        warnings.append(f"{path}: {shifted}")
        notes.append(shifted)
    # the uniform grid of the nominal step, on 12 decimals as a file would print it
    rec = Record(np.round(np.arange(len(time)) * dt, 12), accel, dt, str(path), unit,
                 notes=notes, warnings=warnings, metadata={"npts": len(time)})
    return _plausible(rec)


def _plausible(rec):
    """The record with its PGA warnings (if any) in its notes and warnings."""
    found = plausibility_warnings(rec)
    rec.warnings.extend(found)
    rec.notes.extend(w.split(": ", 1)[1] for w in found)
    return rec


# (each with one way to match a run of spaces: '\s*,?\s*' and '\s*(?:OF|IN)?\s*' split a
# megabyte of spaces every way before failing, for hours)
_NPTS_DT = (re.compile(r"NPTS\s*=\s*(\d+)\s*(?:,\s*)?DT\s*=\s*([-+0-9.Ee]+)", re.I),
            re.compile(r"^\s*(\d+)\s+([-+0-9.Ee]+)\s+NPTS\s*,\s*DT", re.I))
# the quantity line: 'ACCELERATION TIME SERIES IN UNITS OF G' (NGA-West2), 'ACCELERATION TIME
# HISTORY IN UNITS OF G.  FILTER POINTS: ...' (older PEER), 'VELOCITY ... UNITS OF CM/SEC'
_UNITS_OF = re.compile(r"\bUNITS?\s*(?:(?:OF|IN|:|=)\s*)?([^\s,;]+)", re.I)
_DATE = re.compile(r"\d{1,2}/\d{1,2}/\d{2,4}")
#: PEER's file suffixes of the other quantities
OTHER_QUANTITIES = {".vt2": "velocity", ".dt2": "displacement"}


def _event_station(line):
    """Event, date, station and component of an AT2 file's second line, as far as it says:
    'Northridge-01, 1/17/1994, Arleta - Nordhoff Fire Sta, 360' (NGA-West2) or 'NORTHRIDGE EQ
    01/17/94, ARLETA, 360 (CDMG STATION 24087)' (older)."""
    parts = [p.strip() for p in line.split(",") if p.strip()]
    meta = {}
    if len(parts) >= 3:
        meta["event"], meta["component"] = parts[0], parts[-1]
        middle = parts[1:-1]
        if middle and _DATE.fullmatch(middle[0]):
            meta["date"] = middle.pop(0)
        else:
            date = _DATE.search(parts[0])
            if date:
                meta["date"] = date.group(0)
        if middle:
            meta["station"] = ", ".join(middle)
    elif line.strip():
        meta["event"] = line.strip()
    return meta


def read_at2(path):
    """PEER ``.AT2``: four header lines (title; event, date, station, component; the quantity
    and its unit; NPTS and DT in the NGA-West2 or the older layout), then the values in the
    stated unit. A header that does not say acceleration is refused (a .VT2 or .DT2 read as
    acceleration gives nonsense)."""
    lines = _lines(path)
    if len(lines) < 4:
        raise RecordError(path, len(lines) or 1, "truncated AT2 header: expected 4 header lines "
                          "ending with 'NPTS= n, DT= dt SEC'")
    match = None
    for pattern in _NPTS_DT:
        match = pattern.search(lines[3])
        if match:
            break
    if match is None:
        raise RecordError(path, 4, f"expected 'NPTS= n, DT= dt SEC', found {lines[3].strip()!r}")
    npts, dt = int(match.group(1)), _number(path, 4, match.group(2))
    if not dt > 0:
        raise RecordError(path, 4, f"DT = {dt} must be positive")
    if npts > MAX_RECORD_SAMPLES:
        raise RecordError(path, 4, f"NPTS = {npts}: more than the {MAX_RECORD_SAMPLES:,} "
                          "samples a record may hold")
    quantity = lines[2].strip()
    upper = quantity.upper()
    for other in ("VELOCITY", "DISPLACEMENT"):
        if other in upper:
            raise RecordError(path, 3, f"the header says {other.lower()} ({quantity!r}); "
                              "give the acceleration record (.AT2)")
    if "ACCEL" not in upper:
        raise RecordError(path, 3, f"the header does not say acceleration ({quantity!r}); "
                          "expected e.g. 'ACCELERATION TIME SERIES IN UNITS OF G'")
    stated = _UNITS_OF.search(quantity)
    if stated is None:
        raise RecordError(path, 3, f"the header states no unit ({quantity!r}); expected e.g. "
                          "'... IN UNITS OF G'")
    unit = parse_unit(stated.group(1))
    if unit is None:
        raise RecordError(path, 3, f"unit {stated.group(1)!r} unknown ({quantity!r}); "
                          f"accepted: {unit_names()}")
    values, tokens, last = [], [], 4
    for lineno, line in enumerate(lines[4:], start=5):
        words = line.split()
        if len(values) + len(words) > npts:  # refused at once, not after reading the rest
            raise RecordError(path, lineno, f"header declares NPTS = {npts} but the file holds "
                              f"more values (value {npts + 1} is on line {lineno})")
        values.extend(_number(path, lineno, tok) for tok in words)
        tokens.extend(words)
        if words:
            last = lineno
    if len(values) != npts:
        raise RecordError(path, len(lines), f"header declares NPTS = {npts} but the file holds "
                          f"{len(values)} values" + (" (truncated?)" if len(values) < npts else ""))
    if npts < 2:
        raise RecordError(path, 4, f"NPTS = {npts}; a record needs at least two samples")
    _check_torn(path, lines, last, tokens)
    with np.errstate(over="ignore"):
        accel = np.array(values) * ACCELERATION_UNITS[unit]
    _check_finite(path, 4, accel, dt, unit)
    meta = _event_station(lines[1])
    meta.update(quantity=quantity, npts=npts)
    return _plausible(Record(np.arange(npts) * dt, accel, dt, str(path), unit,
                             description=lines[1].strip(), metadata=meta))


def read_column(path, dt, units):
    """One acceleration value a line (blank lines and '#' comments skipped), with ``dt`` (s)
    and ``units`` (m/s2, g, cm/s2, mm/s2 or gal, see ``parse_unit``) given by the caller."""
    canonical = parse_unit(units) if isinstance(units, str) else None
    if canonical is None:
        raise RecordError(path, 0, f"units {units!r} unknown; use one of "
                          f"{sorted(ACCELERATION_UNITS)}")
    try:
        dt_ok = (isinstance(dt, (int, float)) and not isinstance(dt, bool) and dt > 0
                 and math.isfinite(dt))
    except OverflowError:  # an int beyond the float range
        dt_ok = False
    if not dt_ok:
        raise RecordError(path, 0, f"dt = {dt!r} must be a positive number of seconds")
    lines = _lines(path)
    values, tokens, last = [], [], 0
    for lineno, line in enumerate(lines, start=1):
        text = line.split("#", 1)[0].strip()
        if text:
            if len(text.split()) != 1:
                raise RecordError(path, lineno, f"expected one value, found {text!r}")
            values.append(_number(path, lineno, text))
            tokens.append(text)
            last = lineno
    if len(values) < 2:
        raise RecordError(path, 0, f"holds {len(values)} value(s); a record needs at least two")
    if "#" not in lines[-1]:
        _check_torn(path, lines, last, tokens)
    with np.errstate(over="ignore"):
        accel = np.array(values) * ACCELERATION_UNITS[canonical]
    _check_finite(path, 0, accel, float(dt), canonical)
    return _plausible(Record(np.arange(len(values)) * float(dt), accel, float(dt), str(path),
                             canonical, metadata={"npts": len(values)}))


def read_record(path, fmt=None, dt=None, units=None):
    """Read a record, choosing the reader from ``fmt`` or the file name (.csv, .at2, other).
    ``units`` is for a column, or a CSV whose header names none."""
    suffix = Path(path).suffix.lower()
    problem = kind_problem(path)  # a folder or a device, before asking for what reading needs
    if problem:
        raise RecordError(path, 0, problem)
    if fmt is None and suffix in OTHER_QUANTITIES:
        raise RecordError(path, 0, f"a PEER {OTHER_QUANTITIES[suffix]} record ({suffix.upper()}); "
                          "give the acceleration record (.AT2)")
    fmt = fmt or {".csv": "csv", ".at2": "at2"}.get(suffix, "column")
    if fmt == "csv":
        canonical = None
        if units is not None:
            canonical = parse_unit(units) if isinstance(units, str) else None
            if canonical is None:
                raise RecordError(path, 0, f"units {units!r} unknown; use one of "
                                  f"{sorted(ACCELERATION_UNITS)}")
        return read_csv(path, canonical)
    if fmt == "at2":
        return read_at2(path)
    if fmt == "column":
        if dt is None or units is None:
            raise RecordError(path, 0, "a single-column record needs 'dt' and 'units'")
        return read_column(path, dt, units)
    raise RecordError(path, 0, f"format {fmt!r} unknown; use csv, at2 or column")


def write_csv(path, record):
    """Write a record in the CSV layout (full precision), atomically."""
    return output.write_csv(path, [record.time, record.accel], CSV_HEADER.split(","))

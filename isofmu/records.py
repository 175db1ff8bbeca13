"""Ground-motion record readers: our CSV layout, PEER NGA ``.AT2`` files and a bare column.

Every reader returns a ``Record`` in SI units (m/s2) on a uniform time grid starting at the
first sample, or raises ``RecordError`` whose message names the file and the line.
"""

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import output

G = 9.80665  # m/s2 per g (standard gravity)
#: acceleration units of a record file -> factor to m/s2
ACCELERATION_UNITS = {"m/s2": 1.0, "g": G, "cm/s2": 0.01, "gal": 0.01}
CSV_HEADER = "time_s,accel_m_s2"
_DT_RTOL = 1e-6  # a sample interval may differ from the first by this much (print rounding)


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
        super().__init__(one_line(f"{where}: {message}"))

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

    @property
    def duration(self):
        return float(self.time[-1] - self.time[0])

    @property
    def pga(self):
        return float(np.max(np.abs(self.accel)))

    def scaled(self, factor):
        return Record(self.time, self.accel * factor, self.dt, self.source, self.units,
                      self.description, self.scale * factor, list(self.notes))

    def window(self, start=None, end=None):
        """The samples with start <= t <= end, time re-based to start at 0."""
        t0 = self.time[0] if start is None else start
        t1 = self.time[-1] if end is None else end
        keep = (self.time >= t0 - 1e-9 * self.dt) & (self.time <= t1 + 1e-9 * self.dt)
        if keep.sum() < 2:
            raise RecordError(self.source, 0, f"time window [{t0}, {t1}] s holds fewer than "
                              "two samples")
        t = self.time[keep]
        return Record(t - t[0], self.accel[keep], self.dt, self.source, self.units,
                      self.description, self.scale, self.notes + [f"window {t0}..{t1} s"])


def _number(path, lineno, text):
    try:
        value = float(text)
    except ValueError:
        raise RecordError(path, lineno, f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise RecordError(path, lineno, f"value {text!r} is not finite")
    return value


def _lines(path):
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig", errors="strict")
    except FileNotFoundError:
        raise RecordError(path, 0, "no such file") from None
    except (OSError, UnicodeDecodeError, ValueError) as err:  # ValueError: NUL in the name
        raise RecordError(path, 0, f"cannot be read ({err})") from None
    return text.splitlines()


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


def read_csv(path):
    """``time_s,accel_m_s2`` CSV (the layout of records/): a header line, then one sample a line."""
    lines = _lines(path)
    if not lines or not lines[0].strip():
        raise RecordError(path, 1, "empty file (expected the header 'time_s,accel_m_s2')")
    if lines[0].strip().replace(" ", "") != CSV_HEADER:
        raise RecordError(path, 1, f"header is {lines[0].strip()!r}, expected {CSV_HEADER!r}")
    t, a = [], []
    for lineno, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        cells = line.split(",")
        if len(cells) != 2:
            raise RecordError(path, lineno, f"expected 2 comma-separated values, found "
                              f"{len(cells)} ({line.strip()!r})")
        t.append(_number(path, lineno, cells[0]))
        a.append(_number(path, lineno, cells[1]))
    time = np.array(t)
    dt = _check_uniform(path, time, 2)
    notes = []
    if time[0] != 0.0:  # a record starts at its first sample: t = 0 there
        notes.append(f"time column starts at {time[0]!r} s: shifted to start at 0")
    # the uniform grid of the nominal step, on 12 decimals as a file would print it
    return Record(np.round(np.arange(len(time)) * dt, 12), np.array(a), dt, str(path),
                  notes=notes)


_NPTS_DT = (re.compile(r"NPTS\s*=\s*(\d+)\s*,\s*DT\s*=\s*([-+0-9.Ee]+)", re.I),
            re.compile(r"^\s*(\d+)\s+([-+0-9.Ee]+)\s+NPTS\s*,\s*DT", re.I))


def read_at2(path):
    """PEER NGA ``.AT2``: four header lines (the fourth holds NPTS and DT), values in g."""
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
    units_line = lines[2].upper()
    factor = 0.01 if ("CM/S" in units_line or "GAL" in units_line) else G
    values = []
    for lineno, line in enumerate(lines[4:], start=5):
        values.extend(_number(path, lineno, tok) for tok in line.split())
    if len(values) != npts:
        raise RecordError(path, len(lines), f"header declares NPTS = {npts} but the file holds "
                          f"{len(values)} values" + (" (truncated?)" if len(values) < npts else ""))
    if npts < 2:
        raise RecordError(path, 4, f"NPTS = {npts}; a record needs at least two samples")
    with np.errstate(over="ignore"):
        accel = np.array(values) * factor
    _check_finite(path, 4, accel, dt, "g" if factor == G else "cm/s2")
    return Record(np.arange(npts) * dt, accel, dt, str(path),
                  "cm/s2" if factor == 0.01 else "g", description=lines[1].strip())


def read_column(path, dt, units):
    """One acceleration value a line (blank lines and '#' comments skipped), with ``dt`` (s)
    and ``units`` (m/s2, g, cm/s2 or gal) given by the caller."""
    if units not in ACCELERATION_UNITS:
        raise RecordError(path, 0, f"units {units!r} unknown; use one of "
                          f"{sorted(ACCELERATION_UNITS)}")
    try:
        dt_ok = (isinstance(dt, (int, float)) and not isinstance(dt, bool) and dt > 0
                 and math.isfinite(dt))
    except OverflowError:  # an int beyond the float range
        dt_ok = False
    if not dt_ok:
        raise RecordError(path, 0, f"dt = {dt!r} must be a positive number of seconds")
    values = []
    for lineno, line in enumerate(_lines(path), start=1):
        text = line.split("#", 1)[0].strip()
        if text:
            if len(text.split()) != 1:
                raise RecordError(path, lineno, f"expected one value, found {text!r}")
            values.append(_number(path, lineno, text))
    if len(values) < 2:
        raise RecordError(path, 0, f"holds {len(values)} value(s); a record needs at least two")
    with np.errstate(over="ignore"):
        accel = np.array(values) * ACCELERATION_UNITS[units]
    _check_finite(path, 0, accel, float(dt), units)
    return Record(np.arange(len(values)) * float(dt), accel, float(dt), str(path), units)


def read_record(path, fmt=None, dt=None, units=None):
    """Read a record, choosing the reader from ``fmt`` or the file name (.csv, .at2, other)."""
    fmt = fmt or {".csv": "csv", ".at2": "at2"}.get(Path(path).suffix.lower(), "column")
    if fmt == "csv":
        return read_csv(path)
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

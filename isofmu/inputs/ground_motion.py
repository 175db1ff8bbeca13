"""The ground motion of a scenario: ``[ground_motion]`` read into a ``Record`` (a record file
in any of the readers' formats, or a synthetic motion), cut to a window and scaled (a factor, a
PGA, a PSa at a period), or a suite of record files and globs, each prepared the same way; then
sampled for the ``[simulation]`` step (``run_length``). Every problem is one ScenarioError line
naming the file, key and value."""

import fnmatch
import glob
import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..analysis import spectra
from ..fmu import kernel
from ..fmu import laws
from ..fmu.constants import GRAVITY as G
from . import motion
from .checker import ScenarioError
from .records import ACCELERATION_UNITS, Record, RecordError, parse_unit, read_record

#: Most samples of a synthetic motion, and most communication steps of one run: a larger run
#: would need more memory than a workstation has (the runner keeps every step's outputs).
MAX_SAMPLES = 10_000_000
#: Largest ground acceleration a motion may hold (m/s2, about 10^5 g): far beyond any
#: earthquake, and small enough that the responses stay finite and plottable (a harmonic of
#: 1e308 m/s2 made matplotlib fail after the run).
MAX_ACCELERATION = 1e6


@dataclass
class SuiteRecord:
    """One record of a suite, read, windowed, scaled and sampled for its own step."""
    name: str           # the file name (the path as matched if two files share a name)
    motion: Record
    info: dict          # as Scenario.motion_info of a single-record scenario
    step: float
    stop_time: float


MOTION_KEYS = {
    "record": {"record", "format", "dt", "units"},
    "harmonic": {"amplitude", "frequency", "duration", "dt", "ramp", "phase"},
    "sine_sweep": {"amplitude", "start_frequency", "end_frequency", "duration", "dt", "method",
                   "ramp"},
    "white_noise": {"rms", "duration", "dt", "seed", "envelope"},
    "kanai_tajimi": {"s0", "omega_g", "zeta_g", "duration", "dt", "seed", "envelope"},
    "suite": {"records", "format", "dt", "units"},
}
COMMON_MOTION_KEYS = {"type", "scale", "scale_to_pga", "scale_to_sa", "start", "end",
                      "pad_zeros"}
#: Most records of one suite: more would be a fragility study of its own, beyond what one
#: scenario file holds in memory comfortably (every record is read before anything runs).
MAX_RECORDS = 10_000
SA_KEYS = {"period", "value", "damping"}
#: a scale factor (scale_to_pga, scale_to_sa) outside these is warned about: a record scaled
#: more than 4x (or to less than a quarter) keeps the duration and frequency content of an
#: earthquake of another size, which practice avoids (factors of 1/4 .. 4, e.g. Bommer and
#: Acevedo 2004); a 2-sample record scaled to PSa got 2435 silently (issue 20)
PLAUSIBLE_SCALE = (0.25, 4.0)


def search_folders(path):
    """The folders a relative data file is looked up in: the scenario's folder, its parent,
    the current folder."""
    return [path.parent, path.parent.parent, Path.cwd()]


def find_file(path, name):
    """A data file named in a scenario (``~`` expanded): as given if absolute, else the first
    of ``search_folders`` that holds it; None if none does."""
    p = Path(os.path.expanduser(name))  # (Path.expanduser raises for "~nosuchuser/...")
    if p.is_absolute() or "\0" in name:  # NUL: no file can have it; the reader says so
        return p if p.is_absolute() else path.parent / p
    for base in search_folders(path):
        try:
            if (base / p).exists():
                return base / p
        except (OSError, ValueError):  # a name too long, or with NUL: the reader says so
            return base / p
    return None


def _envelope(chk, table, where):
    if "envelope" not in table:
        return None
    env = table["envelope"]
    if not isinstance(env, dict):
        raise chk.error(where, '"envelope" must be a table {rise, strong, decay}')
    chk.keys(env, f"{where[:-1]}.envelope]", {"rise", "strong", "decay"},
             required=("rise", "strong", "decay"))
    return tuple(chk.number(env, f"{where[:-1]}.envelope]", k, minimum=0.0)
                 for k in ("rise", "strong", "decay"))


def _synthetic(chk, table, where, kind, duration, dt):
    if kind == "harmonic":
        return motion.harmonic(chk.number(table, where, "amplitude"),
                               chk.number(table, where, "frequency", positive=True),
                               duration, dt, chk.number(table, where, "ramp", 0.0, minimum=0),
                               chk.number(table, where, "phase", 0.0))
    if kind == "sine_sweep":
        return motion.sine_sweep(chk.number(table, where, "amplitude"),
                                 chk.number(table, where, "start_frequency", positive=True),
                                 chk.number(table, where, "end_frequency", positive=True),
                                 duration, dt,
                                 chk.string(table, where, "method", "log",
                                            choices={"log", "linear"}),
                                 chk.number(table, where, "ramp", 0.0, minimum=0))
    if kind == "white_noise":
        return motion.white_noise(chk.number(table, where, "rms", positive=True), duration,
                                  dt, chk.integer(table, where, "seed", 0, minimum=0),
                                  _envelope(chk, table, where))
    return motion.kanai_tajimi(chk.number(table, where, "s0", positive=True),
                               chk.number(table, where, "omega_g", positive=True),
                               chk.number(table, where, "zeta_g", positive=True),
                               duration, dt,
                               chk.integer(table, where, "seed", 0, minimum=0),
                               _envelope(chk, table, where))


def _check_motion(chk, where, rec, when):
    """A motion whose values overflowed (huge amplitude, scale or frequency) is refused here:
    the FMU would discard every step with a non-finite input; one beyond MAX_ACCELERATION
    would give responses too large to plot."""
    if not np.all(np.isfinite(rec.accel)):
        raise chk.error(where, f"the ground acceleration is not finite{when} (the values "
                        "overflow)")
    if rec.pga > MAX_ACCELERATION:
        raise chk.error(where, f"the ground acceleration reaches {rec.pga:.3g} m/s2{when}; at "
                        f"most {MAX_ACCELERATION:.0e} m/s2 ({MAX_ACCELERATION / G:.3g} g) is "
                        "supported")


def _motion_kind(chk, table, where):
    # every key against all motions' keys first: a typo ('recrod') gets a did-you-mean, not
    # 'missing required key "type"'
    chk.keys(table, where, set().union(*MOTION_KEYS.values()) | COMMON_MOTION_KEYS)
    if "record" in table and "records" in table:
        raise chk.error(where, 'give "record" (one file) or "records" (a suite), not both')
    if "type" not in table and "record" not in table and "records" not in table:
        raise chk.error(where, 'give "record" (a record file), "records" (a suite: files or '
                        f'globs) or "type" (one of {", ".join(sorted(MOTION_KEYS))})')
    default = "record" if "record" in table else "suite" if "records" in table else None
    kind = chk.string(table, where, "type", default, choices=set(MOTION_KEYS))
    chk.keys(table, where, MOTION_KEYS[kind] | COMMON_MOTION_KEYS)
    return kind


def ground_motion(chk, table, cases=()):
    """(record, summary info, pad_zeros) of the [ground_motion] table: a record file or a
    synthetic motion, then the optional time window and scaling (``cases``: for scale_to_sa's
    period = "isolated")."""
    where = "[ground_motion]"
    kind = _motion_kind(chk, table, where)
    if kind == "suite":
        raise chk.error(where, "a suite (records = [...]) is run by isofmu.studies.suite")
    if kind == "record":
        rec = _record_motion(chk, table, where)
    else:
        rec = _synthetic_motion(chk, table, where, kind)
    rec, info = _prepared(chk, table, where, rec, kind, _scaling(chk, table, where, cases))
    if kind == "harmonic":
        info["frequency_rad_s"] = float(table["frequency"])
    return rec, info, info["pad_zeros"]


def _prepared(chk, table, where, rec, kind, rule):
    """The motion windowed and scaled as the table says, and its summary info."""
    _check_motion(chk, where, rec, "")
    file_info = _record_info(rec) if kind in ("record", "suite") else None
    rec, spectral = _scaled(chk, where, _windowed(chk, table, where, rec), rule)
    pad = table.get("pad_zeros", False)
    if not isinstance(pad, bool):
        raise chk.error(f"[ground_motion] pad_zeros = {pad!r}", "expected true or false")
    info = {"type": "record" if kind == "suite" else kind, "source": rec.source,
            "description": rec.description,
            "file_units": rec.units, "scale_factor": rec.scale, "pga_m_s2": rec.pga,
            "pga_time_s": rec.pga_time, "dt_s": rec.dt, "duration_s": rec.duration,
            "samples": len(rec.time), "pad_zeros": pad, "notes": rec.notes}
    if file_info is not None:
        info["record"] = file_info
    if spectral is not None:
        info["scale_to_sa"] = spectral
    return rec, info


def suite_motions(chk, table, cases):
    """([(name, record, info)], pad_zeros) of a suite's [ground_motion] table: every file the
    ``records`` list names or its globs match, each read by its own format (or the table's
    ``format``), windowed and scaled by the table's keys like a single record."""
    where = "[ground_motion]"
    _motion_kind(chk, table, where)
    files = _suite_files(chk, table, where)
    rule = _scaling(chk, table, where, cases)
    names = [p.name for p, _ in files]
    if len(set(names)) < len(names):  # same file name in two folders: the paths tell them apart
        names = [shown for _, shown in files]
    motions = []
    for (path, shown), name in zip(files, names):
        rec = _read_record_file(chk, table, f"{where} records: {shown!r}", path)
        rec, info = _prepared(chk, table, f'{where} record "{name}"', rec, "suite", rule)
        motions.append((name, rec, info))
    return motions, motions[0][2]["pad_zeros"]


def _suite_files(chk, table, where):
    """[(path, as matched)] of ``records``: each entry a file or a glob (``**`` recursive),
    relative like ``record`` (the scenario's folder, its parent, the current folder: the first
    folder in which the entry matches a file), its matches sorted; a file matched twice, an entry
    that matches no file and more than MAX_RECORDS files are refused."""
    entries = table["records"]
    if isinstance(entries, str):
        entries = [entries]
    if not isinstance(entries, list) or not entries or \
            not all(isinstance(e, str) and e.strip() for e in entries):
        raise chk.error(f"{where} records = {entries!r}", "expected a list of record files or "
                        'globs, e.g. ["suite/*.AT2", "extra.csv"]')
    files, seen = [], {}
    for i, entry in enumerate(entries):
        at = f"{where} records[{i}] = {entry!r}"
        if "\0" in entry:
            raise chk.error(at, "a file name cannot hold a NUL character")
        matches = _glob(chk.path, entry)
        if matches is None:
            folders = ", ".join(str(f) for f in search_folders(chk.path))
            what = "matches no file" if glob.has_magic(entry) else "no such file"
            raise chk.error(at, f"{what} in any of the folders searched: {folders}")
        for path, shown in matches:
            key = path.resolve()
            if key in seen:
                raise chk.error(at, f"{shown} is already in the suite (by {seen[key]!r}); "
                                "list each record once")
            seen[key] = entry
            files.append((path, shown))
        if len(files) > MAX_RECORDS:
            raise chk.error(at, f"the suite holds more than {MAX_RECORDS:,} records")
    return files


def _glob(scenario_path, entry):
    """[(path, as matched)] of one ``records`` entry (files only, sorted), or None."""
    # os.path's: "~nosuchuser/*.csv" stays as written (then matches no file); Path.expanduser
    # raised RuntimeError, a traceback (found by tests/fuzz/fuzz_py_scenario.py)
    pattern = os.path.expanduser(entry)
    absolute = Path(pattern).is_absolute()
    for base in [None] if absolute else search_folders(scenario_path):
        try:
            if "**" in Path(pattern).parts:
                found = _recursive_glob(base, pattern)
            elif glob.has_magic(pattern):
                found = glob.glob(pattern, root_dir=base)
            else:
                found = [pattern] if (Path(base or "") / pattern).exists() else []
        except (OSError, ValueError):  # a name too long, an unreadable folder
            found = []
        hits = sorted((Path(base or "") / f, f) for f in found)
        hits = [(p, f) for p, f in hits if not p.is_dir()]
        if hits:
            return hits
    return None


def _recursive_glob(base, pattern):
    """glob.glob(pattern, root_dir=base, recursive=True), each real folder entered once per
    ``**``: glob follows a link back to a parent until the path is 40 levels deep (issue 20: the
    suite named a record by that path), and two such links give 2^40 paths (a hang)."""
    parts = Path(pattern).parts
    found, seen = [], set()

    def match(prefix, i):
        full = os.path.join(base or "", prefix) if prefix else (base or ".")
        if i == len(parts):
            found.append(prefix)
            return
        part = parts[i]
        if part == "**":
            try:
                st = os.stat(full)
            except OSError:
                return
            if (i, st.st_dev, st.st_ino) in seen:  # a link back to a folder already walked
                return
            seen.add((i, st.st_dev, st.st_ino))
            match(prefix, i + 1)  # zero folders
            for name in _listdir(full, folders=True):
                match(os.path.join(prefix, name), i)
        elif glob.has_magic(part):
            for name in fnmatch.filter(_listdir(full, hidden=part.startswith(".")), part):
                match(os.path.join(prefix, name), i + 1)
        elif os.path.lexists(os.path.join(full, part)):
            match(os.path.join(prefix, part), i + 1)

    if parts and Path(pattern).is_absolute():
        match(parts[0], 1)
    else:
        match("", 0)
    return [f for f in found if f]


def _listdir(folder, folders=False, hidden=False):
    """The sorted names in ``folder`` (only its sub-folders if ``folders``), without hidden
    ones unless ``hidden``, as glob lists them; [] if it cannot be listed."""
    try:
        names = sorted(os.listdir(folder))
    except OSError:
        return []
    names = [n for n in names if hidden or not n.startswith(".")]
    if folders:
        names = [n for n in names if os.path.isdir(os.path.join(folder, n))]
    return names


def _record_info(rec):
    """What a record file says of itself and its PGA as read (before any window or scaling):
    event, date, station, component (as far as the file names them), file, unit, dt, NPTS."""
    info = {k: rec.metadata[k] for k in ("event", "date", "station", "component", "quantity")
            if k in rec.metadata}
    info.update(file=rec.source, unit=rec.units, dt_s=rec.dt,
                npts=rec.metadata.get("npts", len(rec.time)), pga_m_s2=rec.pga,
                pga_g=rec.pga / G, pga_time_s=rec.pga_time)
    return info


def _record_motion(chk, table, where):
    name = chk.string(table, where, "record")
    path = find_file(chk.path, name)
    if path is None:
        folders = ", ".join(str(f) for f in search_folders(chk.path))
        raise chk.error(f"{where} record = {name!r}", f"no such file in any of the folders "
                        f"searched: {folders}")
    return _read_record_file(chk, table, f"{where} record = {name!r}", path)


def _read_record_file(chk, table, at, path):
    """The record file at ``path``, by the table's format (else its name), units and dt."""
    where = "[ground_motion]"
    units = table.get("units")
    if units is not None:
        units = chk.string(table, where, "units")
        if parse_unit(units) is None:
            raise chk.error(f"{where} units = {units!r}", "must be one of "
                            f"{sorted(ACCELERATION_UNITS)} (or m/s/s, cm/s/s, mm/s/s)")
    dt = chk.number(table, where, "dt", positive=True) if "dt" in table else None
    fmt = chk.string(table, where, "format", "", choices={"", "csv", "at2", "column"})
    actual = fmt or {".csv": "csv", ".at2": "at2"}.get(path.suffix.lower(), "column")
    takes = {"column": ("units", "dt"), "csv": ("units",), "at2": ()}[actual]
    for key in ("units", "dt"):
        if key in table and key not in takes:
            raise chk.error(f"{where} {key} = {table[key]!r}",
                            f"a {actual} record states its own {key}; only a single-column "
                            "record (and, for units, a CSV) takes it from the scenario (here: "
                            f"{path.name})")
    try:
        return read_record(path, fmt or None, dt=dt, units=units)
    except RecordError as err:
        raise chk.error(at, str(err)) from None


def _synthetic_motion(chk, table, where, kind):
    dt = chk.number(table, where, "dt", positive=True)
    duration = chk.number(table, where, "duration", positive=True)
    samples = duration / dt
    if not samples <= MAX_SAMPLES:
        raise chk.error(f"{where} duration = {duration!r}",
                        f"needs {samples:.3g} samples of dt = {dt!r} s; at most "
                        f"{MAX_SAMPLES:,} are supported")
    if round(samples) < 1:
        raise chk.error(f"{where} duration = {duration!r}", f"is shorter than dt = {dt!r}")
    with np.errstate(all="ignore"):  # overflow is reported below, as one line
        try:
            return _synthetic(chk, table, where, kind, duration, dt)
        except ScenarioError:
            raise
        except (ArithmeticError, ValueError) as err:  # overflow; inf - inf in math.fsum
            raise chk.error(where, f"the {kind} motion cannot be generated with these "
                            f"values ({type(err).__name__}: {err})") from None


def _windowed(chk, table, where, rec):
    """The record cut to [start, end] if either is given."""
    if "start" not in table and "end" not in table:
        return rec
    start = chk.number(table, where, "start", float(rec.time[0]), minimum=0.0)
    end = chk.number(table, where, "end", float(rec.time[-1]))
    if end <= start:
        raise chk.error(f"{where} end = {end!r}", f"must be after start = {start!r}")
    try:
        return rec.window(start, end)
    except RecordError as err:
        raise chk.error(where, str(err)) from None


_QUANTITY = re.compile(r"\s*([+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)\s*(.*?)\s*")


def pga_target(chk, table, where, key="scale_to_pga"):
    """An acceleration (``scale_to_pga``, scale_to_sa's ``value``) in m/s2: a number (m/s2) or a
    string with a unit ("0.4 g", "392 gal", "3.4 m/s2")."""
    value = table[key]
    at = f"{where} {key} = {value!r}"
    if isinstance(value, str):
        m = _QUANTITY.fullmatch(value)
        unit = parse_unit(m.group(2)) if m and m.group(2) else None
        if unit is None:
            raise chk.error(at, 'expected a number (m/s2) or a number and a unit, e.g. "0.4 g", '
                            f'"392 gal" (units: {sorted(ACCELERATION_UNITS)})')
        target = float(m.group(1)) * ACCELERATION_UNITS[unit]
        if not (math.isfinite(target) and target > 0):
            raise chk.error(at, "must be positive and finite")
        return target, at
    return chk.number(table, where, key, positive=True), at


def _scaling(chk, table, where, cases):
    """The table's scaling rule, checked once: (kind, value, at, spectral target or None)
    with kind None, "scale", "pga" or "sa"."""
    given = [k for k in ("scale", "scale_to_pga", "scale_to_sa") if k in table]
    if len(given) > 1:
        raise chk.error(where, f'give one of "scale", "scale_to_pga" and "scale_to_sa", not '
                        f'{" and ".join(repr(g) for g in given)}')
    if "scale_to_pga" in table:
        target, at = pga_target(chk, table, where)
        return "pga", target, at, None
    if "scale" in table:
        factor = chk.number(table, where, "scale")
        return "scale", factor, f"{where} scale = {factor!r}", None
    if "scale_to_sa" in table:
        sa = _sa_target(chk, table["scale_to_sa"], f"{where[:-1]}.scale_to_sa]", cases)
        return "sa", sa["target_m_s2"], f"{where} scale_to_sa", sa
    return None, None, None, None


def _sa_target(chk, spec, where, cases):
    """scale_to_sa = {period, value, damping}: the target pseudo-spectral acceleration
    ``value`` (m/s2 or with a unit) of the SDOF oscillator of ``period`` (s, or "isolated":
    2 pi / w_1 of the first isolated case, eq. 22.12) and ``damping`` (fraction of critical,
    default 0.05)."""
    if not isinstance(spec, dict):
        raise chk.error(where, 'expected a table { period = <s> or "isolated", value = <m/s2 or '
                        '"0.2 g">, damping = 0.05 }')
    chk.keys(spec, where, SA_KEYS, required=("period", "value"))
    period = spec["period"]
    out = {}
    if period == "isolated":
        isolated = [c for c in cases if not c.params["fixed_base"]]
        if not isolated:
            raise chk.error(f"{where} period = 'isolated'", "needs an isolated case "
                            "(fixed_base = false); give the period in s")
        case = isolated[0]
        law = laws.law_of(case.params)
        if law.family != laws.LINEAR:  # eq. 22.12 is the linear bearing's period only
            raise chk.error(f"{where} period = 'isolated'", f"is eq. 22.12's period of the "
                            f"linear bearing, but case \"{case.name}\" has bearing.model = "
                            f"{law.code} ({law.name}); give the period "
                            "in s (e.g. its effective period T_eff from isofmu modal "
                            "--displacement D)")
        w1 = kernel.calculated_parameters(case.params)[0]
        out.update(period_of=f'case "{case.name}": 2 pi / natural_frequency[1] '
                   f'({w1:.6g} rad/s, eq. 22.12)')
        period = 2.0 * math.pi / w1
    elif isinstance(period, str):
        raise chk.error(f"{where} period = {period!r}", 'expected a period in s or "isolated"')
    else:
        period = chk.number(spec, where, "period", positive=True)
    why = spectra.period_problem(period)
    if why is not None:
        raise chk.error(f"{where} period = {spec['period']!r}", why)
    target, _ = pga_target(chk, spec, where, "value")
    damping = chk.number(spec, where, "damping", 0.05, minimum=0.0)
    if damping >= 1.0:
        raise chk.error(f"{where} damping = {damping!r}", "must be below 1 (a fraction of "
                        "critical)")
    return dict(out, period_s=period, damping=damping, target_m_s2=target)


def _spectral_acceleration(rec, period, damping):
    """PSa of the record at ``period`` and ``damping`` (isofmu.analysis.spectra: the exact response
    of
    the SDOF oscillator to the record linear between its samples)."""
    return float(spectra.response_spectra(rec.accel, rec.dt, [period], [damping]).psa[0, 0])


def _scaled(chk, where, rec, rule):
    """(record, spectral info or None): the record scaled by the rule of ``_scaling``."""
    kind, value, at, sa = rule
    spectral = None
    if kind is None:
        return rec, None
    if where != "[ground_motion]":  # a suite's record: its name after the key
        at = f"{at} ({where.split('] ', 1)[1]})"
    if kind == "pga":
        if rec.pga == 0:
            raise chk.error(at, "the motion is all zeros")
        factor = value / rec.pga
    elif kind == "sa":
        period = sa["period_s"]
        if rec.duration < period:  # a 2-sample record got a factor of 2435 (issue 20)
            raise chk.error(at, f"the motion lasts {rec.duration:.4g} s, less than the period "
                            f"{period:.4g} s it is scaled at: the oscillator does not finish "
                            "one cycle within it, so its PSa measures the start of its "
                            "response, not the motion; give a longer record or scale at a "
                            "shorter period")
        psa = _spectral_acceleration(rec, period, sa["damping"])
        if not psa > 0:
            raise chk.error(at, f"the motion's PSa at {period:.4g} s is 0 (the motion "
                            "is all zeros)")
        factor = value / psa
        spectral = dict(sa, record_sa_m_s2=psa)
    else:
        factor = value
    with np.errstate(all="ignore"):
        rec = rec.scaled(factor)
    _check_motion(chk, at, rec, " after scaling")
    low, high = PLAUSIBLE_SCALE
    if kind in ("pga", "sa") and not low <= factor <= high:
        warning = (f"scale factor {factor:.4g} is outside {low:g} .. {high:g}: the record keeps "
                   "the duration and frequency content of an earthquake of another size")
        rec.warnings.append(f"{at}: {warning}")
        rec.notes.append(warning)
    return rec, spectral


def scaling_text(table):
    for key in ("scale", "scale_to_pga", "scale_to_sa"):
        if key in table:
            return {key: table[key]}
    return {}


def run_length(chk, sim, rec, info, pad, whose=""):
    """(record as the steps see it, step, stop time) of one motion under [simulation];
    ``whose`` names a suite's record in the messages."""
    step = chk.number(sim, "[simulation]", "step", rec.dt, positive=True)
    rec = _sampled_for(chk, sim, rec, step, info, whose)
    stop = chk.number(sim, "[simulation]", "stop_time", float(rec.time[-1]), positive=True)
    if stop > rec.time[-1] + 1e-9 * rec.dt and not pad:
        raise chk.error(f"[simulation] stop_time = {stop!r}",
                        f"is past the end of the ground motion{whose} ({rec.time[-1]:g} s); set "
                        "[ground_motion] pad_zeros = true to continue with zero input")
    if not stop / step <= MAX_SAMPLES:
        raise chk.error(f"[simulation] stop_time = {stop!r}",
                        f"needs {stop / step:.3g} steps of {step!r} s; at most "
                        f"{MAX_SAMPLES:,} are supported")
    n = int(round(stop / step))
    if n < 1:
        raise chk.error(f"[simulation] stop_time = {stop!r}", f"is shorter than one step "
                        f"({step!r} s)")
    if not math.isclose(n * step, stop, rel_tol=1e-9, abs_tol=1e-12):
        raise chk.error(f"[simulation] stop_time = {stop!r}",
                        f"is not a whole number of steps of {step!r} s")
    return rec, step, n * step


def _sampled_for(chk, sim, rec, step, info, whose=""):
    """The motion as the steps of ``step`` see it. A step equal to the motion's dt, or dt/m for
    a whole m, sees every sample (the first-order hold interpolates linearly in between); any
    other step would drop or shift samples, so it is refused unless [simulation] resample =
    true, which resamples the motion at the step by linear interpolation (said in the notes)."""
    resample = sim.get("resample", False)
    if not isinstance(resample, bool):
        raise chk.error(f"[simulation] resample = {resample!r}", "expected true or false")
    ratio = rec.dt / step
    m = round(ratio)
    if m >= 1 and abs(ratio - m) <= 1e-9 * ratio:
        return rec
    if not resample:
        raise chk.error(f"[simulation] step = {step!r}",
                        f"the ground motion{whose} is sampled at dt = {rec.dt!r} s; a step must "
                        "be dt or dt/m for a whole m (then the record is interpolated linearly "
                        "in between), or set [simulation] resample = true to resample the "
                        "motion at the step (linear interpolation; samples between the new "
                        "points are not seen)")
    resampled = motion.resample(rec, step)
    info["resampled"] = {"from_dt_s": rec.dt, "to_dt_s": step, "samples": len(resampled.time),
                         "method": "linear interpolation at the step; samples between the new "
                                   "points are not seen",
                         "pga_m_s2": resampled.pga}
    info["notes"] = list(resampled.notes)
    return resampled


def require_suite_to_scale(chk, where, scenario, study, scaler):
    """A study that scales a record suite itself ([design], [ida]): the scenario must give the
    suite, unscaled. ``study`` names it in the messages ("an IDA"), ``scaler`` what scales."""
    if scenario.suite is None:
        raise chk.error(where, f"{study} scales a record suite: give [ground_motion] records = "
                        '["..."] (e.g. records/suite_kt/*.csv)')
    scaling_key = next(iter(scenario.motion_info.get("scaling", {})), None)
    if scaling_key:
        raise chk.error(f"[ground_motion] {scaling_key}", f"{study} scales the records itself "
                        f"({scaler}); remove it")

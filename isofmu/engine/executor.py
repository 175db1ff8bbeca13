"""The executor of many runs that sweeps and record suites share: every point (a parameter set
driven by one of the study's motions) run on local worker processes, each of which
instantiates the FMU once and resets it between points (fmpy's efficient-loop pattern), on a
Dask distributed cluster (the FMU file shipped to the workers), or on the batch engine in this
process; every finished point appended at once to a partial log (a CRC-32 per row), so an
interrupted study keeps its points and ``--resume`` skips them; the fingerprint that ties a
log or a published result to what it was computed from; the choice of engine."""

import csv
import hashlib
import io
import json
import math
import os
import time
import zlib
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from ..inputs.checker import ScenarioError
from ..packaging.fmufile import fmu_info
from ..results import engineering
from ..results.output import write_text

#: Most local worker processes: more than a few per CPU only add processes and memory.
WORKERS_PER_CPU = 4
MAX_WORKERS = WORKERS_PER_CPU * (os.cpu_count() or 1)


@dataclass
class Point:
    index: int
    case: str
    values: tuple     # one per axis
    params: dict      # every FMU parameter
    motion: int = 0   # which of the run's motions drives it (a suite's record; a sweep has one)


def fingerprint(axes, points, motions, outputs, input_hold, fmu_guid, spectra=None,
                engine="fmu"):
    """Identifies the sweep's results by what they are computed from, after parsing and
    resolving (so a comment in the scenario changes nothing, a changed record does): the axes,
    every point's parameters (and motion), the ground-motion samples and step of every motion
    [(inputs, step)], the outputs, the input hold and the FMU's GUID (and the spectra settings
    a spectral value is computed with), and the engine (the batch engine's values differ from
    the FMU's in the last digits: a log is not resumed on the other engine)."""
    definition = {
        "axes": [[a.name, a.values] for a in axes],
        "points": [[p.case, list(p.values), sorted(p.params.items())] +
                   ([p.motion] if len(motions) > 1 else []) for p in points],
        "outputs": list(outputs), "input_hold": input_hold, "fmu": str(fmu_guid),
        "engine": engine}
    if any(o in engineering.SWEEP_METRICS for o in outputs) and spectra is not None:
        definition["spectra"] = [spectra.dampings[0], spectra.broadening]
    if len(motions) == 1:
        definition.update(step=float(motions[0][1]), samples=len(motions[0][0]))
    else:
        definition["motions"] = [[float(step), len(accel)] for accel, step in motions]
    h = hashlib.sha256(json.dumps(definition, sort_keys=True).encode())
    for accel, _ in motions:
        h.update(np.ascontiguousarray(accel, dtype="<f8").tobytes())
    return h.hexdigest()[:16]


_WORKER = {}


def _process_setup():
    """The one place a local worker process prepares itself before it loads the FMU: it
    ignores SIGINT (the parent handles Ctrl-C and cancels the pool) and ends when its parent
    ends, even after kill -9 of the parent (``process.init_worker``). Called first in every
    process of the local pool, never in the parent or on Dask."""
    from .process import init_worker
    init_worker()


def _pool_init(fmu_path, motions, outputs, spectra=None):
    _process_setup()
    _worker_init(fmu_path, motions, outputs, spectra)


def _worker_init(fmu_path, motions, outputs, spectra=None):
    """One FMU instance for the process, and the run's motions [(inputs, step)] (a sweep has
    one, a suite one per record), sent once rather than with every point."""
    from .runner import FmuRunner
    _WORKER.clear()
    _WORKER.update(runner=FmuRunner(fmu_path, instance_name=f"sweep{os.getpid()}"),
                   motions=[(np.asarray(a), s) for a, s in motions], outputs=list(outputs),
                   spectra=spectra)


def _worker_run(index, params, motion=0):
    w = _WORKER
    accel, step = w["motions"][motion]
    return index, engineering.point_values(w["runner"], accel, step, w["outputs"], params,
                                           w["spectra"])


def _dask_run(index, params, fmu_bytes, guid, accel, step, outputs, spectra=None):
    """A Dask task: the FMU arrives as bytes, is written once per worker process and loaded
    once; later tasks on that worker reuse the instance. The motion comes with the task (a
    future Dask resolves on the worker, which keeps it), so nothing of an earlier run's
    motions is reused."""
    if _WORKER.get("guid") != guid:
        import tempfile
        path = Path(tempfile.gettempdir()) / f"isofmu-{os.getpid()}-{abs(hash(guid))}.fmu"
        if not path.exists():
            path.write_bytes(fmu_bytes)
        if "runner" in _WORKER:
            _WORKER["runner"].close()
        _worker_init(path, [], outputs, spectra)
        _WORKER["guid"] = guid
    return index, engineering.point_values(_WORKER["runner"], np.asarray(accel), step, outputs,
                                           params, spectra)


def run_local(points, fmu, motions, outputs, workers, on_result, spectra=None):
    """Every point on ``workers`` local processes (or in this one), each point driven by its
    motion of ``motions`` [(inputs, step)]; ``on_result(index, values)`` as points finish."""
    if workers <= 1:
        _worker_init(fmu, motions, outputs, spectra)
        try:
            for p in points:
                on_result(*_worker_run(p.index, p.params, p.motion))
        finally:
            _WORKER.pop("runner").close()
        return
    ctx = get_context("spawn")  # a fresh interpreter per worker: nothing of the parent's FMI state
    with ProcessPoolExecutor(workers, mp_context=ctx, initializer=_pool_init,
                             initargs=(str(fmu), [(np.asarray(a).tolist(), s)
                                                  for a, s in motions], outputs,
                                       spectra)) as pool:
        futures = [pool.submit(_worker_run, p.index, p.params, p.motion) for p in points]
        try:
            for f in as_completed(futures):
                on_result(*f.result())
        except BaseException:
            for f in futures:
                f.cancel()
            raise


def run_dask(points, fmu, motions, outputs, scheduler, on_result, client=None, spectra=None):
    try:
        from distributed import Client, as_completed as dask_completed
    except ImportError:
        raise ScenarioError("--scheduler needs Dask distributed: pip install "
                            "'isofmu[dask]'") from None
    own = client is None
    client = client or Client(scheduler)
    try:
        guid = fmu_info(fmu)["guid"]
        fmu_bytes = client.scatter(Path(fmu).read_bytes(), broadcast=True)
        accels = client.scatter([np.asarray(a) for a, _ in motions], broadcast=True)
        futures = [client.submit(_dask_run, p.index, p.params, fmu_bytes, guid,
                                 accels[p.motion], motions[p.motion][1], outputs, spectra,
                                 pure=False)
                   for p in points]
        for f in dask_completed(futures):
            on_result(*f.result())
    finally:
        if own:
            client.close()


# ----------------------------------------------------------------------------------------------
# The partial log
# ----------------------------------------------------------------------------------------------

def row(point, peaks):
    return [point.index, point.case] + [repr(v) if isinstance(v, float) else v
                                        for v in point.values] + [repr(float(v)) for v in peaks]


def _csv_line(row):
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(row)
    return buf.getvalue()


def _partial_line(point, peaks):
    """One row of the partial log: the sweep.csv row and the CRC-32 of its text, so a torn,
    truncated or altered row is recognised (and its point recomputed)."""
    text = _csv_line(row(point, peaks))[:-1]
    return f"{text},{zlib.crc32(text.encode('utf-8')):08x}\n"


def read_partial(path, fp, points, n_outputs):
    """Peaks already computed: {point index: peaks}. Only complete rows count: ended by a line
    break, their checksum right, the point's index, case and axis values those of this sweep,
    every peak a finite number; any other row (a torn last line, garbage, invalid UTF-8) is
    dropped and its point computed again."""
    done = {}
    for index, fields, peaks, _ in read_partial_rows(path, fp, n_outputs):
        if 0 <= index < len(points) and _matches(points[index], fields, peaks):
            done[index] = peaks
    return done


def _matches(point, fields, peaks):
    return fields == [str(x) for x in row(point, peaks)]


def read_partial_rows(path, fp, n_outputs):
    """The log's complete rows [(index, fields, peaks, line)] in order: ended by a line break,
    their checksum right, every peak a finite number (whose point they are is for the caller
    to check)."""
    out = []
    if not path.exists():
        return out
    lines = path.read_bytes().split(b"\n")[:-1]  # the part after the last line break is torn
    if not lines or lines[0] != f"# sweep {fp}".encode():
        raise ScenarioError(f"{path}: was written for another sweep definition or FMU; "
                            "remove it or run without --resume")
    for raw in lines[2:]:
        try:
            text, crc = raw.decode("utf-8").rsplit(",", 1)
            if len(crc) != 8 or int(crc, 16) != zlib.crc32(text.encode("utf-8")):
                continue
            fields = next(csv.reader([text]))
            index = int(fields[0])
            peaks = [float(x) for x in fields[-n_outputs:]]
        except (ValueError, IndexError, StopIteration, csv.Error):
            continue
        if all(map(math.isfinite, peaks)):
            out.append((index, fields, peaks, raw.decode("utf-8") + "\n"))
    return out


def _partial_header(fp, header):
    return f"# sweep {fp}\n" + ",".join(header) + ",crc32\n"


def completed(out_dir, fp, files):
    """The summary of this very sweep (or suite: its ``files``, the table first) if its
    results are already published in out_dir."""
    from ..results.output import _marker
    marker = _marker(out_dir)
    if not marker or not set(files) <= set(marker["files"]):
        return None
    try:
        summary = json.loads((out_dir / "summary.json").read_text("utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or summary.get("fingerprint") != fp or \
            not (out_dir / files[0]).is_file():
        return None
    return summary


def compute(partial, fp, header, points, fmu, motions, outputs, workers, scheduler, client,
            resume, progress, spectra=None, engine="fmu"):
    """The values of every point, {index: values} (``engineering.point_values``: peaks, and
    spectral values with the ``spectra`` settings), run on local processes or Dask
    (``scheduler`` or ``client``), each finished point appended to the ``partial`` log at once
    (its columns ``header``: the study's table, a CRC-32 after each row); with ``resume`` the
    points the log already holds are not run again. Returns (values, the
    points run now, the local workers used, wall time in s). Shared by sweeps and suites. With
    ``engine`` "batch" the points run in this process on the batch engine instead."""
    peaks = read_partial(partial, fp, points, len(outputs)) if resume else {}
    todo = [p for p in points if p.index not in peaks]
    workers = min(workers or os.cpu_count() or 1, MAX_WORKERS, max(len(todo), 1))

    def execute(on_result):
        _execute(todo, fmu, motions, outputs, workers, scheduler, client, on_result, spectra,
                 engine)

    # the log starts again with only the rows accepted (a torn or bad row is not appended to)
    write_text(partial, _partial_header(fp, header) +
               "".join(_partial_line(points[i], peaks[i]) for i in sorted(peaks)))
    t0 = time.perf_counter()
    _compute_logged(partial, points, peaks, execute, progress)
    return peaks, todo, workers, time.perf_counter() - t0


def _execute(todo, fmu, motions, outputs, workers, scheduler, client, on_result, spectra,
             engine):
    if engine == "batch":
        run_batch(todo, motions, outputs, on_result, spectra)
    elif scheduler or client is not None:
        run_dask(todo, fmu, motions, outputs, scheduler, on_result, client, spectra)
    else:
        run_local(todo, fmu, motions, outputs, workers, on_result, spectra)


def compute_rounds(partial, fp, header, next_round, fmu, outputs, workers, scheduler, client,
                   resume, progress, spectra=None, engine="fmu"):
    """Rounds of points on the executor ``compute`` uses, each round planned from the values of
    every point before it (hunt-and-fill): ``next_round(values)`` gives the next round's
    (points, motions), its points' indices continuing the earlier rounds' and each point's
    motion an index into the round's motions, or None when the study is done. Every finished
    point goes into the ``partial`` log at once; with ``resume`` a point the log holds (the same
    index, case and axis values: the rounds are deterministic given the values) is not run
    again. Returns (values, the points run now, the most local workers used, wall time in
    s)."""
    logged = {}
    for index, fields, peaks, line in (read_partial_rows(partial, fp, len(outputs))
                                       if resume else []):
        logged.setdefault(index, []).append((fields, peaks, line))
    # the log starts again with the complete rows only (a torn row is not appended to)
    write_text(partial, _partial_header(fp, header) +
               "".join(line for i in sorted(logged) for _, _, line in logged[i]))
    values, ran, used = {}, [], 1
    t0 = time.perf_counter()
    try:
        with open(partial, "a", encoding="utf-8", newline="") as log:
            by_index = {}
            on_result = _logging(log, by_index, values, progress)
            while (plan := next_round(values)) is not None:
                points, motions = plan
                todo = []
                for p in points:
                    hit = [pk for f, pk, _ in logged.get(p.index, ()) if _matches(p, f, pk)]
                    if hit:
                        values[p.index] = hit[-1]
                        progress(1)
                    else:
                        todo.append(p)
                if not todo:
                    continue
                by_index.clear()
                by_index.update((p.index, p) for p in todo)
                n = min(workers or os.cpu_count() or 1, MAX_WORKERS, len(todo))
                used = max(used, n)
                _execute(todo, fmu, motions, outputs, n, scheduler, client, on_result,
                         spectra, engine)
                ran += todo
    finally:
        progress.close()
    return values, ran, used, time.perf_counter() - t0


#: points per call of the batch engine (each call runs them on every core's thread)
BATCH_CHUNK = 64


def run_batch(points, motions, outputs, on_result, spectra=None):
    """Every point on the C engine in this process: the points of the motions of one step in
    chunks of BATCH_CHUNK (each run its own motion), each chunk's runs on a thread per CPU
    (batch.simulate), as a worker would compute them (``engineering.point_values``: the same
    peaks); a spectral value needs the floor's history, so with one among the outputs each
    point goes on its own."""
    from . import batch
    if any(o in engineering.SWEEP_METRICS for o in outputs):
        runner = batch.BatchRunner()
        for p in points:
            accel, step = motions[p.motion]
            on_result(p.index, engineering.point_values(runner, accel, step, outputs,
                                                        p.params, spectra))
        return
    threads = os.cpu_count() or 1
    by_step = {}  # the points of every motion of one step, chunks across motions (an IDA's)
    for m, (accel, step) in enumerate(motions):
        by_step.setdefault(float(step), []).extend(p for p in points if p.motion == m)
    for step, mine in by_step.items():
        for first in range(0, len(mine), BATCH_CHUNK):
            chunk = mine[first:first + BATCH_CHUNK]
            peaks = batch.simulate([p.params for p in chunk],
                                   [motions[p.motion][0] for p in chunk], step, outputs,
                                   peaks_only=True, per_run=True, threads=threads)
            for p, values in zip(chunk, peaks):
                on_result(p.index, values.tolist())


def executor_name(scheduler, client, workers, engine="fmu"):
    """What ran the points, for the summary."""
    if engine == "batch":
        return "the batch engine in this process"
    if scheduler or client is not None:
        return f"dask {scheduler or 'client'}"
    return f"{workers} local process(es)"


def _logging(log, points, store, progress):
    """The callback of a finished point: its values into ``store``, its row into the partial
    ``log`` at once (flushed: an interruption keeps it for --resume), one step of progress;
    ``points[index]`` is the point."""
    def on_result(index, values):
        store[index] = values
        log.write(_partial_line(points[index], values))
        log.flush()
        progress(1)
    return on_result


def _compute_logged(partial, points, peaks, execute, progress):
    """Fill ``peaks`` by ``execute(on_result)``, appending every finished point to the partial
    log at once (flushed), so an interruption keeps it for --resume."""
    progress(len(peaks))
    with open(partial, "a", encoding="utf-8", newline="") as log:
        try:
            execute(_logging(log, points, peaks, progress))
        finally:
            progress.close()

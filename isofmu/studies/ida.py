"""Incremental dynamic analysis (issue 23): every record of the suite scaled to every stripe
of ``[ida] levels`` (the intensity measure: PSa at a period, or PGA, of the record as the
suite holds it), every case (a bearing law each, say), one run each on the executor sweeps and
suites use (``isofmu.engine.executor``: the C engine in chunks, local processes, Dask; the
partial log ``ida.partial.csv`` and ``--resume``). A point's motion is its record's FMU inputs
times the level's scale factor level / IM(record) (the inputs are linear in the record).

From the peaks, per case and limit state (an output and its capacity, ``[[ida.limit_state]]``),
the fragility of isofmu.analysis.fragility (Baker 2015): the lognormal of the first
exceedances on each record's IDA curve (the curve linear between stripes and from the origin
to the first stripe: a scaled linear response starts there) by the closed form, where every
record exceeds by the top stripe; the stripes' binomial maximum likelihood; a bootstrap over
the records for both. With ``[ida] method = "hunt"`` no stripes: per record and case,
hunt-and-fill (isofmu.analysis.hunt_fill) in rounds on the same executor
(``executor.compute_rounds``: each round one run of every unfinished record and case, planned
from the runs before, logged as it finishes, so --resume replans the same rounds), the
first exceedances of each limit state interpolated across their final brackets and fitted
by the closed form (no stripes: no binomial fit). Results: ``ida.csv`` (one row a run),
``fragility.csv``, ``ida.svg`` (the IDA curves per output and case), ``fragility.svg``,
``report.html``, ``summary.json``.
"""

import csv
import io
import math

import numpy as np

from ..analysis import fragility, hunt_fill
from ..engine.choice import choose_engine
from ..engine.executor import Point, compute_rounds, fingerprint
from ..fmu.constants import GRAVITY as G
from ..inputs.ground_motion import MAX_ACCELERATION
from ..inputs.ida import record_intensity
from ..inputs.motion import step_inputs
from ..inputs.scenario import ScenarioError
from ..packaging.fmufile import fmu_info
from ..results import figures
from ..results.engineering import unit_of
from ..results.output import write_text
from . import expect, sweep
from .protocol import ManyRuns, common_summary

PARTIAL = "ida.partial.csv"
FILES = ["ida.csv", "fragility.csv", "ida.svg", "ida.png", "fragility.svg", "fragility.png",
         "report.html", "summary.json"]
#: the grid of intensities (multiples of the top stripe) the bootstrap band is given on
BAND_POINTS = 60


def _number(v):
    return "" if v is None else repr(float(v))


#: the stripes' scaled motions (records x levels x samples) held at once: 2 values a sample
MAX_SAMPLES = 100_000_000


class Ida(ManyRuns):
    """An IDA (the driver's protocol)."""

    PARTIAL, FILES, UNIT, COUNT = PARTIAL, FILES, "run", "runs"
    REPORT = True

    def __init__(self, scenario, fmu, options):
        self.scenario, self.fmu, self.options = scenario, fmu, options
        s = self.settings = scenario.ida
        sweep.check_options(options)
        records, levels = scenario.suite, s.levels
        hunt = s.method == "hunt"
        per_record = s.hunt.max_runs if hunt else len(levels)
        total = len(scenario.cases) * len(records) * per_record
        if total > sweep.MAX_POINTS:
            what = "hunt max_runs" if hunt else "levels"
            raise ScenarioError(f"{scenario.path}: {total} runs ({len(scenario.cases)} case(s) "
                                f"x {len(records)} records x {per_record} {what}): at most "
                                f"{sweep.MAX_POINTS} per IDA")
        samples = sum(round(r.stop_time / r.step) for r in records) * (0 if hunt else len(levels))
        if samples > MAX_SAMPLES:  # the stripes' scaled motions are held in memory at once
            raise ScenarioError(f"{scenario.path}: the stripes' scaled records hold {samples} "
                                f"samples ({len(records)} records x {len(levels)} levels): at "
                                f"most {MAX_SAMPLES} (about 1.6 GB); fewer levels or records")
        self.intensities = []
        for rec in records:
            im = record_intensity(s, rec.motion)
            if not (math.isfinite(im) and im > 0):
                raise ScenarioError(f"{scenario.path}: [ida] record \"{rec.name}\": its "
                                    f"{s.describe()} is {im!r}, so it cannot be scaled")
            self.intensities.append(im)
        self.engine = choose_engine(options.engine or "auto", options.workers,
                                    options.scheduler or (options.client is not None))
        self.info = fmu_info(fmu)
        if hunt:
            self._plan_hunt()
            return
        self.factors = [[level / im for level in levels] for im in self.intensities]
        self.motions = []
        for rec, factors in zip(records, self.factors):
            n = int(round(rec.stop_time / rec.step))
            inputs = step_inputs(rec.motion, np.arange(n) * rec.step, scenario.input_hold)
            self.motions += [(inputs * f, rec.step) for f in factors]
        self.points = []
        for case in scenario.cases:
            for r, rec in enumerate(records):
                for j, level in enumerate(levels):
                    self.points.append(Point(len(self.points), case.name, (rec.name, level),
                                             case.params, r * len(levels) + j))
        self.log_axes = [sweep.Axis("record", [r.name for r in records], False),
                         sweep.Axis("level [m/s2]", list(levels), False)]
        self.fp = fingerprint(self.log_axes, self.points, self.motions, scenario.outputs,
                              scenario.input_hold, self.info["guid"], engine=self.engine[0])

    def _plan_hunt(self):
        """Hunt-and-fill: the records' unscaled inputs, the tracks (case, record) and the
        fingerprint of what the rounds are planned from (the hunt keys and the limit states
        too: they decide every intensity)."""
        scenario, s = self.scenario, self.settings
        self.inputs = []
        for rec in scenario.suite:
            n = int(round(rec.stop_time / rec.step))
            self.inputs.append((step_inputs(rec.motion, np.arange(n) * rec.step,
                                            scenario.input_hold), rec.step))
        self.tracks = [(c, r) for c in range(len(scenario.cases))
                       for r in range(len(scenario.suite))]
        self.columns = [scenario.outputs.index(ls.output) for ls in s.limit_states]
        h = s.hunt
        self.log_axes = [sweep.Axis("record", [r.name for r in scenario.suite], False),
                         sweep.Axis("intensity [m/s2]", [], False)]
        fp_axes = self.log_axes + [
            sweep.Axis("hunt", [h.start, h.step, h.growth, h.tolerance, h.max_runs], False),
            # the intensity measure and each record's value of it decide every scale factor
            sweep.Axis("IM", [s.intensity, s.period, s.damping, *self.intensities], False),
            sweep.Axis("limit states", [[ls.output, ls.capacity] for ls in s.limit_states],
                       False)]
        tracks = [Point(k, scenario.cases[c].name, (scenario.suite[r].name,),
                        scenario.cases[c].params, r) for k, (c, r) in enumerate(self.tracks)]
        self.points = []
        self.fp = fingerprint(fp_axes, tracks, self.inputs, scenario.outputs,
                              scenario.input_hold, self.info["guid"], engine=self.engine[0])

    # ------------------------------------------------------------------------------------------
    def compute(self, out_dir):
        if self.settings.method == "hunt":
            return self.compute_hunt(out_dir)
        r = sweep.Result(*self.run_points(out_dir, sweep._header(self.log_axes,
                                                                 self.scenario.outputs)))
        r.fits = self.fits(r.peaks)
        return r

    def compute_hunt(self, out_dir):
        """Rounds of runs until every track is done (hunt_fill.next_intensity None)."""
        from ..engine.progress import Progress
        scenario, s, o = self.scenario, self.settings, self.options
        caps = [ls.capacity for ls in s.limit_states]
        self.runs = {t: [] for t in self.tracks}   # (intensity, [peak per limit state])
        # a record is scaled no further than its PGA reaching MAX_ACCELERATION (the bound of
        # every scaled record: beyond it the hunt of a limit state never reached ends)
        ceilings = [MAX_ACCELERATION * im /  # the values, not a first-order hold's slopes
                    max(float(np.max(np.abs(np.reshape(a, (len(a), -1))[:, 0]))), 1e-300)
                    for (a, _), im in zip(self.inputs, self.intensities)]
        self.point_track = {}
        pending = []

        def next_round(values):
            for p in pending:
                peaks = values[p.index]
                self.runs[self.point_track[p.index]].append(
                    (p.values[1], [peaks[j] for j in self.columns]))
            pending.clear()
            motions = []
            for t in self.tracks:
                im = hunt_fill.next_intensity(self.runs[t], caps, s.hunt, ceilings[t[1]])
                if im is None:
                    continue
                c, r = t
                p = Point(len(self.points), scenario.cases[c].name,
                          (scenario.suite[r].name, float(im)), scenario.cases[c].params,
                          len(motions))
                accel, step = self.inputs[r]
                motions.append((accel * (p.values[1] / self.intensities[r]), step))
                self.point_track[p.index] = t
                self.points.append(p)
                pending.append(p)
            return (list(pending), motions) if pending else None

        progress = Progress(len(self.tracks) * s.hunt.max_runs, o.quiet, scenario.name,
                            unit=self.UNIT)
        r = sweep.Result(*compute_rounds(
            out_dir / self.PARTIAL, self.fp, sweep._header(self.log_axes, scenario.outputs),
            next_round, self.fmu, scenario.outputs, o.workers, o.scheduler, o.client, o.resume,
            progress, scenario.spectra, self.engine[0]))
        r.fits = self.fits(r.peaks)
        return r

    def hunt_curve(self, peaks, c, r, output):
        """(intensities, peaks of ``output``) of one track's runs, by intensity."""
        j = self.scenario.outputs.index(output)
        runs = sorted((p.values[1], peaks[p.index][j]) for p in self.points
                      if self.point_track[p.index] == (c, r))
        return np.array([x for x, _ in runs]), np.array([y for _, y in runs])

    def curves_of(self, peaks, case, output):
        """[(intensities, peaks)] per record of one case."""
        if self.settings.method == "hunt":
            c = [c.name for c in self.scenario.cases].index(case)
            return [self.hunt_curve(peaks, c, r, output)
                    for r in range(len(self.scenario.suite))]
        levels = np.asarray(self.settings.levels)
        return [(levels, row) for row in self.peaks_of(peaks, case, output)]

    def peaks_of(self, peaks, case, output):
        """(records, levels) array of one case's peaks of ``output``."""
        j = self.scenario.outputs.index(output)
        nr, nl = len(self.scenario.suite), len(self.settings.levels)
        c = [c.name for c in self.scenario.cases].index(case)
        first = c * nr * nl
        return np.array([[peaks[first + r * nl + k][j] for k in range(nl)]
                         for r in range(nr)])

    def fits(self, peaks):
        """Per case and limit state: the IDA and stripe fits and their bootstrap bands."""
        s, levels = self.settings, np.asarray(self.settings.levels)
        hunt = s.method == "hunt"
        if hunt:
            levels = np.array(sorted(p.values[1] for p in self.points))
        grid = np.geomspace(levels[0] / 4, levels[-1] * 1.5, BAND_POINTS)
        out = []
        for c, case in enumerate(self.scenario.cases):
            for k, ls in enumerate(s.limit_states):
                brackets = None
                if hunt:
                    n = len(self.scenario.suite)
                    runs = [self.runs[(c, r)] for r in range(n)]
                    first = np.array([hunt_fill.first_exceedance(x, k, ls.capacity)
                                      for x in runs])
                    brackets = [hunt_fill.bracket(x, k, ls.capacity) for x in runs]
                    exceed = None
                else:
                    edp = self.peaks_of(peaks, case.name, ls.output)
                    exceed = hunt_fill.exceeds(edp, ls.capacity)
                    first = first_exceedances(levels, edp, ls.capacity)
                    n = len(edp)

                def ida_of(draws, first=first):
                    """every draw's closed form at once (fragility.ida_fits)"""
                    if np.isnan(first).any():  # a record never exceeds: no closed form
                        return [None] * len(draws)
                    return fragility.ida_fits(first[draws])

                def msa_of(draws, exceed=exceed, n=n):
                    """every draw's stripes fitted at once (fragility.msa_fits)"""
                    return fragility.msa_fits(levels, n, exceed[draws].sum(axis=1), records=n)
                everyone = np.arange(n)
                entry = {"case": case.name, "limit_state": ls, "first": first,
                         "counts": None if hunt else exceed.sum(axis=0), "records": n,
                         "grid": grid, "brackets": self._brackets(brackets, c)}
                if hunt:
                    entry["msa"] = (None, None)
                for method, fit_of in ((("ida", ida_of),) if hunt else
                                       (("ida", ida_of), ("msa", msa_of))):
                    fit = fit_of(everyone[None])[0]
                    band = (fragility.bootstrap(fit_of, n, grid, s.bootstrap, s.seed,
                                                s.confidence, batch=True)
                            if fit is not None and s.bootstrap else None)
                    entry[method] = (fit, band)
                out.append(entry)
        return out

    def _brackets(self, brackets, c):
        """Per record the final bracket of hunt-and-fill: its intensities, scale factors and
        peaks, and the runs the record took (None for stripes)."""
        if brackets is None:
            return None
        out = []
        for r, (rec, b) in enumerate(zip(self.scenario.suite, brackets)):
            entry = {"record": rec.name, "runs": len(self.runs[(c, r)])}
            if b is not None:
                lo, y_lo, hi, y_hi = b
                im = self.intensities[r]
                entry.update(below_m_s2=lo, below_scale=lo / im, below_peak=y_lo,
                             above_m_s2=hi, above_scale=hi / im, above_peak=y_hi)
            out.append(entry)
        return out

    # ------------------------------------------------------------------------------------------
    def summary(self, r):
        scenario, s = self.scenario, self.settings
        out = common_summary(scenario, self.info)
        out["input_hold"] = scenario.input_hold
        out["ground_motion"] = dict(scenario.motion_info)
        out["records"] = {rec.name: dict(rec.info, step_s=rec.step, stop_time_s=rec.stop_time,
                                         intensity_m_s2=im)
                          for rec, im in zip(scenario.suite, self.intensities)}
        out["ida"] = {"intensity": s.intensity, "measure": s.describe(),
                      "period_s": s.period if s.intensity == "PSa" else None,
                      "damping": s.damping if s.intensity == "PSa" else None,
                      "levels_m_s2": list(s.levels),
                      "levels_g": [v / G for v in s.levels],
                      "scheme": s.method,
                      "hunt": None if s.hunt is None else {
                          "start_m_s2": s.hunt.start, "step_m_s2": s.hunt.step,
                          "growth": s.hunt.growth, "tolerance_m_s2": s.hunt.tolerance,
                          "max_runs": s.hunt.max_runs,
                          "method": "Vamvatsikos & Cornell 2004 (EESD 33(11)) hunt-and-fill: "
                                    "hunt up by a growing step to the first exceedance of "
                                    "every limit state, then bisect each bracket to the "
                                    "tolerance"},
                      "limit_states": [{"name": ls.name, "output": ls.output,
                                        "capacity": ls.capacity, "unit": unit_of(ls.output)}
                                       for ls in s.limit_states],
                      "bootstrap": {"samples": s.bootstrap, "confidence": s.confidence,
                                    "seed": s.seed},
                      "method": "Baker 2015 (Earthquake Spectra 31(1)): ida = the lognormal "
                                "of the first exceedances (eq. 3-4, the curve linear between "
                                "stripes), msa = binomial maximum likelihood of the stripes' "
                                "counts (eq. 11)"}
        out["fragility"] = [_fit_summary(e) for e in r.fits]
        expectations = check_expectations(scenario, out["fragility"])
        out.update(study="ida", runs=len(self.points), computed_now=len(r.todo),
                   resumed=len(self.points) - len(r.todo), engine=self.engine[0],
                   engine_choice=self.engine[1], executor=self.executor(r.workers),
                   wall_time_s=r.wall, expectations=expectations, files=self.names(),
                   fingerprint=self.fp)
        return out

    def write(self, folder, r, summary):
        return [write_text(folder / "ida.csv", self.ida_csv(r.peaks)),
                write_text(folder / "fragility.csv", fragility_csv(summary["fragility"]))]

    def ida_csv(self, peaks):
        """One row a run: case, record, level, the record's IM as held, the scale factor, the
        peaks."""
        scenario = self.scenario
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["case", "record", "level [m/s2]", "record IM [m/s2]", "scale factor"] +
                   [f"peak {o} [{unit_of(o)}]" for o in scenario.outputs])
        if self.settings.method == "hunt":  # every run, by case, record and intensity
            for p in sorted(self.points, key=lambda p: (*self.point_track[p.index],
                                                        p.values[1])):
                im = self.intensities[self.point_track[p.index][1]]
                w.writerow([p.case, p.values[0], _number(p.values[1]), _number(im),
                            _number(p.values[1] / im)] + [_number(v) for v in peaks[p.index]])
            return buf.getvalue()
        nl = len(self.settings.levels)
        for p in self.points:
            r, k = divmod(p.motion, nl)
            w.writerow([p.case, p.values[0], _number(p.values[1]),
                        _number(self.intensities[r]), _number(self.factors[r][k])] +
                       [_number(v) for v in peaks[p.index]])
        return buf.getvalue()

    def draw(self, folder, r, summary):
        scenario, s = self.scenario, self.settings
        curves = {(case.name, o): self.curves_of(r.peaks, case.name, o)
                  for case in scenario.cases for o in scenario.outputs}
        files = figures.ida_curves(folder, scenario, s, curves,
                                   {o: unit_of(o) for o in scenario.outputs})
        files += figures.fragility_curves(folder, scenario, s, r.fits)
        return files

    @staticmethod
    def table(s):
        return format_summary(s)


def check_expectations(scenario, fits):
    """The [[expect]] rows: ``stat`` "msa_median" etc. of the first limit state on the output
    (isofmu.inputs.ida.EXPECT_STATS), its value None (failed) where there is no fit."""
    def value_of(e):
        fit = next(f for f in fits if f["case"] == e.case and f["output"] == e.output)
        method, quantity = e.stat.split("_")
        entry = fit[method]
        if "none" in entry:
            return math.nan
        return entry["median_m_s2" if quantity == "median" else "dispersion"]
    rows = expect.check(scenario.expectations, value_of)
    for row in rows:
        if math.isnan(row["value"]):
            row["value"] = None
    return rows


def first_exceedances(levels, edp, capacity):
    """Per record (rows of ``edp`` at ``levels``): the intensity at which its IDA curve first
    reaches ``capacity``, the curve linear between stripes and from (0, 0) to the first
    (NaN where no stripe reaches it)."""
    out = np.full(len(edp), np.nan)
    im = np.concatenate([[0.0], levels])
    for r, row in enumerate(edp):
        y = np.concatenate([[0.0], row])
        hit = np.nonzero(hunt_fill.exceeds(row, capacity))[0]
        if not len(hit):
            continue
        k = hit[0] + 1
        out[r] = hunt_fill.crossing(im[k - 1], y[k - 1], im[k], y[k], capacity)
    return out


def _fit_summary(e):
    ls = e["limit_state"]
    out = {"case": e["case"], "limit_state": ls.name, "output": ls.output,
           "capacity": ls.capacity, "unit": unit_of(ls.output), "records": e["records"],
           "first_exceedance_m_s2": [None if math.isnan(x) else float(x) for x in e["first"]],
           "exceedances_per_level": (None if e["counts"] is None else
                                     [int(c) for c in e["counts"]])}
    if e.get("brackets") is not None:
        out["brackets"] = e["brackets"]
    for method in ("ida", "msa"):
        fit, band = e[method]
        entry = None
        if fit is not None:
            entry = {"median_m_s2": fit.median, "median_g": fit.median / G,
                     "dispersion": fit.dispersion}
            if band is not None:
                entry["band"] = {"confidence": band.confidence, "samples": band.samples,
                                 "fitted": band.fitted,
                                 "median_m_s2": list(band.median),
                                 "dispersion": list(band.dispersion),
                                 "grid_m_s2": band.grid.tolist(),
                                 "low": band.low.tolist(), "high": band.high.tolist()}
        elif method == "ida":
            missing = sum(math.isnan(x) for x in e["first"])
            top = "within max_runs" if e["counts"] is None else "by the top level"
            entry = {"none": f"{missing} of {e['records']} records do not reach the capacity "
                             f"{top}" if missing else
                             "the first exceedances are all equal"}
        elif e["counts"] is None:
            entry = {"none": "hunt-and-fill has no stripes: the closed form of the first "
                             "exceedances only"}
        else:
            entry = {"none": "the stripes' counts are separated (every stripe below some "
                             "level without exceedance, every one above all exceeded, or "
                             "none or all exceed): the likelihood has no maximum"}
        out[method] = entry
    return out


def fragility_csv(fits):
    """One row per case x limit state x method."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["case", "limit state", "output", "capacity", "unit", "method", "records",
                "median [m/s2]", "median [g]", "dispersion", "band confidence",
                "median low [m/s2]", "median high [m/s2]", "dispersion low",
                "dispersion high", "bootstrap fitted", "note"])
    for f in fits:
        for method in ("ida", "msa"):
            e = f[method]
            band = e.get("band") or {}
            lo_hi = band.get("median_m_s2", (None, None))
            d_lo_hi = band.get("dispersion", (None, None))
            w.writerow([f["case"], f["limit_state"], f["output"], _number(f["capacity"]),
                        f["unit"], method, f["records"], _number(e.get("median_m_s2")),
                        _number(e.get("median_g")), _number(e.get("dispersion")),
                        _number(band.get("confidence")), _number(lo_hi[0]),
                        _number(lo_hi[1]), _number(d_lo_hi[0]), _number(d_lo_hi[1]),
                        band.get("fitted", ""), e.get("none", "")])
    return buf.getvalue()


def format_summary(s):
    if s.get("already_complete"):
        return (f"ida {s['scenario']} is complete: its {s['runs']} runs were run and "
                f"published before (fingerprint {s['fingerprint']}); nothing rerun")
    ida = s["ida"]
    how = (f"{len(ida['levels_m_s2'])} levels" if ida.get("scheme") != "hunt" else
           f"hunt-and-fill (at most {ida['hunt']['max_runs']} runs each)")
    lines = [f"ida {s['scenario']}: {len(s['cases'])} case(s) x {len(s['records'])} records x "
             f"{how} of {ida['measure']} = {s['runs']} runs "
             f"({s['computed_now']} run now, {s['resumed']} resumed) in "
             f"{s['wall_time_s']:.2f} s on {s['executor']}",
             f"{'case':24s} {'limit state':34s} {'method':6s} {'median [g]':>10s} "
             f"{'beta':>6s} {'median band [g]':>17s}"]
    methods = ("ida",) if ida.get("scheme") == "hunt" else ("ida", "msa")
    for f in s["fragility"]:
        for method in methods:
            e = f[method]
            if "none" in e:
                lines.append(f"{f['case']:24s} {f['limit_state']:34s} {method:6s} "
                             f"{'-':>10s} {'-':>6s}  no fit: {e['none']}")
                continue
            band = e.get("band")
            shown = (f"{band['median_m_s2'][0] / G:.3f}-{band['median_m_s2'][1] / G:.3f}"
                     if band else "-")
            lines.append(f"{f['case']:24s} {f['limit_state']:34s} {method:6s} "
                         f"{e['median_g']:10.4f} {e['dispersion']:6.3f} {shown:>17s}")
    return "\n".join(lines + expect.table_lines(s["expectations"]))

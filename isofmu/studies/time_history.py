"""The time-history study of ``isofmu run``: every case driven through the FMU by the
scenario's ground motion; one CSV per case, the peaks in summary.json, the figures
(``isofmu.results.figures``), and the terminal table of peaks."""

import sys
import unicodedata

import numpy as np

from ..results import engineering, figures, output, units
from . import expect
from .protocol import CaseStudy
from ..analysis.model import OUTPUT_UNITS, PEAK_OUTPUTS
from ..inputs.motion import input_at, step_inputs
from ..inputs.scenario import ScenarioError
from ..results.stats import fitted_amplitude, peak

#: what the FMU is given over each communication step, by [simulation] input_hold
INPUT_TEXT = {
    "linear": "first-order hold: the motion's line over each step (ground_acceleration at its "
              "start and ground_acceleration_slope), the exact response to the linearly "
              "interpolated record (exact integrator) or textbook Newmark-beta",
    "zero": "zero-order hold: the motion's value at the start of each step, held over it "
            "(ground_acceleration only, as a master that sends no slope)"}


def steps(scenario):
    return int(round(scenario.stop_time / scenario.step))


def total_steps(scenario):
    return len(scenario.cases) * steps(scenario)


def csv_stems(scenario, case):
    """The CSV files a case writes (without .csv): its time history, and its spectra."""
    stem = output.file_name(case.name)
    return [stem] + ([f"spectra_{stem}"] if scenario.spectra is not None else [])


def check(scenario):
    """Refuse, before anything runs, cases whose names give the same CSV file name (also
    through the spectra files: a case "spectra_x" and a case "x"), or names that differ only in
    letter case or Unicode normalisation ("Case.csv", "case.csv"): one file on the
    case-insensitive file systems of macOS and Windows (issue 20)."""
    names = [stem for c in scenario.cases for stem in csv_stems(scenario, c)]
    if len(set(names)) < len(names):
        clash = next(n for n in names if names.count(n) > 1)
        raise ScenarioError(f"{scenario.path}: [[case]] names map to the same file name "
                            f"{clash}.csv; rename one of them")
    seen = {}
    for stem in names:
        # simple (one-to-one) upper case, as NTFS compares names: "ß" stays, "é" is "É"
        key = "".join(u if len(u := c.upper()) == 1 else c
                      for c in unicodedata.normalize("NFC", stem))
        if key in seen:
            raise ScenarioError(f"{scenario.path}: [[case]] names give the files {seen[key]}.csv "
                                f"and {stem}.csv, which differ only in letter case (one file "
                                "on macOS and Windows); rename one of them")
        seen[key] = stem


class Result:
    """The communication times, the ground acceleration the FMU saw at them and
    {case: {output: values}} of one run."""

    def __init__(self, times, ground, series):
        self.times, self.ground, self.series = times, ground, series


def simulate(scenario, runner, progress):
    n = steps(scenario)
    times = np.round(np.arange(n + 1) * scenario.step, 12)  # 0.06, not 0.06000000000000001
    inputs = step_inputs(scenario.motion, times[:-1], scenario.input_hold)
    # the FMU's running peaks are recorded for every case (summary.json: fmu_running_peaks)
    # and what the engineering quantities and spectra are computed from
    names = list(dict.fromkeys(scenario.outputs + PEAK_OUTPUTS + engineering.needed_outputs()))
    series = {}
    for case in scenario.cases:
        out = runner.run(inputs, scenario.step, names, params=case.params, progress=progress)
        series[case.name] = {name: out[:, i] for i, name in enumerate(names)}
    if scenario.input_hold == "zero":  # the value held over each step (last one repeated)
        ground = np.append(inputs, inputs[-1])
    else:  # the record's line: its value at every communication point
        ground = input_at(scenario.motion, times)
    return Result(times, ground, series)


def _record_line(scenario, times):
    """The ground motion as the spectra see it: the record's line at the communication points
    (with a zero-order hold too: a spectrum is of the record, not of what a master held)."""
    return input_at(scenario.motion, times)


def check_expectations(scenario, result):
    def value_of(exp):
        times = result.times
        if exp.after > times[-1]:
            raise ScenarioError(f"{scenario.path}: [[expect]] after = {exp.after!r}: is past "
                                f"the end of the run ({times[-1]:g} s)")
        keep = times >= exp.after - 1e-12
        t, y = times[keep], result.series[exp.case][exp.output][keep]
        if exp.stat == "peak":
            return peak(t, y)[0]
        if exp.stat == "peak_time":
            return peak(t, y)[1]
        if exp.stat == "rms":
            return float(np.sqrt(np.mean(y**2)))
        return fitted_amplitude(t, y, scenario.motion_info["frequency_rad_s"])
    return expect.check(scenario.expectations, value_of)


def _label(name):
    return f"{name} [{OUTPUT_UNITS[name]}]"


def write(scenario, out_dir, result, summary):
    """The case CSVs, and the time history's part of the summary; returns the files."""
    summary["simulation"] = {"step_s": scenario.step, "stop_time_s": scenario.stop_time,
                             "steps": steps(scenario),
                             "input_hold": scenario.input_hold,
                             "input": INPUT_TEXT[scenario.input_hold]}
    summary["ground_motion"] = dict(scenario.motion_info)
    if scenario.spectra is not None:
        summary["spectra"] = {
            "damping": scenario.spectra.dampings, "periods_s": scenario.spectra.periods.tolist(),
            "broadening": scenario.spectra.broadening,
            "method": "linear elastic SDOF, exact map for the record linear between the "
                      "communication points (Nigam-Jennings), at rest at t = 0, peaks at "
                      "the communication points; PSa = w^2 Sd, PSv = w Sd; of the absolute "
                      "accelerations of the ground, base mat, structure (floor) and "
                      "equipment; demand at the equipment period T_e = 2 pi/w_e: the "
                      "largest floor PSa within +-broadening of T_e (ASCE 4 peak "
                      "broadening)"}
    times, files = result.times, []
    for case in scenario.cases:
        s = result.series[case.name]
        entry = summary["cases"][case.name]
        entry["peaks"] = {o: dict(zip(("peak", "time_s"), peak(times, s[o])),
                                  unit=OUTPUT_UNITS[o]) for o in scenario.outputs}
        entry["extremes"] = {o: dict(engineering.extremes(times, s[o]), unit=OUTPUT_UNITS[o])
                             for o in scenario.outputs}
        entry["fmu_running_peaks"] = {o: float(s[o][-1]) for o in PEAK_OUTPUTS}
        entry["engineering"] = engineering.quantities(times, s, case.params)
        entry["modal"] = engineering.modal(case.params, s)  # nonlinear: k_eff of its loop
        columns = [times] + [s[o] for o in scenario.outputs]
        names = ["time [s]"] + [_label(o) for o in scenario.outputs]
        stems = csv_stems(scenario, case)
        files.append(output.write_csv(out_dir / f"{stems[0]}.csv", columns, names))
        if scenario.spectra is not None:
            files.append(_write_spectra(scenario, out_dir, result, case, entry, stems[1]))
    params = {c.name: c.params for c in scenario.cases}
    ratios = engineering.reduction(summary["cases"], params)
    if ratios is not None:
        summary["reduction"] = ratios
    # the bearings' loops and their equivalent linear properties
    return files + engineering.equivalent_linear_entries(scenario, out_dir, result, summary)


def _write_spectra(scenario, out_dir, result, case, entry, stem):
    """A case's spectra into summary.json and spectra_<case>.csv."""
    settings, h = scenario.spectra, scenario.step
    levels = engineering.case_spectra(h, _record_line(scenario, result.times),
                                      result.series[case.name], settings)
    entry["spectra"] = engineering.spectra_json(levels)
    entry["spectral_demand"] = engineering.spectral_demand(
        h, result.series[case.name][engineering.SPECTRUM_LEVELS[engineering.FLOOR]],
        case.params, settings)
    columns, names = engineering.spectra_columns(levels)
    return output.write_csv(out_dir / f"{stem}.csv", columns, names)


def plot(scenario, out_dir, result, summary):
    """The figures (isofmu.results.figures, in the formats asked for): the ground motion, one
    figure per output with a panel per case, the equipment against the structure (Fig. 22.13)
    and the floor spectra; drawn side by side (figures.drawn)."""
    shown = scenario.report_units
    cases = [(c.name, bool(c.params["fixed_base"])) for c in scenario.cases]
    times, text = result.times, scenario.description or scenario.name
    jobs = ([(figures.ground_motion, (out_dir, times, result.ground, scenario.motion_info,
                                      text, shown))]
            + [(figures.output_panels, (out_dir, times, result.series, cases, o,
                                        OUTPUT_UNITS[o], text, shown)) for o in scenario.outputs]
            + [(figures.equipment_vs_structure, (out_dir, times, result.series, cases, text,
                                                 shown)),
               (figures.spectra_of, (out_dir, summary, text, shown))])
    return figures.drawn(jobs, first=[len(jobs) - 1])  # the floor spectra: the slowest


def table_lines(summary):
    """The ground motion and the peak of every output of every case, in the [report] units."""
    g = summary["ground_motion"]
    shown = units.from_dict(summary.get("report", {}).get("units"))
    acc = shown.unit("m/s2")
    lines = [f"ground motion: {g['source']}, scale {g['scale_factor']:.6g}, PGA "
             f"{shown.convert(g['pga_m_s2'], 'm/s2'):.5g} {acc}, dt {g['dt_s']:g} s, "
             f"{g['duration_s']:g} s; step {summary['simulation']['step_s']:g} s",
             f"{'case':24s} {'output':26s} {'peak':>12s} {'unit':6s} {'at [s]':>8s}"]
    for cname, c in summary["cases"].items():
        for o, pk in c["peaks"].items():
            lines.append(f"{cname:24s} {o:26s} {shown.convert(pk['peak'], pk['unit']):12.5g} "
                         f"{shown.unit(pk['unit']):6s} {pk['time_s']:8.2f}")
    lines += equivalent_linear_lines(summary)
    return lines


def equivalent_linear_lines(summary):
    """A nonlinear case's equivalent linear bearing (ASCE 7-16 ch. 17, summary.json's
    ``equivalent_linear``): the design beta_eff at D first, the record's peak-cycle ratio
    named as what it is."""
    lines = []
    for cname, c in summary["cases"].items():
        eq = c.get("equivalent_linear")
        if not eq or "effective_stiffness_N_m" not in eq:
            continue
        d = (abs(eq["max_displacement_m"]) + abs(eq["min_displacement_m"])) / 2
        lines.append(f"{cname}: equivalent linear bearing (ASCE 7-16 ch. 17) at D = {d:.4g} m: "
                     f"k_eff = {eq['effective_stiffness_N_m']:.4g} N/m, T_eff = "
                     f"{eq['effective_period_s']:.3g} s, beta_eff = "
                     f"{eq['effective_damping']:.3f} (the law's loop at D, eq. 17.8-2; the "
                     f"record's cycle through the peak over its (|D+| + |D-|)^2: "
                     f"{eq['peak_cycle_damping']:.3f})")
    return lines


class TimeHistory(CaseStudy):
    """The study of ``isofmu run`` for this scenario (isofmu.studies.driver's protocol): this
    module's functions."""
    module = sys.modules[__name__]

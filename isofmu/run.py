"""``isofmu run``: execute a scenario through the FMU and write CSV, summary.json and plots.

Files are written to a temporary name in the output folder and renamed into place, so an
interrupted or failed run never leaves a half-written file behind.
"""

import json
import math
import os
import re
import shutil
import tempfile
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from . import closed_form, kernel, model
from .runner import FmuRunner
from .scenario import OUTPUT_UNITS, ScenarioError, input_at

PEAK_OUTPUTS = ["equipment.peak_acceleration", "structure.peak_acceleration",
                "base.peak_acceleration", "base.peak_displacement"]


# ----------------------------------------------------------------------------------------------
# Atomic files
# ----------------------------------------------------------------------------------------------

def _atomic(path, write):
    path = Path(path)
    tmp = path.with_name(f".{path.name}.part")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def write_text(path, text):
    return _atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))


def write_csv(path, columns, names):
    """CSV with a header of 'name [unit]' and full-precision values."""
    header = ",".join(names)
    body = "\n".join(",".join(repr(float(v)) for v in row) for row in zip(*columns))
    return write_text(path, header + "\n" + body + "\n")


def save_figure(fig, path):
    import matplotlib.pyplot as plt
    try:
        fig.tight_layout()
        return _atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120))
    finally:
        plt.close(fig)


def file_name(text):
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_") or "case"


def strict_json(value):
    """JSON text without NaN/Infinity (not JSON): non-finite numbers become null."""
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v
    return json.dumps(clean(value), indent=2, allow_nan=False) + "\n"


class Staging:
    """Results are written into a staging folder beside ``out_dir`` and published only when
    all of them exist: each file is renamed into ``out_dir`` (summary.json last) and the files
    an earlier run listed in its summary.json but this one did not write are removed, so the
    folder never mixes two runs and a failure leaves the earlier results as they were."""

    def __init__(self, out_dir):
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.out_dir.name}.staging-",
                                          dir=self.out_dir))

    def __enter__(self):
        return self

    def publish(self):
        previous = set()
        try:
            previous = set(json.loads((self.out_dir / "summary.json").read_text())["files"])
        except (OSError, ValueError, KeyError, TypeError):
            pass
        new = sorted(p.name for p in self.path.iterdir())
        for name in sorted(new, key=lambda n: n == "summary.json"):
            os.replace(self.path / name, self.out_dir / name)
        for name in previous - set(new):
            if "/" not in name and name != "summary.json":
                (self.out_dir / name).unlink(missing_ok=True)

    def __exit__(self, *exc):
        shutil.rmtree(self.path, ignore_errors=True)


# ----------------------------------------------------------------------------------------------
# Statistics
# ----------------------------------------------------------------------------------------------

def peak(t, y):
    i = int(np.argmax(np.abs(y)))
    return float(abs(y[i])), float(t[i])


def fitted_amplitude(t, y, omega):
    """Amplitude of the best-fitting sinusoid (plus offset) of frequency omega."""
    basis = np.column_stack([np.cos(omega * t), np.sin(omega * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    return float(math.hypot(coef[0], coef[1]))


def output_response(p, omega):
    """Complex steady-state amplitude of every (non-peak) output per unit ground acceleration,
    from the damped equations of motion (K - w^2 M + i w C) X = -M r."""
    m, k, c = model.matrices(p)
    n = len(m)
    x = np.linalg.solve(k - omega**2 * m + 1j * omega * c, -m @ np.ones(n))
    z = np.zeros(6, dtype=complex)
    z[:n], z[3:3 + n] = x, 1j * omega * x
    rows, direct = kernel.output_rows(p)
    out = {name: z[i] for i, (name, _, _) in enumerate(kernel.OUTPUTS[:6])}
    for (name, _, _), row, d in zip(kernel.OUTPUTS[6:11], rows, direct):
        out[name] = np.dot(row, z) + d
    return out


def undamped_closed_form(p, omega):
    """Eq. 22.20 (isolated) or eq. 22.21 (fixed base): |a/a_g| of equipment, structure, base."""
    f = closed_form.rigid_bearing_accelerations if p["fixed_base"] else \
        closed_form.harmonic_accelerations
    a = np.abs(f(p, omega))
    return dict(zip(("equipment.acceleration", "structure.acceleration", "base.acceleration"), a))


# ----------------------------------------------------------------------------------------------
# Running
# ----------------------------------------------------------------------------------------------

def fmu_info(fmu):
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return {"path": str(fmu), "guid": root.get("guid"), "version": root.get("version"),
            "generation_tool": root.get("generationTool"), "model_name": root.get("modelName")}


class Progress:
    """tqdm bar over all steps of a run, shown only if the run lasts more than about a second."""

    def __init__(self, total, quiet, desc, unit="step"):
        self.bar = None
        if not quiet:
            from tqdm import tqdm
            self.bar = tqdm(total=total, delay=1.0, unit=unit, unit_scale=unit == "step",
                            desc=desc, leave=False)

    def __call__(self, n):
        if self.bar is not None:
            self.bar.update(n)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def run_time_history(scenario, runner, progress):
    n = int(round(scenario.stop_time / scenario.step))
    times = np.round(np.arange(n + 1) * scenario.step, 12)  # 0.06, not 0.06000000000000001
    u = input_at(scenario.motion, times[:-1], scenario.motion_info["pad_zeros"])
    names = scenario.outputs + [o for o in PEAK_OUTPUTS if o not in scenario.outputs]
    results = {}
    for case in scenario.cases:
        out = runner.run(u, scenario.step, names, params=case.params, progress=progress)
        results[case.name] = {name: out[:, i] for i, name in enumerate(names)}
    ground = np.append(u, u[-1])  # the value held over each step (last one repeated)
    return times, ground, results


def harmonic_steps(fr, omega):
    """Steps of a frequency-response run at omega: points_per_period a period, at most
    max_step long, a whole number of them over settle + measure."""
    duration = fr.settle + fr.measure
    return max(int(math.ceil(duration / min(fr.max_step,
                                            2 * math.pi / omega / fr.points_per_period))), 1)


def run_frequency_response(scenario, runner, progress):
    fr = scenario.frequency_response
    duration = fr.settle + fr.measure
    results = {}
    for case in scenario.cases:
        rows = {o: [] for o in scenario.outputs}
        for omega in fr.frequencies:
            n = harmonic_steps(fr, omega)
            h = duration / n
            t = np.arange(n + 1) * h
            out = runner.run(fr.amplitude * np.sin(omega * t[:-1]), h, scenario.outputs,
                             params=case.params, progress=progress)
            window = t >= fr.settle
            for i, name in enumerate(scenario.outputs):
                rows[name].append(fitted_amplitude(t[window], out[window, i], omega) /
                                  fr.amplitude)
        expected = [output_response(case.params, w) for w in fr.frequencies]
        closed = [undamped_closed_form(case.params, w) for w in fr.frequencies]
        results[case.name] = {
            name: {"fmu": np.array(rows[name]),
                   "damped": np.array([abs(e[name]) for e in expected]),
                   "closed_form": np.array([c.get(name, np.nan) for c in closed])}
            for name in scenario.outputs}
    return results


def _label(name):
    return f"{name} [{OUTPUT_UNITS[name]}]"


def evaluate(scenario, exp, series, times):
    """The value of one [[expect]] statistic."""
    if exp.stat == "transmissibility_max_error":
        r = series[exp.case][exp.output]
        return float(np.max(np.abs(r["fmu"] / r["damped"] - 1.0)))
    y = series[exp.case][exp.output]
    keep = times >= exp.after - 1e-12
    t, y = times[keep], y[keep]
    if exp.stat == "peak":
        return peak(t, y)[0]
    if exp.stat == "peak_time":
        return peak(t, y)[1]
    if exp.stat == "rms":
        return float(np.sqrt(np.mean(y**2)))
    omega = scenario.motion_info.get("frequency_rad_s")
    return fitted_amplitude(t, y, omega)


def check_expectations(scenario, series, times):
    rows = []
    for exp in scenario.expectations:
        if times is not None and exp.after > times[-1]:
            raise ScenarioError(f"{scenario.path}: [[expect]] after = {exp.after!r}: is past "
                                f"the end of the run ({times[-1]:g} s)")
        if exp.stat == "transmissibility_max_error" and scenario.frequency_response is None:
            raise ScenarioError(f"{scenario.path}: [[expect]] stat = "
                                f"'transmissibility_max_error' needs a [frequency_response]")
        if exp.stat == "steady_amplitude" and "frequency_rad_s" not in scenario.motion_info:
            raise ScenarioError(f"{scenario.path}: [[expect]] stat = 'steady_amplitude' needs a "
                                "harmonic [ground_motion]")
        if scenario.frequency_response is not None and \
                exp.stat != "transmissibility_max_error":
            raise ScenarioError(f"{scenario.path}: [[expect]] stat = {exp.stat!r}: a "
                                "[frequency_response] scenario supports "
                                "'transmissibility_max_error' only")
        value = evaluate(scenario, exp, series, times)
        rows.append({"case": exp.case, "output": exp.output, "stat": exp.stat,
                     "after_s": exp.after, "min": exp.low, "max": exp.high, "value": value,
                     "passed": bool(exp.low <= value <= exp.high), "why": exp.why})
    return rows


def run(scenario, fmu, out_dir, quiet=False):
    """Run every case; write the results into out_dir. Returns the summary dict."""
    out_dir = Path(out_dir)
    fr = scenario.frequency_response
    if fr is not None:
        bad = [o for o in scenario.outputs if o in PEAK_OUTPUTS]
        if bad:
            raise ScenarioError(f"{scenario.path}: [simulation] outputs: {bad[0]} has no "
                                "steady-state amplitude; a [frequency_response] takes the "
                                "displacements, velocities, accelerations and forces")
    names = [file_name(c.name) for c in scenario.cases]
    if fr is None and len(set(names)) < len(names):
        clash = next(n for n in names if names.count(n) > 1)
        raise ScenarioError(f"{scenario.path}: [[case]] names map to the same file name "
                            f"{clash}.csv; rename one of them")
    info = fmu_info(fmu)
    runner = FmuRunner(fmu, instance_name=scenario.name)
    try:
        if fr is None:
            total = len(scenario.cases) * int(round(scenario.stop_time / scenario.step))
        else:
            total = sum(harmonic_steps(fr, w) for w in fr.frequencies) * len(scenario.cases)
        progress = Progress(total, quiet, scenario.name)
        try:
            if fr is None:
                times, ground, series = run_time_history(scenario, runner, progress)
            else:
                series, times, ground = run_frequency_response(scenario, runner, progress), \
                    None, None
        finally:
            progress.close()
    finally:
        runner.close()

    expectations = check_expectations(scenario, series, times)
    with Staging(out_dir) as staging:
        summary = _write_results(scenario, staging.path, info, times, ground, series,
                                 expectations)
        staging.publish()
    return summary


def _write_results(scenario, out_dir, info, times, ground, series, expectations):
    fr = scenario.frequency_response
    summary = {"scenario": scenario.name, "description": scenario.description,
               "file": str(scenario.path), "fmu": info, "outputs": scenario.outputs,
               "units": {o: OUTPUT_UNITS[o] for o in scenario.outputs}, "cases": {}}
    files = []
    if fr is None:
        summary["simulation"] = {"step_s": scenario.step, "stop_time_s": scenario.stop_time,
                                 "steps": int(round(scenario.stop_time / scenario.step)),
                                 "input": "linear interpolation of the motion at each "
                                          "communication point, held over the step"}
        summary["ground_motion"] = dict(scenario.motion_info)
    else:
        summary["frequency_response"] = {
            "frequencies_rad_s": fr.frequencies.tolist(), "amplitude_m_s2": fr.amplitude,
            "settle_s": fr.settle, "measure_s": fr.measure,
            "points_per_period": fr.points_per_period, "max_step_s": fr.max_step}
    for case in scenario.cases:
        entry = {"parameters": case.params, "overrides": case.overrides,
                 "integrator": kernel.INTEGRATORS[case.params["integrator"]],
                 "substeps": case.params["substeps"]}
        if fr is None:
            s = series[case.name]
            entry["peaks"] = {o: dict(zip(("peak", "time_s"), peak(times, s[o])),
                                      unit=OUTPUT_UNITS[o]) for o in scenario.outputs}
            entry["fmu_running_peaks"] = {o: float(s[o][-1]) for o in PEAK_OUTPUTS}
            columns = [times] + [s[o] for o in scenario.outputs]
            names = ["time [s]"] + [_label(o) for o in scenario.outputs]
            files.append(write_csv(out_dir / f"{file_name(case.name)}.csv", columns, names))
        else:
            entry["transmissibility"] = {
                o: {k: v.tolist() for k, v in series[case.name][o].items()}
                for o in scenario.outputs}
            entry["transmissibility_max_error"] = {
                o: float(np.max(np.abs(series[case.name][o]["fmu"] /
                                       series[case.name][o]["damped"] - 1.0)))
                for o in scenario.outputs}
        summary["cases"][case.name] = entry
    if fr is not None:
        columns, names = [fr.frequencies], ["omega [rad/s]"]
        for case in scenario.cases:
            for o in scenario.outputs:
                for kind, values in series[case.name][o].items():
                    columns.append(values)
                    names.append(f"{case.name}: {o} {kind} [1]")
        files.append(write_csv(out_dir / "frequency_response.csv", columns, names))

    summary["expectations"] = expectations
    files += plot(scenario, out_dir, times, ground, series)
    summary["files"] = sorted(str(Path(f).name) for f in files) + ["summary.json"]
    write_text(out_dir / "summary.json", strict_json(summary))
    return summary


# ----------------------------------------------------------------------------------------------
# Plots (matplotlib, headless)
# ----------------------------------------------------------------------------------------------

def plot(scenario, out_dir, times, ground, series):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    if scenario.frequency_response is not None:
        p0 = scenario.cases[0].params
        naturals = [w for w in kernel.natural_frequencies(p0) if w > 0]
        w = scenario.frequency_response.frequencies
        fine = np.geomspace(w[0], w[-1], 1500)
        for o in scenario.outputs:
            fig, ax = plt.subplots(figsize=(8, 4.5))
            lo, hi = np.inf, 0.0
            for case in scenario.cases:
                r = series[case.name][o]
                damped = [abs(output_response(case.params, x)[o]) for x in fine]
                line, = ax.loglog(fine, damped, "-", label=f"{case.name}: damped FRF")
                ax.loglog(w, r["fmu"], "o", ms=4, color=line.get_color(),
                          label=f"{case.name}: FMU steady state")
                if np.all(np.isfinite(r["closed_form"])):
                    closed = [undamped_closed_form(case.params, x)[o] for x in fine]
                    ax.loglog(fine, closed, "--", lw=0.8, color=line.get_color(), alpha=0.6,
                              label=f"{case.name}: undamped closed form (eq. 22.20)")
                lo, hi = min(lo, np.min(damped)), max(hi, np.max(damped))
            ax.set_ylim(lo / 3, hi * 3)
            for wn in naturals:
                ax.axvline(wn, color="grey", lw=0.6, ls=":")
            ax.set_xlabel("excitation frequency ω [rad/s] (dotted: natural frequencies)")
            ax.set_ylabel(f"|{o}| / |a_g|  [1]")
            ax.set_title(f"{scenario.name}: steady-state transmissibility of {o}", fontsize=10)
            ax.grid(True, which="both", alpha=0.3)
            ax.legend(fontsize=8)
            files.append(save_figure(fig, out_dir / f"{file_name(o)}.png"))
        return files

    fig, ax = plt.subplots(figsize=(9, 3.5))
    ax.plot(times, ground, lw=0.7, color="k")
    info = scenario.motion_info
    ax.set_title(f"Ground motion: {Path(info['source']).name} (PGA {info['pga_m_s2']:.4g} m/s2, "
                 f"scale {info['scale_factor']:.5g})", fontsize=9)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("ground acceleration [m/s2]")
    ax.grid(True, alpha=0.3)
    files.append(save_figure(fig, out_dir / "ground_motion.png"))
    for o in scenario.outputs:
        fig, ax = plt.subplots(figsize=(9, 3.5))
        for i, case in enumerate(scenario.cases):
            y = series[case.name][o]
            pk, tp = peak(times, y)
            ax.plot(times, y, lw=0.8, zorder=len(scenario.cases) - i, label=f"{case.name} (peak {pk:.3g} {OUTPUT_UNITS[o]} at "
                                            f"{tp:.2f} s)")
        ax.set_title(f"{scenario.name}: {o}", fontsize=10)
        ax.set_xlabel("time [s]")
        ax.set_ylabel(_label(o))
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        files.append(save_figure(fig, out_dir / f"{file_name(o)}.png"))
    return files


# ----------------------------------------------------------------------------------------------
# Terminal table
# ----------------------------------------------------------------------------------------------

def format_summary(summary):
    lines = [f"scenario {summary['scenario']}: FMU {summary['fmu']['guid']}"]
    if "ground_motion" in summary:
        g = summary["ground_motion"]
        lines.append(f"ground motion: {g['source']}, scale {g['scale_factor']:.6g}, PGA "
                     f"{g['pga_m_s2']:.4f} m/s2, dt {g['dt_s']:g} s, {g['duration_s']:g} s; "
                     f"step {summary['simulation']['step_s']:g} s")
        lines.append(f"{'case':24s} {'output':26s} {'peak':>12s} {'unit':6s} {'at [s]':>8s}")
        for cname, c in summary["cases"].items():
            for o, pk in c["peaks"].items():
                lines.append(f"{cname:24s} {o:26s} {pk['peak']:12.5g} {pk['unit']:6s} "
                             f"{pk['time_s']:8.2f}")
    else:
        lines.append(f"{'case':24s} {'output':26s} {'max |FMU/FRF - 1|':>18s}")
        for cname, c in summary["cases"].items():
            for o, err in c["transmissibility_max_error"].items():
                lines.append(f"{cname:24s} {o:26s} {err:18.3e}")
    for e in summary["expectations"]:
        mark = "ok  " if e["passed"] else "FAIL"
        lines.append(f"[{mark}] {e['case']}: {e['stat']} of {e['output']} = {e['value']:.5g} "
                     f"(expected {e['min']:g} .. {e['max']:g})")
    return "\n".join(lines)

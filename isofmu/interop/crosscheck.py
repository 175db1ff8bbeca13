"""Export the FMU in the layout of the FMI Cross-Check repository (modelica/fmi-cross-check,
rules version 4.1, section 9.1: exported FMUs)::

    DIR/fmus/2.0/cs/linux64/<tool>/<version>/IsolatedStructureEquipment/
        IsolatedStructureEquipment.fmu       the FMU
        IsolatedStructureEquipment_in.csv    input: the El Centro record (ground_acceleration)
        IsolatedStructureEquipment_ref.csv   reference result
        IsolatedStructureEquipment_ref.opt   StartTime, StopTime, StepSize, RelTol
        README.md                            what the files are and how they were made

The reference result is not produced by running the FMU: it is the exact zero-order-hold
recurrence z[n+1] = Phi z[n] + Gamma a_g[n] evaluated here, in a plain Python loop, with Phi and
Gamma from ``isofmu.fmu.kernel`` (the matrix exponential of the augmented state matrix) and the
parameter values read from the FMU's model description. It shares the kernel's physics and
discretisation with the FMU, but not the FMU binary, pythonfmu's wrapper, the FMI glue, the
stepper or an FMI host; the tests check it against scipy's ``expm`` as well.

What is written is checked with fmpy's own cross-check validator
(``fmpy.cross_check.validate_vendor_repo.validate_test_fmu``) before ``export`` returns.
"""

import hashlib
import math
import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from .. import __version__, paths
from ..packaging.build import ensure_built
from ..fmu import kernel, model as fmu_model
from ..fmu import structure_interface as interface
from ..packaging.fmus import STRUCTURE
from ..packaging.fmufile import interface_problem, model_description
from ..results.output import lock, write_csv, write_text
from ..results.stats import peak

FMI_VERSION = "2.0"
FMI_TYPE = "cs"
PLATFORM = "linux64"           # the platform the FMU is exported and checked for here
TOOL = "isofmu"
MODEL_NAME = STRUCTURE.model_name
RECORD = paths.ELCENTRO
INPUT = "ground_acceleration"
#: Outputs in the reference result (the rules recommend at most 10 important variables).
REFERENCE_OUTPUTS = ("equipment.acceleration", "structure.acceleration", "base.acceleration",
                     "base.displacement", "structure.base_shear")
REL_TOL = 1e-4                 # required key; the FMU's fixed-step integration does not use it
#: Default length of the experiment in samples: fmpy's cross-check runner doubles the
#: communication step until an experiment has at most 1000 steps (it passes no output interval,
#: so the DefaultExperiment's 0.02 s becomes 0.08 s for the whole record, and the FMU then holds
#: every fourth sample: 25 % of the peak off the reference, yet inside fmpy's band), and its
#: report flags CSV files with more than 1000 rows. 1000 samples = 0 to 19.98 s, which holds the
#: strong motion and every peak of the isolated response (5.7 to 5.9 s).
DEFAULT_SAMPLES = 1000
MAX_FMU_BYTES = 10_000_000     # fmpy's validator: an FMU must not be larger than 10 MB


class CrossCheckError(RuntimeError):
    """The export cannot be written, or fmpy's validator found problems in what was written."""


@dataclass
class Export:
    model_dir: Path            # .../fmus/2.0/cs/linux64/<tool>/<version>/<Model>
    files: list                # file names in model_dir
    stop_time: float
    step: float
    peaks: dict                # output name -> (peak |value|, time of the peak)


def model_dir(dest, tool=TOOL, version=__version__, platform=PLATFORM, model=MODEL_NAME):
    """The folder of one exported FMU below the repository root ``dest``."""
    return Path(dest) / "fmus" / FMI_VERSION / FMI_TYPE / platform / tool / version / model


# ----------------------------------------------------------------------------------------------
# Reading the FMU and the record
# ----------------------------------------------------------------------------------------------

def fmu_parameters(root):
    """The start values of the kernel's parameters, as the FMU declares them."""
    params = {}
    for sv in root.find("ModelVariables"):
        name = sv.get("name")
        if sv.get("causality") != "parameter" or name not in interface.DEFAULTS:
            continue
        typed = next(iter(sv))
        start = typed.get("start")
        if start is None:
            continue
        if typed.tag == "Real":
            params[name] = float(start)
        elif typed.tag == "Integer":
            params[name] = int(start)
        elif typed.tag == "Boolean":
            params[name] = start.strip().lower() in ("true", "1")
    return params


def _check_fmu(fmu, root):
    problems = []
    if root.get("fmiVersion") != FMI_VERSION:
        problems.append(f"fmiVersion is {root.get('fmiVersion')!r}, expected {FMI_VERSION!r}")
    cs = root.find("CoSimulation")
    model = cs.get("modelIdentifier") if cs is not None else None
    if not model:
        problems.append("no CoSimulation modelIdentifier (the cross-check folder and file "
                        "names use it)")
    else:
        with zipfile.ZipFile(fmu) as z:
            if f"binaries/{PLATFORM}/{model}.so" not in z.namelist():
                problems.append(f"no binaries/{PLATFORM}/{model}.so")
    mismatch = interface_problem(fmu, STRUCTURE.variables)  # any build of the structure
    if mismatch is not None:
        problems.append(f"not the structure's interface: it {mismatch}")
    names = {sv.get("name"): sv.get("causality") for sv in root.find("ModelVariables")}
    if names.get(INPUT) != "input":
        problems.append(f"no input {INPUT!r}")
    for name in REFERENCE_OUTPUTS:
        if names.get(name) != "output":
            problems.append(f"no output {name!r}")
    if problems:
        raise CrossCheckError(f"{fmu}: " + "; ".join(problems))


def read_record(path=RECORD):
    """(time, accel, dt) of a record in the ``time_s,accel_m_s2`` layout (as read by
    ``isofmu.inputs.records``; values are kept as they are, not scaled)."""
    from ..inputs.records import read_csv
    rec = read_csv(path)
    return [float(t) for t in rec.time], [float(a) for a in rec.accel], rec.dt


# ----------------------------------------------------------------------------------------------
# The reference result
# ----------------------------------------------------------------------------------------------

def reference_response(params, accel, h, outputs=REFERENCE_OUTPUTS):
    """Outputs at the communication points t_n = n h, n = 0..len(accel), for accel[n] held over
    [t_n, t_n + h]: the kernel's exact (or Newmark) map per substep, iterated in plain Python.

    Returns {name: list of len(accel) + 1 values}; row 0 is the FMU's initial state (at rest).
    """
    p = dict(interface.DEFAULTS)
    p.update(params)
    fmu_model.validate(p)
    phi, gamma, _ = kernel.substep_map(p, h)  # the held input of the export: slope 0
    rows, direct = kernel.output_rows(p)
    index = {name: i for i, name in enumerate(interface.OUTPUT_NAMES)}
    picks = []
    for name in outputs:
        i = index.get(name)
        if i is None or i >= kernel.N_STATE + len(rows):
            raise ValueError(f"{name!r} is not an output the reference can compute "
                             "(the state and the rows of kernel.output_rows, not the running peaks)")
        picks.append(i)

    def sample(z, ag):
        vals = []
        for i in picks:
            if i < kernel.N_STATE:
                vals.append(z[i])
            else:
                r = i - kernel.N_STATE
                vals.append(math.fsum(c * x for c, x in zip(rows[r], z)) + direct[r] * ag)
        return vals

    z = [0.0] * kernel.N_STATE
    series = [sample(z, 0.0)]          # initial outputs: the FMU starts at rest, all zero
    n_sub = p["substeps"]
    for ag in accel:
        for _ in range(n_sub):
            z = [math.fsum(c * x for c, x in zip(row, z)) + g * ag
                 for row, g in zip(phi, gamma)]
        series.append(sample(z, ag))
    return {name: [s[j] for s in series] for j, name in enumerate(outputs)}


# ----------------------------------------------------------------------------------------------
# Files
# ----------------------------------------------------------------------------------------------

def write_table(path, time, columns):
    """Cross-check CSV (rules, appendix B): quoted names in line 1, unquoted numbers after,
    each a C floating-point literal that reads back to the same double."""
    for row in zip(time, *columns.values()):
        for x in row:
            if not math.isfinite(x):
                raise CrossCheckError(f"non-finite value {x!r} cannot be written to a "
                                      "cross-check CSV")
    write_csv(path, [time, *columns.values()], [f'"{n}"' for n in ["time", *columns]],
              encoding="ascii", newline="\n")


def write_opt(path, start, stop, step, rel_tol=REL_TOL):
    write_text(path, f"StartTime, {start!r}\nStopTime, {stop!r}\nStepSize, {step!r}\n"
               f"RelTol, {rel_tol!r}\n", encoding="ascii", newline="\n")


def _sha256(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _value(x):
    if isinstance(x, bool):
        return "true" if x else "false"
    return f"{x:.10g}" if isinstance(x, float) else str(x)


def _readme(root, fmu_file, params, start, stop, step, record, record_samples, record_end,
            peaks, pga, tool, version, platform, model=MODEL_NAME):
    n_steps = round((stop - start) / step)
    try:
        record_name = record.relative_to(paths.DATA).as_posix()
    except ValueError:
        record_name = record.name
    return README_TEMPLATE.format(
        MODEL_NAME=model, FMI_VERSION=FMI_VERSION, INPUT=INPUT, platform=platform,
        tool=tool, version=version, generation_tool=root.get("generationTool"),
        fmu_name=fmu_file.name, guid=root.get("guid"), model_version=root.get("version"),
        sha256=_sha256(fmu_file), license=root.get("license") or "see the project",
        copyright=root.get("copyright") or "", start=start, stop=stop, step=step,
        n_steps=n_steps, samples=n_steps + 1, pga=pga, record_name=record_name,
        record_span=f"{record_samples} samples, {record_end!r} s",
        window_note=_window_note(n_steps, record_samples, step),
        rows_par=_parameter_rows(params), rows_out=_output_rows(peaks))


def _window_note(n_steps, record_samples, step):
    """Why the experiment is shorter than the record, or why its length needs care."""
    if n_steps + 1 <= DEFAULT_SAMPLES and n_steps + 1 < record_samples:
        return (f" The window holds the strong motion and every peak of the response;"
                f" it keeps the experiment within {DEFAULT_SAMPLES} communication steps, "
                "beyond which FMPy's cross-check runner coarsens the step.")
    if n_steps + 1 > DEFAULT_SAMPLES:
        return (f" More than {DEFAULT_SAMPLES} steps: FMPy's cross-check runner (which"
                " passes no output interval) coarsens the communication step, so run"
                f" with an explicit step of {step!r} s.")
    return ""


def _parameter_rows(params):
    units = interface.UNITS
    return "\n".join(f"| `{n}` | {_value(params[n])} | {units.get(n, '')} |" for n in params)


def _output_rows(peaks):
    units = interface.UNITS
    return "\n".join(f"| `{n}` | {units[n]} | {peaks[n][0]:.6g} at {peaks[n][1]:.2f} s |"
                      for n in REFERENCE_OUTPUTS)


#: README.md of an export (str.format fields, filled by ``_readme``)
README_TEMPLATE = """# {MODEL_NAME}

The base-isolated structure carrying sensitive equipment of the *Vibration and Shock Handbook*
(2005), section 22.3, eq. 22.11: three lumped masses (equipment, superstructure, base mat) on
elastomeric bearings, driven by the ground acceleration. FMI {FMI_VERSION} Co-Simulation,
platform {platform}, exported by {tool} {version} (built with {generation_tool}).

| item | value |
|---|---|
| FMU | `{fmu_name}`, GUID `{guid}`, model version {model_version} |
| SHA-256 | `{sha256}` |
| input | `{INPUT}` (m/s2) |
| experiment | {start!r} s to {stop!r} s, communication step {step!r} s ({n_steps} steps) |
| license | {license} ({copyright}) |

## Files

* `{MODEL_NAME}_in.csv`: the 1940 El Centro NS accelerogram (USGS / Caltech, public domain),
  `{record_name}` of the isofmu project ({record_span}), from {start!r} s to {stop!r} s
  ({samples} samples), unscaled (PGA {pga:.4g} m/s2), one sample every {step!r} s as column
  `{INPUT}`.{window_note}
* `{MODEL_NAME}_ref.csv`: the reference result at every communication point, the start and
  stop time included.
* `{MODEL_NAME}_ref.opt`: StartTime, StopTime, StepSize (the communication step) and RelTol.
  The FMU integrates with a fixed map per communication step and does not use the tolerance.

## How to simulate

Use a fixed communication step of {step!r} s from {start!r} s to {stop!r} s and set
`{INPUT}` from `{MODEL_NAME}_in.csv` at every communication point. The FMU cannot interpolate
inputs (`canInterpolateInputs="false"`): it holds the value set before each `fmi2DoStep` over
that step and integrates the hold exactly. The communication points coincide with the
record's samples, so linear interpolation of the input file (the cross-check rule) gives the
samples themselves. Parameters keep their start values (Table 22.2, isolated base, exact
integrator):

| parameter | start value | unit |
|---|---|---|
{rows_par}

## Reference result

Not produced by the FMU. `isofmu export-crosscheck` computes it in plain Python, independent
of the FMU binary, pythonfmu's wrapper and any FMI host: the exact zero-order-hold map
z[n+1] = Phi z[n] + Gamma a_g[n] (Phi, Gamma from the matrix exponential of the augmented
state matrix, `isofmu.fmu.kernel`) iterated over the input samples, with the parameter values of
the FMU's model description; the outputs are linear in the state (absolute accelerations
-(M^-1 (C v + K x)), base shear k_s (x_s - x_b) + c_s (v_s - v_b)). The physics module is the
same one the FMU embeds; the isofmu tests check this reference against an independent scipy
`expm` calculation and the FMU's results (run through fmpy) against this reference, both to
1e-9 of each signal's peak, and run fmpy's cross-check validation on these files.

| output | unit | peak of the absolute value |
|---|---|---|
{rows_out}

## Requirements of the FMU

The binary is pythonfmu's wrapper, which embeds CPython 3 without linking it: the host must
have a CPython 3 installed (the FMU's Python code needs the standard library only). Python
hosts (e.g. FMPy) need nothing else. C/C++ hosts must preload that Python's shared library and
set `PYTHONHOME` to its prefix before loading the FMU:

    export LD_PRELOAD=$(python3 -c "import sysconfig as s; print(s.get_config_var('LIBDIR') + '/' + s.get_config_var('INSTSONAME'))")
    export PYTHONHOME=$(python3 -c "import sys; print(sys.base_prefix)")

## Compliance

The FMU passes `fmpy validate` and these files pass FMPy's
`fmpy.cross_check.validate_vendor_repo` (both checked when the files were written). The FMI
Compliance Checker (fmuCheck) was not run on this FMU.
"""


# ----------------------------------------------------------------------------------------------
# Export and checks
# ----------------------------------------------------------------------------------------------

def validate(model_path):
    """fmpy's cross-check checks of one exported-FMU folder (file sizes, the model description
    with schema validation, FMI version and type from the folder names, _ref.opt, _in.csv and
    _ref.csv against the FMU's variables): a list of problems, empty when the folder complies."""
    from fmpy.cross_check.validate_vendor_repo import validate_test_fmu
    model_path = Path(model_path)
    problems = list(validate_test_fmu(str(model_path)))
    if (model_path / "notCompliantWithLatestRules").exists():
        problems.append(f"{model_path} is marked notCompliantWithLatestRules")
    return problems


def export(dest, fmu=None, tool=TOOL, version=__version__, platform=PLATFORM, record=RECORD,
           stop_time=None):
    """Write the cross-check folder of ``fmu`` (default: dist/, built if missing or stale)
    below the repository root ``dest`` and validate it with fmpy; returns an ``Export``.

    ``stop_time`` (default: the first ``DEFAULT_SAMPLES`` samples, 19.98 s of El Centro) must
    lie on the record's time grid; the communication step is the record's sample interval.
    """
    fmu = Path(fmu) if fmu is not None else ensure_built(STRUCTURE)
    dest = Path(dest)
    root = _checked_fmu(fmu, dest)
    params = fmu_parameters(root)
    full_time, accel, step = read_record(record)
    n_steps = _steps(full_time, step, stop_time)
    time, accel = full_time[:n_steps + 1], accel[:n_steps + 1]
    start, stop = time[0], time[-1]
    ref = reference_response(params, accel[:n_steps], step)
    peaks = {name: peak(time, values) for name, values in ref.items()}

    model = root.find("CoSimulation").get("modelIdentifier")  # the folder and file names
    final = model_dir(dest, tool, version, platform, model)
    final.parent.mkdir(parents=True, exist_ok=True)
    held = lock(final.parent)  # where the model folder is staged and replaced (issue 20)
    try:
        stage = Path(tempfile.mkdtemp(prefix=f".{model}.", dir=final.parent))
        try:
            shutil.copyfile(fmu, stage / f"{model}.fmu")
            write_table(stage / f"{model}_in.csv", time, {INPUT: accel})
            write_table(stage / f"{model}_ref.csv", time, ref)
            write_opt(stage / f"{model}_ref.opt", start, stop, step)
            pga = max(abs(a) for a in accel)
            write_text(stage / "README.md",
                       _readme(root, stage / f"{model}.fmu", params, start, stop, step,
                               Path(record), len(full_time), full_time[-1], peaks, pga, tool,
                               version, platform, model))
            _put_in_place_validated(stage, final)
        except BaseException:
            shutil.rmtree(stage, ignore_errors=True)
            raise
    finally:
        if held is not None:
            held.close()
    return Export(final, sorted(p.name for p in final.iterdir()), stop, step, peaks)


def _checked_fmu(fmu, dest):
    """The model description of an FMU fit for export (and fmpy-valid), ``dest`` a folder."""
    if not fmu.is_file():
        raise CrossCheckError(f"{fmu}: no such file")
    if fmu.stat().st_size > MAX_FMU_BYTES:
        raise CrossCheckError(f"{fmu}: larger than 10 MB")
    if dest.exists() and not dest.is_dir():
        raise CrossCheckError(f"{dest}: exists and is not a folder")
    root = model_description(fmu)
    _check_fmu(fmu, root)
    from fmpy.validation import validate_fmu
    fmu_problems = list(validate_fmu(str(fmu)))
    if fmu_problems:
        raise CrossCheckError(f"{fmu}: fmpy validate: " + "; ".join(map(str, fmu_problems)))
    return root


def _steps(time, step, stop_time):
    """Communication steps of the experiment: up to ``stop_time`` on the record's grid, or
    ``DEFAULT_SAMPLES`` samples."""
    start = time[0]
    if stop_time is None:
        return min(len(time), DEFAULT_SAMPLES) - 1
    n_steps = round((stop_time - start) / step)
    off_grid = abs(start + n_steps * step - stop_time) > 1e-9 * step
    if off_grid or not 1 <= n_steps <= len(time) - 1:
        raise CrossCheckError(f"stop time {stop_time!r} s is not a point of the record's "
                              f"grid between {time[1]!r} and {time[-1]!r} s")
    return n_steps


def _put_in_place_validated(stage, final):
    """Move the staged folder to ``final`` and validate it there: fmpy's validator reads
    version, type and platform from the folder names. The earlier export is kept aside until
    the new one passes (and put back if it does not)."""
    backup = None
    if final.exists():
        backup = final.with_name(f".{final.name}.previous")
        shutil.rmtree(backup, ignore_errors=True)
        os.replace(final, backup)
    os.replace(stage, final)
    problems = validate(final)
    if problems:
        shutil.rmtree(final)
        if backup is not None:
            os.replace(backup, final)
        raise CrossCheckError(f"fmpy's cross-check validation of {final}: {len(problems)} "
                              "problem(s): " + "; ".join(problems))
    if backup is not None:
        shutil.rmtree(backup)


def verify(model_path, rtol=1e-9):
    """Run the exported FMU with fmpy as a cross-check importer would (input file, _ref.opt
    settings) and compare with the reference: fmpy's cross-check ``validate_result`` (its
    epsilon band) and a strict bound (``rtol`` of each signal's peak). Needs scipy (fmpy's
    comparison uses it). Returns a list of problems (empty: passed)."""
    import fmpy
    import numpy as np
    from fmpy.cross_check import validate_result
    from fmpy.util import read_csv, read_ref_opt_file

    model_path = Path(model_path)
    name = model_path.name
    opts = read_ref_opt_file(str(model_path / f"{name}_ref.opt"))
    reference = read_csv(str(model_path / f"{name}_ref.csv"))
    outputs = list(reference.dtype.names[1:])
    result = fmpy.simulate_fmu(str(model_path / f"{name}.fmu"), start_time=opts["StartTime"],
                               stop_time=opts["StopTime"], output_interval=opts["StepSize"],
                               input=read_csv(str(model_path / f"{name}_in.csv")),
                               output=outputs)
    problems = []
    problem = validate_result(result=result, reference=reference, t_start=opts["StartTime"],
                              t_stop=opts["StopTime"])
    if problem is not None:
        problems.append(f"fmpy.cross_check.validate_result: {problem}")
    if len(result) != len(reference) or not np.allclose(result["time"], reference["time"],
                                                        rtol=0, atol=1e-9 * opts["StepSize"]):
        problems.append(f"result has {len(result)} points, the reference {len(reference)}")
        return problems
    for out in outputs:
        scale = float(np.max(np.abs(reference[out]))) or 1.0
        err = float(np.max(np.abs(result[out] - reference[out])))
        if err > rtol * scale:
            problems.append(f"{out}: max deviation {err:.3g} exceeds {rtol:g} of the peak "
                            f"{scale:.6g}")
    return problems

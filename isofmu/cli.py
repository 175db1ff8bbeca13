"""Command line: ``isofmu <command>`` (run, report, sweep, design, modal, system,
export-crosscheck, check).

Every command maps its failures to one exit code in ``_carry_out``: 2 for bad input (also an
``--fmu`` that cannot be loaded here, a ``--run`` host that is not installed) or an unwritable
output folder, 3 when an FMU fails or cannot be built (also: dist/ is not writable and its FMU
is missing or stale), 1 for a failed expectation (``--check``), 130 when interrupted (Ctrl-C:
nothing is published). Each failure is one line on stderr. ``isofmu check`` has its own: 0 no
check failed, 1 a check failed (``--strict``: or was skipped), 2 bad arguments or a checker
that could not run (isofmu.interop.check.exit_code).
"""

import argparse
import sys
from pathlib import Path

from . import __version__

DESCRIPTION = ("The base-isolated building of the Vibration and Shock Handbook (sec. 22.3) as "
               "an FMI 2.0 co-simulation FMU: run scenarios and sweeps through it, check a "
               "design, print its modal quantities, write it into an SSP system or the FMI "
               "Cross-Check layout.")
EXIT_BAD_INPUT = 2
EXIT_FMU_FAILED = 3


def _error(message):
    print(f"isofmu: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _carry_out(job, out, scheduler=None, writing="the results", bad_input=()):
    """(result, None) of job(), or (None, exit code) after a one-line message: 2 for bad input
    (also the exceptions ``bad_input``) or an unwritable ``out``, 3 when an FMU fails or its
    build does."""
    import subprocess
    from .inputs.records import RecordError
    from .engine.batch import BatchError
    from .engine.runner import FmuError
    from .inputs.scenario import ScenarioError
    from .results.output import Busy
    try:
        return job(), None
    except (ScenarioError, RecordError, Busy, *bad_input) as err:
        return None, _error(err)
    except FmuError as err:
        print(f"isofmu: the FMU failed: {err}", file=sys.stderr)
        return None, EXIT_FMU_FAILED
    except BatchError as err:
        print(f"isofmu: the batch engine failed: {err}", file=sys.stderr)
        return None, EXIT_FMU_FAILED
    except subprocess.CalledProcessError:
        print("isofmu: building an FMU failed (see the messages above)", file=sys.stderr)
        return None, EXIT_FMU_FAILED
    except OSError as err:
        if scheduler and not isinstance(err, (FileNotFoundError, PermissionError,
                                              NotADirectoryError, FileExistsError)):
            return None, _error(f"--scheduler {scheduler}: {err}")  # e.g. nothing listens
        return None, _error(f"{out}: cannot write {writing} ({err.strerror or err})")


def _fmu(fmu_arg):
    """(path, None) of the structure FMU to run: --fmu, checked, or dist/'s, built if missing or
    stale; (None, exit code) after a one-line error."""
    from .packaging.build import ensure_built
    from .packaging.build import is_stale
    from .packaging.fmufile import NotAnFmu, fmu_info, interface_problem, load_problem
    from .packaging.fmus import STRUCTURE
    model_name = STRUCTURE.model_name
    if not fmu_arg:
        path = STRUCTURE.default_path()
        why = _unwritable(path.parent) if is_stale(STRUCTURE, path) else None
        if why is not None:
            print(f"isofmu: the FMU {path.name} is missing or stale and cannot be built into "
                  f"{path.parent}/ ({why}); set ISOFMU_DIST to a writable folder or pass --fmu",
                  file=sys.stderr)
            return None, EXIT_FMU_FAILED

        def build():
            return ensure_built(STRUCTURE), None
        built, code = _carry_out(build, "dist/", writing="the FMU")
        return built or (None, code)
    fmu = Path(fmu_arg)
    if not fmu.is_file():
        return None, _error(f"--fmu {fmu}: no such file")
    try:
        name = fmu_info(fmu)["model_name"]
        mismatch = interface_problem(fmu, STRUCTURE.variables)
    except NotAnFmu:
        return None, _error(f"--fmu {fmu}: not an FMU (no readable modelDescription.xml)")
    if mismatch is not None:  # any FMU with the structure's interface runs (e.g. the native)
        return None, _error(f"--fmu {fmu}: is the FMU of {name!r}, which {mismatch}; it needs "
                            f"the interface of {model_name!r}")
    why = load_problem(fmu)  # a broken FMU may end the process that loads it: checked first
    if why is not None:
        return None, _error(f"--fmu {fmu}: {why}")
    return fmu, None


def _unwritable(folder):
    """Why no file can be created in folder (made if missing), or None."""
    import tempfile
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as err:
        return err.strerror or str(err)
    return None


def _out_and_fmu(out_arg, fmu_arg, scenario):
    """(out, fmu, None), or (None, None, exit code) after a one-line error."""
    out = Path(out_arg) if out_arg else Path("results") / scenario.name
    if out.exists() and not out.is_dir():
        return None, None, _error(f"--out {out}: exists and is not a folder")
    fmu, code = _fmu(fmu_arg)
    return out, fmu, code


def _load_or_error(path):
    from .inputs.records import RecordError
    from .inputs.scenario import ScenarioError, load
    try:
        return load(path), None
    except (ScenarioError, RecordError) as err:
        return None, _error(err)


def _parameters(args):
    """(parameter set, None) of ``isofmu design``/``modal``: Table 22.2, then a scenario's
    [model] and one of its cases (--case, else the first), then --param NAME=VALUE; or (None,
    exit code) after a one-line error."""
    from .inputs.checker import Checker
    from .inputs.parameters import model_layer, resolve_parameters
    from .inputs.scenario import ScenarioError
    layers = []
    where_file = Path(args.scenario) if args.scenario else Path("command line")
    if args.scenario:
        scenario, code = _load_or_error(where_file)
        if scenario is None:
            return None, code
        names = [c.name for c in scenario.cases]
        if args.case is not None and args.case not in names:
            return None, _error(f"--case {args.case!r}: {where_file} has the cases {names}")
        case = scenario.cases[names.index(args.case) if args.case is not None else 0]
        layers.append((f'[[case]] "{case.name}"', case.overrides))
    elif args.case is not None:
        return None, _error(f"--case {args.case!r}: give the scenario file it belongs to")
    chk = Checker(where_file)
    given = {}
    for item in args.param or []:
        if "=" not in item:
            return None, _error(f"--param {item!r}: expected NAME=VALUE")
        name, value = item.split("=", 1)
        given[name.strip()] = _parse_value(value.strip())
    if getattr(args, "fixed_base", False):
        given["fixed_base"] = True
    try:
        layers.append(("--param", model_layer(chk, given, "--param")))
        return resolve_parameters(chk, layers)[0], None
    except ScenarioError as err:
        return None, _error(err)


def _modal(args):
    """Frequencies, periods, mode shapes, participation factors and effective modal masses
    (eq. 22.12); the isolation quantities (eq. 22.13, 22.26) for an isolated building only."""
    import math
    import numpy as np
    from .analysis import model
    p, code = _parameters(args)
    if p is None:
        return code
    p, code = _linearised(p, args.displacement)
    if p is None:
        return code
    try:
        w, shapes, gamma, mass = model.modes(p)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError) as err:
        return _error(f"the modes cannot be computed for these parameters ({err})")
    fixed = bool(p["fixed_base"])
    dofs = ["equipment", "structure"] + ([] if fixed else ["base"])
    print(f"{'fixed base (eq. 22.14)' if fixed else 'base-isolated (eq. 22.11)'}: "
          f"{len(w)} modes")
    print(f"{'mode':>4s} {'omega [rad/s]':>14s} {'f [Hz]':>8s} {'T [s]':>8s}  "
          f"{'shape (' + ', '.join(dofs) + ')':34s} {'participation':>13s} "
          f"{'effective mass [kg]':>20s}")
    total = sum(mass)
    for n in range(len(w)):
        shape = ", ".join(f"{x:6.3f}" for x in shapes[n])
        period = 2 * math.pi / w[n] if w[n] > 0 else math.inf
        print(f"{n + 1:4d} {w[n]:14.4f} {w[n] / (2 * math.pi):8.4f} {period:8.4f}  "
              f"({shape}){'':{34 - 2 - len(shape)}s} {gamma[n]:13.4g} "
              f"{mass[n]:13.6g} ({mass[n] / total:6.2%})")
    moving = sum(p[f"{d}.mass"] for d in dofs)
    print(f"sum of effective masses {total:.6g} kg = the moving masses ({' + '.join(dofs)}): "
          f"{moving:.6g} kg")
    c = model.calculated(p)
    print(f"w_e = {c['equipment.frequency']:.4f}, w_s = {c['structure.frequency']:.4f} rad/s, "
          f"w_e/w_s = {c['equipment_frequency_ratio']:.4f}")
    if not fixed:
        print(f"w_b = {c['bearing.frequency']:.4f} rad/s; isolation frequency estimate "
              f"(eq. 22.13) {c['isolation_frequency_estimate']:.4f} rad/s; critical ratio "
              f"(eq. 22.26) {c['critical_frequency_ratio']:.4f}")
    return 0


def _run(args):
    from .inputs.scenario import DEFAULT_SCENARIO
    scenario, code = _load_or_error(Path(args.scenario) if args.scenario else DEFAULT_SCENARIO)
    if scenario is None:
        return code
    return _study(scenario, args)


def _study(scenario, args):
    """Run the scenario's study (isofmu.studies.driver) into --out, print its table; the exit
    code (1 with --check if an expectation failed)."""
    from .studies.driver import Options, run, study_of
    out, fmu, code = _out_and_fmu(args.out, args.fmu, scenario)
    if fmu is None:
        return code
    scheduler = getattr(args, "scheduler", None)
    options = Options(engine=args.engine, workers=getattr(args, "workers", None),
                      scheduler=scheduler, resume=getattr(args, "resume", False),
                      quiet=args.quiet, figures=args.figures)
    summary, code = _carry_out(lambda: run(scenario, fmu, out, options), f"--out {out}",
                               scheduler)
    if summary is None:
        return code
    print(study_of(scenario).table(summary))
    print(f"results in {out}/: {', '.join(summary.get('files', []))}")
    failed = [e for e in summary["expectations"] if not e["passed"]]
    if args.check and failed:
        print(f"isofmu: {len(failed)} expectation(s) failed", file=sys.stderr)
        return 1
    return 0


def _report(args):
    """``isofmu report RESULTS_DIR``: report.html again from a run's summary.json and figures."""
    import json
    from .results.output import Busy, ForeignFiles
    from .results.report import REPORT, regenerate
    folder = Path(args.results)
    summary = folder / "summary.json"
    if not folder.is_dir():
        return _error(f"report: {folder}: no such folder")
    try:
        data = json.loads(summary.read_text("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as err:
        return _error(f"report: {summary}: not a readable summary of isofmu run "
                      f"({getattr(err, 'strerror', None) or err})")
    if not isinstance(data, dict) or not isinstance(data.get("cases"), dict) or \
            "outputs" not in data:
        return _error(f"report: {summary}: not the summary of an isofmu run (a sweep's "
                      "results have no report)")
    try:
        path = regenerate(folder)
    except ForeignFiles as err:
        return _error(f"report: {folder}: {err.strerror}")
    except Busy as err:
        return _error(f"report: {err}")
    except OSError as err:
        return _error(f"report: {folder / REPORT}: cannot write it ({err.strerror or err})")
    except (KeyError, TypeError, ValueError) as err:
        return _error(f"report: {summary}: lacks what the report shows ({type(err).__name__}: "
                      f"{err})")
    print(f"wrote {path}")
    return 0


def _sweep(args):
    scenario, code = _load_or_error(Path(args.scenario))
    if scenario is None:
        return code
    if scenario.sweep is None and scenario.suite is None:
        return _error(f"{args.scenario}: has no [sweep] table and no record suite (use "
                      "'isofmu run' for a single run)")
    if args.workers is not None and args.workers < 1:
        return _error(f"--workers {args.workers}: must be at least 1")
    return _study(scenario, args)


def _figure_arguments(p):
    """--figures MODE and --no-figures (isofmu.results.figures.MODES; default: the scenario's
    [report] figures, else "lean")."""
    from .results.figures import MODES
    p.add_argument("--figures", choices=tuple(MODES),
                   help="which figures: lean (default: SVG only, what report.html embeds), all "
                        "(SVG and PNG), none (no figure; matplotlib is not imported)")
    p.add_argument("--no-figures", dest="figures", action="store_const", const="none",
                   help="the same as --figures none")


def _parameter_arguments(p):
    """The options naming a parameter set (``isofmu design``, ``isofmu modal``)."""
    p.add_argument("scenario", nargs="?", help="scenario file (its [model] and a case)")
    p.add_argument("--case", help="the scenario's case (default: its first)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="parameter by FMU name or derived key, e.g. "
                        "equipment.frequency_ratio=0.15 (repeatable)")
    p.add_argument("--displacement", type=float, metavar="D",
                   help="bearing displacement amplitude in m at which a nonlinear bearing "
                        "(bearing.model 2, 3, 4) is replaced by its equivalent linear one, "
                        "k_eff = F(D)/D (ASCE 7-16 ch. 17); needed for sliding bearings")


def _parse_value(text):
    import tomllib
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _linearised(p, displacement):
    """(the parameter set with a linear bearing, None) for modal analysis and the guideline,
    after printing which linearisation of a nonlinear law it is (linearisation.at_displacement);
    or (None, exit code) after a one-line error."""
    import math
    from .fmu.laws import is_nonlinear
    from .analysis.linearisation import LinearisationError, at_displacement
    if displacement is not None and not (math.isfinite(displacement) and displacement > 0):
        return None, _error(f"--displacement {displacement!r}: must be a positive number of "
                            "metres (the bearing displacement amplitude D)")
    if not is_nonlinear(p):
        if displacement is not None:
            print(f"note: --displacement {displacement:g} m is not used: "
                  + ("a fixed base has no bearing" if p["fixed_base"] else
                     "the linear elastomeric bearing (bearing.model = 1) has k_b at any "
                     "amplitude"))
        return p, None
    try:
        lin = at_displacement(p, displacement)
    except LinearisationError as err:
        return None, _error(f"--displacement D (m) is needed: {err}" if displacement is None
                            else f"--displacement {displacement:g}: {err}")
    if lin.displacement is None:
        from .fmu import laws
        print(f"note: {lin.law} bearing without --displacement: k_b = {lin.stiffness:.6g} N/m, "
              f"{lin.basis}" + ("; give --displacement D (m) for the equivalent linear bearing "
                                "at an amplitude D" if laws.law_of(p).family == laws.EPP else ""))
    else:
        print(f"{lin.law} bearing linearised at D = {lin.displacement:g} m: k_b = "
              f"{lin.stiffness:.6g} N/m, {lin.basis}; beta_eff = "
              f"{lin.damping:.4f} (loop {lin.damping - lin.viscous_damping:.4f} + viscous c_b "
              f"{lin.viscous_damping:.4f}), T_eff = {lin.period:.4f} s (2 pi sqrt(W/(g k_eff)), "
              "rigid superstructure); the modes below use k_b = k_eff")
    return lin.parameters(p), None


def _design(args):
    from .analysis.design import DesignError, RIGID_RATIO, assess
    p, code = _parameters(args)
    if p is None:
        return code
    p, code = _linearised(p, args.displacement)
    if p is None:
        return code
    try:
        a = assess(p)
    except DesignError as err:
        return _error(f"--param {err}")
    print("natural frequencies (eq. 22.12): " +
          ", ".join(f"{w:.4f}" for w in a.natural_frequencies) +
          f" rad/s ({'fixed base' if a.fixed_base else 'isolated'})")
    print(f"w_e = {a.w_e:.4f}, w_s = {a.w_s:.4f}, w_b = {a.w_b:.4f} rad/s")
    print(f"equipment frequency ratio w_e/w_s = {a.ratio:.4f}")
    if a.fixed_base:
        print("fixed base: the guideline (eq. 22.26) concerns the isolated building's "
              "fundamental frequency and does not apply")
        return 0
    print(f"isolation frequency estimate (eq. 22.13): {a.isolation_frequency:.4f} rad/s")
    print(f"critical ratio (eq. 22.26) = {a.critical:.4f}; tuning ratio w_1/w_s = {a.tuning:.4f} "
          f"(w_1 by eq. 22.13: the equipment resonates with the isolated building)")
    if a.verdict == "isolated":
        print(f"ISOLATED: w_e/w_s = {a.ratio:.4f} <= {a.critical:.4f} (eq. 22.26), margin "
              f"{a.margin:.1%}: the equipment is isolated with the building (the mounting may "
              f"stiffen up to k_e = {a.k_e_max:.4g} N/m)")
    elif a.verdict == "tuned":
        print(f"TUNED: w_e/w_s = {a.ratio:.4f} is within 15 % of the tuning ratio "
              f"{a.tuning:.4f}: the equipment resonates with the isolated building (Fig. "
              f"22.14's peak); soften the mounting to k_e <= {a.k_e_max:.4g} N/m (eq. 22.26; now "
              f"{a.k_e:.4g} N/m) or stiffen it to w_e/w_s >= {RIGID_RATIO:g}")
    elif a.verdict == "rigid":
        print(f"RIGID: w_e/w_s = {a.ratio:.4f} >= {RIGID_RATIO:g}: the equipment follows the "
              f"structure (its acceleration at most {a.amplification - 1:.1%} above the "
              f"structure's at w_s, 1/(1 - (w_s/w_e)^2), as Fig. 22.14 shows); isolating it "
              f"by eq. 22.26 would need k_e <= {a.k_e_max:.4g} N/m (now {a.k_e:.4g} N/m)")
    else:
        print(f"AMPLIFIED: w_e/w_s = {a.ratio:.4f} is above the critical ratio {a.critical:.4f} "
              f"(eq. 22.26) and below the rigid range ({RIGID_RATIO:g}): the mounting "
              f"amplifies the structure's motion; k_e <= {a.k_e_max:.4g} N/m isolates it (now "
              f"{a.k_e:.4g} N/m)")
    return 0


#: the structure's outputs whose peaks ``isofmu system --run`` prints
SYSTEM_PRINTED_OUTPUTS = ("structure.acceleration", "equipment.acceleration",
                          "base.displacement", "structure.base_shear")


def _system(args):
    """Write the SSP (building the FMUs if needed), optionally copy its SSD and run it."""
    if args.update_copy and args.pythonfmu:
        return _error("--update-copy copies the native system's description (the one kept in "
                      "scenarios/system/): drop --pythonfmu")
    if args.run in ("libcosim", "ecos"):
        module, package = {"libcosim": ("libcosimpy", "libcosimpy"),
                           "ecos": ("ecospy", "ecospy")}[args.run]
        try:
            __import__(module)  # (system.run_libcosim / run_ecos import it lazily)
        except (ImportError, OSError) as err:  # ecospy's library needs libtbb.so.12
            return _error(f"--run {args.run} needs {package} (pip install {package}): {err}")
    _, code = _carry_out(lambda: _write_and_run_system(args), f"--out {args.out}",
                         writing="the system")
    return code or 0


def _write_and_run_system(args):
    import zipfile
    from .interop import system
    from .results.output import atomic
    from .results.stats import peak
    ssp = system.write_ssp(args.out, flavour="pythonfmu" if args.pythonfmu else "native")
    print(f"wrote {ssp}")
    if args.update_copy:
        with zipfile.ZipFile(ssp) as z:
            ssd = z.read(system.SSD_NAME)
        atomic(system.SCENARIO_COPY, lambda tmp: tmp.write_bytes(ssd))
        print(f"wrote {system.SCENARIO_COPY}")
    if args.run == "libcosim":
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        log_output_level(CosimLogLevel.WARNING)  # libcosim's default is debug
    if args.run:
        series = {"libcosim": lambda: system.run_libcosim(ssp)[0],
                  "ecos": lambda: system.run_ecos(ssp)[0],
                  "fmpy": lambda: system.run_fmpy(ssp)}[args.run]()
        t = series["time"]
        for name in SYSTEM_PRINTED_OUTPUTS:
            value, at = peak(t, series[f"{system.STRUCTURE}.{name}"])
            print(f"{args.run}: peak {name:24s} {value:12.5g} at {at:6.2f} s")


def _export_crosscheck(args):
    from .interop.crosscheck import CrossCheckError, export, verify

    if args.stop_time is not None and not (0 < args.stop_time < 1e6):
        return _error(f"--stop-time {args.stop_time}: must be a positive number of seconds")
    fmu, code = _fmu(args.fmu)
    if fmu is None:
        return code
    result, code = _carry_out(lambda: export(args.dir, fmu=fmu, stop_time=args.stop_time),
                              args.dir, writing="the cross-check files",
                              bad_input=(CrossCheckError,))
    if result is None:
        return code
    print(f"wrote {result.model_dir}/: {', '.join(result.files)} (0 to {result.stop_time:g} s, "
          f"step {result.step:g} s); fmpy's cross-check validation found no problems")
    if args.verify:
        try:
            problems = verify(result.model_dir)
        except ImportError as err:
            return _error(f"--verify needs scipy (pip install -e '.[test]'): {err}")
        for problem in problems:
            print(f"isofmu: {problem}", file=sys.stderr)
        if problems:
            return 1
        print("fmpy run of the FMU against the reference: passed")
    return 0


def _check(args):
    """``isofmu check FMU...``: every compliance check on every FMU, one table, optionally JUnit
    XML and GitHub annotations; exits 0 if no check failed, 1 if one did (``--strict``: or was
    skipped), 2 for bad arguments or a checker that could not run (isofmu.interop.check)."""
    import os
    import zipfile
    from .interop import check as chk
    from .results.output import atomic
    for fmu in args.fmu:
        if not Path(fmu).is_file():
            return _error(f"check: {fmu}: no such file")
        if not zipfile.is_zipfile(fmu):
            return _error(f"check: {fmu}: not an FMU (not a zip file)")
    if args.junit and (Path(args.junit).is_dir() or not Path(args.junit).parent.is_dir()):
        return _error(f"--junit {args.junit}: not a file in an existing folder")
    for name in ("timeout", "stop_time", "step"):
        value = getattr(args, name)
        if value is not None and not (value > 0 and value < float("inf")):
            return _error(f"--{name.replace('_', '-')} {value}: not a positive number")
    opts = chk.Options(timeout=args.timeout, stop_time=args.stop_time, step=args.step)
    results = {fmu: chk.check(fmu, opts=opts) for fmu in args.fmu}
    print(chk.format_table(results))
    if args.annotations or os.environ.get("GITHUB_ACTIONS") == "true":
        for line in chk.annotations(results, strict=args.strict):
            print(line)
    if args.junit:
        try:
            atomic(Path(args.junit),
                   lambda tmp: tmp.write_bytes(chk.junit_xml(results, strict=args.strict)))
        except OSError as err:
            return _error(f"--junit {args.junit}: cannot write it ({err.strerror or err})")
        print(f"wrote {args.junit}")
    every = [r for rs in results.values() for r in rs]
    count = {s: sum(r.status == s for r in every) for s in (chk.FAILED, chk.SKIPPED, chk.ERROR)}
    code = chk.exit_code(results, strict=args.strict)
    said = [f"{count[chk.FAILED]} failed"] if count[chk.FAILED] else []
    if count[chk.SKIPPED]:
        said.append(f"{count[chk.SKIPPED]} skipped" + (" (--strict: failures)" if args.strict
                                                        else ""))
    if count[chk.ERROR]:
        said.append(f"{count[chk.ERROR]} could not run")
    print(f"{len(every)} checks on {len(results)} FMU(s): " + (", ".join(said) or "none failed")
          + f"; exit code {code}")
    return code


def _quiet_matplotlib():
    """Matplotlib warns on stderr when it cannot write its config or cache folder (an unwritable
    HOME): give it a private one in the temporary folder instead (kept across runs, so its font
    cache is built once). Its missing-glyph warnings are not the user's concern either."""
    import os
    import tempfile
    import warnings
    warnings.filterwarnings("ignore", message=r"Glyph \d+ .*missing from", category=UserWarning)
    if os.environ.get("MPLCONFIGDIR"):
        return
    home = Path(os.path.expanduser("~"))
    config = Path(os.environ.get("XDG_CONFIG_HOME") or home / ".config") / "matplotlib"
    cache = Path(os.environ.get("XDG_CACHE_HOME") or home / ".cache") / "matplotlib"
    if _unwritable(config) is None and _unwritable(cache) is None:
        return
    private = Path(tempfile.gettempdir()) / f"isofmu-matplotlib-{os.getuid()}"
    try:
        private.mkdir(mode=0o700, exist_ok=True)
    except OSError:
        private = Path(tempfile.mkdtemp(prefix="isofmu-matplotlib-"))
    os.environ["MPLCONFIGDIR"] = str(private)


def main(argv=None):
    _quiet_matplotlib()
    parser = argparse.ArgumentParser(prog="isofmu", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"isofmu {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("run", help="run a scenario file (default: the El Centro scenario)")
    p.add_argument("scenario", nargs="?", help="scenario TOML file")
    p.add_argument("--out", help="output folder (default results/<scenario name>/)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--check", action="store_true",
                   help="exit with 1 if an [[expect]] bound is not met")
    p.add_argument("--fmu", help="FMU to run (default: dist/, built if missing or stale)")
    p.add_argument("--engine", choices=("fmu", "batch"),
                   help="fmu (default) or batch: the kernel's recurrence solved at once, "
                        "linear cases only (a sweep or suite scenario: as isofmu sweep, default "
                        "auto)")
    _figure_arguments(p)
    p.set_defaults(func=_run)
    p = sub.add_parser("report", help="write report.html again from a results folder of "
                                      "'isofmu run' (its summary.json and figures)")
    p.add_argument("results", metavar="RESULTS_DIR", help="e.g. results/<scenario name>")
    p.set_defaults(func=_report)
    p = sub.add_parser("sweep", help="a scenario over a grid of parameters (its [sweep] table)")
    p.add_argument("scenario", help="scenario TOML file with a [sweep] table")
    p.add_argument("--workers", type=int, help="local worker processes (default: CPU count)")
    p.add_argument("--scheduler", help="address of a Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--out", help="output folder (default results/<scenario name>/)")
    p.add_argument("--resume", action="store_true", help="skip points already finished")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--check", action="store_true",
                   help="exit with 1 if a [[sweep.expect]] bound is not met")
    p.add_argument("--fmu", help="FMU to run (default: dist/, built if missing or stale)")
    p.add_argument("--engine", choices=("auto", "fmu", "batch"),
                   help="auto (default): the batch engine in this process when every point "
                        "is linear and neither --workers nor --scheduler is given, else FMU runs")
    _figure_arguments(p)
    p.set_defaults(func=_sweep)
    p = sub.add_parser("design", help="check the equipment against the design guideline "
                                      "(eq. 22.26)")
    _parameter_arguments(p)
    p.set_defaults(func=_design)
    p = sub.add_parser("modal", help="frequencies, periods, mode shapes, participation factors "
                                     "and effective masses (Table 22.2 unless changed)")
    _parameter_arguments(p)
    p.add_argument("--fixed-base", action="store_true", help="the same as --param "
                                                             "fixed_base=true")
    p.set_defaults(func=_modal)
    p = sub.add_parser("system", help="write the SSP system isolated_building.ssp (El Centro "
                       "source -> the FMU, both native: no Python needed); --run runs it with "
                       "libcosim, Ecos or fmpy")
    from . import paths
    from .interop import system  # standard library only at import
    p.add_argument("--out", default=str(paths.dist()),
                   help=f"folder for {system.SSP_NAME} (default {paths.dist()})")
    p.add_argument("--run", choices=("libcosim", "ecos", "fmpy"),
                   help="also run it with this host and print the structure's peaks")
    p.add_argument("--pythonfmu", action="store_true",
                   help="the pythonfmu FMUs instead of the native ones (a host then needs "
                        "Python)")
    p.add_argument("--update-copy", action="store_true",
                   help=f"also copy its {system.SSD_NAME} to scenarios/system/")
    p.set_defaults(func=_system)
    p = sub.add_parser("export-crosscheck",
                       help="write the FMI Cross-Check files (fmus/2.0/cs/linux64/...) below DIR")
    p.add_argument("dir", metavar="DIR", help="root of a cross-check repository (or any folder)")
    p.add_argument("--fmu", help="FMU to export (default: dist/, built if missing or stale)")
    p.add_argument("--stop-time", type=float,
                   help="end of the experiment in s, on the record's 0.02 s grid "
                        "(default 19.98: 1000 samples)")
    p.add_argument("--verify", action="store_true",
                   help="also run the FMU with fmpy and compare with the reference (needs scipy)")
    p.set_defaults(func=_export_crosscheck)
    p = sub.add_parser("check", help="run every compliance check available here (fmpy "
                       "validate, VDMCheck2/3, fmutool -check, C smoke runs of CS and ME, "
                       "reference results) on FMI 2.0 and 3.0 FMUs; exit code 0 none failed, "
                       "1 a check failed, 2 bad arguments or a checker could not run")
    p.add_argument("fmu", nargs="+", metavar="FMU", help="FMU file(s), ours or any other")
    p.add_argument("--junit", metavar="FILE", help="also write the results as JUnit XML")
    p.add_argument("--strict", action="store_true",
                   help="a skipped check (a tool missing here) is a failure")
    p.add_argument("--timeout", type=float, default=600, metavar="SECONDS",
                   help="for each external tool and smoke run (default 600)")
    p.add_argument("--stop-time", type=float, metavar="SECONDS",
                   help="end of the smoke runs (default: the FMU's default experiment)")
    p.add_argument("--step", type=float, metavar="SECONDS",
                   help="step of the smoke runs (default: the FMU's default experiment)")
    p.add_argument("--annotations", action="store_true",
                   help="also print GitHub Actions annotations (::error file=...::); on by "
                        "default when GITHUB_ACTIONS=true")
    p.set_defaults(func=_check)
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print("isofmu: interrupted", file=sys.stderr)
        return 130
    finally:
        # after the last FMU load of the command (fmpy's and libcosim's runs of the system
        # too): the process's exit skips pythonfmu 0.7.0's faulty destructor (isofmu.engine.process)
        from .engine.process import guard_exit_if_fmu_loaded
        guard_exit_if_fmu_loaded()


if __name__ == "__main__":
    sys.exit(main())

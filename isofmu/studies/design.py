"""The isolation engineer's design study (issue 22): a scenario with ``[design]`` and a record
suite runs, in one command, every step a design office takes for an isolated building with
sensitive equipment:

1. the target spectrum of the code (isofmu.analysis.codes: ASCE 7-16 §11.4, EN 1998-1
   §3.2.2.2, or a user's CSV);
2. the bounding cases: each nominal case's bearing with its properties times lambda_min and
   lambda_max (ASCE 7-16 §17.2.8.4; ``laws.Law.modified``);
3. the ELF displacement D_M of every case by iteration on its equivalent linear bearing
   (ASCE 7-16 §17.5.3, eqs. 17.5-1, 17.5-2; EN 1998-1 §10.9), with V_b = k_M D_M;
4. the suite's scaling to the target over the code's period range from those periods
   (isofmu.analysis.scaling; ASCE 7-16 §17.3, EN 1998-1 §3.2.3.1.2(4)), single components;
5. the response histories: every record x case on the executor (the C engine where it can);
6. the response beside the closed forms: D_M and V_b, the code's lower limits (§17.6.4), the
   governing bound per output, the moat clearance per record, the equipment's demand beside
   ASCE 7-16 ch. 13's F_p and its limits; pass/fail per criterion with its clause.

Results: design_factors.csv, design_spectra.csv, design_cases.csv, suite.csv,
suite_statistics.csv, the figures (design_spectra, design_elf, design_response,
design_equipment), summary.json and report.html (isofmu.results.design_report).
"""

import csv
import io
import math
from dataclasses import replace

import numpy as np

from ..analysis import codes, scaling, spectra
from ..analysis.model import modes
from ..engine.choice import choose_engine
from ..engine.executor import fingerprint
from ..fmu import laws
from ..fmu.constants import GRAVITY as G
from ..fmu.model import validate
from ..inputs.design import SINGLE_COMPONENT
from ..inputs.ground_motion import SuiteRecord
from ..inputs.scenario import Case, ScenarioError
from ..packaging.fmufile import fmu_info
from ..results import figures
from ..results.output import write_text
from . import suite, sweep
from .protocol import ManyRuns

PARTIAL = "design.partial.csv"
FILES = ["design_factors.csv", "design_spectra.csv", "design_cases.csv", "suite.csv",
         "suite_statistics.csv", "design_spectra.png", "design_spectra.svg", "design_elf.png",
         "design_elf.svg", "design_response.png", "design_response.svg",
         "design_equipment.png", "design_equipment.svg", "summary.json"]
#: what the study runs, whatever [simulation] outputs lists besides
OUTPUTS = ["base.displacement", "bearing.force", "structure.base_shear",
           "structure.acceleration", "equipment.acceleration", "floor.spectral_demand"]
#: the bound expected to govern each output (ASCE 7-16 §17.2.8.4: lower-bound properties give
#: the largest displacement, upper-bound the largest forces and floor accelerations)
EXPECTED_BOUND = {"base.displacement": "lower bound", "bearing.force": "upper bound",
                  "structure.base_shear": "upper bound", "structure.acceleration": "upper bound",
                  "equipment.acceleration": "upper bound",
                  "floor.spectral_demand": "upper bound"}
ROLES = ("nominal", "lower bound", "upper bound")
#: the plotting grid of the spectra figure (s)
PLOT_PERIODS = np.geomspace(0.02, 10.0, 160)


def case_name(nominal, role):
    return nominal if role == "nominal" else f"{nominal} ({role})"


def bounding_cases(scenario, d):
    """[(Case, role, nominal case name)]: every nominal case, then its lower- and upper-bound
    cases (all its properties times lambda_min, resp. lambda_max), if [design] bounding."""
    out = []
    for case in scenario.cases:
        out.append((case, "nominal", case.name))
        if not d.bounding:
            continue
        law = laws.law_of(case.params)
        for role, k in (("lower bound", 0), ("upper bound", 1)):
            factors = {prop: pair[k] for prop, pair in d.bounding.items()}
            changed = law.modified(case.params, factors)
            params = dict(case.params, **changed)
            try:
                validate(params)
            except laws.ParameterError as err:
                raise ScenarioError(f"{scenario.path}: [design.bounding]: the {role} of case "
                                    f'"{case.name}" gives {err}') from None
            out.append((Case(case_name(case.name, role), params,
                             dict(case.overrides, **changed)), role, case.name))
    return out


def period_range(d, elf, roles):
    """(low, high) s of the scaling range, and how it was found: the code's multiples of the
    upper-bound cases' shortest and the lower-bound cases' longest effective period (the
    nominal ones without bounding), or [design.scaling] range_s."""
    if d.range_s:
        return d.range_s, "given in s ([design.scaling] range_s)"
    upper = [elf[c].period for c, r in roles.items() if r == ("upper bound" if d.bounding
                                                              else "nominal")]
    lower = [elf[c].period for c, r in roles.items() if r == ("lower bound" if d.bounding
                                                              else "nominal")]
    lo, hi = d.range_multiples
    which = ("upper-bound", "lower-bound") if d.bounding else ("nominal", "nominal")
    p = d.rule["period"]
    return ((lo * min(upper), hi * max(lower)),
            f"{lo:g} x the shortest {which[0]} {p} ({min(upper):.4g} s) to {hi:g} x the "
            f"longest {which[1]} {p} ({max(lower):.4g} s)")


class Design(ManyRuns):
    """The [design] study (the driver's protocol): planned whole before anything runs (the
    bounding cases, D_M of each, the range, the suite's factors), the runs on the executor."""

    PARTIAL, FILES, UNIT, COUNT = PARTIAL, FILES, "run", "runs"
    REPORT = True

    def __init__(self, scenario, fmu, options):
        sweep.check_options(options)
        d = self.settings = scenario.design
        self.original = scenario
        cases = bounding_cases(scenario, d)
        self.roles = {c.name: role for c, role, _ in cases}
        self.nominal_of = {c.name: n for c, _, n in cases}
        self.elf = {}
        for case, _, _ in cases:
            try:
                self.elf[case.name] = codes.elf_displacement(case.params, d.target)
            except (codes.DisplacementError, ValueError) as err:
                raise ScenarioError(f"{scenario.path}: [design]: case \"{case.name}\": {err}") \
                    from None
        self.fixed_periods = {c.name: _fixed_base_period(c.params) for c, _, _ in cases}
        (lo, hi), self.range_text = period_range(d, self.elf, self.roles)
        self.range = (lo, hi)
        self.grid = scaling.period_grid(lo, hi, d.periods)
        try:
            target = d.target.psa(self.grid)
        except ValueError as err:
            raise ScenarioError(f"{scenario.path}: [design.spectrum]: {err} (the scaling range "
                                f"{lo:.4g} to {hi:.4g} s)") from None
        records = scenario.suite
        raw = _spectra(records, self.grid) / G
        pga = np.array([r.motion.pga for r in records]) / G
        try:
            self.scaling = scaling.scale(self.grid, raw, target, d.ratio, d.method, pga,
                                         d.target.pga if d.zero_period else None)
        except ValueError as err:
            raise ScenarioError(f"{scenario.path}: [design.scaling]: {err}") from None
        scaled = [SuiteRecord(r.name, r.motion.scaled(f), dict(r.info, scale_factor=r.motion
                                                                .scale * f,
                                                                pga_m_s2=r.motion.pga * f),
                              r.step, r.stop_time)
                  for r, f in zip(records, self.scaling.factors)]
        self.raw_pga = pga
        outputs = list(dict.fromkeys(OUTPUTS + scenario.outputs))
        self.scenario = replace(scenario, cases=[c for c, _, _ in cases], suite=scaled,
                                outputs=outputs)
        if len(self.scenario.suite) * len(cases) > sweep.MAX_POINTS:
            raise ScenarioError(f"{scenario.path}: {len(records)} records x {len(cases)} cases: "
                                f"at most {sweep.MAX_POINTS} runs")
        self.axes = []
        self.points = suite.points_of(self.scenario, [])
        self.engine = choose_engine(options.engine or "auto", options.workers,
                                    options.scheduler or (options.client is not None))
        self.info = fmu_info(fmu)
        self.motions = suite.motions_of(self.scenario)
        self.log_axes = [sweep.Axis("record", [r.name for r in scaled], False)]
        self.fp = fingerprint(self.log_axes, self.points, self.motions, outputs,
                              scenario.input_hold, self.info["guid"], scenario.spectra,
                              engine=self.engine[0])
        self.options = options
        self.fmu = fmu

    def compute(self, out_dir):
        r = sweep.Result(*self.run_points(out_dir, sweep._header(self.log_axes,
                                                                 self.scenario.outputs)))
        r.stats = suite.statistics(self.scenario, [], self.points, r.peaks)
        return r

    # -- summary --------------------------------------------------------------------------

    def summary(self, r):
        s = self.scenario
        out = suite._summary(s, self.info, [], self.points, r.peaks, r.stats)
        design = self.design_summary(r)
        expectations = suite.check_expectations(s, r.stats) + [
            {"case": c["case"], "output": c["quantity"], "stat": "design check",
             "value": c["value"], "min": c["min"], "max": c["max"], "passed": c["passed"],
             "why": c["clause"]} for c in design["checks"] if c["passed"] is not None]
        out.update(study="design", design=design, runs=len(self.points),
                   computed_now=len(r.todo), resumed=len(self.points) - len(r.todo),
                   engine=self.engine[0], engine_choice=self.engine[1],
                   executor=self.executor(r.workers), wall_time_s=r.wall,
                   expectations=expectations, files=self.names(), fingerprint=self.fp)
        return out

    def design_summary(self, r):
        d, sc = self.settings, self.scaling
        stats = {case: table for case, _, table in r.stats}
        peaks = {(p.case, p.values[0]): dict(zip(self.scenario.outputs, r.peaks[p.index]))
                 for p in self.points}
        cases = {}
        for case in self.scenario.cases:
            e = self.elf[case.name]
            law = laws.law_of(case.params)
            dm_reduced = codes.reduced_displacement(e.displacement, e.period,
                                                    self.fixed_periods[case.name])
            entry = {"role": self.roles[case.name], "nominal": self.nominal_of[case.name],
                     "law": law.name, "bearing": _bearing(case.params),
                     "properties": _properties(case.params),
                     "elf": e.as_dict(), "fixed_base_period_s": self.fixed_periods[case.name],
                     "D_M_reduced_m": dm_reduced,
                     "response": {o: stats[case.name][o]["design"]
                                  for o in self.scenario.outputs}}
            rd = entry["response"]
            entry["ratios"] = {"displacement_over_D_M": rd["base.displacement"] / e.displacement,
                               "bearing_force_over_V_b": rd["bearing.force"] / e.base_shear}
            cases[case.name] = entry
        governing = _governing(self.scenario, stats, self.roles, self.nominal_of)
        equipment = self._equipment(stats, peaks)
        clearance = self._clearance(peaks)
        return {
            "settings": d.describe(), "single_component": SINGLE_COMPONENT,
            "spectrum": {"periods_s": PLOT_PERIODS.tolist(),
                         "psa_g": _target_on(d.target, PLOT_PERIODS),
                         "breakpoints_s": d.target.breakpoints()},
            "range": {"low_s": self.range[0], "high_s": self.range[1],
                      "how": self.range_text},
            "scaling": {"method": sc.method, "ratio": sc.ratio,
                        "factors": {rec.name: float(f) for rec, f in
                                    zip(self.scenario.suite, sc.factors)},
                        "pga_g": {rec.name: float(p) for rec, p in
                                  zip(self.scenario.suite, self.raw_pga * sc.factors)},
                        "governing_period_s": sc.governing_period,
                        "least_margin": float(sc.margin.min()),
                        "largest_margin": float(sc.margin.max()),
                        "pga_margin": sc.pga_margin,
                        "periods_s": sc.periods.tolist(), "target_g": sc.target.tolist(),
                        "required_g": sc.required.tolist(), "achieved_g": sc.achieved.tolist(),
                        "margin": sc.margin.tolist(),
                        "clause": d.rule["clause"]},
            "cases": cases, "governing": governing, "equipment": equipment,
            "clearance": clearance,
            "checks": self._checks(cases, governing, equipment, clearance)}


    def _equipment(self, stats, peaks):
        eq = self.settings.equipment or {}
        out = {}
        for case in self.scenario.cases:
            p = case.params
            w_p = p["equipment.mass"] * G
            st = stats[case.name]
            entry = {"W_p_N": w_p, "period_s": 2 * math.pi / math.sqrt(
                p["equipment.stiffness"] / p["equipment.mass"]),
                "acceleration_g": st["equipment.acceleration"]["design"] / G,
                "demand_g": st["floor.spectral_demand"]["design"] / G,
                "acceleration_max_g": st["equipment.acceleration"]["max"] / G,
                "demand_max_g": st["floor.spectral_demand"]["max"] / G}
            entry["force_N"] = entry["acceleration_g"] * w_p
            if eq.get("S_DS"):
                fp = codes.component_force(eq["S_DS"], w_p, eq["a_p"], eq["R_p"], eq["I_p"],
                                           eq["z_over_h"])
                entry.update(F_p=fp, F_p_over_W_p=fp["F_p"] / w_p,
                             force_over_F_p=entry["force_N"] / fp["F_p"])
            for key, output in (("acceleration_limit", "equipment.acceleration"),
                                ("demand_limit", "floor.spectral_demand")):
                if eq.get(key):
                    entry[f"{key}_g"] = eq[key] / G
                    entry[f"{key}_exceeded_by"] = [
                        rec.name for rec in self.scenario.suite
                        if peaks[(case.name, rec.name)][output] > eq[key]]
            out[case.name] = entry
        return out

    def _clearance(self, peaks):
        gap = self.settings.clearance
        if gap is None:
            return None
        return {"gap_m": gap, "cases": {
            case.name: {"exceeded_by": [rec.name for rec in self.scenario.suite
                                        if peaks[(case.name, rec.name)]["base.displacement"]
                                        > gap],
                        "records": len(self.scenario.suite),
                        "largest_m": max(peaks[(case.name, rec.name)]["base.displacement"]
                                         for rec in self.scenario.suite),
                        "D_M_m": self.elf[case.name].displacement}
            for case in self.scenario.cases}}

    def _checks(self, cases, governing, equipment, clearance):
        """Every criterion: {criterion, case, quantity, value, min, max, passed (None: not
        checked), clause}."""
        d, sc, n = self.settings, self.scaling, len(self.scenario.suite)
        checks = [_check("records in the suite", "", "records", n, d.rule["records"], None,
                         n >= d.rule["records"], d.rule["clause"].split(":")[0]),
                  _check("the scaled suite meets the target at every period of the range", "",
                         "least margin over ratio x target", float(sc.margin.min()), -1e-9,
                         None, bool(sc.margin.min() >= -1e-9), d.rule["clause"])]
        if sc.pga_target is not None:
            checks.append(_check("mean PGA of the scaled suite at least a_g S", "",
                                 "mean PGA / (a_g S) - 1", sc.pga_margin, -1e-9, None,
                                 sc.pga_margin >= -1e-9, "EN 1998-1 §3.2.3.1.2(4)b"))
        for g in governing:
            checks.append(_check(f"the {g['expected']} governs {g['output']}", g["nominal"],
                                 g["output"], g["value"], None, None, g["as_expected"],
                                 "ASCE 7-16 §17.2.8.4 (bounding: lower bound for "
                                 "displacement, upper bound for forces and accelerations)"))
        if d.code == "asce7-16":
            for name, c in cases.items():
                checks += _lower_limits(name, c)
        if clearance is not None:
            for name, c in clearance["cases"].items():
                checks.append(_check("moat clearance at least the ELF displacement D_M", name,
                                     "clearance - D_M [m]", clearance["gap_m"] - c["D_M_m"],
                                     0.0, None, clearance["gap_m"] >= c["D_M_m"],
                                     "ASCE 7-16 §17.2.5.5 (recalled: the moat clears D_TM; "
                                     "here D_M, no torsion)"))
                checks.append(_check("no record's peak base displacement exceeds the "
                                     "clearance", name, "records exceeding", len(
                                         c["exceeded_by"]), None, 0, not c["exceeded_by"],
                                     "the given clearance, counted per record"))
        for name, e in equipment.items():
            for key, what in (("acceleration_limit", "equipment's peak absolute "
                                                     "acceleration"),
                              ("demand_limit", "floor PSa at the equipment period")):
                if f"{key}_g" in e:
                    value = e["acceleration_g" if key == "acceleration_limit" else "demand_g"]
                    checks.append(_check(f"{what} (design value) within its limit", name,
                                         f"{what} [g]", value, None, e[f"{key}_g"],
                                         value <= e[f"{key}_g"],
                                         "the equipment's qualification limit ([design."
                                         "equipment])"))
        return checks

    # -- files ----------------------------------------------------------------------------

    def write(self, folder, r, summary):
        s = self.scenario
        return [write_text(folder / "design_factors.csv", self._factors_csv()),
                write_text(folder / "design_spectra.csv", self._spectra_csv()),
                write_text(folder / "design_cases.csv", self._cases_csv(summary)),
                write_text(folder / "suite.csv", suite.suite_csv(s, [], self.points, r.peaks)),
                write_text(folder / "suite_statistics.csv",
                           suite.statistics_csv(s, [], r.stats))]

    def _factors_csv(self):
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["record", "scale factor", "PGA as scaled [g]"])
        for rec, f, pga in zip(self.scenario.suite, self.scaling.factors,
                               self.raw_pga * self.scaling.factors):
            w.writerow([rec.name, repr(float(f)), repr(float(pga))])
        return buf.getvalue()

    def _spectra_csv(self):
        sc = self.scaling
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["period [s]", "target PSa [g]", "required (ratio x target) [g]",
                    ("lowest record" if sc.method == "each" else "suite mean") +
                    " PSa [g]", "margin [1]"] +
                   [f"{rec.name} PSa [g]" for rec in self.scenario.suite])
        for j, t in enumerate(sc.periods):
            w.writerow([repr(float(t)), repr(float(sc.target[j])), repr(float(sc.required[j])),
                        repr(float(sc.achieved[j])), repr(float(sc.margin[j]))] +
                       [repr(float(x)) for x in sc.scaled[:, j]])
        return buf.getvalue()

    def _cases_csv(self, summary):
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["case", "role", "law", "D_M [m]", "T_M [s]", "beta_M [1]",
                    "damping coefficient [1]", "k_M [N/m]", "V_b [N]", "V_b/W [1]",
                    "iterations", "response-history base.displacement [m]",
                    "response-history bearing.force [N]"])
        for name, c in summary["design"]["cases"].items():
            e = c["elf"]
            w.writerow([name, c["role"], c["law"]] + [repr(float(e[k])) for k in (
                "D_M_m", "T_M_s", "beta_M", "damping_coefficient", "k_M_N_m", "V_b_N",
                "V_b_over_W")] + [e["iterations"], repr(c["response"]["base.displacement"]),
                                  repr(c["response"]["bearing.force"])])
        return buf.getvalue()

    def draw(self, folder, r, summary):
        d = summary["design"]
        sc = self.scaling
        wide = _spectra(self.scenario.suite, PLOT_PERIODS) / G
        files = figures.design_spectra(
            folder, PLOT_PERIODS, d["spectrum"]["psa_g"], wide, sc, self.range,
            {n: self.elf[n].period for n in self.roles}, self.roles,
            [rec.name for rec in self.scenario.suite], self.original.description,
            self.settings.target.name)
        files += figures.design_elf(folder, self._elf_curves(), self.settings.target.name)
        files += figures.design_response(folder, self.scenario, self.points, r.peaks, d,
                                         self.roles)
        files += figures.design_equipment(folder, self.scenario, self.points, r.peaks, d,
                                          self.roles)
        return files

    def _elf_curves(self):
        """{case: (D grid, f(D) = the spectrum's displacement at the bearing's T_eff(D),
        beta_eff(D), D_M)}: the iteration's map, whose fixed point is D_M."""
        out = {}
        for case in self.scenario.cases:
            e = self.elf[case.name]
            grid = np.linspace(0.02 * e.displacement, 2.0 * e.displacement, 80)
            f = []
            for x in grid:
                props = laws.effective_properties(case.params, float(x))
                f.append(self.settings.target.displacement(props["effective_period"],
                                                           props["effective_damping"]))
            out[case.name] = (grid, np.array(f), e.displacement, self.roles[case.name])
        return out

    @staticmethod
    def table(s):
        return format_summary(s)


# ----------------------------------------------------------------------------------------------

def _fixed_base_period(p):
    w, _, _, _ = modes(dict(p, fixed_base=True))
    return 2 * math.pi / float(w[0])


def _spectra(records, periods):
    """(records, periods): each record's 5 % PSa (m/s2), as run (isofmu.analysis.spectra)."""
    return np.array([spectra.response_spectra(r.motion.accel, r.motion.dt, periods,
                                              [0.05]).psa[0] for r in records])


def _target_on(target, periods):
    """The target's PSa (g) at ``periods``, None where a user's spectrum does not reach."""
    if isinstance(target, codes.UserSpectrum):
        inside = (periods >= target.periods[0]) & (periods <= target.periods[-1])
        values = np.full(len(periods), np.nan)
        values[inside] = target.psa(periods[inside])
    else:
        values = target.psa(periods)
    return [None if not math.isfinite(v) else float(v) for v in values]


def _bearing(p):
    law = laws.law_of(p)
    names = ("bearing.stiffness", "bearing.damping") + tuple(law.parameters)
    return {n: p[n] for n in names}


def _properties(p):
    """Q_d (N), k_d (N/m) and the yield displacement D_y (m) of the bearing's loop, from its
    EPP element (laws: k_lin, k_p, F_p), and the weight W (N)."""
    k_lin, k_p, f_p = laws.law_of(p).element(p)
    return {"Q_d_N": f_p, "k_d_N_m": k_lin,
            "D_y_m": f_p / k_p if f_p > 0 and 0 < k_p < math.inf else 0.0,
            "W_N": laws.weight(p)}


def _governing(scenario, stats, roles, nominal_of):
    """Per nominal case and output: the bound whose design value is largest, beside the one
    expected."""
    out = []
    nominals = [c.name for c in scenario.cases if roles[c.name] == "nominal"]
    if len({r for r in roles.values()}) == 1:
        return out
    for nominal in nominals:
        members = [c.name for c in scenario.cases if nominal_of[c.name] == nominal]
        for o in scenario.outputs:
            if o not in EXPECTED_BOUND:
                continue
            values = {roles[c]: stats[c][o]["design"] for c in members}
            top = max(values, key=values.get)
            out.append({"nominal": nominal, "output": o, "values": values, "governing": top,
                        "expected": EXPECTED_BOUND[o], "value": values[top],
                        "as_expected": top == EXPECTED_BOUND[o]})
    return out


def _lower_limits(name, c):
    """ASCE 7-16 §17.6.4 (recalled): the response-history design values at least 80 % of the
    ELF displacement (D'_M, eq. 17.6-1; D_TM = D'_M here, the one-direction model has no
    torsion) and 90 % of V_b; where one is not, the limit governs and the response quantities
    are scaled up by ``factor`` (§17.6.4.3). Not a pass/fail criterion: ``passed`` None."""
    out = []
    for what, output, limit, fraction in (
            ("displacement", "base.displacement", c["D_M_reduced_m"], "80 % of D'_M"),
            ("isolation-system shear", "bearing.force", c["elf"]["V_b_N"], "90 % of V_b")):
        need = codes.LOWER_LIMITS["displacement" if output == "base.displacement" else
                                  "base_shear"] * limit
        got = c["response"][output]
        entry = _check(f"lower limit on the response-history {what}: {fraction}", name,
                       output, got, need, None, None, "ASCE 7-16 §17.6.4.1 (recalled), "
                       "§17.6.4.3: below it, the limit governs")
        entry.update(limit=fraction, factor=max(1.0, need / got),
                     governs="the response history" if got >= need else
                     f"the lower limit (scale by {need / got:.3f})")
        out.append(entry)
    return out


def _check(criterion, case, quantity, value, low, high, passed, clause):
    return {"criterion": criterion, "case": case, "quantity": quantity,
            "value": None if value is None else float(value),
            "min": None if low is None else float(low),
            "max": None if high is None else float(high),
            "passed": None if passed is None else bool(passed), "clause": clause}


def format_summary(s):
    if s.get("already_complete"):
        return suite.format_summary(s)
    d = s["design"]
    sc = d["scaling"]
    lines = [f"design study {s['scenario']}: {len(s['records'])} records x "
             f"{len(s['cases'])} cases = {s['runs']} runs ({s['computed_now']} run now, "
             f"{s['resumed']} resumed) in {s['wall_time_s']:.2f} s on {s['executor']}",
             f"target: {d['settings']['spectrum']['clause']}",
             f"range {d['range']['low_s']:.4g} .. {d['range']['high_s']:.4g} s "
             f"({d['range']['how']}); {sc['method']} factors "
             + ", ".join(f"{v:.4g}" for v in sc["factors"].values())
             + f"; governing period {sc['governing_period_s']:.4g} s (single horizontal "
             "components: the codes ask for pairs, this model has one direction)",
             f"{'case':34s} {'D_M [m]':>9s} {'T_M [s]':>8s} {'beta_M':>7s} {'RHA/D_M':>8s}"]
    for name, c in d["cases"].items():
        e = c["elf"]
        lines.append(f"{name:34s} {e['D_M_m']:9.4f} {e['T_M_s']:8.4f} {e['beta_M']:7.3f} "
                     f"{c['ratios']['displacement_over_D_M']:8.3f}")
    failed = [c for c in d["checks"] if c["passed"] is False]
    lines.append(f"criteria: {sum(c['passed'] is True for c in d['checks'])} met, "
                 f"{len(failed)} not met" + "".join(
                     f"\n  NOT MET: {c['criterion']} ({c['case'] or 'suite'}: "
                     f"{c['value']:.4g})" for c in failed))
    lines += [f"  lower limit governs ({c['case']}): {c['criterion']}, {c['governs']}"
              for c in d["checks"] if str(c.get("governs", "")).startswith("the lower")]
    return "\n".join(lines)

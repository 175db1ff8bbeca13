"""The protocol every study follows (``Study``), the options of a run (``Options``), and what
the studies of cases share (``CaseStudy``, ``common_summary``). A study is made from the
scenario, checking everything before anything runs (one ScenarioError line); then
isofmu.studies.driver calls ``compute``, ``summary``, ``write`` (tables), ``draw`` (figures,
through isofmu.results.figures) and ``finish``, and prints ``table(summary)``."""

from dataclasses import dataclass

from ..fmu.structure_interface import INTEGRATORS
from ..packaging.fmufile import fmu_info
from ..results import engineering
from . import expect


@dataclass
class Options:
    """How to run: the engine ("fmu", "batch", "auto"; None: the study's default), the
    executor of many runs (local ``workers``, a Dask ``scheduler`` address or ``client``),
    ``resume`` from a partial log, ``quiet`` (no progress bar), ``figures`` (a mode of
    isofmu.results.figures.MODES; None: the scenario's [report] figures)."""
    engine: str = None
    workers: int = None
    scheduler: str = None
    client: object = None
    resume: bool = False
    quiet: bool = False
    figures: str = None


class Study:
    """The protocol. ``__init__(scenario, fmu, options)`` checks the scenario for the study and
    plans it (raising one ScenarioError line before anything runs or is written)."""

    #: files in the results folder that are the study's working files, kept by staging
    KEEP = ()
    #: whether the results folder gets report.html
    REPORT = False

    @property
    def formats(self):
        """The formats its figures are written in (--figures, else [report] figures)."""
        from ..results.figures import DEFAULT_MODE, MODES
        return MODES[self.options.figures or getattr(self.scenario, "figures", DEFAULT_MODE)]

    def names(self):
        """The files the study will publish, if known before it runs (checked first against
        the user's files in the folder), else None."""
        return None

    def completed(self, out_dir):
        """The summary of these very results if they are published in out_dir already."""
        return None

    def compute(self, out_dir):
        raise NotImplementedError

    def summary(self, result):
        raise NotImplementedError

    def write(self, folder, result, summary):
        """The tables; returns the files."""
        return []

    def draw(self, folder, result, summary):
        """The figures (isofmu.results.figures); returns the files."""
        return []

    def finish(self, out_dir):
        """After publishing (a partial log goes)."""

    @staticmethod
    def table(summary):
        """The terminal table of the study's summary."""
        raise NotImplementedError


def common_summary(scenario, info):
    """The part of summary.json every study of cases has (``info``: the FMU's fmu_info); the
    study adds its own keys."""
    return {"scenario": scenario.name, "description": scenario.description,
            "file": str(scenario.path), "fmu": info, "outputs": scenario.outputs,
            "units": {o: engineering.unit_of(o) for o in scenario.outputs},
            "report": {"units": scenario.report_units.as_dict()},
            "cases": {case.name: {"parameters": case.params, "overrides": case.overrides,
                                  "integrator": INTEGRATORS[case.params["integrator"]],
                                  "substeps": case.params["substeps"]}
                      for case in scenario.cases}}


class CaseStudy(Study):
    """A study of the scenario's cases, each one run of one runner (the FMU, or the batch
    engine): a time history or a frequency response. The subclass names its ``module``, whose
    functions ``check``, ``total_steps``, ``simulate``, ``check_expectations``, ``write``,
    ``plot`` and ``table_lines`` do the study's own part."""

    REPORT = True
    module = None

    def __init__(self, scenario, fmu, options):
        from ..engine.choice import run_engine
        self.scenario, self.fmu, self.options = scenario, fmu, options
        metrics = [o for o in scenario.outputs if o in engineering.SWEEP_METRICS]
        if metrics:
            from ..inputs.checker import ScenarioError
            raise ScenarioError(f"{scenario.path}: [simulation] outputs: \"{metrics[0]}\" is a "
                                "sweep value (isofmu sweep); isofmu run reports it in "
                                "summary.json as each case's spectral_demand")
        self.module.check(scenario)
        self.engine = run_engine(options.engine or "fmu")

    def compute(self, out_dir):
        from ..engine.choice import runner_of
        from ..engine.progress import Progress
        runner = runner_of(self.scenario, self.fmu, self.engine)
        try:
            progress = Progress(self.module.total_steps(self.scenario), self.options.quiet,
                                self.scenario.name)
            try:
                result = self.module.simulate(self.scenario, runner, progress)
            finally:
                progress.close()
        finally:
            runner.close()
        self.expectations = self.module.check_expectations(self.scenario, result)
        return result

    def summary(self, result):
        summary = common_summary(self.scenario, fmu_info(self.fmu))
        summary["engine"] = self.engine
        return summary

    def write(self, folder, result, summary):
        files = self.module.write(self.scenario, folder, result, summary)
        summary["expectations"] = self.expectations
        return files

    def draw(self, folder, result, summary):
        return self.module.plot(self.scenario, folder, result, summary)

    @classmethod
    def table(cls, summary):
        engine = ("FMU" if summary.get("engine", "fmu") == "fmu" else
                  "batch engine (the C engine, the native FMU's kernel) beside the FMU")
        return "\n".join([f"scenario {summary['scenario']}: {engine} {summary['fmu']['guid']}"]
                         + cls.module.table_lines(summary)
                         + expect.table_lines(summary["expectations"]))


class ManyRuns(Study):
    """A study of many runs on the executor (isofmu.engine.executor): a sweep, a suite. Every
    finished run goes into its partial log at once (``PARTIAL``, kept across the staging swap)
    and ``--resume`` skips them; its results are ``FILES``, the table first. The subclass plans
    ``points``, ``motions``, ``engine`` and the fingerprint ``fp`` and gives the log's ``header``
    and ``UNIT`` (a point, a run), whose count a published summary holds under ``COUNT``."""

    PARTIAL = FILES = UNIT = COUNT = None

    @property
    def KEEP(self):
        return (self.PARTIAL,)

    def names(self):
        from ..results.figures import published
        return published(self.FILES, self.formats)

    def completed(self, out_dir):
        from ..engine.executor import completed
        if (out_dir / self.PARTIAL).exists():
            return None
        done = completed(out_dir, self.fp, self.names())
        return None if done is None else dict(done, already_complete=True, computed_now=0,
                                              resumed=done[self.COUNT])

    def run_points(self, out_dir, header):
        """{index: values}, the points run now, the local workers, the wall time (s)."""
        from ..engine.executor import compute
        from ..engine.progress import Progress
        o, s = self.options, self.scenario
        return compute(out_dir / self.PARTIAL, self.fp, header, self.points, self.fmu,
                       self.motions, s.outputs, o.workers, o.scheduler, o.client, o.resume,
                       Progress(len(self.points), o.quiet, s.name, unit=self.UNIT), s.spectra,
                       self.engine[0])

    def executor(self, workers):
        from ..engine.executor import executor_name
        return executor_name(self.options.scheduler, self.options.client, workers,
                             self.engine[0])

    def finish(self, out_dir):
        (out_dir / self.PARTIAL).unlink()

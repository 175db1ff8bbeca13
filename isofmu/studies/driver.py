"""The one driver of every study.

A scenario asks for one study (``study_of``): a time history under its ground motion, a
frequency response, a sweep over a parameter grid, a record suite; each is a
``protocol.Study``. ``run`` does what they share the same way for all of them: the results
folder checked for the user's files, locked while the study computes and publishes (every
study: a run into a running suite's folder replaced it, issue 20), staged and
published only when complete (``isofmu.results.output.Staging``), summary.json, report.html
where the study has one, resuming a study of many runs whose results are already published.
"""

from pathlib import Path

from ..results import output, report
from ..results.output import Staging, strict_json, write_text
from .protocol import Options  # noqa: F401 (the driver's API: run(..., Options(...)))


def study_of(scenario):
    """The class of the scenario's study."""
    if getattr(scenario, "ida", None) is not None:
        from .ida import Ida
        return Ida
    if getattr(scenario, "design", None) is not None:
        from .design import Design
        return Design
    if scenario.suite is not None:
        from .suite import Suite
        return Suite
    if scenario.sweep is not None:
        from .sweep import Sweep
        return Sweep
    if scenario.frequency_response is not None:
        from .frequency_response import FrequencyResponse
        return FrequencyResponse
    from .time_history import TimeHistory
    return TimeHistory


def run(scenario, fmu, out_dir, options=None):
    """Run the scenario's study into out_dir; returns the summary dict."""
    study = study_of(scenario)(scenario, fmu, options or Options())
    out_dir = Path(out_dir)
    names = study.names()
    if names is not None:
        output.refuse_foreign(out_dir, names, keep=study.KEEP)
    output.clean_stale(out_dir)  # a killed run's old results come back before the lock's mkdir
    lock = output.lock(out_dir, f"--out {out_dir}")
    try:
        done = study.completed(out_dir) if study.options.resume else None
        if done is not None:
            return done
        result = study.compute(out_dir)
        summary = study.summary(result)
        with Staging(out_dir, keep=study.KEEP) as staging:
            files = study.write(staging.path, result, summary)
            if study.formats:  # else matplotlib is not even imported
                from ..results import figures
                with figures.writing(study.formats):
                    files += study.draw(staging.path, result, summary)
            if study.REPORT:
                summary["files"] = (sorted(str(Path(f).name) for f in files) +
                                    [report.REPORT, "summary.json"])
            write_text(staging.path / "summary.json", strict_json(summary))
            if study.REPORT:
                report.write(staging.path, summary)
            staging.publish()
        study.finish(out_dir)
        return summary
    finally:
        if lock is not None:
            lock.close()



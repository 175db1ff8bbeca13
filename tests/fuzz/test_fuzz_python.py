"""Coverage-guided fuzzing of the Python parsers (issue 20): atheris targets for the record
readers (fuzz_py_records.py: AT2, CSV, column) and the scenario loader (fuzz_py_scenario.py),
seeded with real files (seeds_python/: heads of El Centro and a PEER AT2 with its \\r\\r\\n line
ends, the shipped scenarios), each run for PY_FUZZ_SECONDS (default 25 s) in a child process.
A failure is any uncaught exception other than the documented one-line RecordError /
ScenarioError, a multi-line or unbounded message, a non-finite record, or an input that takes
longer than 20 s (libFuzzer's -timeout: a hang). What they found is replayed from
regressions_python/ (a "~user" of no user in a glob: a traceback); the megabyte lines that
backtracked, found by hand, are in tests/inputs/test_records.py. atheris is a test dependency (pyproject's test extra): without it this module fails."""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import atheris  # noqa: F401 (a missing fuzzer fails here, it is not skipped)
import pytest

HERE = Path(__file__).resolve().parent
SEEDS = HERE / "seeds_python"
SECONDS = int(os.environ.get("PY_FUZZ_SECONDS", "25"))
#: the reader each record seed is fed to: the first byte of a records input picks it
#: (fuzz_py_records.READERS: 0 csv by name, 1 at2 by name, 2 column)
RECORD_SEEDS = {"elcentro_head.csv": 0, "arleta_head.at2": 1, "column.txt": 2}


def _corpus(tmp_path, target):
    """A fresh corpus folder holding the seeds as the target reads them."""
    corpus = tmp_path / "corpus"
    corpus.mkdir()
    if target == "records":
        for name, reader in RECORD_SEEDS.items():
            (corpus / name).write_bytes(bytes([reader]) + (SEEDS / "records" / name).read_bytes())
    else:
        for seed in (SEEDS / "scenarios").iterdir():
            (corpus / seed.name).write_bytes(seed.read_bytes())
    return corpus


def _env(tmp_path):
    """The environment of a target's process: its files in a fresh folder under tmp_path."""
    work = tmp_path / "work"
    work.mkdir(exist_ok=True)
    return dict(os.environ, PY_FUZZ_WORKDIR=str(work))


def _fuzz(tmp_path, target, *args):
    return subprocess.run([sys.executable, str(HERE / f"fuzz_py_{target}.py"), *args,
                           f"-artifact_prefix={tmp_path}/", "-timeout=20", "-rss_limit_mb=2048"],
                          cwd=tmp_path, capture_output=True, text=True, env=_env(tmp_path),
                          timeout=SECONDS + 120)


@pytest.mark.parametrize("target", ["records", "scenario"])
def test_the_seeds_pass(tmp_path, target):
    """Every seed is a valid input the target accepts (run once each, not fuzzed)."""
    corpus = _corpus(tmp_path, target)
    run = _fuzz(tmp_path, target, *map(str, sorted(corpus.iterdir())))
    assert run.returncode == 0, run.stderr[-3000:]
    if target == "records":  # the seeds are records the readers read, not refusals
        from isofmu.inputs.records import read_record
        assert read_record(SEEDS / "records" / "arleta_head.at2").metadata["npts"] == 10
        assert len(read_record(SEEDS / "records" / "elcentro_head.csv").accel) == 39
    else:  # the shipped scenarios load in the target's folder (they reach every check)
        shutil.rmtree(tmp_path / "work")
        run = subprocess.run([sys.executable, "-c", LOAD_SEEDS, str(HERE / "fuzz_py_scenario.py"),
                              *map(str, sorted(corpus.iterdir()))], capture_output=True,
                             text=True, timeout=300, cwd=tmp_path, env=_env(tmp_path))
        assert run.returncode == 0 and run.stdout.split() == ["loads"] * 5, \
            (run.stdout, run.stderr[-2000:])


LOAD_SEEDS = """
import importlib.util, sys
spec = importlib.util.spec_from_file_location("target", sys.argv[1])
target = importlib.util.module_from_spec(spec)
spec.loader.exec_module(target)
for seed in sys.argv[2:]:
    target.SCENARIO.write_bytes(open(seed, "rb").read())
    target.load(target.SCENARIO, warn=None)
    print("loads")
"""


#: the targets whose fuzzer found something (the records fuzzer has found nothing yet)
FOUND = ["scenario"]


@pytest.mark.parametrize("target", FOUND)
def test_what_the_fuzzers_found_stays_fixed(tmp_path, target):
    """regressions_python/<target>-*: the inputs the fuzzers failed on, replayed (scenario-
    tilde-user-glob.toml: "~records/..." raised pathlib's RuntimeError, a traceback; its
    one-line answer is held in tests/inputs/test_records.py)."""
    found = sorted((HERE / "regressions_python").glob(f"{target}-*"))
    assert found
    run = _fuzz(tmp_path, target, *map(str, found))
    assert run.returncode == 0, run.stderr[-3000:]


@pytest.mark.parametrize("target", ["records", "scenario"])
def test_fuzzing_finds_no_failure(tmp_path, target):
    corpus = _corpus(tmp_path, target)
    run = _fuzz(tmp_path, target, f"-max_total_time={SECONDS}", str(corpus))
    found = [p.name for p in tmp_path.iterdir() if p.name.startswith(("crash-", "timeout-",
                                                                         "oom-", "slow-unit-"))]
    assert run.returncode == 0 and not found, (found, run.stderr[-3000:])
    assert "Done " in run.stderr, run.stderr[-2000:]

"""atheris target (issue 20, fuzzing the Python side): the scenario loader.

The input is a scenario file in a folder whose records/ holds short real records (El Centro's
first 4 s under the shipped name, twice as a suite), so the shipped scenarios as seeds reach
their record, suite, spectra and expectation checks. A ScenarioError is the documented answer
(one line); any other exception is a finding. Nothing runs a simulation: ``load`` parses,
reads the records and checks."""

import os
import sys
import tempfile
from pathlib import Path

import atheris

with atheris.instrument_imports(include=["isofmu"]):  # our code's coverage only
    from isofmu.inputs.scenario import ScenarioError, load

HERE = Path(__file__).resolve().parent
#: where the target writes its files: PY_FUZZ_WORKDIR (the tests give a fresh folder; libFuzzer
#: exits without running atexit, so a temporary folder of its own would stay behind)
FOLDER = Path(os.environ.get("PY_FUZZ_WORKDIR")
              or tempfile.mkdtemp(prefix="fuzz_scenario_"))


def _folder():
    """FOLDER/records/elcentro_1940_ns.csv and records/suite_kt/{a,b}.csv: El Centro's first
    4 s (200 samples: longer than the suite's scale_to_sa period); the scenario is
    FOLDER/scenarios/s.toml, so "records/..." resolves in its parent folder as for a shipped
    scenario."""
    lines = (HERE.parents[1] / "records" / "elcentro_1940_ns.csv").read_bytes().splitlines(True)
    head = b"".join(lines[:201])
    (FOLDER / "records" / "suite_kt").mkdir(parents=True)
    (FOLDER / "scenarios").mkdir()
    for path in ("elcentro_1940_ns.csv", "suite_kt/a.csv", "suite_kt/b.csv"):
        (FOLDER / "records" / path).write_bytes(head)
    return FOLDER / "scenarios" / "s.toml"


SCENARIO = _folder()


def check(data):
    SCENARIO.write_bytes(data)
    try:
        load(SCENARIO, warn=None)
    except ScenarioError as err:
        text = str(err)
        assert "\n" not in text and "\r" not in text, f"multi-line message {text[:2000]!r}"


def main():
    atheris.Setup(sys.argv, check)
    atheris.Fuzz()


if __name__ == "__main__":
    main()

"""atheris target (issue 20, fuzzing the Python side): the scenario loader.

The input is a scenario file in a folder whose records/ holds short real records (the head of
El Centro under the shipped name, two of it as a suite), so the shipped scenarios as seeds reach
their record, suite, spectra and expectation checks. A ScenarioError is the documented answer
(one line); any other exception is a finding. Nothing runs a simulation: ``load`` parses,
reads the records and checks."""

import os
import shutil
import sys
import tempfile
from pathlib import Path

import atheris

with atheris.instrument_imports(include=["isofmu"]):  # our code's coverage only
    from isofmu.inputs.scenario import ScenarioError, load

HERE = Path(__file__).resolve().parent
FOLDER = Path(tempfile.mkdtemp(prefix="fuzz_scenario_"))


def _folder():
    """FOLDER/records/elcentro_1940_ns.csv and records/suite_kt/{a,b}.csv: 40 samples of El
    Centro (seeds_python/records/elcentro_head.csv); the scenario is FOLDER/scenarios/s.toml."""
    head = HERE / "seeds_python" / "records" / "elcentro_head.csv"
    (FOLDER / "records" / "suite_kt").mkdir(parents=True)
    (FOLDER / "scenarios").mkdir()
    shutil.copy(head, FOLDER / "records" / "elcentro_1940_ns.csv")
    for name in ("a.csv", "b.csv"):
        shutil.copy(head, FOLDER / "records" / "suite_kt" / name)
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
    os.chdir(FOLDER)  # records named relative to the current folder resolve here too
    atheris.Setup(sys.argv, check)
    atheris.Fuzz()


if __name__ == "__main__":
    main()

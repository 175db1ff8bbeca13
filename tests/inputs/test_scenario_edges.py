"""Scenario files that gave a wrong message or a traceback (issue 10): a UTF-8 BOM, a hidden
file name, dotted keys thousands of levels deep, a NUL in the name, a harmonic too large to
plot. Bad input: one line on stderr naming the file, exit code 2."""

import contextlib
import io

import pytest

from helpers import GOOD_SCENARIO as GOOD
from helpers import write_scenario as write
from isofmu import cli
from isofmu.inputs.scenario import ScenarioError, load


def cli_run(*args):
    """isofmu run through cli.main: (exit code, stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["run", *map(str, args)])
    return code, err.getvalue()


def test_a_scenario_with_a_utf8_bom(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + GOOD.encode())
    s = load(path)
    assert s.name == "t" and s.stop_time == 1.0


def test_a_hidden_file_name_is_not_blamed_on_scenario_name(tmp_path):
    s = load(write(tmp_path, GOOD.replace('name = "t"', ""), ".hidden.toml"))
    assert s.name == "hidden"
    with pytest.raises(ScenarioError) as err:
        load(write(tmp_path, GOOD.replace('name = "t"', ""), "..toml"))
    assert "the file name '..toml' gives no usable results folder name; set [scenario] name" \
        in str(err.value) and "name = " not in str(err.value)


@pytest.mark.parametrize("table", ["model", "sweep"])
def test_dotted_keys_thousands_deep(tmp_path, fmu_path, table):
    key = ".".join(["a"] * 3000)
    path = write(tmp_path, GOOD + f"[{table}]\n{key} = 1\n")
    code, err = cli_run(path, "--quiet", "--out", tmp_path / "out", "--fmu", fmu_path)
    assert code == 2 and err.count("\n") == 1 and "Traceback" not in err, err[-500:]
    assert err.startswith(f"isofmu: error: {path}") and 'unknown key "a.a.a' in err, err[:300]


def test_a_nul_in_the_scenario_name_without_out(tmp_path, fmu_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    path = write(tmp_path, GOOD.replace('name = "t"', 'name = "a\\u0000b"'))
    code, err = cli_run(path, "--quiet", "--fmu", fmu_path)
    assert code == 2 and err.count("\n") == 1, err
    assert "[scenario] name = 'a\\x00b': must be usable as a folder name" in err, err
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("amplitude", ["1e308", "-1e10"])
def test_a_harmonic_too_large_to_plot(tmp_path, fmu_path, amplitude):
    path = write(tmp_path, f'[ground_motion]\ntype = "harmonic"\namplitude = {amplitude}\n'
                           'frequency = 2.0\nduration = 1.0\ndt = 0.01\n')
    code, err = cli_run(path, "--quiet", "--out", tmp_path / "out", "--fmu", fmu_path)
    assert code == 2 and err.count("\n") == 1, err
    assert "the ground acceleration reaches 1e+" in err and "at most 1e+06 m/s2" in err, err
    assert not (tmp_path / "out").exists()


def test_non_ascii_case_names_give_distinct_files(tmp_path, fmu_path):
    cases = "".join(f'[[case]]\nname = "{n}"\n' for n in ("é", "ü", "!!", "??", "Erdbeben 1"))
    path = write(tmp_path, GOOD.replace("stop_time = 1.0", "stop_time = 0.1") + cases)
    out = tmp_path / "out"
    code, err = cli_run(path, "--quiet", "--out", out, "--fmu", fmu_path)
    assert code == 0, err
    csvs = sorted(p.name for p in out.glob("*.csv") if not p.name.startswith("spectra_"))
    assert len(csvs) == 5 and "é.csv" in csvs and "ü.csv" in csvs and "Erdbeben_1.csv" in csvs


@pytest.mark.parametrize("names,files", [
    (("Case", "case"), ("Case.csv", "case.csv")),
    (("É", "é"), ("É.csv", "é.csv")),
    (("ǆ", "Ǆ"), ("ǆ.csv", "Ǆ.csv")),
])
def test_case_names_differing_only_in_letter_case_are_refused(tmp_path, fmu_path, names, files):
    """Before: "Case" and "case" ran (exit 0) into Case.csv and case.csv, one file on the
    case-insensitive file systems of macOS and Windows: one case's results lost there. Now one
    line, exit 2, nothing written."""
    cases = "".join(f'[[case]]\nname = "{n}"\n' for n in names)
    path = write(tmp_path, GOOD.replace("stop_time = 1.0", "stop_time = 0.1") + cases)
    out = tmp_path / "out"
    code, err = cli_run(path, "--quiet", "--out", out, "--fmu", fmu_path)
    assert code == 2 and err.count("\n") == 1, err
    assert (f"{path}: [[case]] names give the files {files[0]} and {files[1]}, which differ "
            "only in letter case (one file on macOS and Windows); rename one of them") in err
    assert not out.exists()


def test_a_decomposed_case_name_is_the_composed_one(tmp_path, fmu_path):
    """Before: "e" + U+0301 (NFD, as macOS stores names) became the file e.csv, beside a case
    "é" (NFC) in é.csv: two spellings of one name, two names on disk. Now both are é.csv, and
    refused as one file name."""
    cases = '[[case]]\nname = "\u00e9"\n[[case]]\nname = "e\u0301"\n'
    path = write(tmp_path, GOOD.replace("stop_time = 1.0", "stop_time = 0.1") + cases)
    code, err = cli_run(path, "--quiet", "--out", tmp_path / "out", "--fmu", fmu_path)
    assert code == 2 and err.count("\n") == 1, err
    assert "[[case]] names map to the same file name \u00e9.csv" in err, err

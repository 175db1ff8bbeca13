"""Record readers: round trips of each format and a clear error for each kind of bad file."""

import numpy as np
import pytest

from helpers import ELCENTRO
from isofmu.inputs.records import (G, RecordError, read_at2, read_column, read_csv, read_record,
                                   write_csv)


def at2_text(values_g, dt, header="NPTS=  {n}, DT=   {dt:.4f} SEC", units="UNITS OF G"):
    lines = ["PEER NGA STRONG MOTION DATABASE RECORD",
             "Imperial Valley-02, 5/19/1940, El Centro Array #9, 180",
             f"ACCELERATION TIME SERIES IN {units}", header.format(n=len(values_g), dt=dt)]
    for i in range(0, len(values_g), 5):
        lines.append("".join(f"{v:15.7E}" for v in values_g[i:i + 5]))
    return "\n".join(lines) + "\n"


def test_shipped_record():
    rec = read_csv(ELCENTRO)
    assert len(rec.time) == 2689 and rec.dt == pytest.approx(0.02)
    assert rec.pga == pytest.approx(3.417) and rec.duration == pytest.approx(53.76)


def test_csv_round_trip(tmp_path):
    rec = read_csv(ELCENTRO)
    third = rec.scaled(1 / 3)  # values that need all 17 digits
    write_csv(tmp_path / "r.csv", third)
    back = read_csv(tmp_path / "r.csv")
    assert np.array_equal(back.time, rec.time) and np.array_equal(back.accel, third.accel)


@pytest.mark.parametrize("header", ["NPTS=  {n}, DT=   {dt:.4f} SEC",
                                    "{n}   {dt:.4f}   NPTS, DT"])
def test_at2_round_trip(tmp_path, header):
    rng = np.random.default_rng(0)
    g_values = np.round(rng.normal(0, 0.05, 23), 7)
    (tmp_path / "r.at2").write_text(at2_text(g_values, 0.005, header))
    rec = read_record(tmp_path / "r.at2")
    assert rec.dt == 0.005 and len(rec.time) == 23 and rec.units == "g"
    assert np.allclose(rec.accel, g_values * G, rtol=1e-6, atol=0)
    assert rec.time[-1] == pytest.approx(22 * 0.005)


def test_at2_in_cm_per_s2(tmp_path):
    (tmp_path / "r.at2").write_text(at2_text([1.0, -250.5, 30.25], 0.02,
                                             units="UNITS OF CM/SEC/SEC"))
    rec = read_at2(tmp_path / "r.at2")
    assert rec.units == "cm/s2" and np.allclose(rec.accel, [0.01, -2.505, 0.3025])


@pytest.mark.parametrize("units,factor", [("m/s2", 1.0), ("g", G), ("cm/s2", 0.01),
                                          ("gal", 0.01)])
def test_single_column_round_trip(tmp_path, units, factor):
    values = [0.0, 1.5, -2.25, 3.0]
    (tmp_path / "r.txt").write_text("# acceleration\n" + "\n".join(map(str, values)) + "\n\n")
    rec = read_record(tmp_path / "r.txt", dt=0.01, units=units)
    assert np.allclose(rec.accel, np.array(values) * factor) and rec.dt == 0.01
    assert np.allclose(rec.time, [0, 0.01, 0.02, 0.03])


BAD_CSV = [
    ("", "r.csv:1: empty file"),
    ("time,acc\n0,0\n", "r.csv:1: header is 'time,acc'"),
    ("time_s,accel_m_s2\n0.00,0.1\n0.02,0.2\n0.05,0.3\n0.07,0.1\n",
     "r.csv:4: non-uniform time step: 0.02 -> 0.05"),
    ("time_s,accel_m_s2\n0.00,0.1\n0.02,nan\n", "r.csv:3: value 'nan' is not finite"),
    ("time_s,accel_m_s2\n0.00,0.1\n0.02,abc\n", "r.csv:3: 'abc' is not a number"),
    ("time_s,accel_m_s2\n0.00,0.1\n0.02\n", "r.csv:3: expected 2 comma-separated values"),
    ("time_s,accel_m_s2\n0.00,0.1\n", "holds 1 sample(s)"),
    ("time_s,accel_m_s2\n0.02,0.1\n0.00,0.1\n", "r.csv:3: time does not increase"),
]


@pytest.mark.parametrize("text,message", BAD_CSV)
def test_bad_csv(tmp_path, text, message):
    (tmp_path / "r.csv").write_text(text)
    with pytest.raises(RecordError) as err:
        read_csv(tmp_path / "r.csv")
    assert message in str(err.value) and "\n" not in str(err.value)


def test_bad_at2(tmp_path):
    p = tmp_path / "r.at2"
    good = at2_text([0.01] * 12, 0.01)
    p.write_text(good.rsplit("\n", 2)[0] + "\n")  # last line cut off: 10 of 12 values
    with pytest.raises(RecordError, match=r"r.at2:\d+: header declares NPTS = 12 but the file "
                                          r"holds 10 values \(truncated\?\)"):
        read_at2(p)
    p.write_text("\n".join(good.splitlines()[:2]))
    with pytest.raises(RecordError, match="r.at2:2: truncated AT2 header"):
        read_at2(p)
    p.write_text(good.replace("NPTS=", "POINTS="))
    with pytest.raises(RecordError, match="r.at2:4: expected 'NPTS= n, DT= dt SEC'"):
        read_at2(p)
    p.write_text(good.replace("1.0000000E-02", "NaN", 1))
    with pytest.raises(RecordError, match="r.at2:5: value 'NaN' is not finite"):
        read_at2(p)


def test_bad_column_and_missing_file(tmp_path):
    p = tmp_path / "r.txt"
    p.write_text("0.1\n0.2 0.3\n")
    with pytest.raises(RecordError, match="r.txt:2: expected one value"):
        read_column(p, 0.01, "g")
    with pytest.raises(RecordError, match="units 'furlongs' unknown"):
        read_column(p, 0.01, "furlongs")
    with pytest.raises(RecordError, match="needs 'dt' and 'units'"):
        read_record(p)
    with pytest.raises(RecordError, match="nothere.csv: no such file"):
        read_record(tmp_path / "nothere.csv")


# -- hostile files (issue 20) -------------------------------------------------------------------

def _cli(*args, timeout=60):
    """``isofmu ARGS`` in a subprocess (a hang or the OOM killer must not take pytest along):
    (exit code, stderr)."""
    import subprocess
    import sys
    from helpers import ROOT
    run = subprocess.run([sys.executable, "-m", "isofmu", *map(str, args)], cwd=ROOT,
                         capture_output=True, text=True, timeout=timeout)
    return run.returncode, run.stderr


def _scenario(tmp_path, record, extra=""):
    p = tmp_path / "s.toml"
    p.write_text(f'[scenario]\nname = "s"\n[ground_motion]\nrecord = "{record}"\n{extra}')
    return p


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom", "fifo"])
def test_a_device_or_fifo_as_record_is_refused_at_once(tmp_path, device):
    """Before: /dev/zero was read until the OOM killer ended the process (exit 137);
    /dev/urandom and a FIFO never finished. Now one line, exit 2, within seconds."""
    import os
    if device == "fifo":
        device = tmp_path / "fifo"
        os.mkfifo(device)
    code, err = _cli("run", _scenario(tmp_path, device, 'units = "g"\ndt = 0.01\n'
                                      'format = "column"\n'), "--quiet", "--out", tmp_path / "o")
    assert code == 2 and err.count("\n") == 1, err
    assert f"{device}: is not a regular file (a device, FIFO or socket); give a file" in err
    assert not (tmp_path / "o").exists()


def test_a_scenario_that_is_a_device_or_too_large_is_refused(tmp_path):
    """Before: ``isofmu run /dev/zero`` read the scenario until memory ran out; a FIFO hung."""
    import os
    os.mkfifo(tmp_path / "fifo.toml")
    for path, words in [("/dev/zero", "is not a regular file"),
                        (tmp_path / "fifo.toml", "is not a regular file"),
                        (tmp_path, "is a folder, not a file")]:
        code, err = _cli("run", path, "--quiet", "--out", tmp_path / "o")
        assert code == 2 and err.count("\n") == 1 and f"{path}: {words}" in err, err
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:
        f.truncate(5 * 2**20)  # sparse: 5 MiB of NUL, not on disk
    code, err = _cli("run", big, "--quiet", "--out", tmp_path / "o")
    assert code == 2 and err.count("\n") == 1, err
    assert f"{big}: holds more than 4 MiB, more than a scenario file may (5 MiB)" in err


def test_a_record_file_beyond_the_size_cap_is_refused_unread(tmp_path):
    """A regular file of 64 MiB + 1 byte (sparse) is refused from its size; one of a line of
    64 MiB within the cap gives a short message (before: the message quoted the whole line)."""
    big = tmp_path / "big.txt"
    with open(big, "wb") as f:
        f.truncate(64 * 2**20 + 1)
    with pytest.raises(RecordError) as err:
        read_record(big, dt=0.01, units="g")
    assert str(err.value) == (f"{big}: holds more than 64 MiB, more than a record file may "
                              "(64 MiB)")
    line = tmp_path / "line.txt"
    line.write_bytes(b"1" * 2**20 + b"x\n")
    with pytest.raises(RecordError) as err:
        read_record(line, dt=0.01, units="g")
    assert str(err.value).startswith(f"{line}:1: '111") and len(str(err.value)) < 1100
    assert str(err.value).endswith("11x' is not a number")


def test_more_lines_or_values_than_a_record_may_hold(tmp_path):
    many = tmp_path / "many.txt"
    many.write_bytes(b"0\n" * 4_000_200)
    with pytest.raises(RecordError, match="holds 4,000,200 lines, more than the 4,000,000 "
                                          "samples a record may hold"):
        read_record(many, dt=0.01, units="g")
    at2 = tmp_path / "r.at2"
    at2.write_text(at2_text([0.01, 0.02], 0.01).replace("NPTS=  2", "NPTS=  9999999"))
    with pytest.raises(RecordError, match=r"r.at2:4: NPTS = 9999999: more than the 4,000,000"):
        read_record(at2)
    at2.write_text(at2_text([0.01, 0.02, 0.03, 0.04, 0.05, 0.06], 0.01).replace(
        "NPTS=  6", "NPTS=  2"))
    with pytest.raises(RecordError, match=r"r.at2:5: header declares NPTS = 2 but the file "
                                          r"holds more values \(value 3 is on line 5\)"):
        read_record(at2)


def test_a_folder_as_record_is_named_as_one(tmp_path):
    """Before: a folder given as record said "a single-column record needs 'dt' and 'units'"."""
    (tmp_path / "records").mkdir()
    for fmt in (None, "csv", "at2", "column"):
        with pytest.raises(RecordError) as err:
            read_record(tmp_path / "records", fmt)
        assert str(err.value) == f"{tmp_path / 'records'}: is a folder, not a file"


def test_a_latin1_header_is_read_and_latin1_data_refused(tmp_path):
    """Before: one Latin-1 byte in an AT2 header ("Sé" as 0xE9, from a Windows editor) made the
    whole file unreadable (not UTF-8). Headers are read leniently (a line that is not UTF-8 is
    Latin-1), values strictly: a value holding such a byte is refused by its line."""
    text = at2_text([0.01, -0.02, 0.03], 0.01).replace("El Centro Array #9", "Sé Station")
    raw = text.encode("latin-1")
    assert b"S\xe9 Station" in raw
    (tmp_path / "r.at2").write_bytes(raw)
    rec = read_record(tmp_path / "r.at2")
    assert rec.metadata["station"] == "Sé Station"
    assert rec.accel == pytest.approx(np.array([0.01, -0.02, 0.03]) * G, rel=1e-12)
    (tmp_path / "d.at2").write_bytes(raw.replace(b"-2.0000000E-02", b"-2.0000000E-0\xb5"))
    with pytest.raises(RecordError, match=r"d.at2:5: '-2.0000000E-0µ' is not a number"):
        read_record(tmp_path / "d.at2")
    csv = "time [s],accél [g]\n0,0.1\n0.01,0.2\n".encode("latin-1")
    (tmp_path / "r.csv").write_bytes(csv)
    assert read_record(tmp_path / "r.csv").pga == pytest.approx(0.2 * G, rel=1e-12)


def test_a_glob_over_a_symlink_loop_finds_each_record_once(tmp_path):
    """Before: ``**`` followed a link back to a parent until the path was 40 levels deep (the
    suite named the record by that path), and two such links made 2^40 paths (a hang)."""
    import os
    import time
    from isofmu.inputs.scenario import load
    folder = tmp_path / "suite" / "a"
    folder.mkdir(parents=True)
    for name in ("x.csv", "a/y.csv"):
        (tmp_path / "suite" / name).write_text("time_s,accel_m_s2\n0,0.5\n1,-0.7\n2,0.2\n")
    os.symlink("..", folder / "up")
    os.symlink("../..", folder / "upup")
    os.symlink(".", tmp_path / "suite" / "self")
    p = tmp_path / "s.toml"
    p.write_text('[scenario]\nname = "s"\n[ground_motion]\nrecords = ["suite/**/*.csv"]\n')
    start = time.monotonic()
    s = load(p, warn=None)
    assert time.monotonic() - start < 10
    assert [r.name for r in s.suite] == ["y.csv", "x.csv"]
    assert sorted(r.motion.source for r in s.suite) == [str(tmp_path / "suite" / "a" / "y.csv"),
                                                        str(tmp_path / "suite" / "x.csv")]


_AT2_HEAD = "PEER\nE, 1/1/2000, S, 0\n"
#: lines of a megabyte that made a reader's regular expression backtrack for hours (issue 20)
BACKTRACKING = {
    "a run of digits ending in a letter": ("r.txt", "1" * 2**20 + "x\n", "is not a number"),
    "a run of lone carriage returns": ("r.txt", "\r" * 2**20 + "0.1\n0.2\n", None),
    "spaces after UNITS": ("r.at2", _AT2_HEAD + "ACCELERATION IN UNITS" + " " * 2**20 + "\n"
                           "NPTS= 2, DT= 0.01\n0.1 0.2\n", "unit 'S' unknown"),
    "spaces after NPTS": ("r.at2", _AT2_HEAD + "ACCELERATION IN UNITS OF G\nNPTS= 2" +
                          " " * 2**20 + "x\n0.1 0.2\n", "expected 'NPTS= n, DT= dt SEC'"),
    "a CSV header of brackets": ("r.csv", "t," + "(" * 2**20 + "\n0,1\n0.01,2\n",
                                 "header is 1,048,578 characters long"),
}


READ_IN_A_CHILD = """
import sys
from isofmu.inputs.records import RecordError, read_record
try:
    print(read_record(sys.argv[1], dt=0.01, units="g").pga)
except RecordError as err:
    print(err)
"""


@pytest.mark.parametrize("name", list(BACKTRACKING))
def test_a_megabyte_line_is_read_in_linear_time(tmp_path, name):
    """Read in a child process with a time limit: a regression fails, it does not hang."""
    import subprocess
    import sys
    file, text, message = BACKTRACKING[name]
    (tmp_path / file).write_text(text, newline="")
    run = subprocess.run([sys.executable, "-c", READ_IN_A_CHILD, str(tmp_path / file)],
                         capture_output=True, text=True, timeout=30)
    assert run.returncode == 0, run.stderr[-2000:]
    if message is None:
        assert float(run.stdout) == pytest.approx(0.2 * G)
    else:
        assert message in run.stdout and len(run.stdout) < 1100, run.stdout[:2000]


LOAD_IN_A_CHILD = """
import sys
from isofmu.inputs.scenario import ScenarioError, load
try:
    load(sys.argv[1])
except ScenarioError as err:
    print(err)
"""


def test_a_megabyte_quantity_in_a_scenario_is_refused_at_once(tmp_path):
    import subprocess
    import sys
    p = tmp_path / "s.toml"
    p.write_text(f'[ground_motion]\nrecord = "{ELCENTRO}"\nscale_to_pga = "{"1" * 2**20}x"\n')
    run = subprocess.run([sys.executable, "-c", LOAD_IN_A_CHILD, str(p)], capture_output=True,
                         text=True, timeout=30)
    assert run.returncode == 0, run.stderr[-2000:]
    assert "expected a number (m/s2) or a number and a unit" in run.stdout, run.stdout[:2000]


@pytest.mark.parametrize("key,entry", [("records", '["~nosuchuser/suite/*.csv"]'),
                                       ("records", '["~nosuchuser/x.csv"]'),
                                       ("record", '"~nosuchuser/x.csv"')])
def test_a_tilde_of_no_user_is_a_missing_file(tmp_path, key, entry):
    """Found by the atheris scenario fuzzer (tests/fuzz/regressions_python): before, "~records/
    suite_kt/*.csv" ended in RuntimeError "Could not determine home directory" (pathlib's
    expanduser of a user that does not exist), a traceback. Now the name stays as written and
    is not found, in one line."""
    from isofmu.inputs.scenario import ScenarioError, load
    p = tmp_path / "s.toml"
    p.write_text(f'[scenario]\nname = "s"\n[ground_motion]\n{key} = {entry}\n'
                 + ('units = "g"\ndt = 0.01\n' if key == "record" else ""))
    with pytest.raises(ScenarioError) as err:
        load(p, warn=None)
    assert "\n" not in str(err.value) and ("no such file" in str(err.value)
                                           or "matches no file" in str(err.value)), err.value

"""Records as they come from the wild (issue 10): PEER files with \\r\\r\\n line breaks, both AT2
header layouts, velocity and displacement files, units spelled many ways, CSVs naming their unit,
torn files, numbers Python reads but records never mean, implausible PGAs; and the scenario side
of records: units in scale_to_pga, a typo in 'record', where a file was looked for. Every
expected value is computed by hand from the samples written here."""

import contextlib
import io
import json
from pathlib import Path

import numpy as np
import pytest

from helpers import write_scenario as write
from isofmu import cli
from isofmu.records import G, RecordError, read_at2, read_record
from isofmu.scenario import ScenarioError, load

DATA = Path(__file__).resolve().parent / "data"
ARLETA = DATA / "arleta_360_crcrlf.at2"
ARLETA_DT2 = DATA / "arleta_360_displacement.dt2"
# the samples of ARLETA (g), as written in the file
ARLETA_G = [-0.00143600, 0.00231000, -0.30850, 0.12500, 0.050000,
            0.030000, -0.020000, 0.010000, 0.0, -0.0050000]


def at2(quantity="ACCELERATION TIME SERIES IN UNITS OF G", values="  0.1000000E-01 "
        " -0.2000000E-01  0.3000000E-01", npts=3, end="\n", line2="Test, 1/1/2000, Here, 90"):
    return (f"PEER NGA STRONG MOTION DATABASE RECORD\n{line2}\n{quantity}\n"
            f"NPTS=    {npts}, DT=   .0100 SEC\n{values}{end}")


def cli_run(path, out, fmu_path):
    """isofmu run through cli.main: (exit code, stderr)."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["run", str(path), "--quiet", "--out", str(out), "--fmu", str(fmu_path)])
    return code, err.getvalue()


# -- 1. line breaks ------------------------------------------------------------------------

def test_peer_file_with_cr_cr_lf_line_breaks():
    """The layout of OpenSees' ExampleScripts/ARL360.at2: older PEER header, \\r\\r\\n."""
    assert b"\r\r\n" in ARLETA.read_bytes()
    rec = read_record(ARLETA)
    assert rec.dt == 0.02 and len(rec.time) == 10 and rec.units == "g"
    assert np.allclose(rec.accel, np.array(ARLETA_G) * 9.80665, rtol=1e-12, atol=0)
    assert rec.pga == pytest.approx(0.30850 * 9.80665, rel=1e-12)  # 3.025351525 m/s2
    assert rec.pga_time == pytest.approx(0.04)
    assert rec.metadata["event"] == "NORTHRIDGE EQ 01/17/94 1231"
    assert rec.metadata["date"] == "01/17/94"
    assert rec.metadata["station"] == "ARLETA"
    assert rec.metadata["component"] == "360 (CDMG STATION 24087)"


@pytest.mark.parametrize("brk", ["\n", "\r\n", "\r\r\n"])
def test_line_numbers_are_the_files_with_any_line_break(tmp_path, brk):
    lines = at2(values="  0.1000000E-01\n  0.2000000E-01\n  0.3000000E-01\n  abc",
                npts=4).split("\n")
    mixed = brk.join(lines[:5]) + "\r\n" + "\r\r\n".join(lines[5:]) + "\n"
    (tmp_path / "r.at2").write_bytes(mixed.encode())
    with pytest.raises(RecordError, match=r"r\.at2:8: 'abc' is not a number"):
        read_at2(tmp_path / "r.at2")


# -- 2. header layouts, the quantity line --------------------------------------------------

def test_nga_west2_header_and_event_station_line(tmp_path):
    (tmp_path / "r.at2").write_text(at2(line2="Northridge-01, 1/17/1994, Arleta - Nordhoff "
                                              "Fire Sta, 360"))
    rec = read_at2(tmp_path / "r.at2")
    assert rec.dt == 0.01 and np.allclose(rec.accel, [0.01 * G, -0.02 * G, 0.03 * G])
    assert rec.metadata == {"event": "Northridge-01", "date": "1/17/1994",
                            "station": "Arleta - Nordhoff Fire Sta", "component": "360",
                            "quantity": "ACCELERATION TIME SERIES IN UNITS OF G", "npts": 3}


def test_displacement_and_velocity_files_are_refused(tmp_path):
    with pytest.raises(RecordError, match=r"\.dt2: a PEER displacement record \(\.DT2\)"):
        read_record(ARLETA_DT2)
    with pytest.raises(RecordError, match=r"\.dt2:3: the header says displacement"):
        read_record(ARLETA_DT2, "at2")  # was read as acceleration in g: PGA 127 m/s2
    (tmp_path / "v.at2").write_text(at2("VELOCITY TIME SERIES IN UNITS OF CM/S"))
    with pytest.raises(RecordError, match=r"v\.at2:3: the header says velocity"):
        read_record(tmp_path / "v.at2")
    (tmp_path / "q.at2").write_text(at2("TIME SERIES IN UNITS OF G"))
    with pytest.raises(RecordError, match=r"q\.at2:3: the header does not say acceleration"):
        read_record(tmp_path / "q.at2")


# -- 7. units of AT2 headers, torn files ---------------------------------------------------

@pytest.mark.parametrize("stated,factor", [("M/S/S", 1.0), ("M/S2", 1.0), ("M/SEC/SEC", 1.0),
                                           ("MM/S2", 0.001), ("CM/S2", 0.01),
                                           ("CM/SEC/SEC", 0.01), ("GAL", 0.01), ("G.", G)])
def test_at2_units_are_read_as_stated(tmp_path, stated, factor):
    (tmp_path / "r.at2").write_text(at2(f"ACCELERATION TIME SERIES IN UNITS OF {stated}"))
    rec = read_at2(tmp_path / "r.at2")
    assert np.allclose(rec.accel, np.array([0.01, -0.02, 0.03]) * factor, rtol=1e-12, atol=0)


def test_an_unknown_at2_unit_is_refused(tmp_path):
    (tmp_path / "r.at2").write_text(at2("ACCELERATION TIME SERIES IN UNITS OF FT/S2"))
    with pytest.raises(RecordError, match=r"r\.at2:3: unit 'FT/S2' unknown"):
        read_at2(tmp_path / "r.at2")


def test_an_at2_torn_inside_its_last_number_is_refused(tmp_path):
    # the last value 0.4900000E-01 g cut to 0.4900000E-0: 0.49 g (4.8 m/s2), not 0.049 g
    (tmp_path / "r.at2").write_text(at2(values="  0.1000000E-01 -0.2000000E-01  0.4900000E-0",
                                        end=""))
    with pytest.raises(RecordError, match=r"r\.at2:5: the last value '0.4900000E-0' has fewer "
                                          r"digits .*\(truncated\?\)"):
        read_at2(tmp_path / "r.at2")
    # the same file, whole, without a final line break, is fine
    (tmp_path / "r.at2").write_text(at2(values="  0.1000000E-01 -0.2000000E-01  0.4900000E-01",
                                        end=""))
    assert read_at2(tmp_path / "r.at2").pga == pytest.approx(0.049 * G)


# -- 8. numbers ----------------------------------------------------------------------------

@pytest.mark.parametrize("token", ["1_000", "١", "0x10", "1e", "+-1"])
def test_numbers_python_reads_but_records_do_not_mean(tmp_path, token):
    (tmp_path / "r.csv").write_text(f"time_s,accel_m_s2\n0.0,0.5\n0.01,{token}\n0.02,0.5\n")
    with pytest.raises(RecordError, match=r"r\.csv:3: .* is not a number"):
        read_record(tmp_path / "r.csv")
    (tmp_path / "r.txt").write_text(f"0.5\n{token}\n0.5\n")
    with pytest.raises(RecordError, match=r"r\.txt:2: .* is not a number"):
        read_record(tmp_path / "r.txt", dt=0.01, units="m/s2")

"""atheris target (issue 20, fuzzing the Python side): the record readers.

The input's first byte picks the reader (csv, at2, column, or by the file name), the rest is
the file. A RecordError is the documented answer (one line, bounded length); any other
exception, a multi-line message or a record that is not finite, uniform and at least two
samples long is a finding. Run: python tests/fuzz/fuzz_py_records.py [libFuzzer flags] DIRS
(tests/fuzz/test_fuzz_python.py runs it bounded in time)."""

import os
import sys
import tempfile

import atheris
import numpy as np

with atheris.instrument_imports(include=["isofmu"]):  # our code's coverage, not numpy's
    from isofmu.inputs.records import RecordError, read_record

#: where the target writes its files: PY_FUZZ_WORKDIR (the tests give a fresh folder; libFuzzer
#: exits without running atexit, so a temporary folder of its own would stay behind)
FOLDER = os.environ.get("PY_FUZZ_WORKDIR") or tempfile.mkdtemp(prefix="fuzz_records_")
#: the reader by the first byte: (file suffix, format, dt, units)
READERS = [(".csv", None, None, None), (".at2", None, None, None), (".txt", "column", 0.01, "g"),
           (".csv", "csv", None, "cm/s2"), (".dat", "at2", None, None),
           (".txt", None, 0.005, "m/s2")]


def check(data):
    """One input: None if the reader's answer is a documented one, else AssertionError."""
    if not data:
        return
    suffix, fmt, dt, units = READERS[data[0] % len(READERS)]
    path = os.path.join(FOLDER, "r" + suffix)
    with open(path, "wb") as f:
        f.write(data[1:])
    try:
        rec = read_record(path, fmt, dt=dt, units=units)
    except RecordError as err:
        text = str(err)
        assert "\n" not in text and "\r" not in text, f"multi-line message {text!r}"
        assert len(text) < len(path) + 1200, f"a message of {len(text)} characters"
        assert text.startswith(path), f"a message not naming the file: {text[:200]!r}"
        return
    assert len(rec.accel) >= 2 and len(rec.time) == len(rec.accel), "fewer than two samples"
    assert np.all(np.isfinite(rec.accel)) and np.all(np.isfinite(rec.time)), "not finite"
    assert rec.dt > 0 and np.isfinite(rec.dt), f"dt = {rec.dt!r}"


def main():
    atheris.Setup(sys.argv, check)
    atheris.Fuzz()


if __name__ == "__main__":
    main()

"""Writing result files: every file is written to a temporary name beside it and renamed into
place (``os.replace``), so an interrupted or failed run never leaves a half-written file; a set
of results is staged in a folder and published only when all of it exists (``Staging``).

This is the one home of file writing for the host tools (scenario runs, sweeps, the SSP writer,
the cross-check export, records).
"""

import hashlib
import json
import math
import os
import re
import shutil
import tempfile
from pathlib import Path


def atomic(path, write):
    """Call ``write(tmp)`` on a temporary ``.<name>.part`` beside ``path``, then rename it to
    ``path``; the temporary file is removed if ``write`` fails. Returns ``path``."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.part")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def write_text(path, text, encoding="utf-8", newline=None):
    return atomic(path, lambda tmp: tmp.write_text(text, encoding=encoding, newline=newline))


def write_csv(path, columns, names, encoding="utf-8", newline=None):
    """CSV with the header ``names`` and full-precision values (``repr`` of each float: it
    reads back to the same double), one row per index of the ``columns``."""
    lines = [",".join(names)]
    lines += [",".join(repr(float(v)) for v in row) for row in zip(*columns)]
    return write_text(path, "\n".join(lines) + "\n", encoding, newline)


def save_figure(fig, path):
    """Save a matplotlib figure as PNG (atomically) and close it."""
    import matplotlib.pyplot as plt
    try:
        fig.tight_layout()
        return atomic(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120))
    finally:
        plt.close(fig)


def file_name(text):
    """``text`` made safe as a file name (case and output names become file names). Letters
    and digits of any script stay (two non-ASCII names must not both become 'case'); a name
    with none gets a suffix from its hash, so distinct names stay distinct files."""
    name = re.sub(r"[^\w.-]+", "_", text).strip("_")
    if name.strip("._-"):
        return name
    return f"case_{hashlib.sha1(text.encode('utf-8', 'surrogatepass')).hexdigest()[:8]}"


def strict_json(value):
    """JSON text without NaN/Infinity (not JSON): non-finite numbers become null."""
    def clean(v):
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v
    return json.dumps(clean(value), indent=2, allow_nan=False) + "\n"


class Staging:
    """Results are written into a staging folder beside ``out_dir`` and published only when
    all of them exist: each file is renamed into ``out_dir`` (summary.json last) and the files
    an earlier run listed in its summary.json but this one did not write are removed, so the
    folder never mixes two runs and a failure leaves the earlier results as they were."""

    def __init__(self, out_dir):
        self.out_dir = Path(out_dir)
        self.out_dir.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.out_dir.name}.staging-",
                                          dir=self.out_dir))

    def __enter__(self):
        return self

    def publish(self):
        previous = set()
        try:
            previous = set(json.loads((self.out_dir / "summary.json").read_text())["files"])
        except (OSError, ValueError, KeyError, TypeError):
            pass
        new = sorted(p.name for p in self.path.iterdir())
        for name in sorted(new, key=lambda n: n == "summary.json"):
            os.replace(self.path / name, self.out_dir / name)
        for name in previous - set(new):
            if "/" not in name and name != "summary.json":
                (self.out_dir / name).unlink(missing_ok=True)

    def __exit__(self, *exc):
        shutil.rmtree(self.path, ignore_errors=True)

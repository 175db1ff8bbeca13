"""Writing result files: every file is written to a temporary name beside it and renamed into
place (``os.replace``), so an interrupted or failed run never leaves a half-written file; a set
of results is staged in a folder and published only when all of it exists (``Staging``).

This is the one home of file writing for the host tools (scenario runs, sweeps, the SSP writer,
the cross-check export, records; figures through ``isofmu.results.figures.save``).
"""

import errno
import glob
import hashlib
import json
import math
import os
import re
import shutil
import tempfile
import time
import unicodedata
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


def file_name(text):
    """``text`` made safe as a file name (case and output names become file names). Letters
    and digits of any script stay (two non-ASCII names must not both become 'case'); a name
    with none gets a suffix from its hash, so distinct names stay distinct files. NFC first: a
    decomposed "e" + U+0301 is the letter "é" (macOS stores names decomposed), not "e_"."""
    name = re.sub(r"[^\w.-]+", "_", unicodedata.normalize("NFC", text)).strip("_")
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


#: The marker file of a folder this tool wrote: {"written_by": "isofmu", "files": [...]}, the
#: files it published there. Only files a marker lists are ever replaced or deleted.
MARKER = ".isofmu-results"
#: the lock file inside a folder an isofmu command is writing into (fcntl.flock; removed when the
#: command ends). Every command that writes a folder takes it: a run, a sweep, a suite, report,
#: system, export-crosscheck (issue 20: a run into a running suite's folder replaced it).
LOCK = ".isofmu-lock"
#: a staging or trash folder of a process still running is left alone until it is this old
STALE_AFTER_S = 600.0


class ForeignFiles(FileExistsError):
    """The output folder holds a file isofmu did not write where it would publish one."""


def _marker(folder):
    """The marker of one of this tool's folders as a dict ("files": the names it lists,
    "staging": true for a staging folder), or None if it carries none."""
    try:
        data = json.loads((Path(folder) / MARKER).read_text("utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("written_by") != "isofmu":
        return None
    files = data.get("files") if isinstance(data.get("files"), list) else []
    return {"staging": data.get("staging") is True,
            "files": [f for f in files if isinstance(f, str) and f not in ("", ".", "..", MARKER)
                      and "/" not in f and "\\" not in f]}


def _write_marker(folder, files, staging=False):
    write_text(Path(folder) / MARKER, json.dumps(
        {"written_by": "isofmu", "staging": staging, "files": sorted(files)}, indent=1) + "\n")


def adopt(folder, name):
    """List ``name``, just written into one of this tool's result folders, in its marker (so
    the next run replaces it like the folder's other files); a folder without a marker is left
    as it is."""
    marker = _marker(folder)
    if marker is not None and not marker["staging"] and name not in marker["files"]:
        _write_marker(folder, marker["files"] + [name])


def _pid_alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: it exists
        return True
    return True


def _remove(path):
    path = Path(path)
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def _move_new(src, dst):
    """Move src to dst unless dst exists (never replacing anything)."""
    if os.path.lexists(dst):
        return False
    try:
        if src.is_dir() and not src.is_symlink():
            os.rename(src, dst)
        else:
            os.link(src, dst, follow_symlinks=False)
            src.unlink()
        return True
    except OSError:
        return False


def _discard(folder, out_dir):
    """Remove one of this tool's staging or trash folders. A staging folder holds only files
    written here: all go. A trash folder (the previous results, swapped out) loses only the files
    its marker lists; anything else in it (a sweep's partial log, a user's file) goes back to
    ``out_dir``, and what cannot is left where it is."""
    folder = Path(folder)
    marker = _marker(folder)
    if marker is None:
        try:
            folder.rmdir()  # a staging folder killed before its marker was written is empty
        except OSError:
            pass
        return
    for p in list(folder.iterdir()):
        if p.name == MARKER:
            continue
        if marker["staging"] or p.name in marker["files"] or p.name.endswith(".part") or \
                p.name == LOCK:  # the lock's second link (``_swap``), or a killed command's
            _remove(p)
        elif out_dir.is_dir():
            _move_new(p, out_dir / p.name)
    if not any(p.name != MARKER for p in folder.iterdir()):
        (folder / MARKER).unlink(missing_ok=True)
        try:
            folder.rmdir()
        except OSError:
            pass


def clean_stale(out_dir):
    """Remove the staging and trash folders beside ``out_dir`` that a killed run left (their
    process is gone, or they are older than STALE_AFTER_S); if a run was killed between taking
    the old results away and putting the new ones in place, the old ones come back."""
    out_dir = Path(out_dir)
    for kind in ("trash", "staging"):
        prefix = f".{out_dir.name}.{kind}-"
        for folder in out_dir.parent.glob(glob.escape(prefix) + "*"):
            try:
                pid = int(folder.name[len(prefix):].split("-", 1)[0])
                age = time.time() - folder.stat().st_mtime
            except (ValueError, OSError):
                continue
            if pid != os.getpid() and _pid_alive(pid) and age < STALE_AFTER_S:
                continue
            if kind == "trash" and not os.path.lexists(out_dir) and _marker(folder):
                try:
                    os.rename(folder, out_dir)
                    continue
                except OSError:
                    pass
            _discard(folder, out_dir)


def foreign_entries(out_dir, keep=()):
    """The entries of out_dir that are neither files this tool published there (its marker lists
    them), nor ``keep``, nor an interrupted atomic write's ``.<name>.part``."""
    out_dir = Path(out_dir)
    if not out_dir.is_dir():
        return set()
    marker = _marker(out_dir)
    ours = set(marker["files"]) if marker else set()
    return {p.name for p in out_dir.iterdir()
            if not (p.name.startswith(".") and p.name.endswith(".part"))} \
        - ours - set(keep) - {MARKER, LOCK}


def refuse_foreign(out_dir, names, keep=()):
    """Raise ForeignFiles if publishing ``names`` into out_dir would replace a file isofmu did
    not write (a study that knows its file names checks before it starts working)."""
    clash = sorted(foreign_entries(out_dir, keep) & set(names))
    if clash:
        raise ForeignFiles(errno.EEXIST, f"{clash[0]} there was not written by isofmu (no "
                           f"{MARKER} lists it); choose another folder or move it away")


class Staging:
    """Results are written into a staging folder beside ``out_dir`` and published only when all
    of them exist, so the folder never mixes two runs and a failure leaves the earlier results
    as they were.

    If ``out_dir`` holds nothing but this tool's files (its marker lists them; ``keep`` names
    working files such as a sweep's partial log, carried over), publishing swaps folders: the old
    one is renamed away, the staging folder renamed to ``out_dir`` (any failure renames the old
    one back), then the old one is removed. A folder that also holds other files (the user's) is
    published into file by file instead, replacing or deleting only the files this tool's marker
    lists; a file of the same name as one to publish that isofmu did not write is refused
    (``ForeignFiles``) before anything is touched. Staging and trash folders a killed run left are
    removed by the next run (``clean_stale``)."""

    def __init__(self, out_dir, keep=()):
        self.out_dir = Path(out_dir)
        self.keep = set(keep)
        self.out_dir.parent.mkdir(parents=True, exist_ok=True)
        clean_stale(self.out_dir)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.out_dir.name}.staging-{os.getpid()}-",
                                          dir=self.out_dir.parent))
        try:
            _write_marker(self.path, [], staging=True)
        except BaseException:
            shutil.rmtree(self.path, ignore_errors=True)
            raise

    def __enter__(self):
        return self

    def foreign(self):
        return foreign_entries(self.out_dir, self.keep)

    def check(self, names):
        refuse_foreign(self.out_dir, names, self.keep)

    def publish(self):
        new = sorted(p.name for p in self.path.iterdir() if p.name != MARKER)
        self.check(new)
        if not os.path.lexists(self.out_dir):
            _write_marker(self.path, new)
            os.rename(self.path, self.out_dir)
        elif not self.foreign():
            self._swap(new)
        else:
            self._into(new)

    def _swap(self, new):
        _write_marker(self.path, new)
        trash = Path(tempfile.mkdtemp(prefix=f".{self.out_dir.name}.trash-{os.getpid()}-",
                                      dir=self.out_dir.parent))
        trash.rmdir()  # a unique name for the old folder
        if _marker(self.out_dir) is None:  # new, or only working files: the trash needs one
            _write_marker(self.out_dir, [])
        held = self.out_dir / LOCK
        if held.exists():  # the new folder holds the lock file from its first instant
            os.link(held, self.path / LOCK)
        os.rename(self.out_dir, trash)
        try:
            os.rename(self.path, self.out_dir)
        except BaseException:
            os.rename(trash, self.out_dir)
            raise
        _discard(trash, self.out_dir)  # the old results go; working files come back

    def _into(self, new):
        marker = _marker(self.out_dir)
        previous = set(marker["files"]) if marker else set()
        # the marker lists the union while files move, so a failure leaves nothing unlisted
        _write_marker(self.out_dir, previous | set(new))
        for name in sorted(new, key=lambda n: n == "summary.json"):
            os.replace(self.path / name, self.out_dir / name)
        for name in previous - set(new):
            _remove(self.out_dir / name)
        _write_marker(self.out_dir, new)

    def __exit__(self, *exc):
        if self.path.exists():
            _discard(self.path, self.out_dir)


class Busy(RuntimeError):
    """Another isofmu command holds the lock of the results folder (one line)."""


class Lock:
    """The held lock of a folder (``lock``); ``close`` releases it: the lock file is removed
    first (while still locked, so a command waiting on it retries on the new file), and the
    folder too if ``lock`` made it and it is left empty."""

    def __init__(self, file, path, made):
        self.file, self.path, self.made = file, path, made

    def close(self):
        if self.file is None:
            return
        try:
            self.path.unlink(missing_ok=True)
            if self.made:
                try:
                    self.path.parent.rmdir()  # only if empty: nothing was published there
                except OSError:
                    pass
        finally:
            self.file.close()
            self.file = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def lock(folder, name=None):
    """An exclusive lock on ``folder`` (made if missing) for one command writing into it:
    fcntl.flock of its LOCK file, a ``Lock`` to close (None where there is no flock: Windows). A
    second command into the same folder is refused with one line (Busy: bad input, exit 2);
    ``name`` is how the message names the folder (default: the path)."""
    folder = Path(folder)
    try:
        import fcntl
    except ImportError:  # no flock (Windows): no lock
        return None
    made = not os.path.isdir(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK
    for _ in range(100):  # a holder removes the file as it releases it: retry on the new one
        f = open(path, "a+", encoding="utf-8")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.seek(0)
            holder = f.read().strip()
            f.close()
            raise Busy(f"{name or folder}: another isofmu command is writing into it"
                       + (f" (pid {holder})" if holder.isdigit() else "") +
                       "; wait for it or choose another folder") from None
        try:
            same = os.path.samestat(os.fstat(f.fileno()), os.stat(path))
        except FileNotFoundError:
            same = False
        if same:
            break
        f.close()
    else:
        raise Busy(f"{name or folder}: its lock file {LOCK} keeps changing; another isofmu "
                   "command is writing into it")
    f.seek(0)
    f.truncate()
    f.write(f"{os.getpid()}\n")
    f.flush()
    return Lock(f, path, made)

"""Reading a file a user names (a scenario, a record): regular files only, of a bounded size.

``record = "/dev/zero"`` was read until the OOM killer ended the process; ``/dev/urandom`` and
a FIFO never finished (issue 20). A device, FIFO or socket is refused before anything is read
(opened without blocking: opening a FIFO would wait for a writer), a folder is named as one, and
a file beyond the caller's size limit is refused from its size, unread.
"""

import os
import stat


class UnreadableFile(ValueError):
    """Why a file cannot be read, as the end of a one-line message ("is a folder, ...")."""


class MissingFile(UnreadableFile):
    """There is no file of that name (callers word this one themselves)."""


def kind_problem(path):
    """Why ``path`` is not a regular file (os.stat: nothing opened), or None; None too when it
    cannot be stat'ed (reading it then says why)."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    if stat.S_ISDIR(st.st_mode):
        return "is a folder, not a file"
    if not stat.S_ISREG(st.st_mode):
        return "is not a regular file (a device, FIFO or socket); give a file"
    return None


def _open_regular(path):
    """A file object (binary) of the regular file at ``path``, and its size."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise MissingFile("no such file") from None
    except IsADirectoryError:
        raise UnreadableFile("is a folder, not a file") from None
    except (OSError, ValueError) as err:  # ValueError: NUL in the name
        raise UnreadableFile(f"cannot be read ({getattr(err, 'strerror', None) or err})") \
            from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise UnreadableFile("is a folder, not a file")
        if not stat.S_ISREG(st.st_mode):
            raise UnreadableFile("is not a regular file (a device, FIFO or socket); give a "
                                 "file")
        return os.fdopen(fd, "rb"), st.st_size
    except BaseException:
        os.close(fd)
        raise


def read_bytes(path, limit, what="file"):
    """The bytes of the regular file ``path``, refused (UnreadableFile) if it is not one or holds
    more than ``limit`` bytes (``what`` names the kind of file in that message)."""
    f, size = _open_regular(path)
    with f:
        too_big = f"holds more than {limit / 2**20:g} MiB, more than a {what} may"
        if size > limit:
            raise UnreadableFile(f"{too_big} ({size / 2**20:.4g} MiB)")
        try:
            data = f.read(limit + 1)
        except OSError as err:
            raise UnreadableFile(f"cannot be read ({err.strerror or err})") from None
    if len(data) > limit:  # it grew while being read
        raise UnreadableFile(too_big)
    return data

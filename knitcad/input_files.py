"""Files a user names as input (a pattern file, a report, a STEP file): regular files only, of bounded size.

A FIFO would block the reader until someone writes to it, ``/dev/zero`` would
fill the memory, and a directory or a socket cannot be read at all; so every
input file is looked at (``stat``, which follows a symlink to its target)
before it is opened, and refused by name with what it is. Its size is checked
against a limit before a byte is read, and the read itself stops at the
limit, should the file grow in between.

Standard library only.
"""

from __future__ import annotations

import os
import stat

from .errors import UsageError

__all__ = [
    "MAX_PATTERN_FILE_BYTES",
    "MAX_REPORT_BYTES",
    "MAX_STUDY_FILE_BYTES",
    "MAX_YARNS_BYTES",
    "InputFileError",
    "file_kind",
    "read_input",
    "regular_file",
]

#: Largest pattern file read: 16 MiB. The largest pattern a preset may ask for
#: (2048 x 2048 stitches) is a 4.2 MB file, and the size estimate refuses far
#: smaller ones (300 x 300) unless forced.
MAX_PATTERN_FILE_BYTES = 16 * 2**20
#: Largest study file read: 16 MiB (a grid of 10,000 cases is a few kB; an explicit list of them about 1 MB).
MAX_STUDY_FILE_BYTES = 16 * 2**20
#: Largest report.json read: 256 MiB. A report holds about 2.4 kB per stitch
#: (jersey 16 x 16: 0.61 MB), so this is a 100,000-stitch fabric, beyond what the
#: size estimate lets run unforced.
MAX_REPORT_BYTES = 256 * 2**20
#: Largest yarns.json read (``knitcad view``): 1 GiB. It holds about 7.4 kB per
#: stitch (the paper's 4 x 4: 118 kB), so this too is beyond 100,000 stitches.
MAX_YARNS_BYTES = 2**30

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


class InputFileError(UsageError):
    """An input file is missing, not a regular file, too large or unreadable."""


def file_kind(mode: int) -> str:
    """What a file of ``st_mode`` is, in words (``a FIFO (named pipe)``); ``a regular file`` for one."""
    for test, name in _KINDS:
        if test(mode):
            return name
    return "a regular file" if stat.S_ISREG(mode) else "not a regular file"


def regular_file(path: str | os.PathLike[str], what: str, limit: int) -> int:
    """Check that ``path`` is a regular file of at most ``limit`` bytes; return its size.

    Parameters
    ----------
    path : path-like
        The file (a symlink is followed to its target).
    what : str
        What the file is meant to be, for the messages (``pattern file``).
    limit : int
        Largest size accepted, in bytes.

    Returns
    -------
    int
        Its size in bytes.

    Raises
    ------
    InputFileError
        The file does not exist, is a directory, FIFO, device or socket,
        or is larger than ``limit``.
    """
    name = os.fspath(path)
    try:
        st = os.stat(name)
    except FileNotFoundError:
        raise InputFileError(f"{what} {name}: no such file") from None
    except OSError as exc:
        raise InputFileError(f"{what} {name}: cannot read: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{what} {name} is {file_kind(st.st_mode)}, not a regular file: give the file itself")
    if st.st_size > limit:
        raise InputFileError(
            f"{what} {name} is {st.st_size:,} bytes, more than the {limit:,} a {what} may have: is it the right file?"
        )
    return st.st_size


def read_input(path: str | os.PathLike[str], what: str, limit: int) -> bytes:
    """Return the bytes of ``path`` after :func:`regular_file` accepted it, reading at most ``limit`` bytes.

    Raises
    ------
    InputFileError
        As :func:`regular_file`, or the file grew past ``limit`` while it was read.
    """
    regular_file(path, what, limit)
    name = os.fspath(path)
    try:
        # O_NONBLOCK: should the path have been replaced by a FIFO since the stat, opening does not block.
        fd = os.open(name, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise InputFileError(f"{what} {name}: cannot read: {exc.strerror or exc}") from None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise InputFileError(f"{what} {name} is {file_kind(os.fstat(fh.fileno()).st_mode)}, not a regular file")
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise InputFileError(f"{what} {name} is larger than the {limit:,} bytes a {what} may have")
    return data

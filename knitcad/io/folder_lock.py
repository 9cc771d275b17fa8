"""One run at a time in an output folder: an exclusive lock on the folder itself.

``knitcad build`` / ``mesh`` (their ``--out``) and ``knitcad sweep`` (its study
folder) hold it for the whole run. It is ``flock`` on the directory's own file
descriptor, so it creates no file (nothing is left behind, whatever ends the
run) and the kernel releases it when the process dies, SIGKILL included. A
second run is refused at once, naming the holder's process id when the
system tells it (Linux ``/proc/locks``); it does not wait.

Standard library only. Where ``fcntl`` is missing (not POSIX) no lock is taken.
"""

from __future__ import annotations

import os
from pathlib import Path
from types import TracebackType

from ..errors import UsageError

__all__ = ["FolderLock", "FolderLockedError", "lock_holder"]


class FolderLockedError(UsageError):
    """Another process holds the folder's lock.

    Attributes
    ----------
    pid : int or None
        The holder, when the system tells it.
    """

    def __init__(self, message: str, pid: int | None) -> None:
        super().__init__(message)
        self.pid = pid

    def __reduce__(self) -> tuple[object, ...]:
        return (FolderLockedError, (str(self), self.pid))


def lock_holder(path: str | os.PathLike[str]) -> int | None:
    """The process id holding a ``flock`` on ``path`` (from ``/proc/locks``), or None if unknown."""
    try:
        st = os.stat(path)
        text = Path("/proc/locks").read_text()
    except OSError:
        return None
    ident = f"{os.major(st.st_dev):02x}:{os.minor(st.st_dev):02x}:{st.st_ino}"
    for line in text.splitlines():
        fields = line.split()
        # "1: FLOCK  ADVISORY  WRITE 12345 08:01:1234 0 EOF" (blocked waiters carry "->" first)
        if len(fields) >= 6 and fields[1] == "FLOCK" and fields[5] == ident:
            try:
                return int(fields[4])
            except ValueError:
                return None
    return None


class FolderLock:
    """Hold an exclusive lock on the directory ``path`` (which must exist) for the ``with`` block.

    Parameters
    ----------
    path : path-like
        The folder.

    Raises
    ------
    FolderLockedError
        (on entering) another process holds it.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self._fd: int | None = None

    def __enter__(self) -> FolderLock:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            return self
        fd = os.open(self.path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0) | getattr(os, "O_CLOEXEC", 0))
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            pid = lock_holder(self.path)
            holder = f"pid {pid}" if pid is not None else "another process"
            raise FolderLockedError(
                f"{self.path} is in use: another knitcad run ({holder}) is writing into it; "
                f"wait for it to finish or give another output folder",
                pid,
            ) from None
        self._fd = fd
        return self

    def release(self) -> None:
        """Release the lock (closing the descriptor releases it)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.release()

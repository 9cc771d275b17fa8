"""The staged output folder: a run's files appear in ``--out`` all at once, or not at all; one run at a time.

The rule every command keeps (``docs/reliability.md``):

* a run holds a lock on ``--out`` (:class:`~knitcad.io.folder_lock.FolderLock`)
  from start to end: a second run into the same folder is refused at once,
  naming the first one's process id;
* a run that **succeeds** moves its files into ``--out`` and removes the files
  an earlier knitcad run left there that this run did not write: those the
  earlier ``report.json`` lists in its ``files`` (and the earlier failure's
  ``failed/`` folder), never anything else;
* a run that **fails** keeps what explains the failure (``report.json``, for
  ``mesh`` also the deck, the solver's output and the partial curve), its
  ``files`` listing them: in ``--out`` itself when ``--out`` holds no earlier
  successful run, else in ``--out/failed/``, so that the earlier successful
  set stays exactly as it was;
* a run that is **interrupted** (Ctrl-C, SIGTERM, SIGHUP) moves nothing, and
  leaves a ``--out`` that existed before exactly as it was;
* a run **killed** outright (SIGKILL) cannot clean up: the next run into the
  same ``--out`` removes the temporary folders that no live process owns.
"""

from __future__ import annotations

import json
import os
import shutil
import socket
import stat
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

from ..errors import KnitcadError, UsageError
from ..io.atomic import write_json
from ..io.folder_lock import FolderLock
from .signals import deferred_signals, interruption_of

#: Prefix of the temporary folders inside ``--out``.
TMP_PREFIX = ".knitcad-tmp-"
#: File in each temporary folder naming the process that owns it.
OWNER_FILE = ".owner"
#: Where a failed run keeps its files when ``--out`` holds an earlier successful run.
FAILED_FOLDER = "failed"
#: The report every run writes (its ``files`` list what the run wrote).
REPORT = "report.json"


def check_out_dir(out: str | os.PathLike[str], flag: str = "--out") -> Path:
    """Return ``out`` as a path; an empty one is a usage error (``Path('')`` would be the working directory)."""
    if not os.fspath(out).strip():
        raise UsageError(f"{flag} is empty: give the directory to write into (e.g. {flag} knitcad-out)")
    return Path(out)


@dataclass(frozen=True)
class EarlierRun:
    """What an earlier knitcad run left in a folder, as its ``report.json`` says.

    Attributes
    ----------
    ok : bool
        It succeeded (``status: ok``).
    files : tuple of str
        The files its report lists (plain names in that folder; anything else in the list is ignored).
    """

    ok: bool
    files: tuple[str, ...]


def earlier_run(folder: Path) -> EarlierRun | None:
    """The run whose ``report.json`` is in ``folder``, or None if there is no knitcad report there."""
    from ..io.report import read_report

    path = folder / REPORT
    if not path.is_file():
        return None
    try:
        rep = read_report(path)
    except UsageError:
        return None
    names = [n for n in rep.get("files") or [] if _plain_name(n)]
    return EarlierRun(ok=rep.get("status") == "ok", files=tuple(dict.fromkeys([*names, REPORT])))


def _plain_name(name: str) -> bool:
    """A file name of the folder itself: no separator, not ``.``/``..``, not hidden (not knitcad's staging)."""
    return bool(name) and name == Path(name).name and name not in (".", "..") and not name.startswith(".")


def _remove_files(folder: Path, names: Sequence[str], keep: Sequence[str] = ()) -> list[Path]:
    """Remove the regular files ``names`` of ``folder`` (a symlink, a directory or a missing name is left alone)."""
    removed = []
    for name in names:
        if name in keep or not _plain_name(name):
            continue
        path = folder / name
        try:
            if stat.S_ISREG(os.lstat(path).st_mode):
                path.unlink()
                removed.append(path)
        except FileNotFoundError:
            continue
    return removed


def _remove_failure_folder(out: Path) -> None:
    """Remove ``out/failed/``'s files its report lists, and the folder if nothing else is in it."""
    folder = out / FAILED_FOLDER
    if not folder.is_dir() or folder.is_symlink():
        return
    run = earlier_run(folder)
    if run is None:
        return
    _remove_files(folder, run.files)
    try:
        folder.rmdir()
    except OSError:
        pass  # something else is in it: not ours to remove


def _process_start(pid: int) -> str | None:
    """The start time of process ``pid`` (Linux ``/proc``), to tell a reused pid apart."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]


def _alive(pid: int, start: str | None) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return start is None or _process_start(pid) in (None, start)


def remove_stale_folders(out: Path) -> list[Path]:
    """Remove the temporary folders in ``out`` whose owner (on this host) is no longer running.

    Parameters
    ----------
    out : Path
        An output folder.

    Returns
    -------
    list of Path
        The folders removed. Folders of live processes, of other hosts, or
        without an owner file are left alone.
    """
    removed = []
    for d in out.glob(TMP_PREFIX + "*"):
        try:
            owner = json.loads((d / OWNER_FILE).read_text())
            pid, start, host = int(owner["pid"]), owner.get("start"), owner.get("host")
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if host == socket.gethostname() and not _alive(pid, start):
            shutil.rmtree(d, ignore_errors=True)
            removed.append(d)
    return removed


class StagedOutput:
    """Write files into ``DIR/.knitcad-tmp-XXXX`` and move them into ``DIR`` at the end, holding ``DIR``'s lock.

    Entering creates ``DIR`` (and missing parents), takes its lock and makes
    the temporary directory, so an unwritable ``DIR`` or one another run is
    writing into fails at once, before any heavy work, as :class:`UsageError`.
    :meth:`commit` moves a successful run's files into place and removes the
    earlier run's files it did not write; :meth:`commit_failure` moves a failed
    run's files where they leave an earlier successful set intact. Leaving the
    block always removes the temporary directory, and without a commit also
    removes the directories it created (if still empty), so a failure leaves no
    new file behind.
    """

    def __init__(self, out: str | os.PathLike[str], *, flag: str = "--out") -> None:
        self.out = check_out_dir(out, flag)
        self.tmp: Path | None = None
        self._created: list[Path] = []
        self._lock: FolderLock | None = None
        self.committed: list[Path] = []

    def __enter__(self) -> StagedOutput:
        out = self.out
        if out.exists() and not out.is_dir():
            raise UsageError(f"cannot write to {out}: it exists and is not a directory")
        missing = []
        p = out.absolute()
        while not p.exists():
            missing.append(p)
            if p.parent == p:
                break
            p = p.parent
        if not p.is_dir():
            raise UsageError(f"cannot write to {out}: {p} is not a directory")
        try:
            for d in reversed(missing):
                d.mkdir()
                self._created.append(d)
            self._lock = FolderLock(out).__enter__()
            remove_stale_folders(out)
            self.tmp = Path(tempfile.mkdtemp(prefix=TMP_PREFIX, dir=out))
            owner = {"pid": os.getpid(), "start": _process_start(os.getpid()), "host": socket.gethostname()}
            (self.tmp / OWNER_FILE).write_text(json.dumps(owner))
        except UsageError:
            self._release()
            raise
        except OSError as exc:
            self._release()
            raise UsageError(f"cannot write to {out}: {exc.strerror or exc}") from None
        return self

    @property
    def folder(self) -> Path:
        """The temporary folder the run writes into (only inside the ``with`` block)."""
        if self.tmp is None:
            raise RuntimeError("StagedOutput is used outside its with block")
        return self.tmp

    def path(self, name: str) -> Path:
        """Return where to write file ``name`` (in the temporary folder)."""
        return self.folder / name

    def _check_written(self, names: Sequence[str]) -> None:
        missing = [n for n in names if not (self.folder / n).is_file()]
        if missing:
            raise KnitcadError(f"internal: expected output file(s) not written: {', '.join(missing)}")

    def _move(self, names: Sequence[str], into: Path) -> list[Path]:
        out = []
        for n in names:
            dst = into / n
            os.replace(self.folder / n, dst)
            out.append(dst)
        return out

    def commit(self, names: Sequence[str]) -> list[Path]:
        """Move a successful run's files ``names`` into ``DIR``; remove the earlier run's files it did not write.

        Removed are only the files the earlier ``report.json`` lists (and the
        earlier failure's ``failed/`` folder); anything else in ``DIR`` stays.
        """
        self._check_written(names)
        with deferred_signals():
            before = earlier_run(self.out)
            moved = self._move(names, self.out)
            if before is not None:
                _remove_files(self.out, before.files, keep=names)
            _remove_failure_folder(self.out)
            self.committed = moved
        return moved

    def failure_folder(self) -> Path:
        """Where a failed run's files go: ``DIR``, or ``DIR/failed`` when ``DIR`` holds an earlier successful run."""
        before = earlier_run(self.out)
        return self.out / FAILED_FOLDER if before is not None and before.ok else self.out

    def commit_failure(self, names: Sequence[str]) -> list[Path]:
        """Move a failed run's files ``names`` to :meth:`failure_folder`; an earlier successful set is left intact."""
        self._check_written(names)
        with deferred_signals():
            into = self.failure_folder()
            if into != self.out:
                if into.is_symlink() or (into.exists() and not into.is_dir()):
                    raise UsageError(f"cannot keep the failed run's files: {into} is not a directory")
                into.mkdir(exist_ok=True)
            before = earlier_run(into)
            moved = self._move(names, into)
            if before is not None:
                _remove_files(into, before.files, keep=names)
            if into == self.out:
                _remove_failure_folder(self.out)
            self.committed = moved
        return moved

    def _remove_created(self) -> None:
        for d in reversed(self._created):
            try:
                d.rmdir()
            except OSError:
                break
        self._created = []

    def _release(self) -> None:
        if self._lock is not None:
            self._lock.release()
            self._lock = None
        if not self.committed:
            self._remove_created()

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        # A second signal must not cut the cleanup short: hold it back until done.
        with deferred_signals():
            if self.tmp is not None:
                shutil.rmtree(self.tmp, ignore_errors=True)
                self.tmp = None
            self._release()


#: What a failed run keeps in ``--out``: the report, and for ``mesh`` the deck,
#: the solver's output and the partial curve. Files not written are skipped.
FAILURE_FILES = (
    "report.json",
    "fabric.inp",
    "fabric.dat",
    "fabric.sta",
    "fabric.cvg",
    "fabric.frd",
    "mesh.vtu",
    "result.vtu",
    "curve.csv",
    "curve.png",
)


def keep_failure(staged: StagedOutput, error: BaseException, report: dict[str, Any]) -> list[Path]:
    """Write ``report`` as report.json, move the failure's files into place (:meth:`StagedOutput.commit_failure`), and say where.

    Parameters
    ----------
    staged : StagedOutput
        The run's staged folder.
    error : BaseException
        The failure; a note naming what was kept, and where, is added to its message.
    report : dict
        The failed run's report (``status: failed`` and a ``failure`` section);
        its ``files`` are set to the files kept.

    Returns
    -------
    list of Path
        The files kept.

    Raises
    ------
    KeyboardInterrupt
        ``error`` is an interruption in disguise (its cause): an interrupted run keeps nothing.
    """
    intr = interruption_of(error)
    if intr is not None:
        raise intr
    names = [n for n in FAILURE_FILES if n != REPORT and (staged.folder / n).is_file()] + [REPORT]
    write_json(staged.path(REPORT), {**report, "files": names})
    kept = staged.commit_failure(names)
    where = kept[0].parent
    note = f"kept in {where}: {', '.join(p.name for p in kept)}"
    if where != staged.out:
        note += f" (the earlier successful run's files in {staged.out} are left as they were)"
    notes = list(getattr(error, "__notes__", []))
    error.__notes__ = [*notes, note]  # BaseException.add_note, which 3.10 lacks
    return kept

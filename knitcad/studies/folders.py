"""A case's folder: written beside its final place, renamed into it when complete.

``DIR/cases/<case-id>/`` holds a finished case's files and, written last, its
marker: :data:`DONE` (``done.json``) when it succeeded, :data:`FAILED`
(``failed.json``, beside ``report.json`` saying why) when it failed. A case
is complete only when ``done.json`` exists; a failed case runs again on the
next run of the study.

While it runs, a case writes into ``DIR/cases/.tmp-<case-id>-XXXX/`` (with an
``.owner`` file naming the process); one ``rename`` publishes it, so neither
a reader nor a resumed study ever sees half a case. A worker killed mid-case
leaves only its ``.tmp-`` folder, which the study removes
(:func:`remove_temporary`). The study holds :func:`study_lock` on ``DIR``
meanwhile (the folder's own lock: no lock file), so that no second run writes there at the same time.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import socket
import tempfile
import uuid
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import Any

from ..io.atomic import write_json
from ..io.folder_lock import FolderLock

__all__ = [
    "CASES",
    "DONE",
    "FAILED",
    "MARKER_FORMAT",
    "OWNER",
    "TMP_PREFIX",
    "CaseFolder",
    "completed",
    "read_marker",
    "remove_temporary",
    "study_lock",
]

#: The sub-folder of ``DIR`` that holds one folder per case.
CASES = "cases"
#: Marker of a case that succeeded (written last).
DONE = "done.json"
#: Marker of a case that failed (written last; the case runs again next time).
FAILED = "failed.json"
#: Prefix of the folders a case is written into before it is published.
TMP_PREFIX = ".tmp-"
#: File in each temporary folder naming the process writing it.
OWNER = ".owner"
#: ``format`` of the markers.
MARKER_FORMAT = "knitcad-case"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def read_marker(folder: Path) -> dict[str, Any] | None:
    """Return the marker of a published case folder (done or failed), or None if it has none."""
    for name in (DONE, FAILED):
        try:
            data = json.loads((folder / name).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        if isinstance(data, dict) and data.get("format") == MARKER_FORMAT:
            return data
    return None


def completed(cases_dir: Path, case_id: str) -> dict[str, Any] | None:
    """Return the ``done.json`` of case ``case_id`` if it is complete, else None."""
    marker = read_marker(cases_dir / case_id)
    if marker is None or marker.get("status") != "ok" or marker.get("case_id") != case_id:
        return None
    return marker


def remove_temporary(cases_dir: Path) -> list[Path]:
    """Remove every temporary case folder in ``cases_dir`` (cases that never finished); return them."""
    removed = []
    for d in cases_dir.glob(TMP_PREFIX + "*"):
        shutil.rmtree(d, ignore_errors=True)
        removed.append(d)
    return removed


def study_lock(out: Path) -> FolderLock:
    """An exclusive lock on the study folder ``out`` (:class:`~knitcad.io.folder_lock.FolderLock`).

    Another study, or a build, writing there is refused with its process id.
    The lock is the folder's own (``flock``): no file is made, none is left.
    """
    return FolderLock(out)


class CaseFolder:
    """Write a case into ``cases_dir/.tmp-<id>-XXXX`` and publish it as ``cases_dir/<id>``.

    Entering creates the temporary folder (and ``cases_dir``); leaving always
    removes it unless :meth:`publish` renamed it into place.
    """

    def __init__(self, cases_dir: str | os.PathLike[str], case_id: str) -> None:
        self.cases_dir = Path(cases_dir)
        self.case_id = case_id
        self.tmp: Path | None = None

    def __enter__(self) -> CaseFolder:
        self.cases_dir.mkdir(parents=True, exist_ok=True)
        self.tmp = Path(tempfile.mkdtemp(prefix=f"{TMP_PREFIX}{self.case_id}-", dir=self.cases_dir))
        os.chmod(self.tmp, 0o777 & ~_umask())  # mkdtemp makes it private; a published case has the usual mode
        owner = {"pid": os.getpid(), "host": socket.gethostname()}
        (self.tmp / OWNER).write_text(json.dumps(owner))
        return self

    @property
    def folder(self) -> Path:
        """The temporary folder (only inside the ``with`` block)."""
        if self.tmp is None:
            raise RuntimeError("CaseFolder is used outside its with block")
        return self.tmp

    @property
    def target(self) -> Path:
        """Where the case is published: ``cases_dir/<case-id>``."""
        return self.cases_dir / self.case_id

    def path(self, name: str) -> Path:
        """Where to write file ``name`` (in the temporary folder)."""
        return self.folder / name

    def files(self) -> dict[str, int]:
        """The files written so far and their sizes in bytes, by name."""
        return {p.name: p.stat().st_size for p in sorted(self.folder.iterdir()) if p.is_file() and p.name != OWNER}

    def publish(
        self, marker_name: str, marker: dict[str, Any], keep_existing: Callable[[dict[str, Any]], bool]
    ) -> dict[str, Any]:
        """Write the marker (last), then rename the folder into place.

        Parameters
        ----------
        marker_name : str
            :data:`DONE` or :data:`FAILED`.
        marker : dict
            Its content.
        keep_existing : callable
            ``keep_existing(marker_in_place)``: when the case is already
            published (another copy of the task finished first, or an earlier
            run), whether to keep that one and drop this one.

        Returns
        -------
        dict
            The marker of the case now in place (this one, or the one kept).
        """
        tmp = self.folder
        (tmp / OWNER).unlink(missing_ok=True)
        write_json(tmp / marker_name, marker)
        target = self.target
        try:
            os.rename(tmp, target)
        except OSError as exc:
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                raise
        else:
            self.tmp = None
            return marker
        existing = read_marker(target)
        if existing is not None and keep_existing(existing):
            return existing
        # Replace: move the old folder aside (still named as temporary), publish, drop the old.
        aside = self.cases_dir / f"{TMP_PREFIX}{self.case_id}-old-{uuid.uuid4().hex[:8]}"
        os.rename(target, aside)
        os.rename(tmp, target)
        self.tmp = None
        shutil.rmtree(aside, ignore_errors=True)
        return marker

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None

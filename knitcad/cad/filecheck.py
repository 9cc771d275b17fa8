"""Check a STEP file of yarn solids: one valid closed solid per course, no overlaps.

Used by ``knitcad check``. Works on any STEP file (not only knitcad's own), so
it cannot cut the yarns into per-stitch pieces as
:func:`knitcad.cad.check_interference` does: it runs ``BRepAlgoAPI_Common``
between whole solids whose bounding boxes overlap. That is slower (seconds per
pair for long courses) but needs nothing but the file.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..errors import CadError
from ..params import DEFAULT_TOLERANCES, Tolerances
from . import _occ
from .export import read_step

__all__ = ["StepReadError", "SolidCheck", "PairCheck", "StepCheckReport", "check_step_file"]


class StepReadError(CadError):
    """The file is missing, not STEP, or the STEP reader could not transfer it."""


@dataclass(frozen=True)
class SolidCheck:
    """One solid of the file: name (as in the file, ``''`` if none), kernel verdicts."""

    name: str
    valid: bool
    free_edges: int
    volume: float

    @property
    def closed(self) -> bool:
        return self.free_edges == 0

    @property
    def passed(self) -> bool:
        return self.valid and self.closed and math.isfinite(self.volume) and self.volume > 0.0


@dataclass(frozen=True)
class PairCheck:
    """Boolean common of two whole solids whose bounding boxes overlap."""

    a: str
    b: str
    common_volume: float
    relative_common_volume: float
    passed: bool
    seconds: float
    error: str | None = None


@dataclass(frozen=True)
class StepCheckReport:
    path: str
    expected_solids: int
    solids: tuple[SolidCheck, ...]
    pairs: tuple[PairCheck, ...]
    pairs_skipped: bool
    failures: tuple[str, ...]
    seconds: float
    box_pairs_total: int = 0
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def passed(self) -> bool:
        return not self.failures

    def as_dict(self) -> dict:
        return {
            "path": self.path,
            "passed": self.passed,
            "expected_solids": self.expected_solids,
            "solids": [
                {"name": s.name, "valid": s.valid, "closed": s.closed, "free_edges": s.free_edges,
                 "volume": s.volume, "passed": s.passed}
                for s in self.solids
            ],
            "pairs": [
                {"a": p.a, "b": p.b, "common_volume": p.common_volume,
                 "relative_common_volume": p.relative_common_volume, "passed": p.passed,
                 "seconds": p.seconds, "error": p.error}
                for p in self.pairs
            ],
            "pairs_skipped": self.pairs_skipped,
            "failures": list(self.failures),
            "notes": list(self.notes),
            "seconds": self.seconds,
        }


def _boxes_overlap(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.all(a[0] <= b[1]) and np.all(b[0] <= a[1]))


def check_step_file(
    path: str | os.PathLike[str],
    n_courses: int,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    *,
    progress: Callable[[str, int, int], None] | None = None,
) -> StepCheckReport:
    """Check that ``path`` holds ``n_courses`` valid, closed, non-overlapping solids.

    Per solid: ``BRepCheck_Analyzer`` validity, no free edges, positive
    volume. If the file names its solids, the names must be ``course_00`` ...
    ``course_{n-1}`` in that order. Pairs whose bounding boxes overlap get a
    boolean common; a pair passes when ``common <= tolerances.common_volume *
    min(V_a, V_b)``. Pairwise booleans are skipped (and that is a failure)
    when the solid count is wrong or a solid is invalid.

    Raises :class:`StepReadError` (a :class:`~knitcad.errors.CadError`)
    when the file is missing, not STEP or unreadable (from :func:`read_step`);
    every other problem is a failure in the report.
    """
    t_start = time.perf_counter()
    try:
        entries = read_step(path)
    except StepReadError:
        raise
    except CadError as exc:
        raise StepReadError(str(exc)) from exc
    failures: list[str] = []
    notes: list[str] = []

    if len(entries) != n_courses:
        failures.append(
            f"the file holds {len(entries)} solid{'s' if len(entries) != 1 else ''} "
            f"but the pattern has {n_courses} course{'s' if n_courses != 1 else ''}"
        )
    names = [name for name, _ in entries]
    if any(names):
        expected = [f"course_{j:02d}" for j in range(len(entries))]
        if names != expected:
            failures.append(
                "solid names are " + ", ".join(n or "(unnamed)" for n in names)
                + "; expected " + ", ".join(expected)
            )
    else:
        notes.append("the file names no solids: they are taken as course_00 ... in file order")
        names = [f"course_{j:02d}" for j in range(len(entries))]
    # duplicate names would make the table ambiguous
    labels = []
    for j, n in enumerate(names):
        labels.append(n if n and names.count(n) == 1 else f"{n or '(unnamed)'}#{j}")

    solids: list[SolidCheck] = []
    n = len(entries)
    if progress is not None:
        progress("solids", 0, n)
    for k, ((_, shape), label) in enumerate(zip(entries, labels)):
        if not _occ.solids(shape):
            solids.append(SolidCheck(label, False, -1, math.nan))
            failures.append(f"{label}: not a solid")
        else:
            valid = _occ.is_valid(shape)
            free = _occ.free_edge_count(shape)
            try:
                vol = _occ.volume(shape)
            except Exception:  # noqa: BLE001 - kernel failure is a failed check
                vol = math.nan
            sc = SolidCheck(label, valid, free, vol)
            solids.append(sc)
            if not valid:
                failures.append(f"{label}: invalid shape (BRepCheck_Analyzer)")
            if free:
                failures.append(f"{label}: not closed ({free} free edge{'s' if free != 1 else ''})")
            if not (math.isfinite(vol) and vol > 0.0):
                failures.append(f"{label}: volume {vol:g} is not positive")
        if progress is not None:
            progress("solids", k + 1, n)

    pairs: list[PairCheck] = []
    skipped = bool(failures)
    n_box = 0
    if skipped:
        notes.append("pairwise interference check skipped: fix the failures above first")
    else:
        boxes = []
        for (_, shape), label in zip(entries, labels):
            try:
                boxes.append(_occ.bounding_box(shape))
            except CadError as exc:
                boxes.append(None)
                failures.append(f"{label}: {exc}")
        todo = [(i, j) for i in range(n) for j in range(i + 1, n)
                if boxes[i] is not None and boxes[j] is not None and _boxes_overlap(boxes[i], boxes[j])]
        n_box = len(todo)
        if progress is not None:
            progress("interference", 0, len(todo))
        for k, (i, j) in enumerate(todo):
            t0 = time.perf_counter()
            err = None
            try:
                v = _occ.common_volume(entries[i][1], entries[j][1])
                rel = v / min(solids[i].volume, solids[j].volume)
                ok = rel <= tolerances.common_volume
            except CadError as exc:
                v, rel, ok, err = math.nan, math.nan, False, str(exc)
            pairs.append(PairCheck(labels[i], labels[j], float(v), float(rel), bool(ok), time.perf_counter() - t0, err))
            if err is not None:
                failures.append(f"{labels[i]} x {labels[j]}: boolean common failed: {err}")
            elif not ok:
                failures.append(
                    f"{labels[i]} x {labels[j]}: common volume {v:.4g} "
                    f"({rel:.3g} of the smaller solid > {tolerances.common_volume:g})"
                )
            if progress is not None:
                progress("interference", k + 1, len(todo))
    return StepCheckReport(
        path=str(path),
        expected_solids=n_courses,
        solids=tuple(solids),
        pairs=tuple(pairs),
        pairs_skipped=skipped,
        failures=tuple(failures),
        seconds=time.perf_counter() - t_start,
        box_pairs_total=n_box,
        notes=tuple(notes),
    )

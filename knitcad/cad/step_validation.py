"""Validate a STEP file of yarn solids: one valid closed solid per course, no overlaps.

Used by ``knitcad check``. Works on any STEP file (not only knitcad's own), so
it has no centrelines to prove anything from, as
:func:`knitcad.cad.check_interference` does: it runs ``BRepAlgoAPI_Common``
between whole solids whose bounding boxes overlap. That is slower (seconds per
pair for long courses) but needs nothing but the file.
"""

from __future__ import annotations

import math
import os
import re
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .._types import FloatArray, Progress
from ..errors import CadError
from ..geometry.centreline import course_name
from ..geometry.periodic import PeriodicBox, Periods
from ..knit.pattern import Pattern, Stitch
from ..params import DEFAULT_TOLERANCES, FabricParams, Tolerances
from . import _occ
from .files import read_step
from .pairs import PairRecord, judge_pair
from .periodic import FACE_MATCH, OPPOSITE, cut_faces, face_partners

if TYPE_CHECKING:
    from OCP.TopoDS import TopoDS_Shape

__all__ = ["PERIOD_EXTENT", "SolidCheck", "StepReadError", "StepValidationReport", "validate_step_file"]

#: How far (in R, or mm without a radius) a periodic cell's solids may reach past its cut planes: the
#: kernel's bounding boxes add the shape tolerance (1e-7 mm) each side.
PERIOD_EXTENT = 1e-4

#: Chordal deflection (in R) of the triangulation a periodic cell's extent is measured on.
MESH_EXTENT_DEFLECTION = 0.01

#: A periodic cell's piece names (:func:`knitcad.solve.periodic_box.piece_name`): the course, then where from.
_PIECE = re.compile(r"^course_(\d+)(_from_above|_from_below)?(_p\d+)?$")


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
        """Whether every edge bounds two faces."""
        return self.free_edges == 0

    @property
    def passed(self) -> bool:
        """Valid, closed and of positive volume."""
        return self.valid and self.closed and math.isfinite(self.volume) and self.volume > 0.0


@dataclass(frozen=True)
class StepValidationReport:
    """Outcome of :func:`validate_step_file`.

    Attributes
    ----------
    path : str
        The file.
    expected_solids : int
        Courses of the pattern (for a periodic cell, the fewest solids it can hold).
    solids : tuple of SolidCheck
        One verdict per solid in the file.
    pairs : tuple of PairRecord
        The boolean commons of solids whose boxes overlap.
    pairs_skipped : bool
        Whether the booleans were skipped (the solids failed first).
    failures : tuple of str
        One line per failure.
    seconds : float
        Time taken.
    notes : tuple of str
        Remarks that are not failures.
    periods : Periods, optional
        A periodic cell's periods (the check was asked for a cell).
    box : PeriodicBox, optional
        The cell box found from its cut planes.
    cut_faces : int
        The cell's cut faces, each paired with its translate.
    max_face_distance : float
        Largest distance from a cut face's boundary, translated, to its partner's (mm).
    """

    path: str
    expected_solids: int
    solids: tuple[SolidCheck, ...]
    pairs: tuple[PairRecord, ...]
    pairs_skipped: bool
    failures: tuple[str, ...]
    seconds: float
    notes: tuple[str, ...] = field(default_factory=tuple)
    periods: Periods | None = None
    box: PeriodicBox | None = None
    cut_faces: int = 0
    max_face_distance: float = 0.0

    @property
    def passed(self) -> bool:
        """Whether nothing failed."""
        return not self.failures

    def as_dict(self) -> dict[str, Any]:
        """Return the report as a JSON-ready dict."""
        return {
            "path": self.path,
            "passed": self.passed,
            "expected_solids": self.expected_solids,
            "periods": self.periods.as_dict() if self.periods is not None else None,
            "box": self.box.as_dict() if self.box is not None else None,
            "cut_faces": self.cut_faces,
            "max_face_distance": self.max_face_distance,
            "solids": [
                {
                    "name": s.name,
                    "valid": s.valid,
                    "closed": s.closed,
                    "free_edges": s.free_edges,
                    "volume": s.volume,
                    "passed": s.passed,
                }
                for s in self.solids
            ],
            "pairs": [p.as_dict() for p in self.pairs],
            "pairs_skipped": self.pairs_skipped,
            "failures": list(self.failures),
            "notes": list(self.notes),
            "seconds": self.seconds,
        }


def _boxes_overlap(a: FloatArray | None, b: FloatArray | None) -> bool:
    if a is None or b is None:
        return False
    return bool(np.all(a[0] <= b[1]) and np.all(b[0] <= a[1]))


def _name_failures(names: Sequence[str], n_courses: int, periodic: bool) -> list[str]:
    """What is wrong with the solids' names (all given): the courses in order, or a periodic cell's pieces."""
    if not periodic:
        expected = [course_name(j) for j in range(len(names))]
        if list(names) != expected:
            return [
                "solid names are " + ", ".join(n or "(unnamed)" for n in names) + "; expected " + ", ".join(expected)
            ]
        return []
    out = []
    bad = [n or "(unnamed)" for n in names if not _PIECE.match(n)]
    if bad:
        out.append(
            "solid names " + ", ".join(bad) + " are not a periodic cell's pieces (course_NN, course_NN_pK, "
            "course_NN_from_above, course_NN_from_below, each with _pK when split)"
        )
    doubled = sorted({n for n in names if names.count(n) > 1})
    if doubled:
        out.append("solid names repeat: " + ", ".join(doubled))
    present = {int(m.group(1)) for m in map(_PIECE.match, names) if m}
    missing = [course_name(j) for j in range(n_courses) if j not in present]
    extra = [course_name(j) for j in sorted(present) if j >= n_courses]
    if missing:
        out.append(
            f"no piece of {', '.join(missing)} (the pattern has {n_courses} course{'s' if n_courses != 1 else ''})"
        )
    if extra:
        out.append(f"pieces of {', '.join(extra)}, a course the pattern has not (it has {n_courses})")
    return out


def _cut_planes(shapes: Sequence[TopoDS_Shape], axis: int) -> list[float]:
    """Where the solids' planar faces normal to ``axis`` lie (the periodic cell's cut planes)."""
    return [
        float(f.offset * np.sign(f.normal[axis]))
        for shape in shapes
        for f in _occ.planar_face_records(shape)
        if abs(abs(f.normal[axis]) - 1.0) < 1e-9
    ]


@dataclass(frozen=True)
class _CellCheck:
    """The box found from a periodic cell's cut planes, its paired cut faces and what failed."""

    box: PeriodicBox | None
    cut_faces: int
    max_face_distance: float
    failures: list[str]


def _check_cell(
    shapes: Sequence[TopoDS_Shape], labels: Sequence[str], boxes: Sequence[FloatArray], periods: Periods, radius: float
) -> _CellCheck:
    """Check a periodic cell's cut planes and faces (see :func:`validate_step_file`).

    Cut at two X planes a period apart (and two Y planes where cut in Y),
    nothing past them, every cut face's translate a cut face on the opposite plane.
    """
    lo = np.min([b[0] for b in boxes], axis=0)
    hi = np.max([b[1] for b in boxes], axis=0)
    tol = PERIOD_EXTENT * radius
    corner, failures = [], []
    for axis, period, flag in ((0, periods.x, "--wale-spacing"), (1, periods.y, "--course-spacing")):
        planes = _cut_planes(shapes, axis)
        name = "XY"[axis]
        if not planes and axis == 0:
            return _CellCheck(
                None, 0, 0.0, ["no solid has a planar face normal to X: a periodic cell's yarns are cut at its X faces"]
            )
        a, b = (min(planes), max(planes)) if planes else (float(lo[axis]), float(lo[axis]) + period)
        if planes and abs(b - a - period) > FACE_MATCH * radius:
            failures.append(
                f"the cut planes normal to {name} are {b - a:.9g} mm apart but the period is {period:.9g} mm: "
                f"give the --pattern and {flag} the periodic cell was built with"
            )
        elif lo[axis] < a - tol or hi[axis] > a + period + tol:
            failures.append(
                f"the solids span {lo[axis]:.6g} to {hi[axis]:.6g} mm in {name}, past the periodic cell's "
                f"{a:.6g} to {a + period:.6g} mm: give the --pattern and {flag} the periodic cell was built with"
            )
        corner.append(a)
    if failures:
        return _CellCheck(None, 0, 0.0, failures)
    box = PeriodicBox(corner[0], corner[1], periods)
    faces = [(label, name, f) for shape, label in zip(shapes, labels) for name, f in cut_faces(shape, box, radius)]
    worst = 0.0
    for (label, name, _), (partners, d) in zip(faces, face_partners([(n, f) for _, n, f in faces], periods, radius)):
        other = OPPOSITE.get(name) or next(k for k, v in OPPOSITE.items() if v == name)
        if len(partners) != 1:
            failures.append(f"{label}: its cut face on {name} has {len(partners)} partners on {other}")
        elif d > FACE_MATCH * radius:
            failures.append(f"{label}: its cut face on {name} misses its partner's boundary by {d:.3g} mm")
        else:
            worst = max(worst, d)
    return _CellCheck(box, len(faces), worst, failures)


#: How far a cap may lie from where the pattern and parameters put it (x = 0 and n W, y = j C), in R;
#: and how far the radius measured from a cap may be from R, relative. knitcad writes both exactly
#: (to the 1e-7 mm of its STEP coordinates).
LAYOUT_TOLERANCE = 1e-3
#: A head whose centre lies within this of z = 0 (in R) says nothing of its side. Relaxed to its
#: minimum, a free fabric's edges lie flatter and its corners roll: the paper's 4 x 4 heads at the
#: right edge lie at +0.91 R and -1.02 R (the corner's on the side opposite its pattern's), every
#: other head at 2.58 R or more from z = 0.
HEAD_SIDE_MARGIN = 1.5


def _layout_failures(
    shapes: Sequence[TopoDS_Shape], labels: Sequence[str], pattern: Pattern, params: FabricParams
) -> tuple[list[str], bool]:
    """Compare a free fabric's solids with the pattern and parameters given: (failures, all are yarns).

    The second value is False when a solid is no yarn of any knitted fabric
    (not two end caps normal to X): then the file is someone else's, and its
    booleans still run. (A stitch centre without yarn is a narrower fabric's
    file, a yarn all the same.)

    Per course j: its two end caps lie on x = 0 and x = n W with their centres at
    y = j C (``docs/geometry.md``: a course ends on the column boundary at its
    sinker, and every course is exactly C above the last), and their area is pi R^2.
    Per stitch (i, j): the yarn crosses x = (i + 1/2) W once, at the head of
    (i, j), which lies behind (z < 0) when the stitch pulled through it,
    (i, j + 1) (the top row: its own kind), is knit, and in front when purl.
    """
    n, W, C, R = pattern.n_cols, params.wale_spacing, params.course_spacing, params.yarn_radius
    tol = LAYOUT_TOLERANCE * R
    out: list[str] = []
    yarns = True
    for j, (shape, label) in enumerate(zip(shapes, labels)):
        caps = [f for f in _occ.planar_face_records(shape) if abs(abs(f.normal[0]) - 1.0) < 1e-9]
        if len(caps) != 2:
            out.append(f"{label}: {len(caps)} planar faces normal to X, not the two end caps of a course")
            yarns = False
            continue
        lo, hi = sorted(caps, key=lambda f: float(f.centroid[0]))
        ends = (float(lo.centroid[0]), float(hi.centroid[0]))
        if abs(ends[0]) > tol or abs(ends[1] - n * W) > tol:
            out.append(
                f"{label} ends at x = {ends[0]:.6g} and {ends[1]:.6g} mm, but the pattern's {n} column"
                f"{'s' if n != 1 else ''} at --wale-spacing {W:g} end at x = 0 and {n * W:.6g}: give the "
                "--pattern and --wale-spacing the file was built with"
            )
        ys = (float(lo.centroid[1]), float(hi.centroid[1]))
        if max(abs(y - j * C) for y in ys) > tol:
            out.append(
                f"{label} ends at y = {ys[0]:.6g} mm, but course {j} at --course-spacing {C:g} is at y = "
                f"{j * C:.6g}: give the --course-spacing the file was built with"
            )
        radius = math.sqrt(0.5 * (lo.area + hi.area) / math.pi)
        if abs(radius / R - 1.0) > LAYOUT_TOLERANCE:
            out.append(
                f"{label}: its end caps are of radius {radius:.6g} mm, not --yarn-radius {R:g}: give the "
                "--yarn-radius the file was built with"
            )
        for i in range(n):
            centre = _occ.section_centre(shape, np.array([(i + 0.5) * W, 0.0, 0.0]), np.array([1.0, 0.0, 0.0]))
            if centre is None:
                out.append(f"{label}: no yarn at the centre of stitch {i + 1} (x = {(i + 0.5) * W:.6g} mm)")
                continue
            above = pattern.rows[j + 1][i] if j + 1 < pattern.n_rows else pattern.rows[j][i]
            z = float(centre[2])
            if abs(z) < HEAD_SIDE_MARGIN * R:
                continue
            if (z < 0) != (above is Stitch.KNIT):
                side, seen = ("in front", "purl") if z > 0 else ("behind", "knit")
                where = (
                    f"row {j + 2}, column {i + 1} (pulled through it)"
                    if j + 1 < pattern.n_rows
                    else f"row {j + 1}, column {i + 1} (its own: the top row)"
                )
                out.append(
                    f"{label}, stitch {i + 1}: its head lies {side} (z = {z:+.3g} mm), as under a {seen} stitch, "
                    f"but pattern {pattern.to_string()!r} has a {above.name.lower()} stitch at {where}: the file "
                    "holds another pattern"
                )
    return out, yarns


def _pair_jobs(boxes: Sequence[FloatArray]) -> list[tuple[int, int]]:
    """(i, j), i < j: the solids whose bounding boxes overlap."""
    n = len(boxes)
    return [(i, j) for i in range(n) for j in range(i + 1, n) if _boxes_overlap(boxes[i], boxes[j])]


def validate_step_file(
    path: str | os.PathLike[str],
    n_courses: int,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    *,
    radius: float | None = None,
    progress: Progress | None = None,
    periods: Periods | None = None,
    pattern: Pattern | None = None,
    params: FabricParams | None = None,
) -> StepValidationReport:
    """Check that ``path`` holds ``n_courses`` valid, closed, non-overlapping solids.

    Per solid: ``BRepCheck_Analyzer`` validity, no free edges, positive
    volume. If the file names its solids, the names must be ``course_00`` ...
    ``course_{n-1}`` in that order. Pairs whose bounding boxes overlap get a
    boolean common; a pair passes when ``common <= tolerances.common_volume *
    min(V_a, V_b)`` and, when ``radius`` is given, the common solid's depth
    (its extent along its thinnest principal axis) is at most
    ``tolerances.overlap_depth * radius``. Pairwise booleans are skipped (and
    that is a failure) when the solid count is wrong or a solid is invalid.

    With ``periods`` the file is a periodic cell (``knitcad build
    --periodic``): it holds at least one piece per course, named as the
    cell's pieces are (``course_00_p1``, ``course_00_from_below`` ...); its
    planar faces normal to X lie on two planes one X period apart (to
    :data:`~knitcad.cad.periodic.FACE_MATCH` R; likewise in Y where it is
    cut in Y), no solid reaches past those planes (to
    :data:`PERIOD_EXTENT` R), and every cut face has exactly one partner on
    the opposite plane, its translate by the period (as the build checks
    them: :func:`~knitcad.cad.periodic.face_partners`). A cell contained in
    its box cannot overlap the neighbouring cells' solids (their boxes
    share only faces), so the booleans run within the periodic cell.

    With ``pattern`` and ``params`` (a free fabric), the solids are also
    compared with them (:func:`_layout_failures`): each course's end caps on
    x = 0 and x = n W at y = j C, of radius R, and at the centre of every stitch
    the head on the side its pattern puts it; a file of another pattern, width,
    spacing or radius fails, naming what differs (before, only the course count
    was compared), and the booleans then wait for the right flags (noted in
    the report) unless the solids are no yarns at all.

    Raises :class:`StepReadError` (a :class:`~knitcad.errors.CadError`)
    when the file is missing, not STEP or unreadable (from :func:`read_step`);
    every other problem is a failure in the report.
    """
    t_start = time.perf_counter()
    try:
        entries = read_step(path)
    except CadError as exc:
        raise StepReadError(str(exc)) from exc
    failures: list[str] = []
    layout: list[str] = []
    yarns = False
    notes: list[str] = []
    periodic = periods is not None
    cell: _CellCheck | None = None

    if len(entries) < n_courses if periodic else len(entries) != n_courses:
        failures.append(
            f"the file holds {len(entries)} solid{'s' if len(entries) != 1 else ''} "
            f"but the pattern has {n_courses} course{'s' if n_courses != 1 else ''}"
            + (" (a periodic cell holds at least one piece of each)" if periodic else "")
        )
    names = [name for name, _ in entries]
    if any(names):
        failures += _name_failures(names, n_courses, periodic)
    elif periodic:
        notes.append("the file names no solids: which course each piece belongs to is not checked")
    else:
        notes.append("the file names no solids: they are taken as course_00 ... in file order")
        names = [course_name(j) for j in range(len(entries))]
    # duplicate names would make the table ambiguous
    labels = []
    for j, name in enumerate(names):
        labels.append(name if name and names.count(name) == 1 else f"{name or '(unnamed)'}#{j}")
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

    pairs: list[PairRecord] = []
    skipped = bool(failures)
    if skipped:
        notes.append("pairwise interference check skipped: fix the failures above first")
    else:
        boxes: list[FloatArray] = []
        for (_, shape), label in zip(entries, labels):
            try:
                boxes.append(_occ.bounding_box(shape))
            except CadError as exc:
                failures.append(f"{label}: {exc}")
        if not failures and periods is not None:
            r = radius if radius is not None else 1.0
            # The pieces' extent from their triangulation: the faces' own boxes span their parameter
            # rectangles, past a cut plane that crosses a tube obliquely.
            extents = [_occ.mesh_extent(e[1], MESH_EXTENT_DEFLECTION * r) for e in entries]
            cell = _check_cell([e[1] for e in entries], labels, extents, periods, r)
            failures += cell.failures
        elif not failures and pattern is not None and params is not None:
            # A fabric of another pattern or parameters: its booleans (most of
            # the check's time, 38 of 48 s on the paper's 4 x 4) would judge
            # the wrong fabric's claims, so they wait for the right flags.
            # Solids that are no yarns are compared and their booleans run.
            if progress is not None:
                progress("layout", 0, 1)
            try:
                layout, yarns = _layout_failures([e[1] for e in entries], labels, pattern, params)
            except CadError as exc:  # the kernel could not cut or measure a solid: shapes other than tubes
                layout, yarns = [f"cannot compare the solids with pattern {pattern.to_string()!r}: {exc}"], False
            if progress is not None:
                progress("layout", 1, 1)
        mismatch = bool(layout) and yarns
        todo = [] if failures or mismatch else _pair_jobs(boxes)
        if failures:
            notes.append("pairwise interference check skipped: fix the failures above first")
            skipped = True
        elif mismatch:
            notes.append(
                "pairwise interference check skipped: the solids are not those of the pattern and parameters "
                "given; check again with the file's own"
            )
            skipped = True
        if progress is not None:
            progress("interference", 0, len(todo))
        for k, (i, j) in enumerate(todo):
            t0 = time.perf_counter()
            err = None
            v, depth = math.nan, None
            try:
                c = _occ.common(entries[i][1], entries[j][1])
                v, depth = c.volume, c.depth
            except CadError as exc:
                err = str(exc)
            rec = judge_pair(
                labels[i],
                labels[j],
                v,
                min(solids[i].volume, solids[j].volume),
                tolerances.common_volume,
                time.perf_counter() - t0,
                error=err,
                depth=depth,
                max_depth=math.inf if radius is None else tolerances.overlap_depth * radius,
            )
            pairs.append(rec)
            if not rec.passed:
                failures.append(rec.failure(tolerances.common_volume, smaller="solid"))
            if progress is not None:
                progress("interference", k + 1, len(todo))
    failures += layout
    return StepValidationReport(
        path=str(path),
        expected_solids=n_courses,
        solids=tuple(solids),
        pairs=tuple(pairs),
        pairs_skipped=skipped,
        failures=tuple(failures),
        seconds=time.perf_counter() - t_start,
        notes=tuple(notes),
        periods=periods,
        box=cell.box if cell is not None else None,
        cut_faces=cell.cut_faces if cell is not None else 0,
        max_face_distance=cell.max_face_distance if cell is not None else 0.0,
    )

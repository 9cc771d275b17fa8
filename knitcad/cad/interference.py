"""Interference check of the written solids: proved from the centrelines, booleans where no proof holds.

Every written face lies within the surface error ``tol`` of the exact tube
of radius R around its centreline (:mod:`knitcad.geometry.tube`), so the
centrelines decide most of the question exactly and cheaply
(:func:`knitcad.solve.thickness.certify`):

1. **Each course on its own.** Its local thickness (least radius of
   curvature, and half the least distance between parts of it up to a few
   segments apart) above ``R + tol`` proves its solid free of folds (proof
   ``thickness``). Otherwise ``BOPAlgo_ArgumentAnalyzer`` decides (proof
   ``analyzer``).
2. **Every near pair**: each local minimum of the centreline distance
   closer than ``2R + reach``, between two courses or two far parts of one.
   A distance above the clearance ``2 (R + tol)`` proves the two tubes apart
   there (proof ``centreline``, with its margin). Below it, and at every near
   pair with ``strict``, ``BRepAlgoAPI_Common`` intersects two local solids
   cut from the written solids' own faces around the near point (the faces
   of the Bezier segments within :data:`WINDOW_REACH` R along the yarn,
   closed by planar disks on their end circles, which are edges of the
   written solid; proof ``boolean``). The pair passes when the common's
   volume is at most ``Tolerances.common_volume`` of the smaller local solid
   and its depth along the contact normal at most ``Tolerances.overlap_depth``
   R, and when the centreline distance does not itself prove a deeper
   overlap (a boolean that misses one is a failure, not a pass).

With ``strict`` the analyzer also runs on every course. Booleans are the
only kernel work; they run through the executor when there are enough of
them (:func:`knitcad.parallel.map_tasks`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import asdict, dataclass, replace
from enum import Enum
from typing import Any

import numpy as np

from .._types import FloatArray, Progress
from ..errors import CadError, InterferenceError
from ..geometry.centreline import YarnPath
from ..parallel import map_tasks, runs_inline
from ..params import DEFAULT_TOLERANCES, Tolerances
from ..sizing import SECONDS_PER_BOOLEAN
from ..solve.thickness import Certificate, NearPair, certify
from . import _brep, _occ
from .pairs import PairRecord, judge_pair
from .solids import YarnSolid

__all__ = [
    "WINDOW_REACH",
    "CourseRecord",
    "InterferenceReport",
    "Proof",
    "check_interference",
]

#: A local solid reaches at least this many R along the yarn on each side of
#: the near point (past the overlap lens of any overlap the check must see,
#: and far enough that its closing disks do not graze the other tube).
WINDOW_REACH = 2.0
#: Near pairs are reported up to a centreline distance 2R + this many R.
NEAR_REACH = 0.5


class Proof(Enum):
    """How a course or a near pair was decided."""

    THICKNESS = "thickness"
    ANALYZER = "analyzer"
    CENTRELINE = "centreline"
    BOOLEAN = "boolean"


@dataclass(frozen=True)
class CourseRecord:
    """How one course's solid was shown free of self-intersection.

    Attributes
    ----------
    name : str
        The course.
    min_curvature_radius, self_distance, thickness : float
        From :class:`knitcad.solve.thickness.CourseThickness` (inf: none).
    margin : float
        Local thickness beyond R plus the surface error (positive proves).
    proof : str
        ``thickness`` or ``analyzer`` (:class:`Proof`).
    passed : bool
        Proved free of folds, or the analyzer found none.
    seconds : float
        Time of the analyzer (0 for a thickness proof).
    """

    name: str
    min_curvature_radius: float
    self_distance: float
    thickness: float
    margin: float
    proof: str
    passed: bool
    seconds: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        """Return the record as a JSON-ready dict (inf as None)."""
        return {k: (None if isinstance(v, float) and math.isinf(v) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True)
class InterferenceReport:
    """Outcome of :func:`check_interference`.

    Attributes
    ----------
    courses : tuple of CourseRecord
        One per course.
    pairs : tuple of PairRecord
        One per near pair, in order of increasing centreline gap.
    passed : bool
        Nothing failed.
    failures : tuple of str
        One line per failed course or pair.
    radius, surface_error, clearance : float
        R; the largest distance of a written face from its exact tube; the
        centreline distance 2 (R + tol) beyond which a pair is proved apart.
    strict : bool
        Whether the analyzer and the booleans ran everywhere.
    booleans : int
        Booleans run.
    certificate_seconds, boolean_seconds, analyzer_seconds, total_seconds : float
        Wall time of each phase.
    """

    courses: tuple[CourseRecord, ...]
    pairs: tuple[PairRecord, ...]
    passed: bool
    failures: tuple[str, ...]
    radius: float
    surface_error: float
    clearance: float
    strict: bool
    booleans: int
    certificate_seconds: float
    boolean_seconds: float
    analyzer_seconds: float
    total_seconds: float

    @property
    def min_gap(self) -> float:
        """Smallest centreline gap (distance - 2R) over the near pairs (inf if none)."""
        return min((p.centreline_gap for p in self.pairs if p.centreline_gap is not None), default=math.inf)

    @property
    def max_relative_common(self) -> float:
        """Largest relative common volume over the booleans run (0 if none)."""
        vals = [p.relative_common_volume for p in self.pairs if p.relative_common_volume is not None]
        return max(vals, default=0.0)

    def count(self, proof: Proof) -> int:
        """Number of pairs decided by ``proof``."""
        return sum(p.proof == proof.value for p in self.pairs)

    @property
    def proved_apart(self) -> int:
        """Near pairs proved apart by their centreline distance alone."""
        return self.count(Proof.CENTRELINE)

    def raise_if_failed(self) -> None:
        """Raise :class:`InterferenceError` naming the first failure and how many more."""
        if not self.passed:
            more = f" (and {len(self.failures) - 1} more)" if len(self.failures) > 1 else ""
            raise InterferenceError(f"yarn interference: {self.failures[0]}{more}")

    def as_dict(self) -> dict[str, Any]:
        """The report's ``interference`` section."""
        return {
            "passed": self.passed,
            "strict": self.strict,
            "failures": list(self.failures),
            "radius": self.radius,
            "surface_tolerance": self.surface_error,
            "clearance": self.clearance,
            "near_pairs": len(self.pairs),
            "proved_by_centreline": self.proved_apart,
            "booleans": self.booleans,
            "min_gap": None if math.isinf(self.min_gap) else self.min_gap,
            "max_relative_common_volume": self.max_relative_common,
            "seconds": {
                "certificate": self.certificate_seconds,
                "booleans": self.boolean_seconds,
                "analyzer": self.analyzer_seconds,
                "total": self.total_seconds,
            },
            "courses": [c.as_dict() for c in self.courses],
            "pairs": [p.as_dict() for p in self.pairs],
        }


# --------------------------------------------------------------------------
# Local solids
# --------------------------------------------------------------------------


def _stitch_of(path: YarnPath, segment: int) -> int:
    return int(np.searchsorted(path.stitch_breaks, segment, side="right") - 1)


def _pair_name(path: YarnPath, u: float) -> str:
    seg = min(int(u), path.spline.n_segments - 1)
    return f"{path.name}/stitch_{_stitch_of(path, seg):02d}"


def window_range(path: YarnPath, u: float, reach: float, avoid: tuple[int, int] | None = None) -> tuple[int, int]:
    """Return the segments ``first .. last - 1`` whose faces reach ``reach`` along the yarn each side of ``u``.

    Parameters
    ----------
    path : YarnPath
        The course.
    u : float
        Curve parameter (segment index plus local parameter) of the near point.
    reach : float
        Arc length wanted on each side.
    avoid : (int, int), optional
        Another window of the same course that this one must not overlap.
    """
    seg = path.spline.segment_lengths()
    s = seg.size
    k = min(int(u), s - 1)
    t = u - k
    first, last = k, k + 1
    back, ahead = t * seg[k], (1.0 - t) * seg[k]
    while back < reach and first > 0 and not (avoid is not None and avoid[0] <= first - 1 < avoid[1]):
        first -= 1
        back += seg[first]
    while ahead < reach and last < s and not (avoid is not None and avoid[0] <= last < avoid[1]):
        ahead += seg[last]
        last += 1
    return first, last


def _common_task(args: tuple[int, Any, Any, FloatArray]) -> tuple[int, float, float | None, float, str | None]:
    index, a, b, normal = args
    t0 = time.perf_counter()
    try:
        c = _occ.common(_occ.as_shape(a), _occ.as_shape(b), normal, keep_arguments=True)
        v, depth, err = c.volume, c.depth, None
    except CadError as exc:
        v, depth, err = math.nan, None, str(exc)
    return index, v, depth, time.perf_counter() - t0, err


def _analyzer_task(args: tuple[int, Any]) -> tuple[int, bool, float]:
    index, shape = args
    t0 = time.perf_counter()
    faults = _occ.self_interference_faults(_occ.as_shape(shape))
    return index, faults, time.perf_counter() - t0


# --------------------------------------------------------------------------
# The check
# --------------------------------------------------------------------------


def _course_records(
    cert: Certificate, solids: Sequence[YarnSolid], strict: bool, executor: Executor | None
) -> tuple[list[CourseRecord], float]:
    todo = [k for k, c in enumerate(cert.courses) if strict or not c.certified]
    t0 = time.perf_counter()
    # The analyzer costs about one boolean per 16 segments of a course.
    seconds = SECONDS_PER_BOOLEAN * sum(_occ.face_count(solids[k].shape) for k in todo) / 16.0
    inline = runs_inline(executor, len(todo), seconds)
    tasks = [(k, solids[k].shape if inline else _occ.shape_to_bytes(solids[k].shape)) for k in todo]
    found = {k: (faults, secs) for k, faults, secs in map_tasks(executor, _analyzer_task, tasks, seconds=seconds)}
    out = []
    for k, c in enumerate(cert.courses):
        faults, secs = found.get(k, (False, 0.0))
        out.append(
            CourseRecord(
                name=c.name,
                min_curvature_radius=c.min_curvature_radius,
                self_distance=c.self_distance,
                thickness=c.thickness,
                margin=c.margin,
                proof=(Proof.ANALYZER if k in found else Proof.THICKNESS).value,
                passed=not faults,
                seconds=secs,
            )
        )
    return out, time.perf_counter() - t0


def check_interference(
    solids: Sequence[YarnSolid],
    paths: Sequence[YarnPath],
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    *,
    strict: bool = False,
    executor: Executor | None = None,
    progress: Progress | None = None,
) -> InterferenceReport:
    """Show the written solids free of overlaps and folds (see the module notes).

    Parameters
    ----------
    solids : sequence of YarnSolid
        The written solids, one per course, built by
        :func:`knitcad.cad.solids.make_yarn_solids` (they carry their tubes).
    paths : sequence of YarnPath
        Their centrelines, in the same order.
    tolerances : Tolerances
        ``common_volume`` and ``overlap_depth`` judge the booleans.
    strict : bool
        Booleans at every near pair and the analyzer on every course.
    executor : Executor, optional
        Where the booleans run (default: this process).
    progress : callable, optional
        ``progress(stage, done, total)``, stages ``certificate`` and ``booleans``.

    Returns
    -------
    InterferenceReport
        Per course and per near pair: the proof and what it measured.
    """
    if len(solids) != len(paths):
        raise CadError(f"got {len(solids)} solids for {len(paths)} centrelines")
    missing = [s.name for s in solids if s.tube is None]
    if missing:
        raise CadError(f"{missing[0]}: the interference check needs the cubic tube solids (SolidMethod.NURBS)")
    t_start = time.perf_counter()
    radius = float(solids[0].radius) if solids else 0.0
    tick = progress if progress is not None else (lambda stage, k, n: None)
    tick("certificate", 0, 1)
    cert = certify(paths, radius, [s.surface_error for s in solids], reach=NEAR_REACH * radius)
    certificate_seconds = time.perf_counter() - t_start
    tick("certificate", 1, 1)

    courses, analyzer_seconds = _course_records(cert, solids, strict, executor)
    failures = [f"{c.name}: BOPAlgo_ArgumentAnalyzer finds self-interference" for c in courses if not c.passed]

    near = sorted(cert.near, key=lambda p: p.distance)
    to_test = [i for i, p in enumerate(near) if strict or p.distance <= cert.clearance]
    t0 = time.perf_counter()
    windows = _windows(near, to_test, solids, paths, radius)
    seconds = SECONDS_PER_BOOLEAN * len(to_test)
    inline = runs_inline(executor, len(to_test), seconds)
    tasks = []
    for i in to_test:
        wa, wb, _, _ = windows[i]
        p = near[i]
        normal = p.point_b - p.point_a if p.distance > 1e-12 else _fallback_normal(paths[p.course_a], p.u_a)
        tasks.append((i, wa if inline else _occ.shape_to_bytes(wa), wb if inline else _occ.shape_to_bytes(wb), normal))
    if tasks:
        tick("booleans", 0, len(tasks))
    results = map_tasks(executor, _common_task, tasks, seconds=seconds, on_result=lambda k, n: tick("booleans", k, n))
    boolean_seconds = time.perf_counter() - t0
    done = {r[0]: r[1:] for r in results}

    max_depth = tolerances.overlap_depth * radius
    pairs = []
    for i, p in enumerate(near):
        a, b = paths[p.course_a], paths[p.course_b]
        name_a, name_b = _pair_name(a, p.u_a), _pair_name(b, p.u_b)
        gap = p.distance - 2.0 * radius
        margin = p.distance - cert.clearance
        mid = 0.5 * (p.point_a + p.point_b)
        point = (float(mid[0]), float(mid[1]), float(mid[2]))
        if i not in done:
            pairs.append(
                PairRecord(
                    name_a,
                    name_b,
                    None,
                    None,
                    True,
                    0.0,
                    centreline_gap=gap,
                    proof=Proof.CENTRELINE.value,
                    margin=margin,
                    point=point,
                )  # fmt: skip
            )
            continue
        v, depth, secs, err = done[i]
        va, vb = windows[i][2], windows[i][3]
        rec = judge_pair(name_a, name_b, v, min(va, vb), tolerances.common_volume, secs, error=err,
                         centreline_gap=gap, depth=depth, max_depth=max_depth)  # fmt: skip
        # The exact tubes overlap by -gap; the written ones by at least -gap - 2 tol.
        proved_overlap = -gap - 2.0 * cert.surface_error
        line = rec.failure(tolerances.common_volume)
        if rec.passed and proved_overlap > max_depth:
            rec = replace(rec, passed=False)
            line = (
                f"{name_a} x {name_b}: the centrelines are {p.distance:.6g} apart, so the tubes overlap by at least "
                f"{proved_overlap:.3g} (allowed {max_depth:.3g}), but the boolean found "
                f"{'no common' if not rec.common_volume else f'a common {rec.depth:.3g} deep'}"
            )
        rec = replace(rec, proof=Proof.BOOLEAN.value, margin=margin, point=point)
        pairs.append(rec)
        if not rec.passed:
            failures.append(line)
    return InterferenceReport(
        courses=tuple(courses),
        pairs=tuple(pairs),
        passed=not failures,
        failures=tuple(failures),
        radius=radius,
        surface_error=cert.surface_error,
        clearance=cert.clearance,
        strict=bool(strict),
        booleans=len(tasks),
        certificate_seconds=certificate_seconds,
        boolean_seconds=boolean_seconds,
        analyzer_seconds=analyzer_seconds,
        total_seconds=time.perf_counter() - t_start,
    )


def _fallback_normal(path: YarnPath, u: float) -> FloatArray:
    """A direction across the yarn at ``u`` (for coincident centrelines, where the chord has none)."""
    k = min(int(u), path.spline.n_segments - 1)
    seg = path.bezier[k]
    tangent = seg[3] - seg[0]
    trial = np.eye(3)[int(np.argmin(np.abs(tangent)))]
    return np.cross(tangent, trial)


def _windows(
    near: Sequence[NearPair], indices: Sequence[int], solids: Sequence[YarnSolid], paths: Sequence[YarnPath],
    radius: float,
) -> dict[int, tuple[Any, Any, float, float]]:  # fmt: skip
    """The two local solids of each near pair to test, and their volumes (pi R^2 times their arc length)."""
    breps: dict[int, _brep.TubeSolid] = {}
    out = {}
    reach = WINDOW_REACH * radius
    for i in indices:
        p = near[i]
        for c in (p.course_a, p.course_b):
            if c not in breps:
                breps[c] = _brep.TubeSolid.of(solids[c].shape, solids[c].tube, radius)  # type: ignore[arg-type]
        ra = window_range(paths[p.course_a], p.u_a, reach)
        rb = window_range(paths[p.course_b], p.u_b, reach, avoid=ra if p.course_a == p.course_b else None)
        if p.course_a == p.course_b and rb[0] < ra[1] and ra[0] < rb[1]:
            raise CadError(f"{paths[p.course_a].name}: the local solids of a near pair overlap along the yarn")
        vols = []
        for c, (first, last) in ((p.course_a, ra), (p.course_b, rb)):
            seg = paths[c].spline.segment_lengths()
            vols.append(math.pi * radius * radius * float(seg[first:last].sum()))
        out[i] = (
            _brep.window_solid(breps[p.course_a], *ra),
            _brep.window_solid(breps[p.course_b], *rb),
            vols[0],
            vols[1],
        )
    return out

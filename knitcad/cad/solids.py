"""Yarn solids: one capped cubic NURBS tube per course, checked, the one set written.

The circle of radius R swept along the centreline with the
rotation-minimizing frame (:mod:`knitcad.geometry.tube`): one degree 3 x 3
rational B-spline face per Bezier segment, within ``Tolerances.tube_surface``
R of the exact tube, its faces sharing their section circles and seams, and
two planar caps (:mod:`knitcad.cad._brep`). These are the solids the
interference check intersects and both files carry: STEP from their poles
(:mod:`knitcad.cad.step_writer`), IGES through OpenCascade.

Each solid is held to the checks below; a failure raises :class:`YarnSolidError`
naming the course and the stage:

========================  =====================================================
stage                     check
========================  =====================================================
``wire``                  finite Bezier chain; centreline curvature radius >= R
``sweep``                 the tube's surface error within the tolerance
``solid``                 one solid, two planar caps of area pi R^2
``validity``              ``BRepCheck_Analyzer`` valid
``free-edges``            every edge bounds two faces (closed shell)
``self-interference``     only with ``strict``: ``BOPAlgo_ArgumentAnalyzer``
``volume``                ``|V / (pi R^2 L) - 1| <= Tolerances.solid_volume``
``area``                  ``|A / (2 pi R L + 2 pi R^2) - 1| <= solid_area``
========================  =====================================================

Self-intersection is otherwise decided from the centreline
(:mod:`knitcad.solve.thickness`), which certifies the exact tube.

``V`` and ``A`` come from ``BRepGProp`` with relative accuracy
:data:`CHECK_EPS` (1e-3: 2e-6 off the converged value on these faces, and a
tenth of the cost of 1e-6). The identities ``V = pi R^2 L`` and
``A = 2 pi R L + 2 pi R^2`` are exact for a tube that does not fold onto
itself, so the 0.2 % tolerance catches pinched or twisted sweeps, not
modelling error.

:attr:`SolidMethod.PIPE_SHELL` (``BRepOffsetAPI_MakePipeShell``, corrected
Frenet, faces of degree 6 x 5-11) is OpenCascade's own sweep of the same
tube, kept as an independent construction to check this one against.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np
from OCP.TopoDS import TopoDS_Shape

from .._types import FloatArray, Progress
from ..errors import CadError
from ..geometry.centreline import YarnPath
from ..geometry.spline import bernstein, gauss_points
from ..geometry.tube import Tube, tubes
from ..parallel import map_tasks
from ..params import DEFAULT_TOLERANCES, Tolerances
from ..sizing import COSTS, Stage
from . import _brep, _occ

__all__ = [
    "CHECK_EPS",
    "YarnSolidError",
    "SolidMethod",
    "YarnSolid",
    "bezier_length",
    "min_curvature_radius",
    "make_yarn_solids",
    "make_piece_solid",
    "make_yarn_solid",
]

#: Relative accuracy of the volume and area integrals of the solid checks.
CHECK_EPS = 1e-3

SOLID_STAGES = ("wire", "sweep", "solid", "validity", "free-edges", "self-interference", "volume", "area")


class SolidMethod(Enum):
    """How the circle is swept along the centreline (see the module notes)."""

    NURBS = "nurbs"
    PIPE_SHELL = "pipe-shell"


class YarnSolidError(CadError):
    """A yarn (or piece) could not be swept into a valid, accurate solid.

    Attributes
    ----------
    course : str
        Name of the course or piece (``course_03``).
    stage : str
        One of :data:`SOLID_STAGES`.
    detail : str
        What failed.
    """

    def __init__(self, course: str, stage: str, detail: str) -> None:
        self.course = course
        self.stage = stage
        self.detail = detail
        super().__init__(f"{course}: the solid failed at stage '{stage}': {detail}")

    def __reduce__(self) -> tuple[Any, ...]:  # picklable across worker processes
        return (YarnSolidError, (self.course, self.stage, self.detail))


@dataclass(frozen=True)
class YarnSolid:
    """One swept, capped, checked yarn solid.

    Attributes
    ----------
    name : str
        ``course_00`` ...
    course : int
        Pattern row index (-1 when unknown, e.g. a free-standing piece).
    shape : TopoDS_Shape
        The OCP ``TopoDS_Solid`` (pickles as BinTools bytes, exactly).
    volume, area : float
        ``BRepGProp`` volume and area of ``shape``.
    centreline_length : float
        Arc length ``L`` of the swept centreline.
    expected_volume, expected_area : float
        ``pi R^2 L`` and ``2 pi R L + 2 pi R^2``.
    radius : float
        Tube radius ``R``.
    bezier : (s, 4, 3) float or None
        The centreline swept.
    method : str
        The :class:`SolidMethod` value.
    tube : Tube or None
        The cubic patches (NURBS solids), what the STEP writer writes.
    surface_error : float
        Bound on the distance between the faces and the exact tube (0 when unknown).
    """

    name: str
    course: int
    shape: TopoDS_Shape = field(repr=False, compare=False)
    volume: float
    area: float
    centreline_length: float
    expected_volume: float
    expected_area: float
    radius: float
    bezier: FloatArray | None = field(default=None, repr=False, compare=False)
    method: str = SolidMethod.NURBS.value
    tube: Tube | None = field(default=None, repr=False, compare=False)
    surface_error: float = 0.0

    def __reduce__(self) -> tuple[Any, ...]:
        """Pickle support: the OCP shape travels as BinTools bytes (exact)."""
        state = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "shape"}
        return (_rebuild_yarn_solid, (_occ.shape_to_bytes(self.shape), state))

    @property
    def volume_error(self) -> float:
        """Relative volume error ``V / (pi R^2 L) - 1``."""
        return self.volume / self.expected_volume - 1.0

    @property
    def area_error(self) -> float:
        """Relative area error ``A / (2 pi R L + 2 pi R^2) - 1``."""
        return self.area / self.expected_area - 1.0


def _rebuild_yarn_solid(data: bytes, state: dict[str, Any]) -> YarnSolid:
    shape = _occ.shape_from_bytes(data)
    found = _occ.solids(shape)
    return YarnSolid(shape=found[0] if len(found) == 1 else shape, **state)


def bezier_length(bezier: FloatArray, n_sub: int = 8) -> float:
    """Return the arc length of a chain of cubic Bezier segments (s, 4, 3).

    Composite 10-point Gauss-Legendre per sub-interval, the same rule as
    :meth:`knitcad.geometry.spline.CatmullRom.segment_lengths`.
    """
    bez = np.asarray(bezier, dtype=float)
    t, w = gauss_points(n_sub)
    d1 = np.einsum("qj,sjd->sqd", bernstein(t, 1), bez)
    return float((np.linalg.norm(d1, axis=2) @ w).sum())


def min_curvature_radius(bezier: FloatArray, per_segment: int = 64) -> tuple[float, int]:
    """Return the smallest sampled radius of curvature of a Bezier chain (s, 4, 3), and its segment.

    ``inf`` for a straight chain. A guard before building, not the
    certificate (that is :mod:`knitcad.solve.thickness`).
    """
    bez = np.asarray(bezier, dtype=float)
    t = np.linspace(0.0, 1.0, per_segment + 1)
    d1 = np.einsum("qj,sjd->sqd", bernstein(t, 1), bez)
    d2 = np.einsum("qj,sjd->sqd", bernstein(t, 2), bez)
    speed = np.linalg.norm(d1, axis=2)
    kappa = np.linalg.norm(np.cross(d1, d2), axis=2) / np.maximum(speed, 1e-300) ** 3
    k_max = kappa.max(axis=1)
    seg = int(np.argmax(k_max))
    if k_max[seg] == 0.0:
        return math.inf, seg
    return float(1.0 / k_max[seg]), seg


def _check_input(bez: FloatArray, radius: float, name: str, check_curvature: bool) -> None:
    if not (math.isfinite(radius) and radius > 0.0):
        raise YarnSolidError(name, "wire", f"radius must be positive and finite, got {radius!r}")
    if bez.ndim != 3 or bez.shape[1:] != (4, 3) or bez.shape[0] < 1 or not np.all(np.isfinite(bez)):
        raise YarnSolidError(name, "wire", f"Bezier segments must be finite with shape (m, 4, 3), got {bez.shape}")
    if check_curvature:
        rho, seg = min_curvature_radius(bez)
        if rho < radius:
            raise YarnSolidError(
                name,
                "wire",
                f"centreline radius of curvature {rho:.4g} in segment {seg} is smaller than "
                f"the yarn radius {radius:g}: the tube would fold onto itself",
            )


def _checked(
    shape: TopoDS_Shape | None,
    failed: str,
    name: str,
    course: int,
    bez: FloatArray,
    radius: float,
    length: float,
    tolerances: Tolerances,
    strict: bool,
    method: SolidMethod,
    tube: Tube | None,
) -> YarnSolid:
    """Hold a built shape to the checks of the module notes; return the record."""
    if shape is None:
        raise YarnSolidError(
            name, failed, f"{method.value} sweep not done (does the path bend tighter than R = {radius:g}?)"
        )
    found = _occ.solids(shape)
    if len(found) != 1:
        raise YarnSolidError(name, "solid", f"expected one solid, got {len(found)}")
    solid = found[0]
    caps = _occ.planar_faces(solid)
    if len(caps) != 2:
        raise YarnSolidError(name, "solid", f"expected two planar end caps, got {len(caps)} planar faces")
    cap_area = math.pi * radius * radius
    for cap in caps:
        a = _occ.area(cap, CHECK_EPS)
        if abs(a / cap_area - 1.0) > tolerances.solid_area:
            raise YarnSolidError(name, "solid", f"end cap area {a:.6g} differs from pi R^2 = {cap_area:.6g}")
    if not _occ.is_valid(solid):
        raise YarnSolidError(name, "validity", "BRepCheck_Analyzer reports an invalid shape")
    n_free = _occ.free_edge_count(solid)
    if n_free:
        raise YarnSolidError(name, "free-edges", f"{n_free} free edge(s): the shell is not closed")
    if strict and _occ.self_interference_faults(solid):
        raise YarnSolidError(name, "self-interference", "BOPAlgo_ArgumentAnalyzer finds self-interference")
    v = _occ.volume(solid, CHECK_EPS)
    a = _occ.area(solid, CHECK_EPS)
    v_exp = math.pi * radius * radius * length
    a_exp = 2.0 * math.pi * radius * length + 2.0 * cap_area
    if not abs(v / v_exp - 1.0) <= tolerances.solid_volume:
        raise YarnSolidError(
            name, "volume", f"volume {v:.6g} differs from pi R^2 L = {v_exp:.6g} by {v / v_exp - 1.0:+.3%}"
        )
    if not abs(a / a_exp - 1.0) <= tolerances.solid_area:
        raise YarnSolidError(
            name, "area", f"area {a:.6g} differs from 2 pi R L + 2 pi R^2 = {a_exp:.6g} by {a / a_exp - 1.0:+.3%}"
        )
    return YarnSolid(
        name=name,
        course=course,
        shape=solid,
        volume=v,
        area=a,
        centreline_length=length,
        expected_volume=v_exp,
        expected_area=a_exp,
        radius=float(radius),
        bezier=bez,
        method=method.value,
        tube=tube,
        surface_error=tube.frame_error if tube is not None else 0.0,
    )


def _tube_solid(name: str, tube: Tube, radius: float, tolerances: Tolerances) -> TopoDS_Shape:
    if tube.frame_error > tolerances.tube_surface * radius:
        raise YarnSolidError(
            name, "sweep", f"the cubic tube misses the exact tube by {tube.frame_error:.3g} mm even at the finest "
            f"subdivision (allowed {tolerances.tube_surface:g} R); does the path bend tighter than R?",
        )  # fmt: skip
    return _brep.tube_solid(tube, radius).solid


def make_piece_solid(
    bezier: FloatArray,
    radius: float,
    name: str,
    course: int = -1,
    *,
    length: float | None = None,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    check_curvature: bool = True,
    strict: bool = False,
    method: SolidMethod = SolidMethod.NURBS,
) -> YarnSolid:
    """Sweep a circle of ``radius`` along Bezier segments (m, 4, 3) and check the solid.

    Parameters
    ----------
    bezier : (m, 4, 3) float
        The centreline.
    radius : float
        R.
    name : str
        The solid's name (in errors too).
    course : int
        Its course.
    length : float, optional
        Centreline length for the expected volume and area (default: computed).
    tolerances : Tolerances
        The checks' tolerances.
    check_curvature : bool
        Reject a centreline bending tighter than R before any kernel call.
    strict : bool
        Also run ``BOPAlgo_ArgumentAnalyzer`` (self-interference).
    method : SolidMethod
        The cubic tube (default) or OpenCascade's pipe shell.

    Returns
    -------
    YarnSolid
        The checked solid.

    Raises
    ------
    YarnSolidError
        Naming the stage that failed.
    """
    bez = np.asarray(bezier, dtype=float)
    _check_input(bez, radius, name, check_curvature)
    length_ = bezier_length(bez) if length is None else float(length)
    method = SolidMethod(method)
    if method is SolidMethod.NURBS:
        tube = tubes([bez], radius, tolerances.tube_surface * radius)[0]
        shape: TopoDS_Shape | None = _tube_solid(name, tube, radius, tolerances)
        return _checked(shape, "sweep", name, course, bez, radius, length_, tolerances, strict, method, tube)
    try:
        spine = _occ.bezier_wire(bez)
        tangent = bez[0, 1] - bez[0, 0]
        if np.linalg.norm(tangent) < 1e-12:  # repeated first pole: use the chord
            tangent = bez[0, 2] - bez[0, 0]
        profile = _occ.circle_profile(bez[0, 0], tangent, radius)
    except CadError as exc:
        raise YarnSolidError(name, "wire", str(exc)) from exc
    shape, failed = _occ.pipe_solid(spine, profile)
    return _checked(shape, failed or "sweep", name, course, bez, radius, length_, tolerances, strict, method, None)


def _solid_task(args: tuple[str, int, FloatArray, float, float, Tolerances, bool]) -> YarnSolid:
    name, course, bez, radius, length, tolerances, strict = args
    # The tube geometry is computed here, in the worker, course by course:
    # vectorized over one course's segments it is as fast per segment as over
    # the whole fabric (measured: 0.8 s against 1.0-2.8 s for 16 x 16), and it
    # then runs in parallel with the rest of the course's work.
    (tube,) = tubes([bez], radius, tolerances.tube_surface * radius)
    shape = _tube_solid(name, tube, radius, tolerances)
    return _checked(shape, "sweep", name, course, bez, radius, length, tolerances, strict, SolidMethod.NURBS, tube)


def make_yarn_solid(
    path: YarnPath,
    radius: float,
    *,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    check_curvature: bool = True,
    strict: bool = False,
    method: SolidMethod = SolidMethod.NURBS,
) -> YarnSolid:
    """Build and check the solid of one course (:func:`make_piece_solid` of its whole centreline)."""
    return make_piece_solid(
        path.bezier,
        radius,
        path.name,
        path.course,
        length=path.length,
        tolerances=tolerances,
        check_curvature=check_curvature,
        strict=strict,
        method=method,
    )


def make_yarn_solids(
    paths: Sequence[YarnPath],
    radius: float,
    *,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    executor: Executor | None = None,
    progress: Progress | None = None,
    strict: bool = False,
    check_curvature: bool = True,
) -> list[YarnSolid]:
    """Build and check the solid of every course, in course order.

    The tubes' geometry is computed for all courses at once (numpy); each
    course's B-rep is built and checked as one task, through ``executor``
    when the work is large enough to repay starting workers
    (:func:`knitcad.parallel.map_tasks`).

    Parameters
    ----------
    paths : sequence of YarnPath
        The centrelines.
    radius : float
        R.
    tolerances : Tolerances
        ``tube_surface`` and the solid checks' tolerances.
    executor : Executor, optional
        Where the per-course tasks may run (default: this process).
    progress : callable, optional
        ``progress("solids", done, total)``.
    strict : bool
        Also run ``BOPAlgo_ArgumentAnalyzer`` on every solid.
    check_curvature : bool
        Reject centrelines bending tighter than R before building.

    Returns
    -------
    list of YarnSolid
        One per course.

    Raises
    ------
    YarnSolidError
        For the first course that fails, naming the stage.
    """
    beziers = [np.asarray(p.bezier, dtype=float) for p in paths]
    for p, bez in zip(paths, beziers, strict=True):
        _check_input(bez, radius, p.name, check_curvature)
    n = len(paths)
    if progress is not None:
        progress("solids", 0, n)
    tasks = [
        (p.name, p.course, bez, float(radius), p.length, tolerances, strict)
        for p, bez in zip(paths, beziers, strict=True)
    ]
    stitches = sum(p.n_stitches for p in paths)
    return map_tasks(
        executor,
        _solid_task,
        tasks,
        seconds=stitches * COSTS[Stage.SOLIDS].seconds,
        on_result=None if progress is None else (lambda k, total: progress("solids", k, total)),
    )

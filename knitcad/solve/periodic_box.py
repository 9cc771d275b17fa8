"""The box of a periodic cell, and the yarn pieces it holds, from the centrelines.

Pure numpy. A periodic fabric (:func:`knitcad.knit.assembly.assemble` with
``periodic=True``) repeats by ``px = n W`` along X and ``py = m C`` along Y.
Its cell is the box ``x0 <= x <= x0 + px``, ``y0 <= y <= y0 + py`` (Z
unbounded), which holds exactly the material of one repeat: each course over
one X period, cut where it leaves the box in Y, and the pieces of the
courses of the repeats above and below that reach into it.

Where the box sits:

* ``x0 = W / 2``, the centre plane of column 0. Every course crosses that
  plane once per period, at the apex of its head in column 0, and nothing
  else crosses it: the legs stay within about 0.27 W of their column
  boundary and the heads meet the plane only at their apex. The periodic
  relaxation keeps the tangent at every apex along X
  (:mod:`knitcad.solve.relax`), so the X cut is the yarn's exact circular
  section, lying on the plane: sweeping the course from one apex to the
  next gives the X faces with no boolean at all.
* ``y0`` is searched (:func:`choose_box`): among planes crossing every yarn
  at a slope of at least :data:`MIN_SLOPE` and keeping (1 + :data:`EDGE_CLEARANCE`) R
  clear of the yarn wherever it runs flatter (no grazing cut), whose cut faces
  stay :data:`EDGE_CLEARANCE` R clear of the X faces (no face touches a
  box edge, so no node needs two sets of constraints) and whose apex
  sections stay as clear of the Y faces, the one whose cuts lie farthest
  from every designed contact. At the paper's parameters that is
  0.385-0.46 C above a course's sinkers, midway up the legs between the
  sinker contacts and the leg-over-head contacts, 3.1-3.3 R from the
  nearest contact.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from ..errors import GeometryError
from ..geometry.centreline import YarnPath, course_name
from ..geometry.periodic import PeriodicBox, Periods
from ..geometry.spline import bernstein
from ..knit.assembly import APEX, FabricCentrelines

#: Smallest |dy/ds| of the yarn where a Y plane may cut it (sine of the angle
#: between the yarn and the plane): a flatter cut would make a long sliver.
MIN_SLOPE = 0.35
#: Least distance, in R, between a cut face and a box edge (the other pair of faces).
EDGE_CLEARANCE = 1.5
#: Candidate planes per course spacing in the search for y0.
Y_CANDIDATES = 200


def period_chain(path: YarnPath, periods: Periods) -> FloatArray:
    """Bezier segments of one course over one X period, apex of column 0 to the next: (16 n, 4, 3) float.

    The course is stored from its sinker at ``x = 0``; the chain starts at
    segment :data:`~knitcad.knit.assembly.APEX` (the apex of column 0) and
    continues with the period's first segments shifted by ``px``.
    """
    bez = path.bezier
    return np.concatenate([bez[APEX:], bez[:APEX] + periods.vector(1, 0)])


def _power(chain: FloatArray, axis: int) -> FloatArray:
    """Power-basis coefficients (s, 4) of one coordinate, lowest degree first."""
    b = chain[:, :, axis]
    return np.stack([b[:, 0], 3 * (b[:, 1] - b[:, 0]), 3 * (b[:, 2] - 2 * b[:, 1] + b[:, 0]),
                     b[:, 3] - 3 * b[:, 2] + 3 * b[:, 1] - b[:, 0]], axis=1)  # fmt: skip


def plane_crossings(chain: FloatArray, axis: int, value: float) -> FloatArray:
    """Chain parameters (segment + local t) where coordinate ``axis`` equals ``value``: sorted (k,) float.

    Exact roots of each segment's cubic, polished by Newton's method. Only
    the segments whose control points straddle ``value`` are solved: a
    Bezier segment lies in their convex hull, so no other can cross.
    """
    coef = _power(chain, axis)
    b = chain[:, :, axis]
    slack = 1e-9 * (1.0 + abs(value))
    straddle = np.flatnonzero((b.min(axis=1) <= value + slack) & (b.max(axis=1) >= value - slack))
    out = []
    for s in straddle.tolist():
        c = coef[s]
        roots = (
            np.roots([c[3], c[2], c[1], c[0] - value]) if abs(c[3]) > 1e-14 else np.roots([c[2], c[1], c[0] - value])
        )
        for r in roots:
            if abs(r.imag) > 1e-9 or not (-1e-12 <= r.real < 1.0 - 1e-12):
                continue
            t = float(min(max(r.real, 0.0), 1.0))
            for _ in range(3):
                f = c[0] + t * (c[1] + t * (c[2] + t * c[3])) - value
                d = c[1] + t * (2 * c[2] + 3 * t * c[3])
                if d != 0.0:
                    t -= f / d
            out.append(s + t)
    return np.unique(np.round(np.asarray(out, dtype=float), 13))


def chain_point(chain: FloatArray, u: float, order: int = 0) -> FloatArray:
    """Point (order 0) or derivative of the chain at parameter ``u``: (3,) float."""
    s = min(int(math.floor(u)), chain.shape[0] - 1)
    return np.asarray(bernstein(np.array([u - s]), order)[0] @ chain[s])


def sub_chain(chain: FloatArray, u0: float, u1: float) -> FloatArray:
    """The chain between parameters ``u0 < u1``, exactly (de Casteljau): (k, 4, 3) float."""
    s0, s1 = int(math.floor(u0)), min(int(math.ceil(u1)) - 1, chain.shape[0] - 1)
    segs = []
    for s in range(s0, s1 + 1):
        a = max(u0 - s, 0.0)
        b = min(u1 - s, 1.0)
        if b - a <= 1e-12:
            continue
        segs.append(_bezier_interval(chain[s], a, b))
    return np.asarray(segs)


def _bezier_interval(p: FloatArray, a: float, b: float) -> FloatArray:
    """The cubic Bezier (4, 3) restricted to local parameters [a, b]."""

    def split(q: FloatArray, t: float) -> tuple[FloatArray, FloatArray]:
        q01, q12, q23 = (1 - t) * q[0] + t * q[1], (1 - t) * q[1] + t * q[2], (1 - t) * q[2] + t * q[3]
        r0, r1 = (1 - t) * q01 + t * q12, (1 - t) * q12 + t * q23
        m = (1 - t) * r0 + t * r1
        return np.array([q[0], q01, r0, m]), np.array([m, r1, q23, q[3]])

    right = split(p, a)[1] if a > 0.0 else p
    if b >= 1.0:
        return right
    return split(right, (b - a) / (1.0 - a))[0]


@dataclass(frozen=True)
class CutPoint:
    """Where a Y face of the box cuts a course.

    Attributes
    ----------
    course : int
        The course cut.
    u : float
        Parameter on its period chain (:func:`period_chain`).
    point, tangent : (3,) float
        Centreline point (on the plane) and unit tangent there.
    plane : int
        ``k``: the plane ``y = y0 + k py`` (of the course as stored).
    """

    course: int
    u: float
    point: FloatArray
    tangent: FloatArray
    plane: int


@dataclass(frozen=True)
class BoxChoice:
    """The chosen cell box and how clear its cuts are.

    Attributes
    ----------
    box : PeriodicBox
        The box.
    cuts : tuple of CutPoint
        Every Y cut of every course.
    contact_clearance : float
        Least distance from a Y cut point to a designed contact point (or its translates).
    edge_clearance : float
        Least gap between a cut face and the other pair of box faces (the
        faces' extents from the centreline point, R / slope for a Y cut).
    min_slope : float
        Least |dy/ds| at a Y cut.
    """

    box: PeriodicBox
    cuts: tuple[CutPoint, ...]
    contact_clearance: float
    edge_clearance: float
    min_slope: float

    def as_dict(self) -> dict[str, float]:
        """Return the choice as report.json lists it."""
        return {
            "x0": self.box.x0,
            "y0": self.box.y0,
            "contact_clearance": self.contact_clearance,
            "edge_clearance": self.edge_clearance,
            "min_slope": self.min_slope,
            "y_cuts": len(self.cuts),
        }


def _y_cuts(chains: Sequence[FloatArray], periods: Periods, y0: float) -> list[CutPoint]:
    cuts = []
    for j, chain in enumerate(chains):
        ylo, yhi = chain[:, :, 1].min(), chain[:, :, 1].max()
        for k in range(math.floor((ylo - y0) / periods.y), math.ceil((yhi - y0) / periods.y) + 1):
            for u in plane_crossings(chain, 1, y0 + k * periods.y).tolist():
                d = chain_point(chain, u, 1)
                cuts.append(CutPoint(j, u, chain_point(chain, u), d / np.linalg.norm(d), k))
    return cuts


def _apex_sections(chains: Sequence[FloatArray]) -> FloatArray:
    """Centres of the X cuts (apexes), (m, 3)."""
    return np.array([c[0, 0] for c in chains])


def choose_box(fabric: FabricCentrelines, contact_points: FloatArray) -> BoxChoice:
    """Place the cell box (see the module notes).

    Parameters
    ----------
    fabric : FabricCentrelines
        A periodic fabric.
    contact_points : (c, 3) float
        Its designed contacts (:class:`~knitcad.solve.centreline_checks.ContactRecord` points).

    Returns
    -------
    BoxChoice
        The box and its clearances.

    Raises
    ------
    GeometryError
        The fabric is not periodic, a course crosses the X face other than
        at one apex, or no Y plane meets the conditions.
    """
    periods = fabric.periods
    if periods is None:
        raise GeometryError("a cell box needs a periodic fabric (build it with periodic=True)")
    p = fabric.params
    R, W, C = p.yarn_radius, p.wale_spacing, p.course_spacing
    x0 = 0.5 * W
    chains = [period_chain(c, periods) for c in fabric.courses]
    for j, chain in enumerate(chains):
        t0, t1 = chain_point(chain, 0.0, 1), chain_point(chain, float(chain.shape[0]), 1)
        tilt = max(np.linalg.norm(t0[1:]) / np.linalg.norm(t0), np.linalg.norm(t1[1:]) / np.linalg.norm(t1))
        if tilt > 1e-9:
            raise GeometryError(f"{course_name(j)}: the tangent at the apex of column 1 is not along X ({tilt:.2e})")
        # The chain runs from x0 to x0 + px: it may meet those planes only at its two ends.
        if plane_crossings(chain, 0, x0).size != 1 or plane_crossings(chain, 0, x0 + periods.x).size:
            raise GeometryError(f"{course_name(j)} crosses the plane x = {x0:g} (mod {periods.x:g}) away from its apex")
    # Translates of the contact points, so a cut near the box boundary sees the contacts beyond it.
    pts = np.asarray(contact_points, dtype=float).reshape(-1, 3)
    shifts = np.array([periods.vector(a, b) for a in (-1, 0, 1) for b in (-2, -1, 0, 1, 2)])
    contacts = (pts[None] + shifts[:, None]).reshape(-1, 3)
    apexes = _apex_sections(chains)
    # Where a yarn runs nearly flat in Y (sinkers, heads), a plane must keep
    # clear of its tube altogether: a cut there would graze the tube without
    # crossing its centreline.
    u = np.linspace(0.0, 1.0, 17)[:-1]
    flat_y = []
    for chain in chains:
        d = np.einsum("qj,sjd->sqd", bernstein(u, 1), chain).reshape(-1, 3)
        x = np.einsum("qj,sjd->sqd", bernstein(u, 0), chain).reshape(-1, 3)
        flat_y.append(x[np.abs(d[:, 1]) < MIN_SLOPE * np.linalg.norm(d, axis=1), 1])
    flats = np.concatenate(flat_y)
    best: BoxChoice | None = None
    for y0 in (np.arange(Y_CANDIDATES) * (C / Y_CANDIDATES)).tolist():
        cuts = _y_cuts(chains, periods, y0)
        if not cuts:
            continue
        if flats.size and min(_to_planes(y, y0, periods.y) for y in flats.tolist()) < (1.0 + EDGE_CLEARANCE) * R:
            continue
        slope = min(abs(c.tangent[1]) for c in cuts)
        if slope < MIN_SLOPE:
            continue
        # A Y cut face reaches R / slope from its centre along the yarn's
        # projection; an apex section R from its centre.
        edge = min(_to_planes(c.point[0], x0, periods.x) - R / abs(c.tangent[1]) for c in cuts)
        edge = min(edge, min(_to_planes(a[1], y0, periods.y) - R for a in apexes))
        if edge < EDGE_CLEARANCE * R:
            continue
        pts_cut = np.array([c.point for c in cuts])
        clear = float(np.min(np.linalg.norm(pts_cut[:, None] - contacts[None], axis=2))) if contacts.size else math.inf
        if best is None or clear > best.contact_clearance:
            best = BoxChoice(PeriodicBox(x0, y0, periods), tuple(cuts), clear, float(edge), float(slope))
    if best is None:
        raise GeometryError("no plane y = const cuts every yarn clear of the box edges")
    return best


def _to_planes(v: float, origin: float, period: float) -> float:
    """Distance from ``v`` to the nearest plane ``origin + k period``."""
    r = (v - origin) % period
    return float(min(r, period - r))


@dataclass(frozen=True)
class CentrelinePiece:
    """The centreline of one solid piece of a periodic cell, inside the box.

    Attributes
    ----------
    name : str
        ``course_02``; ``course_00_from_above`` (course 0 of the repeat
        above, its part inside the box); ``course_03_from_below``; with
        ``_p1``, ``_p2``, ... along the yarn when the box holds that part in
        several pieces.
    course : int
        The course of the repeat it belongs to.
    source : int
        ``0``: the course itself, ``-1``: from the repeat above, ``1``: from
        the repeat below (the piece is that part of the course as stored,
        translated by ``-source py``).
    u0, u1 : float
        Its interval on the course's period chain.
    bezier : (k, 4, 3) float
        The centreline in the box, cut exactly at the faces it ends on.
    start_face, end_face : str
        The face each end lies on: ``x0``, ``x1`` (``x = x0 + px``), ``y0``, ``y1``.
    """

    name: str
    course: int
    source: int
    u0: float
    u1: float
    bezier: FloatArray
    start_face: str
    end_face: str


def centreline_pieces(fabric: FabricCentrelines, box: PeriodicBox) -> tuple[CentrelinePiece, ...]:
    """Cut every course's period chain at the box's Y faces: the pieces of the cell, in course order."""
    periods = box.periods
    out: list[CentrelinePiece] = []
    for j, path in enumerate(fabric.courses):
        chain = period_chain(path, periods)
        cuts = sorted(c.u for c in _y_cuts([chain], periods, box.y0))
        bounds = [0.0, *cuts, float(chain.shape[0])]
        parts = []
        for a, b in zip(bounds[:-1], bounds[1:]):
            y = chain_point(chain, 0.5 * (a + b))[1]
            k = math.floor((y - box.y0) / periods.y)
            parts.append((a, b, int(k)))
        for k in sorted({p[2] for p in parts}, key=lambda v: (v != 0, v)):
            mine = [p for p in parts if p[2] == k]
            for n, (a, b, _) in enumerate(mine, start=1):
                out.append(
                    CentrelinePiece(
                        name=piece_name(j, k, n, len(mine)),
                        course=j,
                        source=k,
                        u0=a,
                        u1=b,
                        bezier=sub_chain(chain, a, b) + periods.vector(0, -k),
                        start_face=_face(chain, a, box, k),
                        end_face=_face(chain, b, box, k),
                    )
                )
    return tuple(out)


def _face(chain: FloatArray, u: float, box: PeriodicBox, k: int) -> str:
    """The box face an end of a piece (parameter ``u``, part ``k``) lies on."""
    if u == 0.0:
        return "x0"
    if u == float(chain.shape[0]):
        return "x1"
    y = chain_point(chain, u)[1] - k * box.periods.y
    return "y0" if abs(y - box.y0) < abs(y - box.y0 - box.periods.y) else "y1"


def piece_name(course: int, source: int, index: int, count: int) -> str:
    """The name of a cell's piece (see :class:`CentrelinePiece`).

    ``source`` 0, -1 (from the repeat above) or 1 (from below); ``index``
    1-based along the yarn of ``count`` pieces of that course and source.
    """
    if source not in (-1, 0, 1):
        raise GeometryError(f"{course_name(course)}: a piece {source} repeats away cannot be in the cell")
    suffix = {0: "", -1: "_from_above", 1: "_from_below"}[source]
    return course_name(course) + suffix + (f"_p{index}" if count > 1 else "")

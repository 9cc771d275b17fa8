"""Fabric assembly: mirror and translate cells into one centreline per course.

Pure numpy. For every pattern row ``j`` the course's Catmull-Rom control
polygon is, column by column,

    S, l2, l3, l4, l5, h2, h3, h4, A, h4', h3', h2', l5', l4', l3', l2'

(16 nodes, 16 segments per stitch): the sinker ``S`` and legs ``l2..l5`` of
stitch ``(i, j)`` from its cell, the head ``h2..h4`` and apex ``A`` of stitch
``(i, j)`` from the cell of the stitch above it (which holds that head), then
the right half, mirrored in the column's centre plane ``x = (i + 1/2) W``.
The course ends on the sinker at ``x = n W`` and starts on the one at
``x = 0``; the two phantom end points are the cells' exterior links (so the
yarn leaves each edge along the X axis).

Edges, as chosen here and documented in the README:

* first and last columns: the yarn ends on the column boundary at the sinker
  node (x = 0 and x = n W), tangent along X, as if the fabric went on;
* bottom row: its legs pass through no head (the cells below are not built);
* top row: its heads hold no loop; they lie as if a stitch of the same kind
  were pulled through them (a virtual row above, copy of the top row).

A *periodic* fabric (``assemble(..., periodic=True)``) has none of these
edges: the pattern is one repeat, the unit cells' contexts wrap around, and each
course is exactly one X period of an endless yarn.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._types import FloatArray, IntArray
from ..geometry.centreline import YarnPath, course_name
from ..geometry.periodic import Periods
from ..params import FabricParams
from .pattern import Pattern
from .unit_cells import ALL_CONTEXTS, UnitCellNodes, placement, unit_cell_map

#: Control nodes (and segments) per stitch in a course polygon.
NODES_PER_STITCH = 16
#: Index of node kinds within one stitch's 16 nodes.
SINKER, NECK_LEFT, APEX, NECK_RIGHT = 0, 4, 8, 12


@dataclass(frozen=True)
class UnitCellSet:
    """Control points of the eight purl-centred cells (index = UnitCellContext.index)."""

    params: FabricParams
    nodes: tuple[UnitCellNodes, ...]
    optimized: bool = False

    def __post_init__(self) -> None:
        if len(self.nodes) != 8:
            raise ValueError(f"a UnitCellSet needs 8 cells, got {len(self.nodes)}")


def initial_unit_cells(params: FabricParams) -> UnitCellSet:
    """The un-optimized cells, straight from the coefficient tables."""
    nodes = []
    for ctx in ALL_CONTEXTS:
        m = unit_cell_map(ctx, params)
        nodes.append(m.nodes(m.x0))
    return UnitCellSet(params=params, nodes=tuple(nodes), optimized=False)


def _flip(points: FloatArray, z_sign: int, dx: float, dy: float) -> FloatArray:
    out = np.array(points, dtype=float)
    out[:, 2] *= z_sign
    out[:, 0] += dx
    out[:, 1] += dy
    return out


def _mirror_x(points: FloatArray, plane_x: float) -> FloatArray:
    out = np.array(points, dtype=float)
    out[:, 0] = 2.0 * plane_x - out[:, 0]
    return out


def course_polygon(pattern: Pattern, cells: UnitCellSet, j: int, periodic: bool = False) -> FloatArray:
    """Catmull-Rom control polygon of course ``j``: (16 n + 3, 3) float.

    ``periodic``: the unit cells' contexts wrap around (:func:`~knitcad.knit.unit_cells.placement`),
    and the three nodes beyond the stitches (the phantom before the first
    sinker, the end sinker and the phantom after it) are the period's own
    nodes shifted by ``n W``: the curve at ``x + n W`` is the curve at ``x``.
    """
    p = cells.params
    W, C = p.wale_spacing, p.course_spacing
    rows: list[FloatArray] = []
    for i in range(pattern.n_cols):
        legs_at = placement(pattern, i, j, periodic)
        head_at = placement(pattern, i, j + 1, periodic)
        leg = cells.nodes[legs_at.context.index].leg
        head = cells.nodes[head_at.context.index].head
        leg_w = _flip(leg, legs_at.z_sign, i * W, j * C)  # leg nodes 0..6
        head_w = _flip(head, head_at.z_sign, i * W, j * C)  # head nodes 0..6
        left = np.concatenate([leg_w[1:6], head_w[2:6]])  # S l2..l5 h2..h4 A
        right = _mirror_x(left[1:8][::-1], (i + 0.5) * W)  # h4'..l2'
        rows += [left, right]
    interior = np.concatenate(rows)
    if periodic:
        return _wrap_period(interior, pattern.n_cols * W)
    end_sinker = _mirror_x(rows[-2][0:1], (pattern.n_cols - 0.5) * W)
    # Phantom end points: the cells' exterior link (the node next to the end
    # sinker mirrored in the sinker's plane), so each end leaves along X.
    first_phantom = _mirror_x(interior[1:2], 0.0)
    end_phantom = _mirror_x(interior[-1:], pattern.n_cols * W)
    return np.concatenate([first_phantom, *rows, end_sinker, end_phantom])


@dataclass(frozen=True)
class FabricCentrelines:
    """Assembled centrelines: one :class:`YarnPath` per pattern row."""

    pattern: Pattern
    params: FabricParams
    courses: tuple[YarnPath, ...]
    cells: UnitCellSet | None = field(default=None, repr=False)
    #: The lattice of a periodic fabric (one repeat of n columns by m rows,
    #: each course one X period long); None for a fabric with free edges.
    periods: Periods | None = None

    @property
    def periodic(self) -> bool:
        """Whether the fabric is one repeat of a fabric that tiles the plane."""
        return self.periods is not None

    @property
    def polygons(self) -> tuple[FloatArray, ...]:
        """Per-course Catmull-Rom control polygons, each (16 n + 3, 3) float."""
        return tuple(c.control_points for c in self.courses)

    def with_polygons(self, polygons: list[FloatArray]) -> FabricCentrelines:
        """Return a copy whose courses have new control polygons (same order and shapes)."""
        courses = tuple(
            YarnPath(name=c.name, course=c.course, control_points=poly, stitch_breaks=c.stitch_breaks)
            for c, poly in zip(self.courses, polygons)
        )
        return FabricCentrelines(
            pattern=self.pattern, params=self.params, courses=courses, cells=self.cells, periods=self.periods
        )


def stitch_breaks(n_cols: int) -> IntArray:
    """Return the segment index where each stitch column begins, and the end: (n_cols + 1,) int."""
    return np.arange(n_cols + 1) * NODES_PER_STITCH


def assemble(pattern: Pattern, cells: UnitCellSet, periodic: bool = False) -> FabricCentrelines:
    """Mirror and translate the cells into one centreline per course.

    ``periodic``: the pattern is one repeat of a fabric that tiles the plane
    (periods ``n W`` and ``m C``); every course is one X period long, from
    the sinker at ``x = 0`` to the one at ``x = n W``.
    """
    breaks = stitch_breaks(pattern.n_cols)
    courses = tuple(
        YarnPath(
            name=course_name(j),
            course=j,
            control_points=course_polygon(pattern, cells, j, periodic),
            stitch_breaks=breaks,
        )
        for j in range(pattern.n_rows)
    )
    p = cells.params
    periods = Periods(pattern.n_cols * p.wale_spacing, pattern.n_rows * p.course_spacing) if periodic else None
    return FabricCentrelines(pattern=pattern, params=cells.params, courses=courses, cells=cells, periods=periods)


def tiling(fabric: FabricCentrelines, tiles: int = 3) -> FabricCentrelines:
    """The centrelines of a ``tiles`` x ``tiles`` tiling of a periodic fabric, as continuous yarns.

    Each course ``j`` of the repeat, in each row of repeats ``b`` from
    ``-(tiles // 2)``, becomes one yarn over ``tiles`` X periods (its period
    repeated, so the yarn runs through every cell face as the periodic curve
    does), named ``course_02@-1`` (course 2 of the repeat below). The result
    has free edges (``periods`` None): it is a patch of the infinite fabric.

    Raises
    ------
    ValueError
        The fabric is not periodic.
    """
    periods = fabric.periods
    if periods is None:
        raise ValueError("only a periodic fabric tiles")
    first = -(tiles // 2)
    courses: list[YarnPath] = []
    for b in range(first, first + tiles):
        for j, c in enumerate(fabric.courses):
            cp = _over_periods(c.control_points, periods, first, tiles, b)
            courses.append(
                YarnPath(f"{course_name(j)}@{b}", len(courses), cp, stitch_breaks(fabric.pattern.n_cols * tiles))
            )
    rows = [row * tiles for row in fabric.pattern.rows] * tiles
    return FabricCentrelines(pattern=Pattern(tuple(rows)), params=fabric.params, courses=tuple(courses))


def _over_periods(poly: FloatArray, periods: Periods, first: int, count: int, b: int) -> FloatArray:
    """A periodic course's control polygon (k, 3) over ``count`` X periods from period ``first``, ``b`` Y periods up.

    The polygon holds one period between a node before its start and two
    after its end (:func:`course_polygon`); the result keeps that layout.
    """
    inner = poly[1:-2]
    parts = [inner + periods.vector(a, b) for a in range(first, first + count)]
    return np.concatenate([poly[:1] + periods.vector(first, b), *parts, poly[1:3] + periods.vector(first + count, b)])


def _periodic_fabric(pattern: Pattern, fabric: FabricCentrelines, polygons: list[FloatArray]) -> FabricCentrelines:
    """A periodic fabric of ``pattern`` (one repeat) with the given course polygons and ``fabric``'s parameters."""
    p = fabric.params
    breaks = stitch_breaks(pattern.n_cols)
    courses = tuple(YarnPath(course_name(j), j, poly, breaks) for j, poly in enumerate(polygons))
    periods = Periods(pattern.n_cols * p.wale_spacing, pattern.n_rows * p.course_spacing)
    return FabricCentrelines(pattern=pattern, params=p, courses=courses, cells=fabric.cells, periods=periods)


def repeat_periodic(fabric: FabricCentrelines, nx: int, ny: int) -> FabricCentrelines:
    """The periodic fabric whose repeat is ``fabric``'s repeated ``nx`` x ``ny`` times: the same centrelines.

    Course ``j + b m`` is course ``j`` translated by ``b`` Y periods, its
    period repeated ``nx`` times along X (node layout as :func:`course_polygon`
    gives the larger repeat).

    Raises
    ------
    ValueError
        The fabric is not periodic.
    """
    periods = fabric.periods
    if periods is None:
        raise ValueError("only a periodic fabric repeats")
    polygons = []
    for b in range(ny):
        for poly in fabric.polygons:
            polygons.append(_over_periods(poly, periods, 0, nx, b))
    return _periodic_fabric(fabric.pattern.repeated(nx, ny), fabric, polygons)


def periodic_part(fabric: FabricCentrelines, pattern: Pattern) -> FabricCentrelines:
    """The periodic fabric of ``pattern``, a smaller repeat, cut from ``fabric``: its first columns and rows.

    The inverse of :func:`repeat_periodic` where ``fabric`` does repeat
    ``pattern`` (the caller checks that it does, e.g. by repeating the part back).
    """
    n = pattern.n_cols
    period = n * fabric.params.wale_spacing
    polygons = [_wrap_period(poly[1 : 1 + NODES_PER_STITCH * n], period) for poly in fabric.polygons[: pattern.n_rows]]
    return _periodic_fabric(pattern, fabric, polygons)


def _wrap_period(interior: FloatArray, period: float) -> FloatArray:
    """One X period's nodes (k, 3) with the node before it and the two after it, as a periodic course holds them."""
    shift = np.array([period, 0.0, 0.0])
    return np.concatenate([interior[-1:] - shift, interior, interior[:2] + shift])

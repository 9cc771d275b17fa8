"""The O-grid cross-section of a yarn: the unit disc meshed with quadrilaterals.

A square core of ``(N/4) x (N/4)`` cells, its sides bulged a little outward
and its interior filled by transfinite (Coons) interpolation, surrounded by
``layers`` rings of ``N`` cells out to the circle (``N = around``, a multiple
of 4, at least 8). The core size, the bulge, the spacing along the core sides
and the number of rings are chosen by a small search (:func:`section_layout`)
that maximizes the smallest corner scaled Jacobian over the square root of
the largest aspect ratio and the fourth root of the quad-area ratio.

For quadratic elements (``order=2``) the same grid is refined once: mid-edge
nodes of the ring edges on the circle lie on the circle at the arc midpoints,
so the discrete boundary deviates from the circle by about 0.0008 R at 8
around (0.0006 mm at R = 0.75 mm) instead of the polygon's R (1 - cos(pi/N)).

Coordinates are of the unit disc; the extrusion scales them by the yarn radius.
Pure numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .._types import FloatArray
from ..errors import ParameterError
from .element_types import check_around

__all__ = [
    "SectionLayout",
    "SectionMesh",
    "quad4_shape",
    "quad8_shape",
    "section_layout",
    "section_mesh",
    "section_properties",
]


@dataclass(frozen=True)
class SectionLayout:
    """The shape parameters of an O-grid (unit disc).

    Attributes
    ----------
    around : int
        Element edges on the circle.
    layers : int
        Rings of cells between the core and the circle.
    core : float
        Half-width of the core square (before the bulge).
    bulge : float
        Blend of the core sides toward the circle through the core corners (0..1).
    tan_blend : float
        Blend of the core-side spacing from uniform (0) to equal-angle (1).
    """

    around: int
    layers: int
    core: float
    bulge: float
    tan_blend: float


@dataclass(frozen=True, eq=False)
class SectionMesh:
    """O-grid of the unit disc.

    Attributes
    ----------
    layout : SectionLayout
        The layout it was built from.
    order : int
        1 (corner nodes only) or 2 (with mid-edge nodes).
    xy : (p, 2) float
        Node coordinates.
    quads : (q, 4) int
        Corner nodes of each quad, counter-clockwise (seen from +T).
    mid : (q, 4) int
        Mid-edge nodes of edges 01, 12, 23, 30 (order 2), else -1.
    outer : (b,) int
        The cells whose edge 1-2 lies on the circle (one per edge around).
    corner_nodes : (c,) int
        Sorted indices of the nodes that are cell corners.
    """

    layout: SectionLayout
    order: int
    xy: FloatArray
    quads: np.ndarray
    mid: np.ndarray
    outer: np.ndarray
    corner_nodes: np.ndarray

    @property
    def n_nodes(self) -> int:
        """Number of section nodes."""
        return int(self.xy.shape[0])

    @property
    def circle_nodes(self) -> np.ndarray:
        """Sorted indices of the nodes on the unit circle."""
        return np.flatnonzero(np.abs(np.hypot(self.xy[:, 0], self.xy[:, 1]) - 1.0) < 1e-12)


def _grid(layout: SectionLayout, refine: int) -> tuple[FloatArray, np.ndarray, np.ndarray]:
    """Points of the structured O-grid; ``refine`` 1 = corners, 2 = with mid-edge points.

    Returns the points (p, 2), the core index grid (rn + 1, rn + 1) and the
    ring index grid (r m + 1, r N), ring row 0 being the core boundary.
    """
    n_around, m = layout.around, layout.layers
    a, beta, w = layout.core, layout.bulge, layout.tan_blend
    n = n_around // 4
    rn, rN = refine * n, refine * n_around
    # Core boundary, counter-clockwise from the corner at -45 degrees:
    # sides 0 = right (x = +a), 1 = top, 2 = left, 3 = bottom.
    t = np.arange(rN)
    side = t // rn
    u = (t % rn) / rn
    c = (1 - w) * (2 * u - 1) + w * np.tan((u - 0.5) * (math.pi / 2))
    ang = side * (math.pi / 2)
    sq = a * np.stack([np.cos(ang) - c * np.sin(ang), np.sin(ang) + c * np.cos(ang)], axis=1)
    circ = sq / np.linalg.norm(sq, axis=1, keepdims=True) * (a * math.sqrt(2.0))
    boundary = (1 - beta) * sq + beta * circ  # (rN, 2)
    k = t % rn
    ij = np.select(
        [side[:, None] == 0, side[:, None] == 1, side[:, None] == 2],
        [
            np.stack([np.full_like(k, rn), k], 1),
            np.stack([rn - k, np.full_like(k, rn)], 1),
            np.stack([np.zeros_like(k), rn - k], 1),
        ],
        np.stack([k, np.zeros_like(k)], 1),
    )
    edge = {(int(i), int(j)): boundary[q] for q, (i, j) in enumerate(ij)}
    pts: list[FloatArray] = []
    core = np.empty((rn + 1, rn + 1), dtype=np.int64)
    for j in range(rn + 1):
        for i in range(rn + 1):
            if (i, j) in edge:
                p = edge[(i, j)]
            else:  # Coons patch of the four core sides
                s, v = i / rn, j / rn
                p = (
                    (1 - s) * edge[(0, j)]
                    + s * edge[(rn, j)]
                    + (1 - v) * edge[(i, 0)]
                    + v * edge[(i, rn)]
                    - (
                        (1 - s) * (1 - v) * edge[(0, 0)]
                        + s * (1 - v) * edge[(rn, 0)]
                        + (1 - s) * v * edge[(0, rn)]
                        + s * v * edge[(rn, rn)]
                    )
                )
            core[i, j] = len(pts)
            pts.append(p)
    ring = np.empty((refine * m + 1, rN), dtype=np.int64)
    ring[0] = core[ij[:, 0], ij[:, 1]]
    theta = -math.pi / 4 + 2 * math.pi * t / rN
    circle = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    for q in range(1, refine * m + 1):
        f = q / (refine * m)
        ring[q] = len(pts) + np.arange(rN)
        pts.extend((1 - f) * boundary + f * circle)
    return np.array(pts), core, ring


def _quad_shape_stats(p: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Per quad (q, 4, 2): min corner scaled Jacobian, edge aspect ratio and area."""
    e_next = np.roll(p, -1, axis=1) - p
    e_prev = np.roll(p, 1, axis=1) - p
    cross = e_next[..., 0] * e_prev[..., 1] - e_next[..., 1] * e_prev[..., 0]
    ln = np.linalg.norm(e_next, axis=-1)
    lp = np.linalg.norm(e_prev, axis=-1)
    sj = (cross / (ln * lp)).min(axis=1)
    area = 0.5 * np.sum(p[..., 0] * np.roll(p[..., 1], -1, 1) - np.roll(p[..., 0], -1, 1) * p[..., 1], axis=1)
    return sj, ln.max(axis=1) / ln.min(axis=1), area


def _build(layout: SectionLayout, order: int) -> SectionMesh:
    r = 2 if order == 2 else 1
    pts, core, ring = _grid(layout, r)
    n, m, rN = layout.around // 4, layout.layers, r * layout.around
    quads, mids, outer = [], [], []
    for j in range(n):
        for i in range(n):
            i0, j0 = r * i, r * j
            quads.append([core[i0, j0], core[i0 + r, j0], core[i0 + r, j0 + r], core[i0, j0 + r]])
            if r == 2:
                mids.append([core[i0 + 1, j0], core[i0 + 2, j0 + 1], core[i0 + 1, j0 + 2], core[i0, j0 + 1]])
    for k in range(m):
        for q in range(layout.around):
            k0, t0, t1 = r * k, (r * q) % rN, (r * q + r) % rN
            # inner t0 -> outer t0 -> outer t1 -> inner t1: counter-clockwise, edge 1-2 outward.
            quads.append([ring[k0, t0], ring[k0 + r, t0], ring[k0 + r, t1], ring[k0, t1]])
            if r == 2:
                tm = (r * q + 1) % rN
                mids.append([ring[k0 + 1, t0], ring[k0 + 2, tm], ring[k0 + 1, t1], ring[k0, tm]])
            if k == m - 1:
                outer.append(len(quads) - 1)
    quad_arr = np.array(quads, dtype=np.int64)
    mid = np.array(mids, dtype=np.int64) if r == 2 else np.full_like(quad_arr, -1)
    if r == 2:  # drop the quad centres of the refined grid, which no element uses
        used = np.unique(np.concatenate([quad_arr.ravel(), mid.ravel()]))
        remap = np.full(pts.shape[0], -1, dtype=np.int64)
        remap[used] = np.arange(used.size)
        pts, quad_arr, mid = pts[used], remap[quad_arr], remap[mid]
    return SectionMesh(
        layout=layout,
        order=order,
        xy=pts,
        quads=quad_arr,
        mid=mid,
        outer=np.array(outer, dtype=np.int64),
        corner_nodes=np.unique(quad_arr),
    )


@lru_cache(maxsize=32)
def section_layout(around: int, layers: int | None = None) -> SectionLayout:
    """Return the best-shaped O-grid layout with ``around`` edges on the circle.

    Parameters
    ----------
    around : int
        Element edges on the circle (multiple of 4, >= 8).
    layers : int, optional
        Number of rings (default: searched over 1 .. max(1, around // 6)).

    Returns
    -------
    SectionLayout
        The layout maximizing min scaled Jacobian / sqrt(max aspect ratio) /
        (max area / min area)^(1/4) among those with a scaled Jacobian above 0.2.

    Raises
    ------
    ParameterError
        ``around`` is not a multiple of 4 of at least 8, or ``layers`` < 1.
    """
    check_around(around)
    if layers is not None and layers < 1:
        raise ParameterError(f"layers must be at least 1, got {layers!r}")
    best: tuple[float, SectionLayout] | None = None
    for m in [layers] if layers else range(1, max(1, around // 6) + 1):
        for a in np.linspace(0.30, 0.65, 15):
            for beta in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6):
                for w in (0.0, 0.25, 0.5, 0.75, 1.0):
                    lay = SectionLayout(around, m, float(a), beta, w)
                    s = _build(lay, 1)
                    sj, ar, area = _quad_shape_stats(s.xy[s.quads])
                    if sj.min() <= 0.2 or area.min() <= 0:
                        continue
                    score = sj.min() / math.sqrt(ar.max()) / (area.max() / area.min()) ** 0.25
                    if best is None or score > best[0]:
                        best = (float(score), lay)
    if best is None:  # pragma: no cover - every around >= 8 has one
        raise ParameterError(f"no valid O-grid layout with {around} elements around")
    return best[1]


def section_mesh(around: int, order: int = 1, layers: int | None = None) -> SectionMesh:
    """Return the O-grid of the unit disc (see the module docstring).

    Parameters
    ----------
    around : int
        Element edges on the circle (multiple of 4, >= 8).
    order : int
        1 for 8-node hexahedra, 2 for 20-node ones (mid-edge nodes).
    layers : int, optional
        Number of rings (default chosen by :func:`section_layout`).

    Raises
    ------
    ParameterError
        Bad ``around``, ``order`` or ``layers``.
    """
    if order not in (1, 2):
        raise ParameterError(f"order must be 1 or 2, got {order!r}")
    return _build(section_layout(around, layers), order)


def quad4_shape(xi: float, eta: float) -> tuple[FloatArray, FloatArray]:
    """Bilinear quad shape functions (4,) and their derivatives (2, 4) at (xi, eta)."""
    n = 0.25 * np.array([(1 - xi) * (1 - eta), (1 + xi) * (1 - eta), (1 + xi) * (1 + eta), (1 - xi) * (1 + eta)])
    dn = 0.25 * np.array([[-(1 - eta), 1 - eta, 1 + eta, -(1 + eta)], [-(1 - xi), -(1 + xi), 1 + xi, 1 - xi]])
    return n, dn


def quad8_shape(xi: float, eta: float) -> tuple[FloatArray, FloatArray]:
    """Serendipity quad (corners 0-3, then mid-edges 01, 12, 23, 30): values (8,), derivatives (2, 8)."""
    corners = ((-1, -1), (1, -1), (1, 1), (-1, 1))
    n = np.empty(8)
    dn = np.empty((2, 8))
    for i, (a, b) in enumerate(corners):
        n[i] = 0.25 * (1 + a * xi) * (1 + b * eta) * (a * xi + b * eta - 1)
        dn[0, i] = 0.25 * a * (1 + b * eta) * (2 * a * xi + b * eta)
        dn[1, i] = 0.25 * b * (1 + a * xi) * (a * xi + 2 * b * eta)
    n[4], dn[:, 4] = 0.5 * (1 - xi * xi) * (1 - eta), (-xi * (1 - eta), -0.5 * (1 - xi * xi))
    n[5], dn[:, 5] = 0.5 * (1 + xi) * (1 - eta * eta), (0.5 * (1 - eta * eta), -(1 + xi) * eta)
    n[6], dn[:, 6] = 0.5 * (1 - xi * xi) * (1 + eta), (-xi * (1 + eta), 0.5 * (1 - xi * xi))
    n[7], dn[:, 7] = 0.5 * (1 - xi) * (1 - eta * eta), (-0.5 * (1 - eta * eta), -(1 - xi) * eta)
    return n, dn


def section_properties(section: SectionMesh) -> tuple[float, float]:
    """Area and second moment of area (about a diameter) of the discrete unit section.

    Integrated with the quads' own shape functions (4 x 4 Gauss points): the
    polygon for ``order`` 1, the curved serendipity cells for ``order`` 2.
    The circle's values are pi and pi / 4.
    """
    g, wg = np.polynomial.legendre.leggauss(4)
    conn = np.concatenate([section.quads, section.mid], axis=1) if section.order == 2 else section.quads
    x = section.xy[conn]  # (q, k, 2)
    area = inertia = 0.0
    for a, wa in zip(g, wg):
        for b, wb in zip(g, wg):
            n, dn = quad8_shape(a, b) if section.order == 2 else quad4_shape(a, b)
            jac = np.einsum("ak,qkd->qad", dn, x)
            det = jac[:, 0, 0] * jac[:, 1, 1] - jac[:, 0, 1] * jac[:, 1, 0]
            p = np.einsum("k,qkd->qd", n, x)
            area += float(np.sum(wa * wb * det))
            inertia += float(np.sum(wa * wb * det * 0.5 * (p[:, 0] ** 2 + p[:, 1] ** 2)))
    return area, inertia

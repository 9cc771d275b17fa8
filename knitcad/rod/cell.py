"""The periodic cell as rod unknowns: control points and lattice, and the yarns around it.

Pure numpy and scipy. The unknown vector ``z`` holds, course by course, the
control points of one X period (``P[1..S]`` of the course polygon, S
segments a period) and then the lattice ``(L1x, L1y, L2x, L2y)``: the fabric
repeats by P1 = (L1x, L1y, 0) (along the courses) and P2 = (L2x, L2y, 0).
Every other control point is a translate: the polygon's wrap-around nodes
(``P[0] = P[S] - P1``, ``P[S+1..S+2] = P[1..2] + P1``) and the copies of the
courses around the cell, ``P + kx P1 + ky P2``. So every node is a linear
function of ``z``, ``nodes = A z`` (:attr:`RodCell.matrix`), and the images
follow the lattice as it changes (the periodic images of
:mod:`knitcad.geometry.periodic`, here with a general lattice and the full
lattice around the cell: the contact term counts each pair from both sides).

Around the cell each course is laid, for every row shift ``ky`` in
``[-Ky, Ky]``, as one long curve over the periods ``kx`` in ``[-Kx, Kx]``
(as :func:`knitcad.knit.assembly.tiling` lays them): a closest point never
runs off the end of a piece, and the yarn's contact with itself (a course
meeting its own next stitch) is a contact along one curve. The active
segments, whose energy counts, are the central period of each course's
``ky = 0`` curve. ``Kx``, ``Ky`` are chosen from the current lattice and
shape (:func:`image_extent`) and re-chosen as the lattice changes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .._types import FloatArray, IntArray

#: Index of the lattice components in the tail of ``z``.
L1X, L1Y, L2X, L2Y = 0, 1, 2, 3


@dataclass(frozen=True)
class RodCell:
    """The node map of a periodic cell and its surroundings.

    Attributes
    ----------
    n_courses : int
        Courses m of the repeat.
    n_segments : int
        Segments S per course and period.
    extent : (int, int)
        ``(Kx, Ky)``: periods laid either side of the cell.
    matrix : scipy.sparse.csr_matrix
        (3 N, n_z): every node coordinate as a linear function of ``z``.
    window : (n_seg, 4) int
        Node indices of every segment of every piece.
    yarn : (n_seg,) int
        One id per infinite yarn (course and row shift).
    pos : (n_seg,) float
        Segment index along its piece (the same yarn's positions).
    active : (n_seg,) bool
        The cell's own segments.
    active_segments : (m S,) int
        Indices of the active segments, course by course, in the course's order.
    """

    n_courses: int
    n_segments: int
    extent: tuple[int, int]
    matrix: sp.csr_matrix
    window: IntArray
    yarn: IntArray
    pos: FloatArray
    active: np.ndarray
    active_segments: IntArray

    @property
    def n_z(self) -> int:
        """Length of the unknown vector."""
        return int(self.matrix.shape[1])

    def nodes(self, z: FloatArray) -> FloatArray:
        """Every node, (N, 3) float."""
        return np.asarray(self.matrix @ z).reshape(-1, 3)


def pack(polygons: list[FloatArray] | tuple[FloatArray, ...], lattice: FloatArray) -> FloatArray:
    """``z`` from course polygons (each (S + 3, 3), the layout of :func:`~knitcad.knit.assembly.course_polygon`) and the lattice (4,)."""
    parts = [np.asarray(p, dtype=float)[1:-2].reshape(-1) for p in polygons]
    return np.concatenate([*parts, np.asarray(lattice, dtype=float)])


def unpack(z: FloatArray, n_courses: int, n_segments: int) -> tuple[list[FloatArray], FloatArray]:
    """Course polygons ((S + 3, 3) each, wrap-around nodes included) and the lattice (4,) of ``z``."""
    S = n_segments
    lat = np.asarray(z[3 * S * n_courses :], dtype=float)
    p1 = np.array([lat[L1X], lat[L1Y], 0.0])
    polys = []
    for j in range(n_courses):
        inner = np.asarray(z[3 * S * j : 3 * S * (j + 1)]).reshape(S, 3)
        polys.append(np.concatenate([inner[-1:] - p1, inner, inner[:2] + p1]))
    return polys, lat


def image_extent(z: FloatArray, n_courses: int, n_segments: int, reach: float) -> tuple[int, int]:
    """``(Kx, Ky)``: enough periods either side that every part of a yarn within ``reach`` of the cell is laid.

    The cell's curves lie within the box of their control polygons widened
    by a quarter of the longest polygon edge (a Catmull-Rom segment
    overshoots its chord by less); a translate ``kx P1 + ky P2`` can come
    within ``reach`` only if its box does.
    """
    polys, lat = unpack(z, n_courses, n_segments)
    pts = np.concatenate(polys)
    edge = max(float(np.linalg.norm(np.diff(p, axis=0), axis=1).max()) for p in polys)
    size = pts.max(axis=0) - pts.min(axis=0) + 0.5 * edge
    Ky = math.ceil((size[1] + reach) / abs(lat[L2Y]))
    Kx = math.ceil((size[0] + reach + Ky * abs(lat[L2X])) / abs(lat[L1X]))
    return max(Kx, 1), max(Ky, 1)


def rod_cell(n_courses: int, n_segments: int, extent: tuple[int, int]) -> RodCell:
    """The node map of ``n_courses`` courses of ``n_segments`` segments with ``extent`` = (Kx, Ky) periods around.

    Piece (j, ky) holds ``(2 Kx + 1) S + 3`` nodes: ``P[S] + (-Kx - 1) P1``,
    then ``P[1 + i] + kx P1`` for kx = -Kx..Kx, then ``P[1..2] + (Kx + 1) P1``,
    all shifted by ``ky P2``.
    """
    S, m = n_segments, n_courses
    Kx, Ky = extent
    base = 3 * S * m
    n_per = (2 * Kx + 1) * S + 3
    rows: list[IntArray] = []
    cols: list[IntArray] = []
    vals: list[FloatArray] = []
    windows, yarns, poss, actives = [], [], [], []
    active_segments = np.empty(m * S, dtype=np.int64)
    node0 = 0
    seg0 = 0
    for j in range(m):
        for ky in range(-Ky, Ky + 1):
            # Source node index i (0..S-1, meaning P[1 + i]) and period a of each piece node.
            src = np.concatenate([[S - 1], np.tile(np.arange(S), 2 * Kx + 1), [0, 1]])
            per = np.concatenate([[-Kx - 1], np.repeat(np.arange(-Kx, Kx + 1), S), [Kx + 1, Kx + 1]])
            nodes = node0 + np.arange(n_per)
            for d in range(3):
                r = 3 * nodes + d
                rows.append(r)
                cols.append(3 * (S * j + src) + d)
                vals.append(np.ones(n_per))
                if d < 2:
                    # x: a L1x + ky L2x; y: a L1y + ky L2y.
                    c1, c2 = (L1X, L2X) if d == 0 else (L1Y, L2Y)
                    nz = per != 0
                    rows.append(r[nz])
                    cols.append(np.full(int(nz.sum()), base + c1))
                    vals.append(per[nz].astype(float))
                    if ky != 0:
                        rows.append(r)
                        cols.append(np.full(n_per, base + c2))
                        vals.append(np.full(n_per, float(ky)))
            n_seg = n_per - 3
            windows.append(node0 + np.arange(n_seg)[:, None] + np.arange(4)[None, :])
            yarns.append(np.full(n_seg, j + m * (ky + Ky)))
            poss.append(np.arange(n_seg, dtype=float))
            act = np.zeros(n_seg, dtype=bool)
            if ky == 0:
                act[Kx * S : (Kx + 1) * S] = True
                active_segments[j * S : (j + 1) * S] = seg0 + Kx * S + np.arange(S)
            actives.append(act)
            node0 += n_per
            seg0 += n_seg
    matrix = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(3 * node0, base + 4)
    )
    return RodCell(
        n_courses=m,
        n_segments=S,
        extent=(Kx, Ky),
        matrix=matrix,
        window=np.concatenate(windows).astype(np.int64),
        yarn=np.concatenate(yarns).astype(np.int64),
        pos=np.concatenate(poss),
        active=np.concatenate(actives),
        active_segments=active_segments,
    )

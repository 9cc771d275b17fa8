"""The order of every crossing, checked after each step: yarns never pass through one another.

Every crossing in the XY projection of a course of the cell (its central
period) with any other yarn around it is found on dense polylines by the
package's one crossing finder (:func:`knitcad.solve.proximity.xy_crossings`),
with which yarn is in front. A crossing of the previous state and the
nearest one of the same two yarns in the next state (within
:data:`MATCH` segments along both) must have the same yarn in front; one that
changed sides is a yarn that went through another.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from ..geometry.curveset import CurvePiece, CurveSet
from ..solve.proximity import xy_crossings
from .cell import RodCell

#: Largest parameter distance (segments, along each yarn) between a crossing and its match a step later.
MATCH = 1.5


@dataclass(frozen=True)
class CrossingOrder:
    """The crossings of a state: per pair of yarns, parameters and which is in front.

    Attributes
    ----------
    keys : list of (int, int, int)
        ``(course a, course b, row shift of b)`` per crossing.
    u : (k, 2) float
        Parameters along a (in its period, segments) and b (from the start of b's central period).
    front : (k,) bool
        Whether a is in front (larger Z).
    """

    keys: list[tuple[int, int, int]]
    u: FloatArray
    front: np.ndarray


def _curveset(cell: RodCell) -> CurveSet:
    Kx, Ky = cell.extent
    n_per = (2 * Kx + 1) * cell.n_segments + 3
    pieces = []
    for p in range(cell.n_courses * (2 * Ky + 1)):
        pieces.append(CurvePiece(start=p * n_per, n_nodes=n_per, course=p, pos0=0.0))
    return CurveSet(matrix=cell.matrix, offset=np.zeros(cell.matrix.shape[0]), pieces=tuple(pieces))


def crossing_order(cell: RodCell, nodes: FloatArray) -> CrossingOrder:
    """The crossings of the cell's courses with every other yarn at ``nodes`` (N, 3)."""
    cs = _curveset(cell)
    Kx, Ky = cell.extent
    S = cell.n_segments
    rows = 2 * Ky + 1
    keys: list[tuple[int, int, int]] = []
    us: list[tuple[float, float]] = []
    fronts: list[bool] = []
    for ja in range(cell.n_courses):
        a = ja * rows + Ky
        for b in range(cell.n_courses * rows):
            if b == a:
                continue
            jb, ky = divmod(b, rows)
            for c in xy_crossings(cs, nodes, a, b):
                ua = c.u_a - Kx * S
                if not 0.0 <= ua < S:
                    continue
                keys.append((ja, jb, ky - Ky))
                us.append((ua, c.u_b - Kx * S))
                fronts.append(c.a_in_front)
    return CrossingOrder(keys, np.array(us, dtype=float).reshape(-1, 2), np.array(fronts, dtype=bool))


def flipped(before: CrossingOrder, after: CrossingOrder) -> list[str]:
    """The crossings of ``before`` whose match in ``after`` has the other yarn in front (empty: order kept)."""
    out = []
    for i, key in enumerate(before.keys):
        best, bj = np.inf, -1
        for j, k2 in enumerate(after.keys):
            if k2 != key:
                continue
            dist = float(np.abs(after.u[j] - before.u[i]).sum())
            if dist < best:
                best, bj = dist, j
        if bj >= 0 and best <= MATCH and after.front[bj] != before.front[i]:
            out.append(f"course {key[0]} at u = {before.u[i, 0]:.2f} and course {key[1]} (row {key[2]:+d})")
    return out

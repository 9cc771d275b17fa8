"""Closest points between yarn centrelines, and crossings in the XY projection.

Pure numpy/scipy (the loops compiled in :mod:`knitcad.kernels`). Distances between centrelines are the fast, exact measure of
tube gaps (gap = distance - 2 R): candidates come from dense samples, each is
refined by Newton's method on the two curve parameters to the exact local
minimum of the distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import kernels
from .curveset import CurveSet
from .spline import FloatArray

#: Pairs of segments closer than this along the same yarn (in segments) are
#: neighbours, not contacts (see :data:`knitcad.kernels.MIN_YARN_SEPARATION`).
MIN_YARN_SEPARATION = kernels.MIN_YARN_SEPARATION


@dataclass(frozen=True)
class ClosePairs:
    """Local minima of the distance between two curves of a :class:`CurveSet`.

    All arrays (m,): pieces ``piece_a``/``piece_b``, piece parameters ``u_a``/
    ``u_b``, points ``point_a``/``point_b`` (m, 3) and ``distance``.
    """

    piece_a: np.ndarray
    u_a: FloatArray
    piece_b: np.ndarray
    u_b: FloatArray
    point_a: FloatArray
    point_b: FloatArray
    distance: FloatArray

    @property
    def size(self) -> int:
        return self.distance.size


def refine_closest(
    cs: CurveSet,
    nodes: FloatArray,
    piece_a: np.ndarray,
    u_a: FloatArray,
    piece_b: np.ndarray,
    u_b: FloatArray,
    iterations: int = 40,
    tol: float = 1e-13,
    bounds: tuple[FloatArray, FloatArray, FloatArray, FloatArray] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Local minima of |C_a(u_a) - C_b(u_b)|, clamped to each piece's range
    (or to ``bounds`` = (lo_a, hi_a, lo_b, hi_b), each (m,)).

    Damped Newton (Levenberg-Marquardt on the 2 x 2 Hessian of half the
    squared distance, shifted to be positive definite), so every step descends
    and each seed ends at a true local minimum, not a saddle; projected at the
    bounds; backtracking where the quadratic model overshoots (the curves are
    only C1 at segment joints). Returns refined (u_a, u_b), both (m,).
    """
    piece_a = np.asarray(piece_a, dtype=np.int64)
    piece_b = np.asarray(piece_b, dtype=np.int64)
    ua = np.asarray(u_a, dtype=float)
    ub = np.asarray(u_b, dtype=float)
    if bounds is None:
        nseg = cs.piece_n_segments
        lo_a = lo_b = np.zeros(ua.size)
        hi_a, hi_b = nseg[piece_a].astype(float), nseg[piece_b].astype(float)
    else:
        lo_a, hi_a, lo_b, hi_b = (np.asarray(v, dtype=float) for v in bounds)
    coef = kernels.coefficients(nodes, cs.seg_window)
    return kernels.refine_many(coef, cs.piece_seg0, cs.piece_n_segments, piece_a, ua, piece_b, ub,
                               lo_a, hi_a, lo_b, hi_b, iterations, tol)


def find_close_pairs(
    cs: CurveSet,
    nodes: FloatArray,
    radius: float,
    per_segment: int = 6,
    require_active: bool = True,
) -> ClosePairs:
    """All local minima of the distance between curves closer than ``radius``.

    Pairs of segments of different yarns, or of one yarn at least
    :data:`MIN_YARN_SEPARATION` segments apart, are candidates when two of
    their ``per_segment`` samples are within ``radius + h`` (``h`` the largest
    sample spacing, so no minimum below ``radius`` is missed; segment pairs
    whose Bezier-hull boxes are farther apart are skipped first); each
    candidate's best sample pair is refined by Newton's method
    (:func:`refine_closest`) and duplicates (several seeds reaching one
    minimum) are dropped. ``require_active``: only pairs with an active piece.
    """
    coef = kernels.coefficients(nodes, cs.seg_window)
    pa, ua, pb, ub, dist = kernels.close_pairs(
        coef, cs.seg_window, cs.seg_piece, cs.seg_local, cs.seg_course, cs.seg_pos, cs.seg_active,
        cs.piece_seg0, cs.piece_n_segments, float(radius), int(per_segment), bool(require_active),
    )
    ca, _, _ = cs.evaluate(nodes, pa, ua, 0)
    cb, _, _ = cs.evaluate(nodes, pb, ub, 0)
    return ClosePairs(pa, ua, pb, ub, ca, cb, dist)


@dataclass(frozen=True)
class Crossing:
    """A crossing of two curves in the XY projection.

    ``u_a``/``u_b`` piece parameters; ``point`` (2,) XY; ``a_in_front`` whether
    curve a has the larger Z there.
    """

    piece_a: int
    u_a: float
    piece_b: int
    u_b: float
    point: FloatArray
    a_in_front: bool


def _polyline(cs: CurveSet, nodes: FloatArray, piece: int, per_segment: int) -> tuple[FloatArray, FloatArray]:
    n = cs.pieces[piece].n_segments
    u = np.linspace(0.0, n, n * per_segment + 1)
    pts, _, _ = cs.evaluate(nodes, np.full(u.size, piece), u, 0)
    return u, pts


def xy_crossings(cs: CurveSet, nodes: FloatArray, piece_a: int, piece_b: int, per_segment: int = 24) -> list[Crossing]:
    """Crossings of two pieces in the XY projection, from dense polylines.

    The polyline crossing gives parameters to about 1 / per_segment; Z order
    is read from the curves at those parameters.
    """
    ua, pa = _polyline(cs, nodes, piece_a, per_segment)
    ub, pb = _polyline(cs, nodes, piece_b, per_segment)
    a0, a1 = pa[:-1, :2], pa[1:, :2]
    # Bounding-box prefilter on the pieces as a whole.
    if (pa[:, 0].max() < pb[:, 0].min() or pb[:, 0].max() < pa[:, 0].min()
            or pa[:, 1].max() < pb[:, 1].min() or pb[:, 1].max() < pa[:, 1].min()):
        return []
    da = a1 - a0
    out: list[Crossing] = []
    hits = kernels.polyline_crossings(np.ascontiguousarray(pa[:, :2]), np.ascontiguousarray(pb[:, :2]))
    for gi, j, ta, tb in zip(*(h.tolist() for h in hits)):
        u1 = ua[gi] + ta * (ua[gi + 1] - ua[gi])
        u2 = ub[j] + tb * (ub[j + 1] - ub[j])
        za = pa[gi, 2] + ta * (pa[gi + 1, 2] - pa[gi, 2])
        zb = pb[j, 2] + tb * (pb[j + 1, 2] - pb[j, 2])
        point = a0[gi] + ta * da[gi]
        out.append(Crossing(piece_a, float(u1), piece_b, float(u2), point, bool(za > zb)))
    out.sort(key=lambda c: c.u_a)
    return out

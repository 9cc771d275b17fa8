"""Closest points between yarn centrelines, and crossings in the XY projection.

Pure numpy/scipy. Distances between centrelines are the fast, exact measure of
tube gaps (gap = distance - 2 R): candidates come from dense samples, each is
refined by Newton's method on the two curve parameters to the exact local
minimum of the distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .curveset import CurveSet
from .spline import FloatArray, segment_weights

#: Pairs of segments closer than this along the same yarn (in segments) are
#: neighbours, not contacts. A stitch has 16 segments of 3-5 mm; four span
#: well over 2 R even at the largest radius knitcad accepts (W > 8 R).
MIN_YARN_SEPARATION = 4.0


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


def _n_segments(cs: CurveSet) -> np.ndarray:
    return np.array([p.n_segments for p in cs.pieces])


#: Power-basis form of a Catmull-Rom segment: C(t) = sum_k t^k (POWER[k] @ P[0..3]).
POWER = np.array(
    [
        [0.0, 1.0, 0.0, 0.0],
        [-0.5, 0.0, 0.5, 0.0],
        [1.0, -2.5, 2.0, -0.5],
        [-0.5, 1.5, -1.5, 0.5],
    ]
)


def segment_coefficients(cs: CurveSet, nodes: FloatArray) -> FloatArray:
    """Power-basis coefficients of every segment: (S, 4, 3) float."""
    return np.einsum("kj,sjd->skd", POWER, nodes[cs.seg_window])


def _derivatives(cs: CurveSet, coef: FloatArray, piece: np.ndarray, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    seg, t = cs.locate(piece, u)
    a = coef[seg]  # (m, 4, 3)
    t = t[:, None]
    c = a[:, 0] + t * (a[:, 1] + t * (a[:, 2] + t * a[:, 3]))
    d = a[:, 1] + t * (2.0 * a[:, 2] + 3.0 * t * a[:, 3])
    e = 2.0 * a[:, 2] + 6.0 * t * a[:, 3]
    return c, d, e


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
    """Local minima of |C_a(u_a) - C_b(u_b)|, clamped to each piece's range.

    Damped Newton (Levenberg-Marquardt on the 2 x 2 Hessian of half the
    squared distance, shifted to be positive definite), so every step descends
    and each seed ends at a true local minimum, not a saddle. Returns refined
    (u_a, u_b).
    """
    ua = np.array(u_a, dtype=float)
    ub = np.array(u_b, dtype=float)
    coef = segment_coefficients(cs, nodes)
    nseg = cs.piece_n_segments
    if bounds is None:
        lo_a = lo_b = np.zeros(ua.size)
        hi_a, hi_b = nseg[piece_a].astype(float), nseg[piece_b].astype(float)
    else:
        lo_a, hi_a, lo_b, hi_b = bounds
    active = np.ones(ua.size, dtype=bool)
    for _ in range(iterations):
        idx = np.flatnonzero(active)
        if idx.size == 0:
            break
        pa, pb = piece_a[idx], piece_b[idx]
        ca, da, ea = _derivatives(cs, coef, pa, ua[idx])
        cb, db, eb = _derivatives(cs, coef, pb, ub[idx])
        r = ca - cb
        ga = np.einsum("md,md->m", r, da)
        gb = -np.einsum("md,md->m", r, db)
        h11 = np.einsum("md,md->m", da, da) + np.einsum("md,md->m", r, ea)
        h22 = np.einsum("md,md->m", db, db) - np.einsum("md,md->m", r, eb)
        h12 = -np.einsum("md,md->m", da, db)
        # Smallest eigenvalue of [[h11, h12], [h12, h22]] and a shift making it >= eps.
        tr, det = h11 + h22, h11 * h22 - h12 * h12
        lam_min = 0.5 * tr - np.sqrt(np.maximum(0.25 * tr * tr - det, 0.0))
        scale = np.einsum("md,md->m", da, da) + np.einsum("md,md->m", db, db)
        mu = np.maximum(0.0, 1e-3 * scale - lam_min)
        a11, a22 = h11 + mu, h22 + mu
        dd = a11 * a22 - h12 * h12
        sa = -(a22 * ga - h12 * gb) / dd
        sb = -(a11 * gb - h12 * ga) / dd
        # Projected Newton: a coordinate on its bound whose step points outward
        # stays there, and the other takes its own 1-D Newton step.
        ua_i, ub_i = ua[idx], ub[idx]
        fix_a = ((ua_i <= lo_a[idx]) & (sa < 0)) | ((ua_i >= hi_a[idx]) & (sa > 0))
        fix_b = ((ub_i <= lo_b[idx]) & (sb < 0)) | ((ub_i >= hi_b[idx]) & (sb > 0))
        sa = np.where(fix_a, 0.0, np.where(fix_b, -ga / a11, sa))
        sb = np.where(fix_b, 0.0, np.where(fix_a, -gb / a22, sb))
        sa = np.clip(sa, -0.5, 0.5)
        sb = np.clip(sb, -0.5, 0.5)
        # Backtracking: the curves are only C1 at segment joints, where Newton's
        # quadratic model can overshoot; halve the step until the distance drops.
        f0 = np.einsum("md,md->m", r, r)
        step = np.ones(idx.size)
        for _ in range(12):
            na = np.clip(ua[idx] + step * sa, lo_a[idx], hi_a[idx])
            nb = np.clip(ub[idx] + step * sb, lo_b[idx], hi_b[idx])
            pa_new, _, _ = _derivatives(cs, coef, pa, na)
            pb_new, _, _ = _derivatives(cs, coef, pb, nb)
            dn = pa_new - pb_new
            worse = np.einsum("md,md->m", dn, dn) > f0 * (1.0 + 1e-15) + 1e-300
            if not worse.any():
                break
            step = np.where(worse, 0.5 * step, step)
        na = np.where(worse, ua[idx], na)
        nb = np.where(worse, ub[idx], nb)
        moved = np.abs(na - ua[idx]) + np.abs(nb - ub[idx])
        ua[idx], ub[idx] = na, nb
        active[idx[moved < tol]] = False
    return ua, ub


def sample_parameters(per_segment: int) -> FloatArray:
    """Local parameters of the candidate samples in one segment: (q,) float."""
    return (np.arange(per_segment) + 0.5) / per_segment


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
    their samples are within ``radius + h`` (``h`` the largest sample spacing,
    so no minimum below ``radius`` is missed); each candidate's best sample
    pair is refined by Newton's method and duplicates (several seeds reaching
    one minimum) are dropped.
    """
    t = sample_parameters(per_segment)
    w = segment_weights(t, 0)
    win = nodes[cs.seg_window]  # (S, 4, 3)
    pts = np.einsum("qj,sjd->sqd", w, win).reshape(-1, 3)
    # Largest gap between consecutive samples bounds the miss distance.
    seg_pts = pts.reshape(-1, per_segment, 3)
    spacing = np.linalg.norm(np.diff(seg_pts, axis=1), axis=2).max() if per_segment > 1 else 0.0
    ends = np.linalg.norm(win[:, 2] - win[:, 1], axis=1).max() / per_segment
    h = max(spacing, ends)
    tree = cKDTree(pts)
    pairs = tree.query_pairs(radius + h, output_type="ndarray")
    empty = ClosePairs(*(np.zeros(0, dtype=np.int64),) * 1, np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
    if pairs.size == 0:
        return empty
    sa, sb = pairs[:, 0] // per_segment, pairs[:, 1] // per_segment
    keep = (cs.seg_course[sa] != cs.seg_course[sb]) | (
        np.abs(cs.seg_pos[sa] - cs.seg_pos[sb]) >= MIN_YARN_SEPARATION
    )
    if require_active:
        keep &= cs.seg_active[sa] | cs.seg_active[sb]
    pairs, sa, sb = pairs[keep], sa[keep], sb[keep]
    if pairs.size == 0:
        return empty
    d = np.linalg.norm(pts[pairs[:, 0]] - pts[pairs[:, 1]], axis=1)
    key = np.minimum(sa, sb) * cs.n_segments + np.maximum(sa, sb)
    order = np.lexsort((d, key))
    first = np.ones(order.size, dtype=bool)
    first[1:] = key[order[1:]] != key[order[:-1]]
    best = order[first]
    ia, ib = pairs[best, 0], pairs[best, 1]
    ga, gb = ia // per_segment, ib // per_segment
    pa, pb = cs.seg_piece[ga], cs.seg_piece[gb]
    ua = cs.seg_local[ga] + t[ia % per_segment]
    ub = cs.seg_local[gb] + t[ib % per_segment]
    ua, ub = refine_closest(cs, nodes, pa, ua, pb, ub)
    ca, seg_a, _ = cs.evaluate(nodes, pa, ua, 0)
    cb, seg_b, _ = cs.evaluate(nodes, pb, ub, 0)
    dist = np.linalg.norm(ca - cb, axis=1)
    # Drop what converged onto the yarn itself, and duplicates.
    ok = (cs.seg_course[seg_a] != cs.seg_course[seg_b]) | (
        np.abs(cs.seg_pos[seg_a] - cs.seg_pos[seg_b]) >= MIN_YARN_SEPARATION - 1.0
    )
    ok &= dist < radius
    lo, hi = np.minimum(seg_a, seg_b), np.maximum(seg_a, seg_b)
    k2 = lo * cs.n_segments + hi
    idx = np.flatnonzero(ok)
    if idx.size == 0:
        return empty
    _, uniq = np.unique(k2[idx], return_index=True)
    idx = idx[np.sort(uniq)]
    return ClosePairs(pa[idx], ua[idx], pb[idx], ub[idx], ca[idx], cb[idx], dist[idx])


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
    b0, b1 = pb[:-1, :2], pb[1:, :2]
    # Bounding-box prefilter on the pieces as a whole.
    if (pa[:, 0].max() < pb[:, 0].min() or pb[:, 0].max() < pa[:, 0].min()
            or pa[:, 1].max() < pb[:, 1].min() or pb[:, 1].max() < pa[:, 1].min()):
        return []
    da = a1 - a0
    db = b1 - b0
    out: list[Crossing] = []
    # Chunk over a's segments to bound memory.
    chunk = 256
    for s in range(0, a0.shape[0], chunk):
        A0, DA = a0[s : s + chunk, None, :], da[s : s + chunk, None, :]
        rel = b0[None, :, :] - A0
        denom = DA[..., 0] * db[None, :, 1] - DA[..., 1] * db[None, :, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            ta = (rel[..., 0] * db[None, :, 1] - rel[..., 1] * db[None, :, 0]) / denom
            tb = (rel[..., 0] * DA[..., 1] - rel[..., 1] * DA[..., 0]) / denom
        hit = (np.abs(denom) > 1e-14) & (ta >= 0) & (ta < 1) & (tb >= 0) & (tb < 1)
        for i, j in zip(*np.nonzero(hit)):
            gi = s + i
            u1 = ua[gi] + ta[i, j] * (ua[gi + 1] - ua[gi])
            u2 = ub[j] + tb[i, j] * (ub[j + 1] - ub[j])
            za = pa[gi, 2] + ta[i, j] * (pa[gi + 1, 2] - pa[gi, 2])
            zb = pb[j, 2] + tb[i, j] * (pb[j + 1, 2] - pb[j, 2])
            point = a0[gi] + ta[i, j] * da[gi]
            out.append(Crossing(piece_a, float(u1), piece_b, float(u2), point, bool(za > zb)))
    out.sort(key=lambda c: c.u_a)
    return out

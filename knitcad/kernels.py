"""Compiled inner loops of the geometry core: closest points, XY crossings,
and the cost function with its gradient.

Numba (nopython, compiled once and cached on disk next to this file). Why a
compiler rather than numpy: one evaluation of the cost function is a few
thousand 2 x 2 Newton solves, segment-pair tests and small scatters. As numpy
array code each costs microseconds of interpreter overhead, about 8 ms per
evaluation of a cell; compiled, the same arithmetic takes about a hundredth of
that. The mathematics is documented where it is used (:mod:`knitcad.energy`,
:mod:`knitcad.proximity`); these functions are its loops, and take the
:class:`~knitcad.curveset.CurveSet` tables as plain arrays.

Conventions: ``coef`` (S, 4, 3) float is the power-basis form of every
Catmull-Rom segment, C(t) = sum_k t^k coef[s, k]; a piece parameter u lies in
[0, n_segments] of its piece and maps to global segment
``piece_seg0[p] + clip(floor(u), 0, n - 1)`` at local ``t = u - floor``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: Power-basis form of a Catmull-Rom segment: C(t) = sum_k t^k (POWER[k] @ P[0..3]).
POWER = np.array(
    [
        [0.0, 1.0, 0.0, 0.0],
        [-0.5, 0.0, 0.5, 0.0],
        [1.0, -2.5, 2.0, -0.5],
        [-0.5, 1.5, -1.5, 0.5],
    ]
)

#: Pairs of segments closer than this along the same yarn (in segments) are
#: neighbours, not contacts. A stitch has 16 segments of 3-5 mm; four span
#: well over 2 R even at the largest radius knitcad accepts (W > 8 R).
MIN_YARN_SEPARATION = 4.0

# Indices into the terms vector returned by energy().
T_CONTACT, T_PENETRATION, T_BENDING, T_CURVATURE, T_LENGTH = 0, 1, 2, 3, 4

_CACHE = True


# --------------------------------------------------------------------------
# Segments


@njit(cache=_CACHE)
def coefficients(nodes, seg_window):
    """Power-basis coefficients of every segment: (S, 4, 3) float."""
    S = seg_window.shape[0]
    out = np.zeros((S, 4, 3))
    for s in range(S):
        for k in range(4):
            for j in range(4):
                w = POWER[k, j]
                if w != 0.0:
                    n = seg_window[s, j]
                    for d in range(3):
                        out[s, k, d] += w * nodes[n, d]
    return out


@njit(cache=_CACHE)
def _basis(t, order):
    """Weights of the segment's 4 window nodes for C^(order)(t)."""
    if order == 0:
        p0, p1, p2, p3 = 1.0, t, t * t, t * t * t
    elif order == 1:
        p0, p1, p2, p3 = 0.0, 1.0, 2.0 * t, 3.0 * t * t
    else:
        p0, p1, p2, p3 = 0.0, 0.0, 2.0, 6.0 * t
    w0 = p0 * POWER[0, 0] + p1 * POWER[1, 0] + p2 * POWER[2, 0] + p3 * POWER[3, 0]
    w1 = p0 * POWER[0, 1] + p1 * POWER[1, 1] + p2 * POWER[2, 1] + p3 * POWER[3, 1]
    w2 = p0 * POWER[0, 2] + p1 * POWER[1, 2] + p2 * POWER[2, 2] + p3 * POWER[3, 2]
    w3 = p0 * POWER[0, 3] + p1 * POWER[1, 3] + p2 * POWER[2, 3] + p3 * POWER[3, 3]
    return w0, w1, w2, w3


@njit(cache=_CACHE)
def _c0(a, s, t, d):
    return a[s, 0, d] + t * (a[s, 1, d] + t * (a[s, 2, d] + t * a[s, 3, d]))


@njit(cache=_CACHE)
def _c1(a, s, t, d):
    return a[s, 1, d] + t * (2.0 * a[s, 2, d] + 3.0 * t * a[s, 3, d])


@njit(cache=_CACHE)
def _c2(a, s, t, d):
    return 2.0 * a[s, 2, d] + 6.0 * t * a[s, 3, d]


@njit(cache=_CACHE)
def _locate(piece, u, piece_seg0, piece_nseg):
    n = piece_nseg[piece]
    k = int(np.floor(u))
    if k < 0:
        k = 0
    if k > n - 1:
        k = n - 1
    return piece_seg0[piece] + k, u - k


@njit(cache=_CACHE)
def _dist2(coef, sa, ta, sb, tb):
    f = 0.0
    for d in range(3):
        r = _c0(coef, sa, ta, d) - _c0(coef, sb, tb, d)
        f += r * r
    return f


@njit(cache=_CACHE)
def _scatter(node_grad, seg_window, s, t, order, v0, v1, v2):
    """node_grad[window(s)] += basis(t) * v."""
    w = _basis(t, order)
    for j in range(4):
        n = seg_window[s, j]
        node_grad[n, 0] += w[j] * v0
        node_grad[n, 1] += w[j] * v1
        node_grad[n, 2] += w[j] * v2


@njit(cache=_CACHE)
def segment_boxes(coef):
    """Axis-aligned boxes of every segment, from its Bezier hull: lo, hi (S, 3)."""
    S = coef.shape[0]
    lo = np.empty((S, 3))
    hi = np.empty((S, 3))
    for s in range(S):
        for d in range(3):
            # Bezier points of the power form a0 + a1 t + a2 t^2 + a3 t^3.
            b0 = coef[s, 0, d]
            b1 = b0 + coef[s, 1, d] / 3.0
            b2 = b1 + (coef[s, 1, d] + coef[s, 2, d]) / 3.0
            b3 = coef[s, 0, d] + coef[s, 1, d] + coef[s, 2, d] + coef[s, 3, d]
            lo[s, d] = min(min(b0, b1), min(b2, b3))
            hi[s, d] = max(max(b0, b1), max(b2, b3))
    return lo, hi


@njit(cache=_CACHE)
def box_pairs(lo, hi, margin):
    """Pairs (a < b) of boxes closer than ``margin`` in every axis: (m, 2) int,
    sorted by (a, b). Sweep and prune along x."""
    S = lo.shape[0]
    order = np.argsort(lo[:, 0])
    cap = 1024
    out = np.empty((cap, 2), dtype=np.int64)
    m = 0
    for ii in range(S):
        i = order[ii]
        xi = hi[i, 0] + margin
        for jj in range(ii + 1, S):
            j = order[jj]
            if lo[j, 0] > xi:
                break
            if lo[j, 1] > hi[i, 1] + margin or lo[i, 1] > hi[j, 1] + margin:
                continue
            if lo[j, 2] > hi[i, 2] + margin or lo[i, 2] > hi[j, 2] + margin:
                continue
            if m == cap:
                cap *= 2
                grown = np.empty((cap, 2), dtype=np.int64)
                grown[:m] = out[:m]
                out = grown
            out[m, 0] = min(i, j)
            out[m, 1] = max(i, j)
            m += 1
    out = out[:m]
    key = out[:, 0] * S + out[:, 1]
    return out[np.argsort(key)]


@njit(cache=_CACHE)
def _not_neighbours(seg_course, seg_pos, a, b, separation):
    return seg_course[a] != seg_course[b] or abs(seg_pos[a] - seg_pos[b]) >= separation


@njit(cache=_CACHE)
def _segment_params(A, i, B, j):
    """Where segment i of polyline A (n, 2) meets segment j of B (m, 2), as
    the parameters (ta, tb) along each, the intersection of their lines;
    NaN when they are parallel, so every range test on it fails."""
    dax, day = A[i + 1, 0] - A[i, 0], A[i + 1, 1] - A[i, 1]
    dbx, dby = B[j + 1, 0] - B[j, 0], B[j + 1, 1] - B[j, 1]
    den = dax * dby - day * dbx
    if abs(den) <= 1e-14:
        return np.nan, np.nan
    rx, ry = B[j, 0] - A[i, 0], B[j, 1] - A[i, 1]
    return (rx * dby - ry * dbx) / den, (rx * day - ry * dax) / den


@njit(cache=_CACHE)
def polyline_crossings(A, B):
    """Crossings of two polylines in the plane: A (n + 1, 2), B (m + 1, 2).

    Returns (i, j, ta, tb): segment i of A (A[i] + ta (A[i+1] - A[i]),
    0 <= ta < 1) crosses segment j of B at tb. Segments are binned along x,
    so the cost grows with n + m and the crossings, not n m.
    """
    n, m = A.shape[0] - 1, B.shape[0] - 1
    x0 = min(A[:, 0].min(), B[:, 0].min())
    x1 = max(A[:, 0].max(), B[:, 0].max())
    width = 1e-12
    for P in (A, B):
        for k in range(P.shape[0] - 1):
            width = max(width, abs(P[k + 1, 0] - P[k, 0]))
    nbin = int((x1 - x0) / width) + 1

    def bin_range(P, k):
        lo = min(P[k, 0], P[k + 1, 0])
        hi = max(P[k, 0], P[k + 1, 0])
        return int((lo - x0) / width), min(int((hi - x0) / width), nbin - 1)

    # B's segments by bin (CSR).
    count = np.zeros(nbin + 1, dtype=np.int64)
    for j in range(m):
        b0, b1 = bin_range(B, j)
        for b in range(b0, b1 + 1):
            count[b + 1] += 1
    start = np.cumsum(count)
    members = np.empty(start[-1], dtype=np.int64)
    fill = start[:-1].copy()
    for j in range(m):
        b0, b1 = bin_range(B, j)
        for b in range(b0, b1 + 1):
            members[fill[b]] = j
            fill[b] += 1
    cap = 64
    oi = np.empty(cap, dtype=np.int64)
    oj = np.empty(cap, dtype=np.int64)
    ota = np.empty(cap)
    otb = np.empty(cap)
    k = 0
    for i in range(n):
        a0, a1 = bin_range(A, i)
        aylo, ayhi = min(A[i, 1], A[i + 1, 1]), max(A[i, 1], A[i + 1, 1])
        for b in range(a0, a1 + 1):
            for q in range(start[b], start[b + 1]):
                j = members[q]
                # Each pair once: in the first bin the two share.
                if b != max(a0, bin_range(B, j)[0]):
                    continue
                if max(B[j, 1], B[j + 1, 1]) < aylo or min(B[j, 1], B[j + 1, 1]) > ayhi:
                    continue
                ta, tb = _segment_params(A, i, B, j)
                if not (0.0 <= ta < 1.0 and 0.0 <= tb < 1.0):
                    continue
                if k == cap:
                    cap *= 2
                    oi2 = np.empty(cap, dtype=np.int64)
                    oj2 = np.empty(cap, dtype=np.int64)
                    ota2 = np.empty(cap)
                    otb2 = np.empty(cap)
                    oi2[:k], oj2[:k], ota2[:k], otb2[:k] = oi[:k], oj[:k], ota[:k], otb[:k]
                    oi, oj, ota, otb = oi2, oj2, ota2, otb2
                oi[k], oj[k], ota[k], otb[k] = i, j, ta, tb
                k += 1
    return oi[:k], oj[:k], ota[:k], otb[:k]


# --------------------------------------------------------------------------
# Closest points


@njit(cache=_CACHE)
def refine_one(coef, piece_seg0, piece_nseg, pa, ua, pb, ub, lo_a, hi_a, lo_b, hi_b, iterations, tol):
    """A local minimum of |C_a(u_a) - C_b(u_b)| within the bounds.

    Damped (Levenberg-Marquardt) projected Newton with backtracking; see
    :func:`knitcad.proximity.refine_closest`.
    """
    for _ in range(iterations):
        sa_, ta = _locate(pa, ua, piece_seg0, piece_nseg)
        sb_, tb = _locate(pb, ub, piece_seg0, piece_nseg)
        ga = gb = h11 = h22 = h12 = f0 = sda = sdb = 0.0
        for d in range(3):
            r = _c0(coef, sa_, ta, d) - _c0(coef, sb_, tb, d)
            da = _c1(coef, sa_, ta, d)
            db = _c1(coef, sb_, tb, d)
            ga += r * da
            gb -= r * db
            h11 += da * da + r * _c2(coef, sa_, ta, d)
            h22 += db * db - r * _c2(coef, sb_, tb, d)
            h12 -= da * db
            f0 += r * r
            sda += da * da
            sdb += db * db
        # Shift the 2 x 2 Hessian to be positive definite: every step descends.
        tr, det = h11 + h22, h11 * h22 - h12 * h12
        lam_min = 0.5 * tr - np.sqrt(max(0.25 * tr * tr - det, 0.0))
        mu = max(0.0, 1e-3 * (sda + sdb) - lam_min)
        a11, a22 = h11 + mu, h22 + mu
        dd = a11 * a22 - h12 * h12
        sa = -(a22 * ga - h12 * gb) / dd
        sb = -(a11 * gb - h12 * ga) / dd
        # Projected Newton: a coordinate on its bound whose step points outward
        # stays there, and the other takes its own 1-D step.
        fix_a = (ua <= lo_a and sa < 0) or (ua >= hi_a and sa > 0)
        fix_b = (ub <= lo_b and sb < 0) or (ub >= hi_b and sb > 0)
        if fix_a:
            sa = 0.0
        elif fix_b:
            sa = -ga / a11
        if fix_b:
            sb = 0.0
        elif fix_a:
            sb = -gb / a22
        sa = min(max(sa, -0.5), 0.5)
        sb = min(max(sb, -0.5), 0.5)
        # Backtracking: the curves are only C1 at segment joints, where the
        # quadratic model can overshoot.
        step = 1.0
        worse = True
        na, nb = ua, ub
        for _k in range(12):
            na = min(max(ua + step * sa, lo_a), hi_a)
            nb = min(max(ub + step * sb, lo_b), hi_b)
            s1, t1 = _locate(pa, na, piece_seg0, piece_nseg)
            s2, t2 = _locate(pb, nb, piece_seg0, piece_nseg)
            worse = _dist2(coef, s1, t1, s2, t2) > f0 * (1.0 + 1e-15) + 1e-300
            if not worse:
                break
            step *= 0.5
        if worse:
            na, nb = ua, ub
        moved = abs(na - ua) + abs(nb - ub)
        ua, ub = na, nb
        if moved < tol:
            break
    return ua, ub


@njit(cache=_CACHE)
def refine_many(coef, piece_seg0, piece_nseg, pa, ua, pb, ub, lo_a, hi_a, lo_b, hi_b, iterations, tol):
    """:func:`refine_one` for every entry: refined (u_a, u_b), both (m,)."""
    m = ua.size
    oa = np.empty(m)
    ob = np.empty(m)
    for i in range(m):
        oa[i], ob[i] = refine_one(coef, piece_seg0, piece_nseg, pa[i], ua[i], pb[i], ub[i],
                                  lo_a[i], hi_a[i], lo_b[i], hi_b[i], iterations, tol)
    return oa, ob


@njit(cache=_CACHE)
def sample_points(coef, t):
    """Points at local parameters t (q,) of every segment: (S, q, 3) float."""
    S, q = coef.shape[0], t.size
    out = np.empty((S, q, 3))
    for s in range(S):
        for i in range(q):
            for d in range(3):
                out[s, i, d] = _c0(coef, s, t[i], d)
    return out


@njit(cache=_CACHE)
def sample_spacing(coef, pts):
    """The largest gap between consecutive samples (S, q, 3) of the segments,
    across joints included: the most by which a sampled distance can miss a
    minimum."""
    S, q = pts.shape[0], pts.shape[1]
    h = 0.0
    for s in range(S):
        for i in range(q - 1):
            e = 0.0
            for d in range(3):
                e += (pts[s, i + 1, d] - pts[s, i, d]) ** 2
            h = max(h, np.sqrt(e))
        # The chord between the segment's ends, per sample (bounds the gap
        # across the joint to the next segment).
        e = 0.0
        for d in range(3):
            e += (coef[s, 1, d] + coef[s, 2, d] + coef[s, 3, d]) ** 2
        h = max(h, np.sqrt(e) / q)
    return h


@njit(cache=_CACHE)
def close_pairs(coef, seg_window, seg_piece, seg_local, seg_course, seg_pos, seg_active, piece_seg0, piece_nseg,
                radius, per_segment, require_active):
    """All local minima of the distance between curves closer than ``radius``.

    Candidates are pairs of segments (of different yarns, or far apart along
    one yarn) two of whose samples lie within ``radius + h``, h the largest
    sample spacing; each candidate's closest sample pair is refined by Newton's
    method. Returns (piece_a, u_a, piece_b, u_b, distance), duplicates (seeds
    reaching one minimum) dropped, in the order of the candidate segment pairs.
    """
    t = (np.arange(per_segment) + 0.5) / per_segment
    pts = sample_points(coef, t)
    reach = radius + sample_spacing(coef, pts)
    lo, hi = segment_boxes(coef)
    pairs = box_pairs(lo, hi, reach)
    return _close_pairs_among(coef, pairs, pts, t, reach, seg_piece, seg_local, seg_course, seg_pos, seg_active,
                              piece_seg0, piece_nseg, radius, require_active)


@njit(cache=_CACHE)
def _close_pairs_among(coef, pairs, pts, t, reach, seg_piece, seg_local, seg_course, seg_pos, seg_active,
                       piece_seg0, piece_nseg, radius, require_active):
    """:func:`close_pairs` over candidate segment pairs (m, 2) sorted by
    (a, b), a superset of those within ``reach``; samples ``pts`` at ``t``."""
    q = t.size
    S = coef.shape[0]
    n = pairs.shape[0]
    ca_ = np.empty(n, dtype=np.int64)
    cb_ = np.empty(n, dtype=np.int64)
    ua = np.empty(n)
    ub = np.empty(n)
    m = 0
    r2 = reach * reach
    for k in range(n):
        a, b = pairs[k, 0], pairs[k, 1]
        if not _not_neighbours(seg_course, seg_pos, a, b, MIN_YARN_SEPARATION):
            continue
        if require_active and not (seg_active[a] or seg_active[b]):
            continue
        best, bi, bj = np.inf, 0, 0
        for i in range(q):
            for j in range(q):
                e = 0.0
                for d in range(3):
                    e += (pts[a, i, d] - pts[b, j, d]) ** 2
                if e < best:
                    best, bi, bj = e, i, j
        if best > r2:
            continue
        ca_[m], cb_[m] = a, b
        ua[m] = seg_local[a] + t[bi]
        ub[m] = seg_local[b] + t[bj]
        m += 1
    out_pa = np.empty(m, dtype=np.int64)
    out_pb = np.empty(m, dtype=np.int64)
    out_ua = np.empty(m)
    out_ub = np.empty(m)
    out_d = np.empty(m)
    keys = np.empty(m, dtype=np.int64)
    ok = np.zeros(m, dtype=np.bool_)
    for k in range(m):
        pa, pb = seg_piece[ca_[k]], seg_piece[cb_[k]]
        u1, u2 = refine_one(coef, piece_seg0, piece_nseg, pa, ua[k], pb, ub[k],
                            0.0, float(piece_nseg[pa]), 0.0, float(piece_nseg[pb]), 40, 1e-13)
        s1, t1 = _locate(pa, u1, piece_seg0, piece_nseg)
        s2, t2 = _locate(pb, u2, piece_seg0, piece_nseg)
        dist = np.sqrt(_dist2(coef, s1, t1, s2, t2))
        out_pa[k], out_pb[k], out_ua[k], out_ub[k], out_d[k] = pa, pb, u1, u2, dist
        keys[k] = min(s1, s2) * S + max(s1, s2)
        # Drop what converged onto the yarn itself.
        ok[k] = _not_neighbours(seg_course, seg_pos, s1, s2, MIN_YARN_SEPARATION - 1.0) and dist < radius
    # Keep the first candidate reaching each pair of segments.
    order = np.argsort(keys, kind="mergesort")
    keep = np.zeros(m, dtype=np.bool_)
    last = -1
    for ii in range(m):
        k = order[ii]
        if not ok[k]:
            continue
        if keys[k] != last:
            keep[k] = True
            last = keys[k]
    idx = np.flatnonzero(keep)
    return out_pa[idx], out_ua[idx], out_pb[idx], out_ub[idx], out_d[idx]


# --------------------------------------------------------------------------
# Contacts


@njit(cache=_CACHE)
def crossings(coef, piece_seg0, piece_nseg, pa, pb, sa0, sb0, window, samples, iterations):
    """Parameters (u_a, u_b) where each contact's two curves cross in the XY
    projection, within +- ``window`` segments of its seed (see
    :func:`knitcad.energy.track_crossings`)."""
    m = pa.size
    k = int(2 * window * samples) + 1
    out_a = np.empty(m)
    out_b = np.empty(m)
    A = np.empty((k, 2))
    B = np.empty((k, 2))
    for c in range(m):
        p, q = pa[c], pb[c]
        lo_a, hi_a = max(sa0[c] - window, 0.0), min(sa0[c] + window, float(piece_nseg[p]))
        lo_b, hi_b = max(sb0[c] - window, 0.0), min(sb0[c] + window, float(piece_nseg[q]))
        step_a = (hi_a - lo_a) / (k - 1)
        step_b = (hi_b - lo_b) / (k - 1)
        for i in range(k):
            s, t = _locate(p, lo_a + i * step_a, piece_seg0, piece_nseg)
            A[i, 0], A[i, 1] = _c0(coef, s, t, 0), _c0(coef, s, t, 1)
            s, t = _locate(q, lo_b + i * step_b, piece_seg0, piece_nseg)
            B[i, 0], B[i, 1] = _c0(coef, s, t, 0), _c0(coef, s, t, 1)
        # The polyline crossing nearest the seed.
        best, ua, ub = np.inf, sa0[c], sb0[c]
        for i in range(k - 1):
            for j in range(k - 1):
                ta, tb = _segment_params(A, i, B, j)
                if not (0.0 <= ta <= 1.0 and 0.0 <= tb <= 1.0):
                    continue
                ca = lo_a + (i + ta) * step_a
                cb = lo_b + (j + tb) * step_b
                dist = abs(ca - sa0[c]) + abs(cb - sb0[c])
                if dist < best:
                    best, ua, ub = dist, ca, cb
        # Newton on C_a,xy(u_a) = C_b,xy(u_b).
        for _ in range(iterations):
            s1, t1 = _locate(p, ua, piece_seg0, piece_nseg)
            s2, t2 = _locate(q, ub, piece_seg0, piece_nseg)
            r0 = _c0(coef, s1, t1, 0) - _c0(coef, s2, t2, 0)
            r1 = _c0(coef, s1, t1, 1) - _c0(coef, s2, t2, 1)
            j11, j21 = _c1(coef, s1, t1, 0), _c1(coef, s1, t1, 1)
            j12, j22 = -_c1(coef, s2, t2, 0), -_c1(coef, s2, t2, 1)
            det = j11 * j22 - j12 * j21
            if abs(det) < 1e-12:
                det = 1e-12
            da = min(max(-(j22 * r0 - j12 * r1) / det, -0.1), 0.1)
            db = min(max(-(-j21 * r0 + j11 * r1) / det, -0.1), 0.1)
            ua = min(max(ua + da, lo_a), hi_a)
            ub = min(max(ub + db, lo_b), hi_b)
        out_a[c], out_b[c] = ua, ub
    return out_a, out_b


@njit(cache=_CACHE)
def contact_minima(coef, piece_seg0, piece_nseg, pa, pb, ua0, ub0, window, grid):
    """Minimum distance over each contact's window around its crossing (see
    :func:`knitcad.energy.contact_distances`): u_a, u_b, distance (m,)."""
    m = pa.size
    q = grid
    out_a = np.empty(m)
    out_b = np.empty(m)
    out_d = np.empty(m)
    A = np.empty((q, 3))
    B = np.empty((q, 3))
    d2 = np.empty(q * q)
    for c in range(m):
        p, r = pa[c], pb[c]
        lo_a, hi_a = max(ua0[c] - window, 0.0), min(ua0[c] + window, float(piece_nseg[p]))
        lo_b, hi_b = max(ub0[c] - window, 0.0), min(ub0[c] + window, float(piece_nseg[r]))
        for i in range(q):
            g = i / (q - 1)
            s, t = _locate(p, lo_a + g * (hi_a - lo_a), piece_seg0, piece_nseg)
            for d in range(3):
                A[i, d] = _c0(coef, s, t, d)
            s, t = _locate(r, lo_b + g * (hi_b - lo_b), piece_seg0, piece_nseg)
            for d in range(3):
                B[i, d] = _c0(coef, s, t, d)
        for i in range(q):
            for j in range(q):
                e = 0.0
                for d in range(3):
                    e += (A[i, d] - B[j, d]) ** 2
                d2[i * q + j] = e
        # Seeds: the crossing and the three best grid points (a window can hold
        # a shallow valley running to its edge besides the contact's basin).
        best = np.argsort(d2)[:3]
        bd, ba, bb = np.inf, ua0[c], ub0[c]
        for k in range(4):
            if k == 0:
                sa, sb = ua0[c], ub0[c]
            else:
                i, j = best[k - 1] // q, best[k - 1] % q
                sa = lo_a + (i / (q - 1)) * (hi_a - lo_a)
                sb = lo_b + (j / (q - 1)) * (hi_b - lo_b)
            u1, u2 = refine_one(coef, piece_seg0, piece_nseg, p, sa, r, sb, lo_a, hi_a, lo_b, hi_b, 40, 1e-13)
            s1, t1 = _locate(p, u1, piece_seg0, piece_nseg)
            s2, t2 = _locate(r, u2, piece_seg0, piece_nseg)
            dist = np.sqrt(_dist2(coef, s1, t1, s2, t2))
            if dist < bd:
                bd, ba, bb = dist, u1, u2
        out_a[c], out_b[c], out_d[c] = ba, bb, bd
    return out_a, out_b, out_d


@njit(cache=_CACHE)
def _pair_gradient(coef, seg_window, piece_seg0, piece_nseg, node_grad, pa, ua, pb, ub, dist, dE_dd):
    """Scatter dE/dd * d(distance)/d(nodes) at fixed closest parameters
    (the envelope theorem)."""
    for c in range(pa.size):
        s1, t1 = _locate(pa[c], ua[c], piece_seg0, piece_nseg)
        s2, t2 = _locate(pb[c], ub[c], piece_seg0, piece_nseg)
        inv = dE_dd[c] / max(dist[c], 1e-300)
        v0 = inv * (_c0(coef, s1, t1, 0) - _c0(coef, s2, t2, 0))
        v1 = inv * (_c0(coef, s1, t1, 1) - _c0(coef, s2, t2, 1))
        v2 = inv * (_c0(coef, s1, t1, 2) - _c0(coef, s2, t2, 2))
        _scatter(node_grad, seg_window, s1, t1, 0, v0, v1, v2)
        _scatter(node_grad, seg_window, s2, t2, 0, -v0, -v1, -v2)


@njit(cache=_CACHE)
def _window_gradient(coef, seg_window, piece_seg0, piece_nseg, node_grad, pa, pb, ua, ub, dist, ua_c, ub_c, window, dE_dd):
    """The part of a contact's gradient that comes from its window moving
    with the XY crossing (implicit differentiation of C_a,xy(u_a) = C_b,xy(u_b);
    see :func:`knitcad.energy.total_energy`)."""
    eps = 1e-9
    for c in range(pa.size):
        na, nb = float(piece_nseg[pa[c]]), float(piece_nseg[pb[c]])
        on_a = (abs(ua[c] - (ua_c[c] - window)) < eps and ua_c[c] - window > 0.0) or (
            abs(ua[c] - (ua_c[c] + window)) < eps and ua_c[c] + window < na)
        on_b = (abs(ub[c] - (ub_c[c] - window)) < eps and ub_c[c] - window > 0.0) or (
            abs(ub[c] - (ub_c[c] + window)) < eps and ub_c[c] + window < nb)
        if not (on_a or on_b):
            continue
        s1, t1 = _locate(pa[c], ua[c], piece_seg0, piece_nseg)
        s2, t2 = _locate(pb[c], ub[c], piece_seg0, piece_nseg)
        inv = 1.0 / max(dist[c], 1e-300)
        lam_a = 0.0
        lam_b = 0.0
        for d in range(3):
            unit = inv * (_c0(coef, s1, t1, d) - _c0(coef, s2, t2, d))
            if on_a:
                lam_a += dE_dd[c] * unit * _c1(coef, s1, t1, d)
            if on_b:
                lam_b -= dE_dd[c] * unit * _c1(coef, s2, t2, d)
        # J = [C_a,xy', -C_b,xy'] at the crossing; mu = -J^-T lambda.
        x1, y1 = _locate(pa[c], ua_c[c], piece_seg0, piece_nseg)
        x2, y2 = _locate(pb[c], ub_c[c], piece_seg0, piece_nseg)
        j11, j12 = _c1(coef, x1, y1, 0), -_c1(coef, x2, y2, 0)
        j21, j22 = _c1(coef, x1, y1, 1), -_c1(coef, x2, y2, 1)
        # Solve J^T mu' = lam, J^T = [[j11, j21], [j12, j22]].
        det = j11 * j22 - j21 * j12
        m0 = -(j22 * lam_a - j21 * lam_b) / det
        m1 = -(-j12 * lam_a + j11 * lam_b) / det
        _scatter(node_grad, seg_window, x1, y1, 0, m0, m1, 0.0)
        _scatter(node_grad, seg_window, x2, y2, 0, -m0, -m1, 0.0)


# --------------------------------------------------------------------------
# Energy terms


@njit(cache=_CACHE)
def _penetration(coef, pairs, seg_window, seg_course, seg_pos, seg_active, node_grad, D, R, weight, t):
    """weight * sum over sample pairs closer than D of ((D - d) / R)^2 and its
    gradient; ``pairs`` (m, 2): candidate segment pairs, a superset of those
    within D."""
    q = t.size
    pts = sample_points(coef, t)
    e = 0.0
    D2 = D * D
    for k in range(pairs.shape[0]):
        a, b = pairs[k, 0], pairs[k, 1]
        if not _not_neighbours(seg_course, seg_pos, a, b, MIN_YARN_SEPARATION):
            continue
        if not (seg_active[a] or seg_active[b]):
            continue
        for i in range(q):
            for j in range(q):
                x = pts[a, i, 0] - pts[b, j, 0]
                y = pts[a, i, 1] - pts[b, j, 1]
                z = pts[a, i, 2] - pts[b, j, 2]
                d2 = x * x + y * y + z * z
                if d2 > D2:
                    continue
                d = np.sqrt(d2)
                pen = (D - d) / R
                e += weight * pen * pen
                g = -2.0 * weight * pen / R / max(d, 1e-300)
                _scatter(node_grad, seg_window, a, t[i], 0, g * x, g * y, g * z)
                _scatter(node_grad, seg_window, b, t[j], 0, -g * x, -g * y, -g * z)
    return e


@njit(cache=_CACHE)
def _bending(coef, seg_window, seg_active, node_grad, curv_grad, ell, kappa_max, w_curv, gt, gw):
    """Bending energy ell * int kappa^2 ds and the curvature barrier
    w_curv * int (kappa^2 / kappa_max^2 - 1)_+^2 dt, with their gradients."""
    e_bend = 0.0
    e_curv = 0.0
    km2 = kappa_max * kappa_max
    for s in range(coef.shape[0]):
        if not seg_active[s]:
            continue
        for i in range(gt.size):
            t = gt[i]
            d1x, d1y, d1z = _c1(coef, s, t, 0), _c1(coef, s, t, 1), _c1(coef, s, t, 2)
            d2x, d2y, d2z = _c2(coef, s, t, 0), _c2(coef, s, t, 1), _c2(coef, s, t, 2)
            cx = d1y * d2z - d1z * d2y
            cy = d1z * d2x - d1x * d2z
            cz = d1x * d2y - d1y * d2x
            n = cx * cx + cy * cy + cz * cz
            sp = d1x * d1x + d1y * d1y + d1z * d1z
            # d2 x c and c x d1: derivatives of n with respect to d1 and d2 (/2).
            ax = d2y * cz - d2z * cy
            ay = d2z * cx - d2x * cz
            az = d2x * cy - d2y * cx
            bx = cy * d1z - cz * d1y
            by = cz * d1x - cx * d1z
            bz = cx * d1y - cy * d1x
            s52 = sp ** -2.5
            wq = ell * gw[i]
            e_bend += wq * n * s52
            f1 = wq * 2.0 * s52
            f2 = wq * 5.0 * n * s52 / sp
            _scatter(node_grad, seg_window, s, t, 1, f1 * ax - f2 * d1x, f1 * ay - f2 * d1y, f1 * az - f2 * d1z)
            _scatter(node_grad, seg_window, s, t, 2, f1 * bx, f1 * by, f1 * bz)
            k2 = n / (sp * sp * sp)
            excess = k2 / km2 - 1.0
            if excess > 0.0:
                e_curv += w_curv * excess * excess * gw[i]
                dphi = w_curv * 2.0 * excess / km2 * gw[i]
                g1 = dphi * 2.0 / (sp * sp * sp)
                g2 = dphi * 6.0 * n / (sp * sp * sp * sp)
                _scatter(curv_grad, seg_window, s, t, 1, g1 * ax - g2 * d1x, g1 * ay - g2 * d1y, g1 * az - g2 * d1z)
                _scatter(curv_grad, seg_window, s, t, 2, g1 * bx, g1 * by, g1 * bz)
    return e_bend, e_curv


@njit(cache=_CACHE)
def group_lengths(coef, group_segments, gt, gw):
    """Length of every group of segments ((g, k) int, -1 padded): (g,) float."""
    G = group_segments.shape[0]
    out = np.zeros(G)
    for g in range(G):
        for k in range(group_segments.shape[1]):
            s = group_segments[g, k]
            if s < 0:
                continue
            for i in range(gt.size):
                t = gt[i]
                v = 0.0
                for d in range(3):
                    v += _c1(coef, s, t, d) ** 2
                out[g] += gw[i] * np.sqrt(v)
    return out


@njit(cache=_CACHE)
def _length(coef, seg_window, node_grad, group_segments, targets, gt, gw):
    """sum over groups ((L - L0) / L0)^2 and its gradient."""
    L = group_lengths(coef, group_segments, gt, gw)
    e = 0.0
    for g in range(L.size):
        rel = (L[g] - targets[g]) / targets[g]
        e += rel * rel
        coefg = 2.0 * rel / targets[g]
        for k in range(group_segments.shape[1]):
            s = group_segments[g, k]
            if s < 0:
                continue
            for i in range(gt.size):
                t = gt[i]
                v0, v1, v2 = _c1(coef, s, t, 0), _c1(coef, s, t, 1), _c1(coef, s, t, 2)
                f = coefg * gw[i] / np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
                _scatter(node_grad, seg_window, s, t, 1, f * v0, f * v1, f * v2)
    return e


@njit(cache=_CACHE)
def energy(nodes, seg_window, seg_piece, seg_local, seg_course, seg_pos, seg_active, piece_seg0, piece_nseg,
           c_pa, c_pb, c_ua, c_ub, group_segments, group_targets,
           R, D, ell, alpha, beta, gamma, penetration, curvature, curvature_radius,
           crossing_window, crossing_samples, contact_window, contact_grid, pen_t, gt, gw):
    """F and its gradient with respect to the nodes (N, 3); and the five terms
    (contact, penetration, bending, curvature, length), unweighted except the
    penetration (weighted by ``penetration``) and the barrier (by ``curvature``)."""
    coef = coefficients(nodes, seg_window)
    Gd = np.zeros_like(nodes)
    terms = np.zeros(5)
    # Designed contacts, two-sided, at their XY crossings.
    if c_pa.size:
        ua_c, ub_c = crossings(coef, piece_seg0, piece_nseg, c_pa, c_pb, c_ua, c_ub, crossing_window, crossing_samples, 8)
        ua, ub, dist = contact_minima(coef, piece_seg0, piece_nseg, c_pa, c_pb, ua_c, ub_c, contact_window, contact_grid)
        dE = np.empty(dist.size)
        for c in range(dist.size):
            dev = (dist[c] - D) / R
            terms[T_CONTACT] += dev * dev
            dE[c] = 2.0 * dev / R
        _pair_gradient(coef, seg_window, piece_seg0, piece_nseg, Gd, c_pa, ua, c_pb, ub, dist, dE)
        _window_gradient(coef, seg_window, piece_seg0, piece_nseg, Gd, c_pa, c_pb, ua, ub, dist, ua_c, ub_c, contact_window, dE)
    # Interpenetration anywhere: over sample pairs (smooth) and over the exact
    # local minima, for what falls between samples.
    # One sweep of segment boxes serves both, at the wider reach.
    t6 = (np.arange(6) + 0.5) / 6
    pts6 = sample_points(coef, t6)
    reach = D + sample_spacing(coef, pts6)
    lo, hi = segment_boxes(coef)
    pairs = box_pairs(lo, hi, reach)
    terms[T_PENETRATION] = _penetration(coef, pairs, seg_window, seg_course, seg_pos, seg_active, Gd, D, R, penetration, pen_t)
    pa, ua, pb, ub, dist = _close_pairs_among(coef, pairs, pts6, t6, reach, seg_piece, seg_local, seg_course, seg_pos,
                                              seg_active, piece_seg0, piece_nseg, D, True)
    dE = np.empty(dist.size)
    for c in range(dist.size):
        pen = max(0.0, D - dist[c]) / R
        terms[T_PENETRATION] += penetration * pen * pen
        dE[c] = -penetration * 2.0 * pen / R
    _pair_gradient(coef, seg_window, piece_seg0, piece_nseg, Gd, pa, ua, pb, ub, dist, dE)
    Gb = np.zeros_like(nodes)
    Gc = np.zeros_like(nodes)
    terms[T_BENDING], terms[T_CURVATURE] = _bending(coef, seg_window, seg_active, Gb, Gc, ell,
                                                    1.0 / (curvature_radius * R), curvature, gt, gw)
    Gl = np.zeros_like(nodes)
    if group_segments.shape[0]:
        terms[T_LENGTH] = _length(coef, seg_window, Gl, group_segments, group_targets, gt, gw)
    G = alpha * Gd + beta * Gb + Gc + gamma * Gl
    f = alpha * (terms[T_CONTACT] + terms[T_PENETRATION]) + beta * terms[T_BENDING] + terms[T_CURVATURE] + gamma * terms[T_LENGTH]
    return f, G, terms


def warm_up() -> str:
    """Compile (first run after an install, about half a minute) or load
    (about a second) every kernel, by running it on two small crossing curves.
    Returns the numba version, for reports."""
    import numba

    # Two 7-node curves crossing in XY, one above the other.
    s = np.linspace(-3.0, 3.0, 7)
    nodes = np.concatenate([np.stack([s, 0 * s, 0 * s + 1.0], 1), np.stack([0 * s, s, 0 * s - 1.0], 1)])
    window = np.concatenate([np.arange(4)[None, :] + np.arange(4)[:, None], 7 + np.arange(4)[None, :] + np.arange(4)[:, None]])
    seg_piece = np.repeat(np.arange(2), 4).astype(np.int64)
    seg_local = np.tile(np.arange(4), 2).astype(np.int64)
    seg_pos = np.tile(np.arange(4) + 0.5, 2)
    active = np.ones(8, dtype=np.bool_)
    seg0 = np.array([0, 4], dtype=np.int64)
    nseg = np.array([4, 4], dtype=np.int64)
    one = np.zeros(1, dtype=np.int64)
    half = np.array([2.0])
    groups = np.arange(8, dtype=np.int64).reshape(2, 4)
    gt = np.array([0.25, 0.75])
    gw = np.array([0.5, 0.5])
    energy(nodes, window.astype(np.int64), seg_piece, seg_local, seg_piece, seg_pos, active, seg0, nseg,
           one, one + 1, half, half, groups, np.array([6.0, 6.0]),
           0.75, 1.505, 12.8, 1.0, 1.0, 1.0, 100.0, 1.0, 1.35, 1.25, 16, 0.35, 9, gt, gt, gw)
    coef = coefficients(nodes, window.astype(np.int64))
    close_pairs(coef, window.astype(np.int64), seg_piece, seg_local, seg_piece, seg_pos, active, seg0, nseg, 3.0, 6, True)
    refine_many(coef, seg0, nseg, one, half, one + 1, half, half - 2, half + 2, half - 2, half + 2, 40, 1e-13)
    group_lengths(coef, groups, gt, gw)
    polyline_crossings(nodes[:7, :2].copy(), nodes[7:, :2].copy())
    return f"numba {numba.__version__}"

"""Compiled segment arithmetic: power-basis coefficients, evaluation, boxes, polyline crossings.

Conventions of every kernel: ``coef`` (S, 4, 3) float is the power-basis form
of every Catmull-Rom segment, C(t) = sum_k t^k coef[s, k]; a piece parameter
u lies in [0, n_segments] of its piece and maps to global segment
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

#: Width, in units of R, of the rounded corner of the interpenetration
#: penalty's hinge (:func:`hinge`).
HINGE_WIDTH = 1e-3


@njit(cache=True)
def hinge(t, width):
    """The interpenetration hinge: value, first and second derivative at depth t (in R).

    max(0, t)^2 with its corner rounded so that it is twice continuously
    differentiable: the second derivative ramps linearly from 0 at t = 0 to
    2 at t = width, so s = t^3 / (3 width) there and
    t^2 - width t + width^2 / 3 beyond (the square shifted by width / 2 and
    raised by width^2 / 12). The plain square's second derivative jumps
    from 0 to 2 at t = 0, exactly where a designed contact sits (d = D), and
    Newton's quadratic model of F is then wrong on one side or the other of
    every sample pair near a contact: the trust region shrank to nothing
    (jersey 1 x 1: 500 iterations without converging). Rounded, the model
    is right within ``width`` R of the corner, and that is where the steps
    end up.
    """
    if t <= 0.0:
        return 0.0, 0.0, 0.0
    if t < width:
        return t * t * t / (3.0 * width), t * t / width, 2.0 * t / width
    return t * t - width * t + width * width / 3.0, 2.0 * t - width, 2.0


@njit(cache=True)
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


@njit(cache=True)
def basis(t, order):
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


@njit(cache=True)
def point_at(a, s, t, d):
    """Return coordinate d of segment s at local t (power form ``a``)."""
    return a[s, 0, d] + t * (a[s, 1, d] + t * (a[s, 2, d] + t * a[s, 3, d]))


@njit(cache=True)
def tangent_at(a, s, t, d):
    """Return coordinate d of dC/dt of segment s at local t."""
    return a[s, 1, d] + t * (2.0 * a[s, 2, d] + 3.0 * t * a[s, 3, d])


@njit(cache=True)
def second_at(a, s, t, d):
    """Return coordinate d of d2C/dt2 of segment s at local t."""
    return 2.0 * a[s, 2, d] + 6.0 * t * a[s, 3, d]


@njit(cache=True)
def locate(piece, u, piece_seg0, piece_nseg):
    """Return the global segment and local t of piece parameter u."""
    n = piece_nseg[piece]
    k = int(np.floor(u))
    if k < 0:
        k = 0
    if k > n - 1:
        k = n - 1
    return piece_seg0[piece] + k, u - k


@njit(cache=True)
def distance2(coef, sa, ta, sb, tb):
    """Return the squared distance between two curve points."""
    f = 0.0
    for d in range(3):
        r = point_at(coef, sa, ta, d) - point_at(coef, sb, tb, d)
        f += r * r
    return f


@njit(cache=True)
def scatter(node_grad, seg_window, s, t, order, v0, v1, v2):
    """node_grad[window(s)] += basis(t) * v."""
    w = basis(t, order)
    for j in range(4):
        n = seg_window[s, j]
        node_grad[n, 0] += w[j] * v0
        node_grad[n, 1] += w[j] * v1
        node_grad[n, 2] += w[j] * v2


@njit(cache=True)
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


@njit(cache=True)
def box_pairs(lo, hi, margin):
    """Return the pairs (a < b) of boxes closer than ``margin`` in every axis: (m, 2) int.

    Sorted by (a, b); sweep and prune along x (:func:`sampled_pairs` without samples).
    """
    return sampled_pairs(lo, hi, margin, np.empty((lo.shape[0], 0, 3)))


@njit(cache=True)
def strip_index(y, y0, h, top):
    """Return the strip ``(y - y0) // h`` of coordinate y, clamped to 0 .. ``top``.

    An index computed from a float: ``int()`` of NaN, an infinity or a
    quotient beyond the int64 range is undefined (it gave -2**63, and the
    count below was written before its array: a line-search trial point of
    non-finite nodes corrupted the heap). Clamped, every box lands in a strip
    that exists; a pair of boxes both beyond ``top`` shares the last strip.
    """
    s = (y - y0) // h
    if not s > 0.0:  # negative, or NaN
        return 0
    if s >= top:
        return top
    return int(s)


@njit(cache=True)
def sampled_pairs(lo, hi, margin, pts):
    """Return the pairs (a < b) of segments two of whose samples lie within ``margin``: (m, 2) int.

    The pairs whose boxes ``lo``, ``hi`` (S, 3) are closer than ``margin``
    in every axis and, when ``pts`` (S, q, 3) has samples (q > 0), two of
    whose samples are; sorted by (a, b). The boxes are put in strips along y
    (a box in every strip its y-range plus margin touches) and each strip is
    swept and pruned along x: a sweep along x alone meets every course at the
    same x, so its work grew with the square of the rows (64 x 64: 24 times
    the 32 x 32's). A pair is reported only in the strip holding the larger
    of its two lower y bounds, which both boxes reach. The samples are tested
    during the sweep, so memory grows with the pairs kept, not with the boxes
    that overlap (a wild trial point of a line search once asked for 2 GB).
    """
    S = lo.shape[0]
    q = pts.shape[1]
    m2 = margin * margin
    cap = 1024
    out = np.empty((cap, 2), dtype=np.int64)
    m = 0
    if S < 2:
        return out[:0]
    ext = np.empty(S)
    for i in range(S):
        ext[i] = hi[i, 1] - lo[i, 1]
    h = 2.0 * np.median(ext) + margin
    y0 = lo[:, 1].min()
    if not h > 0.0:
        h = 1.0
    first = np.empty(S, dtype=np.int64)
    last = np.empty(S, dtype=np.int64)
    n_strips = 0
    for i in range(S):
        first[i] = strip_index(lo[i, 1], y0, h, S)
        last[i] = strip_index(hi[i, 1] + margin, y0, h, S)
        n_strips = max(n_strips, last[i] + 1)
    # Members of each strip (CSR), each strip's members sorted by lower x.
    count = np.zeros(n_strips + 1, dtype=np.int64)
    for i in range(S):
        for t in range(first[i], last[i] + 1):
            count[t + 1] += 1
    start = np.cumsum(count)
    members = np.empty(start[-1], dtype=np.int64)
    fill = start[:-1].copy()
    for i in range(S):
        for t in range(first[i], last[i] + 1):
            members[fill[t]] = i
            fill[t] += 1
    for t in range(n_strips):
        strip = members[start[t] : start[t + 1]]
        order = strip[np.argsort(lo[strip, 0])]
        n = order.size
        for ii in range(n):
            i = order[ii]
            xi = hi[i, 0] + margin
            for jj in range(ii + 1, n):
                j = order[jj]
                if lo[j, 0] > xi:
                    break
                if lo[j, 1] > hi[i, 1] + margin or lo[i, 1] > hi[j, 1] + margin:
                    continue
                if strip_index(max(lo[i, 1], lo[j, 1]), y0, h, S) != t:
                    continue  # reported in its own strip
                if lo[j, 2] > hi[i, 2] + margin or lo[i, 2] > hi[j, 2] + margin:
                    continue
                near = q == 0
                for u in range(q):
                    for v in range(q):
                        e = 0.0
                        for d in range(3):
                            e += (pts[i, u, d] - pts[j, v, d]) ** 2
                        if e <= m2:
                            near = True
                            break
                    if near:
                        break
                if not near:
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


@njit(cache=True)
def not_neighbours(seg_course, seg_pos, a, b, separation):
    """Whether segments a and b are on different yarns or far apart along one."""
    return seg_course[a] != seg_course[b] or abs(seg_pos[a] - seg_pos[b]) >= separation


@njit(cache=True)
def line_intersection(A, i, B, j):
    """Return where segment i of polyline A (n, 2) meets segment j of B (m, 2).

    The parameters (ta, tb) along each of the intersection of their lines;
    NaN when they are parallel, so every range test on it fails.
    """
    dax, day = A[i + 1, 0] - A[i, 0], A[i + 1, 1] - A[i, 1]
    dbx, dby = B[j + 1, 0] - B[j, 0], B[j + 1, 1] - B[j, 1]
    den = dax * dby - day * dbx
    if abs(den) <= 1e-14:
        return np.nan, np.nan
    rx, ry = B[j, 0] - A[i, 0], B[j, 1] - A[i, 1]
    return (rx * dby - ry * dbx) / den, (rx * day - ry * dax) / den


@njit(cache=True)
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
                ta, tb = line_intersection(A, i, B, j)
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


@njit(cache=True)
def sample_points(coef, t):
    """Points at local parameters t (q,) of every segment: (S, q, 3) float."""
    S, q = coef.shape[0], t.size
    out = np.empty((S, q, 3))
    for s in range(S):
        for i in range(q):
            for d in range(3):
                out[s, i, d] = point_at(coef, s, t[i], d)
    return out


@njit(cache=True)
def sample_spacing(coef, pts):
    """Return the largest gap between consecutive samples (S, q, 3), across joints included.

    It is the most by which a sampled distance can miss a minimum.
    """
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

"""Compiled yarn-yarn contact: every sample of the active yarns against every nearby part of any yarn.

Conventions: ``nodes`` (N, 3); ``window`` (S, 4) node indices of every
segment of every piece; ``yarn`` (S,) an id per segment, equal for the
segments of one infinite yarn; ``pos`` (S,) the segment's position along
its yarn (segments); ``active`` (S,) bool. Active segments carry ``K``
samples at the fixed local parameters ``st`` (K,) with reference
arc-length weights ``sw`` (S, K) (zero for non-active segments).

For each active sample x (a fixed material point) and each segment b of
another yarn, or of its own yarn at least ``separation`` segments away, whose
box comes within ``2 R`` of it, the local minimum of |x - C_b(t)| over
t in [0, 1 - JOINT) is found by safeguarded Newton; a stationary point inside the
segment with distance g < 2 R contributes ``0.5 w psi(g)``, psi(g) =
``(E*/4) (2R - g)^2`` (see :mod:`knitcad.rod.energy`). Gradient by the
envelope theorem; the Hessian includes the foot point's sensitivity
(implicit differentiation of (x - C_b(t)) . C_b'(t) = 0).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ...solve.kernels.segments import basis, box_pairs

#: Feet within this of a segment's end (in its parameter) belong to the next segment.
JOINT = 1e-9


@njit(cache=True)
def _point(P, w):
    x = np.empty(3)
    for d in range(3):
        x[d] = w[0] * P[0, d] + w[1] * P[1, d] + w[2] * P[2, d] + w[3] * P[3, d]
    return x


@njit(cache=True)
def _to_chord(x, a, b):
    """Distance from x to the straight segment a-b."""
    ab2 = 0.0
    ax = 0.0
    for d in range(3):
        ab2 += (b[d] - a[d]) ** 2
        ax += (x[d] - a[d]) * (b[d] - a[d])
    t = ax / ab2 if ab2 > 0.0 else 0.0
    t = min(max(t, 0.0), 1.0)
    g2 = 0.0
    for d in range(3):
        g2 += (x[d] - a[d] - t * (b[d] - a[d])) ** 2
    return np.sqrt(g2)


@njit(cache=True)
def _foot(x, Pb, iterations, seed):
    """Return (t, stationary) for the closest point of segment Pb (4, 3) to x within [0, 1].

    Started from ``seed`` (the previous sample's foot) when it is in [0, 1], else from the best of 9 points.
    """
    best, t = np.inf, 0.5
    for k in range(9 if not 0.0 <= seed <= 1.0 else 0):
        tk = k / 8.0
        w = basis(tk, 0)
        e = 0.0
        for d in range(3):
            v = x[d] - (w[0] * Pb[0, d] + w[1] * Pb[1, d] + w[2] * Pb[2, d] + w[3] * Pb[3, d])
            e += v * v
        if e < best:
            best, t = e, tk
    if 0.0 <= seed <= 1.0:
        t = seed
    f1 = 0.0
    for _ in range(iterations):
        w0 = basis(t, 0)
        w1 = basis(t, 1)
        w2 = basis(t, 2)
        f1 = 0.0
        f2 = 0.0
        for d in range(3):
            c0 = w0[0] * Pb[0, d] + w0[1] * Pb[1, d] + w0[2] * Pb[2, d] + w0[3] * Pb[3, d]
            c1 = w1[0] * Pb[0, d] + w1[1] * Pb[1, d] + w1[2] * Pb[2, d] + w1[3] * Pb[3, d]
            c2 = w2[0] * Pb[0, d] + w2[1] * Pb[1, d] + w2[2] * Pb[2, d] + w2[3] * Pb[3, d]
            r = x[d] - c0
            f1 -= r * c1
            f2 += c1 * c1 - r * c2
        if f2 > 0.0:
            step = -f1 / f2
        else:
            step = -0.05 if f1 > 0 else 0.05
        if step > 0.25:
            step = 0.25
        elif step < -0.25:
            step = -0.25
        tn = min(max(t + step, 0.0), 1.0)
        if abs(tn - t) < 1e-15:
            t = tn
            break
        t = tn
    # Stationary: the derivative vanishes (relative to |x - C| |C'|), not merely clamped.
    w0 = basis(t, 0)
    w1 = basis(t, 1)
    f1 = 0.0
    sc = 0.0
    for d in range(3):
        c0 = w0[0] * Pb[0, d] + w0[1] * Pb[1, d] + w0[2] * Pb[2, d] + w0[3] * Pb[3, d]
        c1 = w1[0] * Pb[0, d] + w1[1] * Pb[1, d] + w1[2] * Pb[2, d] + w1[3] * Pb[3, d]
        f1 -= (x[d] - c0) * c1
        sc += c1 * c1
    stationary = abs(f1) <= 1e-9 * sc
    return t, stationary


@njit(cache=True)
def contact_energy(nodes, window, yarn, pos, active, st, sw, R, Estar, separation, hessian):
    """Contact energy, gradient and Hessian of the active samples against every other part of the yarns.

    Returns (energy, grad (N, 3), rows, cols, vals, records) where
    ``records`` (m, 5) float holds, per contributing sample, its segment,
    sample index, the other segment, the foot parameter and the distance g.
    """
    S = window.shape[0]
    K = st.size
    D = 2.0 * R
    c = 0.25 * Estar
    # Bezier-hull boxes of every segment; candidate pairs closer than 2 R in every axis.
    lo = np.empty((S, 3))
    hi = np.empty((S, 3))
    ch0 = np.empty((S, 3))
    ch1 = np.empty((S, 3))
    dev = np.empty(S)
    bz = np.empty((4, 3))
    P = np.empty((4, 3))
    for s in range(S):
        for j in range(4):
            for d in range(3):
                P[j, d] = nodes[window[s, j], d]
        for d in range(3):
            # Bezier points of the Catmull-Rom segment: P1, P1 + (P2 - P0)/6, P2 - (P3 - P1)/6, P2.
            b0 = P[1, d]
            b1 = P[1, d] + (P[2, d] - P[0, d]) / 6.0
            b2 = P[2, d] - (P[3, d] - P[1, d]) / 6.0
            b3 = P[2, d]
            lo[s, d] = min(min(b0, b1), min(b2, b3))
            hi[s, d] = max(max(b0, b1), max(b2, b3))
            ch0[s, d] = b0
            ch1[s, d] = b3
            bz[1, d] = b1
            bz[2, d] = b2
        # The segment lies in the hull of its Bezier points, so within dev of its chord b0-b3.
        dev[s] = max(_to_chord(bz[1], ch0[s], ch1[s]), _to_chord(bz[2], ch0[s], ch1[s]))
    pairs = box_pairs(lo, hi, D)
    w0s = np.empty((K, 4))
    for i in range(K):
        a0, a1, a2, a3 = basis(st[i], 0)
        w0s[i, 0], w0s[i, 1], w0s[i, 2], w0s[i, 3] = a0, a1, a2, a3
    G = np.zeros_like(nodes)
    cap = 4096
    rows = np.empty(cap if hessian else 0, dtype=np.int64)
    cols = np.empty(cap if hessian else 0, dtype=np.int64)
    vals = np.empty(cap if hessian else 0)
    nh = 0
    rcap = 256
    rec = np.empty((rcap, 5))
    nr = 0
    energy = 0.0
    Pa = np.empty((4, 3))
    Pb = np.empty((4, 3))
    x = np.empty(3)
    r = np.empty(3)
    Jw = np.empty(8)
    c1 = np.empty(3)
    c2 = np.empty(3)
    Fzt = np.empty(24)
    gG = np.empty(24)  # grad of G = |r|^2 / 2
    for k in range(pairs.shape[0] * 2):
        if k < pairs.shape[0]:
            sa, sb = pairs[k, 0], pairs[k, 1]
        else:
            sa, sb = pairs[k - pairs.shape[0], 1], pairs[k - pairs.shape[0], 0]
        if not active[sa]:
            continue
        if yarn[sa] == yarn[sb] and abs(pos[sa] - pos[sb]) < separation:
            continue
        for j in range(4):
            for d in range(3):
                Pa[j, d] = nodes[window[sa, j], d]
                Pb[j, d] = nodes[window[sb, j], d]
        Hacc = np.zeros((24, 24))
        used = False
        seed = -1.0
        for i in range(K):
            for d in range(3):
                x[d] = w0s[i, 0] * Pa[0, d] + w0s[i, 1] * Pa[1, d] + w0s[i, 2] * Pa[2, d] + w0s[i, 3] * Pa[3, d]
            # Quick rejection: the sample 2 R or farther from b's box (which holds the segment).
            gap2 = 0.0
            for d in range(3):
                if x[d] < lo[sb, d]:
                    gap2 += (lo[sb, d] - x[d]) ** 2
                elif x[d] > hi[sb, d]:
                    gap2 += (x[d] - hi[sb, d]) ** 2
            if gap2 >= D * D or _to_chord(x, ch0[sb], ch1[sb]) - dev[sb] >= D:
                seed = -1.0
                continue
            t, stationary = _foot(x, Pb, 30, seed)
            seed = t if stationary else -1.0
            # A foot at the joint with the next segment is that segment's (at its t = 0): counted once.
            if not stationary or t >= 1.0 - JOINT:
                continue
            wb0 = basis(t, 0)
            wb1 = basis(t, 1)
            wb2 = basis(t, 2)
            g2 = 0.0
            for d in range(3):
                r[d] = x[d] - (wb0[0] * Pb[0, d] + wb0[1] * Pb[1, d] + wb0[2] * Pb[2, d] + wb0[3] * Pb[3, d])
                g2 += r[d] * r[d]
            if g2 >= D * D:
                continue
            g = np.sqrt(g2)
            wgt = 0.5 * sw[sa, i]
            ov = D - g
            energy += wgt * c * ov * ov
            dpsi = -2.0 * wgt * c * ov  # d(w psi)/dg
            for j in range(4):
                for d in range(3):
                    G[window[sa, j], d] += dpsi * w0s[i, j] * r[d] / g
                    G[window[sb, j], d] -= dpsi * wb0[j] * r[d] / g
            if nr == rcap:
                rcap *= 2
                grown = np.empty((rcap, 5))
                grown[:nr] = rec[:nr]
                rec = grown
            rec[nr, 0], rec[nr, 1], rec[nr, 2], rec[nr, 3], rec[nr, 4] = sa, i, sb, t, g
            nr += 1
            if not hessian:
                continue
            # z = (P_a (12), P_b (12)); r = J z with J = [wa (x) I, -wb (x) I].
            for j in range(4):
                Jw[j] = w0s[i, j]
                Jw[4 + j] = -wb0[j]
            for d in range(3):
                c1[d] = wb1[0] * Pb[0, d] + wb1[1] * Pb[1, d] + wb1[2] * Pb[2, d] + wb1[3] * Pb[3, d]
                c2[d] = wb2[0] * Pb[0, d] + wb2[1] * Pb[1, d] + wb2[2] * Pb[2, d] + wb2[3] * Pb[3, d]
            Ftt = 0.0
            for d in range(3):
                Ftt += c1[d] * c1[d] - r[d] * c2[d]
            # F_zt = -(J^T C_b') - [0; wb' (x) r]   (24,)
            for j in range(8):
                for d in range(3):
                    Fzt[3 * j + d] = -Jw[j] * c1[d]
            for j in range(4):
                for d in range(3):
                    Fzt[12 + 3 * j + d] -= wb1[j] * r[d]
            for j in range(8):
                for d in range(3):
                    gG[3 * j + d] = Jw[j] * r[d]
            ddpsi = 2.0 * wgt * c  # d2(w psi)/dg2
            # d2(w psi) = psi'' grad g grad g^T + psi' (hess G / g - grad G grad G^T / g^3).
            inv_tt = 1.0 / Ftt if Ftt > 0.0 else 0.0
            a_ = dpsi / g
            b_ = ddpsi / g2 - dpsi / (g * g2)
            for p in range(24):
                jp, dp = p // 3, p % 3
                fp = Fzt[p] * inv_tt
                gp = gG[p] * b_
                for qq in range(24):
                    hG = -fp * Fzt[qq]
                    if dp == qq % 3:
                        hG += Jw[jp] * Jw[qq // 3]
                    Hacc[p, qq] += a_ * hG + gp * gG[qq]
            used = True
        if hessian and used:
            # One block per pair of segments: every sample of sa against sb shares their 8 nodes.
            if nh + 576 > cap:
                while nh + 576 > cap:
                    cap *= 2
                r2 = np.empty(cap, dtype=np.int64)
                c2_ = np.empty(cap, dtype=np.int64)
                v2 = np.empty(cap)
                r2[:nh], c2_[:nh], v2[:nh] = rows[:nh], cols[:nh], vals[:nh]
                rows, cols, vals = r2, c2_, v2
            for p in range(24):
                jp, dp = p // 3, p % 3
                np_ = window[sa, jp] if jp < 4 else window[sb, jp - 4]
                for qq in range(24):
                    jq, dq = qq // 3, qq % 3
                    nq = window[sa, jq] if jq < 4 else window[sb, jq - 4]
                    rows[nh] = 3 * np_ + dp
                    cols[nh] = 3 * nq + dq
                    vals[nh] = Hacc[p, qq]
                    nh += 1
    return energy, G, rows[:nh], cols[:nh], vals[:nh], rec[:nr]

"""Compiled second derivatives of the cost function with respect to the control points.

The Hessian of :func:`knitcad.solve.kernels.energy`'s F, term by term (the
mathematics is in :func:`knitcad.solve.energy.energy_hessian`). Storage: the
Hessian is symmetric and couples a node mostly with its neighbours along its
piece, so its upper triangle is kept as 3 x 3 blocks in a node band, ``band``
(N, BAND, 3, 3): ``band[i, k]`` is the block of nodes ``i`` and ``i + k``; the
few blocks farther apart (a contact or a near approach between two pieces)
go to a list, ``cross_i``, ``cross_j`` (m,) int with ``cross_i < cross_j``
and ``cross_v`` (m, 3, 3). :func:`knitcad.solve.energy.energy_hessian`
turns both into one sparse matrix.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .closest import close_pairs_among
from .contacts import contact_minima, crossings
from .segments import (
    HINGE_WIDTH,
    MIN_YARN_SEPARATION,
    basis,
    coefficients,
    hinge,
    locate,
    not_neighbours,
    point_at,
    sample_points,
    sample_spacing,
    sampled_pairs,
    second_at,
    segment_boxes,
    tangent_at,
)

#: Node offsets 0 .. BAND - 1 kept in the band: a length group of four
#: segments couples seven consecutive nodes.
BAND = 7

#: A closest-point parameter this close to a bound of its interval is on it.
ON_BOUND = 1e-9


@njit(cache=True)
def _scatter(band, cross_i, cross_j, cross_v, m, nodes, E, k):
    """Add the element matrix ``E`` (3 k, 3 k) over ``nodes`` (k,) to the Hessian; return the new list length.

    Only the upper triangle is stored: the block of nodes (i, j) with i <= j.
    """
    for a in range(k):
        na = nodes[a]
        for b in range(k):
            nb = nodes[b]
            if nb < na:
                continue
            off = nb - na
            if off < BAND:
                for p in range(3):
                    for q in range(3):
                        band[na, off, p, q] += E[3 * a + p, 3 * b + q]
            else:
                cross_i[m] = na
                cross_j[m] = nb
                for p in range(3):
                    for q in range(3):
                        cross_v[m, p, q] = E[3 * a + p, 3 * b + q]
                m += 1
    return m


@njit(cache=True)
def _curvature_form(a, b, power, g, H, work):
    """Value, gradient (6,) and Hessian (6, 6) of |a x b|^2 |a|^(-2 power) with respect to (a, b).

    ``a`` = C', ``b`` = C''; power 5/2 gives the bending integrand
    kappa^2 |C'|, power 3 gives kappa^2. ``work`` (3, 3) is scratch.
    """
    s = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
    bb = b[0] * b[0] + b[1] * b[1] + b[2] * b[2]
    ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    n = s * bb - ab * ab
    q = s**-power
    c1 = -2.0 * power * s ** (-power - 1.0)
    c2 = 4.0 * power * (power + 1.0) * s ** (-power - 2.0)
    na, nb, qa = work[0], work[1], work[2]
    for i in range(3):
        na[i] = 2.0 * (bb * a[i] - ab * b[i])
        nb[i] = 2.0 * (s * b[i] - ab * a[i])
        qa[i] = c1 * a[i]
    for i in range(3):
        g[i] = q * na[i] + n * qa[i]
        g[3 + i] = q * nb[i]
    for i in range(3):
        for j in range(3):
            dij = 1.0 if i == j else 0.0
            naa = 2.0 * (bb * dij - b[i] * b[j])
            nbb = 2.0 * (s * dij - a[i] * a[j])
            nab = 2.0 * (2.0 * a[i] * b[j] - b[i] * a[j] - ab * dij)
            qaa = c1 * dij + c2 * a[i] * a[j]
            H[i, j] = q * naa + na[i] * qa[j] + qa[i] * na[j] + n * qaa
            H[i, 3 + j] = q * nab + qa[i] * nb[j]
            H[3 + j, i] = H[i, 3 + j]
            H[3 + i, 3 + j] = q * nbb
    return n * q


@njit(cache=True)
def _segment_terms(
    coef, seg_window, seg_active, seg_len, band, cross_i, cross_j, cross_v, m, ell, beta, kappa_max, w_curv, gt, gw
):
    """Bending, the curvature barrier and the length term's curvature part, segment by segment.

    ``seg_len`` (S,): 2 gamma (L - L0) / L0^2 of the segment's length group
    (0 outside any), the factor of the Hessian of L.
    """
    E = np.zeros((12, 12))
    H6 = np.zeros((6, 6))
    Hk = np.zeros((6, 6))
    g6 = np.zeros(6)
    gk = np.zeros(6)
    work = np.empty((3, 3))
    a = np.empty(3)
    b = np.empty(3)
    nodes = np.empty(4, dtype=np.int64)
    ng = gt.size
    B1 = np.empty((ng, 4))
    B2 = np.empty((ng, 4))
    for i in range(ng):
        w1 = basis(gt[i], 1)
        w2 = basis(gt[i], 2)
        for j in range(4):
            B1[i, j] = w1[j]
            B2[i, j] = w2[j]
    km2 = kappa_max * kappa_max
    for s in range(coef.shape[0]):
        if not seg_active[s] and seg_len[s] == 0.0:
            continue
        E[:, :] = 0.0
        for i in range(ng):
            t = gt[i]
            for d in range(3):
                a[d] = coef[s, 1, d] + t * (2.0 * coef[s, 2, d] + 3.0 * t * coef[s, 3, d])
                b[d] = 2.0 * coef[s, 2, d] + 6.0 * t * coef[s, 3, d]
            H6[:, :] = 0.0
            if seg_active[s]:
                _curvature_form(a, b, 2.5, g6, H6, work)
                wq = beta * ell * gw[i]
                for p in range(6):
                    for q in range(6):
                        H6[p, q] *= wq
                if w_curv != 0.0:
                    k2 = _curvature_form(a, b, 3.0, gk, Hk, work)
                    excess = k2 / km2 - 1.0
                    if excess > 0.0:
                        d1 = w_curv * gw[i] * 2.0 * excess / km2
                        d2 = w_curv * gw[i] * 2.0 / (km2 * km2)
                        for p in range(6):
                            for q in range(6):
                                H6[p, q] += d2 * gk[p] * gk[q] + d1 * Hk[p, q]
            if seg_len[s] != 0.0:
                # d2|C'| = (I - t t^T) / |C'|.
                sp2 = a[0] * a[0] + a[1] * a[1] + a[2] * a[2]
                c = seg_len[s] * gw[i] / np.sqrt(sp2)
                for p in range(3):
                    for q in range(3):
                        H6[p, q] += c * ((1.0 if p == q else 0.0) - a[p] * a[q] / sp2)
            for j in range(4):
                b1j, b2j = B1[i, j], B2[i, j]
                for k in range(4):
                    f11 = b1j * B1[i, k]
                    f12 = b1j * B2[i, k]
                    f21 = b2j * B1[i, k]
                    f22 = b2j * B2[i, k]
                    for p in range(3):
                        for q in range(3):
                            E[3 * j + p, 3 * k + q] += (
                                f11 * H6[p, q] + f12 * H6[p, 3 + q] + f21 * H6[3 + p, q] + f22 * H6[3 + p, 3 + q]
                            )
        for j in range(4):
            nodes[j] = seg_window[s, j]
        m = _scatter(band, cross_i, cross_j, cross_v, m, nodes, E, 4)
    return m


@njit(cache=True)
def _group_terms(coef, seg_window, group_segments, targets, gamma, band, cross_i, cross_j, cross_v, m, gt, gw):
    """The length term's rank-one part, 2 gamma / L0^2 grad L grad L^T, group by group."""
    G, K = group_segments.shape
    for g in range(G):
        lo = 1 << 62
        hi = -1
        for k in range(K):
            s = group_segments[g, k]
            if s < 0:
                continue
            for j in range(4):
                lo = min(lo, seg_window[s, j])
                hi = max(hi, seg_window[s, j])
        if hi < 0:
            continue
        n_loc = hi - lo + 1
        v = np.zeros(3 * n_loc)
        for k in range(K):
            s = group_segments[g, k]
            if s < 0:
                continue
            for i in range(gt.size):
                t = gt[i]
                d0, d1, d2 = tangent_at(coef, s, t, 0), tangent_at(coef, s, t, 1), tangent_at(coef, s, t, 2)
                f = gw[i] / np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
                w = basis(t, 1)
                for j in range(4):
                    r = seg_window[s, j] - lo
                    v[3 * r] += f * w[j] * d0
                    v[3 * r + 1] += f * w[j] * d1
                    v[3 * r + 2] += f * w[j] * d2
        c = 2.0 * gamma / (targets[g] * targets[g])
        E = np.empty((3 * n_loc, 3 * n_loc))
        for p in range(3 * n_loc):
            for q in range(3 * n_loc):
                E[p, q] = c * v[p] * v[q]
        nodes = lo + np.arange(n_loc)
        m = _scatter(band, cross_i, cross_j, cross_v, m, nodes, E, n_loc)
    return m


@njit(cache=True)
def _closest_element(coef, seg_window, piece_seg0, piece_nseg, pa, ua, pb, ub, fix_a, fix_b, e1, e2, E, nodes):
    """Element matrix (24, 24) of e(d), d the distance between the closest points C_a(u_a), C_b(u_b).

    ``e1``, ``e2``: e'(d) and e''(d). The Hessian is e'' grad d grad d^T + e' d2d
    with the closest points' motion included (implicit differentiation of
    dd/du = 0): d2d = f_PP - f_uP^T f_uu^-1 f_uP, f = |C_a(u_a) - C_b(u_b)|
    over the control points P and the free parameters u (a parameter fixed
    on a bound of its interval does not move). ``nodes`` (8,) receives the
    two segments' window nodes.
    """
    s1, t1 = locate(pa, ua, piece_seg0, piece_nseg)
    s2, t2 = locate(pb, ub, piece_seg0, piece_nseg)
    r = np.empty(3)
    ra = np.empty(3)
    rb = np.empty(3)
    caa = np.empty(3)
    cbb = np.empty(3)
    for d in range(3):
        r[d] = point_at(coef, s1, t1, d) - point_at(coef, s2, t2, d)
        ra[d] = tangent_at(coef, s1, t1, d)
        rb[d] = -tangent_at(coef, s2, t2, d)
        caa[d] = second_at(coef, s1, t1, d)
        cbb[d] = second_at(coef, s2, t2, d)
    dist = np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
    dist = max(dist, 1e-300)
    n = r / dist
    Pi = np.empty((3, 3))
    for p in range(3):
        for q in range(3):
            Pi[p, q] = ((1.0 if p == q else 0.0) - n[p] * n[q]) / dist
    w0a = basis(t1, 0)
    w0b = basis(t2, 0)
    w1a = basis(t1, 1)
    w1b = basis(t2, 1)
    c = np.empty(8)
    for j in range(4):
        c[j] = w0a[j]
        c[4 + j] = -w0b[j]
        nodes[j] = seg_window[s1, j]
        nodes[4 + j] = seg_window[s2, j]
    Pra = np.zeros(3)
    Prb = np.zeros(3)
    for p in range(3):
        for q in range(3):
            Pra[p] += Pi[p, q] * ra[q]
            Prb[p] += Pi[p, q] * rb[q]
    h11 = h22 = h12 = 0.0
    for p in range(3):
        h11 += ra[p] * Pra[p] + n[p] * caa[p]
        h22 += rb[p] * Prb[p] - n[p] * cbb[p]
        h12 += ra[p] * Prb[p]
    # f_uP (2, 24).
    fu = np.zeros((2, 24))
    for j in range(8):
        for p in range(3):
            fu[0, 3 * j + p] = c[j] * Pra[p]
            fu[1, 3 * j + p] = c[j] * Prb[p]
    for j in range(4):
        for p in range(3):
            fu[0, 3 * j + p] += w1a[j] * n[p]
            fu[1, 3 * (4 + j) + p] -= w1b[j] * n[p]
    # K = f_uu^-1 over the free parameters (zero rows/columns for fixed ones).
    k11 = k12 = k22 = 0.0
    if not fix_a and not fix_b:
        det = h11 * h22 - h12 * h12
        if h11 > 0.0 and det > 1e-14 * max(h11 * h22, 1e-300):
            k11, k12, k22 = h22 / det, -h12 / det, h11 / det
    elif not fix_a:
        if h11 > 0.0:
            k11 = 1.0 / h11
    elif not fix_b:
        if h22 > 0.0:
            k22 = 1.0 / h22
    for j in range(8):
        for k in range(8):
            for p in range(3):
                for q in range(3):
                    x = 3 * j + p
                    y = 3 * k + q
                    fpp = c[j] * c[k] * Pi[p, q]
                    corr = fu[0, x] * (k11 * fu[0, y] + k12 * fu[1, y]) + fu[1, x] * (k12 * fu[0, y] + k22 * fu[1, y])
                    E[x, y] = e2 * c[j] * n[p] * c[k] * n[q] + e1 * (fpp - corr)
    return dist


@njit(cache=True)
def _pair_terms(
    coef, seg_window, piece_seg0, piece_nseg, pa, ua, pb, ub, lo_a, hi_a, lo_b, hi_b, e1, e2,
    band, cross_i, cross_j, cross_v, m,
):  # fmt: skip
    """Closest-point elements of many pairs (see :func:`_closest_element`); bounds (m,) per pair."""
    E = np.empty((24, 24))
    nodes = np.empty(8, dtype=np.int64)
    for c in range(pa.size):
        if e1[c] == 0.0 and e2[c] == 0.0:
            continue
        fix_a = abs(ua[c] - lo_a[c]) < ON_BOUND or abs(ua[c] - hi_a[c]) < ON_BOUND
        fix_b = abs(ub[c] - lo_b[c]) < ON_BOUND or abs(ub[c] - hi_b[c]) < ON_BOUND
        _closest_element(
            coef, seg_window, piece_seg0, piece_nseg, pa[c], ua[c], pb[c], ub[c], fix_a, fix_b, e1[c], e2[c], E, nodes
        )
        m = _scatter(band, cross_i, cross_j, cross_v, m, nodes, E, 8)
    return m


@njit(cache=True)
def _contact_element(
    coef, seg_window, piece_seg0, piece_nseg, pa, ua, pb, ub, ua_c, ub_c, window, e1, e2, E, nodes
):  # fmt: skip
    """Element matrix (48, 48) of a designed contact's e(d), its window moving with the crossing.

    d is the minimum of f = |C_a(u_a) - C_b(u_b)| over the window of
    parameters centred on the XY crossing (u_a^c, u_b^c)(P). A parameter
    inside its window is free (d is stationary in it); one on an edge of the
    window is u^c(P) +- window and moves with the crossing; one on a piece
    end is fixed. With phi(P, u_F) = f(u_E(P), u_F, P) (E the parameters on
    an edge, F the free ones), d2d = phi_PP - phi_PF phi_FF^-1 phi_FP, where
    the crossing's first and second derivatives come from implicit
    differentiation of C_a,xy(u_a^c) = C_b,xy(u_b^c):
    grad u^c = -J^-1 Phi_P, and sum_e f_e d2u^c_e = sum_i mu_i T^i with
    mu = -J^-T f_E and T^i = sum_k Phi^i_kk grad u^c_k grad u^c_k^T
    + Phi^i_kP grad u^c_k^T + grad u^c_k Phi^i_kP^T. ``nodes`` (16,)
    receives the closest points' and the crossing's window nodes.
    """
    na_, nb_ = float(piece_nseg[pa]), float(piece_nseg[pb])
    on_a = (abs(ua - (ua_c - window)) < ON_BOUND and ua_c - window > 0.0) or (
        abs(ua - (ua_c + window)) < ON_BOUND and ua_c + window < na_
    )
    on_b = (abs(ub - (ub_c - window)) < ON_BOUND and ub_c - window > 0.0) or (
        abs(ub - (ub_c + window)) < ON_BOUND and ub_c + window < nb_
    )
    end_a = not on_a and (ua < ON_BOUND or ua > na_ - ON_BOUND)
    end_b = not on_b and (ub < ON_BOUND or ub > nb_ - ON_BOUND)
    free_a = not on_a and not end_a
    free_b = not on_b and not end_b
    s1, t1 = locate(pa, ua, piece_seg0, piece_nseg)
    s2, t2 = locate(pb, ub, piece_seg0, piece_nseg)
    x1, y1 = locate(pa, ua_c, piece_seg0, piece_nseg)
    x2, y2 = locate(pb, ub_c, piece_seg0, piece_nseg)
    for j in range(4):
        nodes[j] = seg_window[s1, j]
        nodes[4 + j] = seg_window[s2, j]
        nodes[8 + j] = seg_window[x1, j]
        nodes[12 + j] = seg_window[x2, j]
    r = np.empty(3)
    ru = np.empty((2, 3))
    cuu = np.empty((2, 3))
    for d in range(3):
        r[d] = point_at(coef, s1, t1, d) - point_at(coef, s2, t2, d)
        ru[0, d] = tangent_at(coef, s1, t1, d)
        ru[1, d] = -tangent_at(coef, s2, t2, d)
        cuu[0, d] = second_at(coef, s1, t1, d)
        cuu[1, d] = -second_at(coef, s2, t2, d)
    dist = max(np.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]), 1e-300)
    n = r / dist
    Pi = np.empty((3, 3))
    for p in range(3):
        for q in range(3):
            Pi[p, q] = ((1.0 if p == q else 0.0) - n[p] * n[q]) / dist
    w0a, w0b, w1a, w1b = basis(t1, 0), basis(t2, 0), basis(t1, 1), basis(t2, 1)
    c = np.zeros(16)
    for j in range(4):
        c[j] = w0a[j]
        c[4 + j] = -w0b[j]
    # f_P (48), f_u (2), f_uu (2, 2), f_uP (2, 48), f_PP (48, 48).
    fP = np.zeros(48)
    for j in range(8):
        for p in range(3):
            fP[3 * j + p] = c[j] * n[p]
    Pru = np.zeros((2, 3))
    for k in range(2):
        for p in range(3):
            for q in range(3):
                Pru[k, p] += Pi[p, q] * ru[k, q]
    fu = np.zeros(2)
    fuu = np.zeros((2, 2))
    for k in range(2):
        for p in range(3):
            fu[k] += n[p] * ru[k, p]
            fuu[k, k] += n[p] * cuu[k, p]
        for m in range(2):
            for p in range(3):
                fuu[k, m] += ru[m, p] * Pru[k, p]
    fuP = np.zeros((2, 48))
    for j in range(8):
        for p in range(3):
            fuP[0, 3 * j + p] = c[j] * Pru[0, p]
            fuP[1, 3 * j + p] = c[j] * Pru[1, p]
    for j in range(4):
        for p in range(3):
            fuP[0, 3 * j + p] += w1a[j] * n[p]
            fuP[1, 3 * (4 + j) + p] -= w1b[j] * n[p]
    phiPP = np.zeros((48, 48))
    for j in range(8):
        for k in range(8):
            for p in range(3):
                for q in range(3):
                    phiPP[3 * j + p, 3 * k + q] = c[j] * c[k] * Pi[p, q]
    phiP = fP.copy()
    phiFP = fuP.copy()
    if on_a or on_b:
        # The crossing: J, Phi_P (2, 48) on the crossing nodes (x and y only), grad u^c (2, 48).
        ta = np.empty(2)
        tb = np.empty(2)
        sa2 = np.empty(2)
        sb2 = np.empty(2)
        for d in range(2):
            ta[d] = tangent_at(coef, x1, y1, d)
            tb[d] = tangent_at(coef, x2, y2, d)
            sa2[d] = second_at(coef, x1, y1, d)
            sb2[d] = second_at(coef, x2, y2, d)
        j11, j12, j21, j22 = ta[0], -tb[0], ta[1], -tb[1]
        det = j11 * j22 - j12 * j21
        if abs(det) < 1e-300:
            det = 1e-300
        i11, i12, i21, i22 = j22 / det, -j12 / det, -j21 / det, j11 / det
        c0a, c0b, c1a, c1b = basis(y1, 0), basis(y2, 0), basis(y1, 1), basis(y2, 1)
        PhiP = np.zeros((2, 48))
        for j in range(4):
            for d in range(2):
                PhiP[d, 3 * (8 + j) + d] = c0a[j]
                PhiP[d, 3 * (12 + j) + d] = -c0b[j]
        gu = np.zeros((2, 48))
        for x in range(48):
            gu[0, x] = -(i11 * PhiP[0, x] + i12 * PhiP[1, x])
            gu[1, x] = -(i21 * PhiP[0, x] + i22 * PhiP[1, x])
        edge = (on_a, on_b)
        # mu = -J^-T f_E.
        fe0 = fu[0] if on_a else 0.0
        fe1 = fu[1] if on_b else 0.0
        mu0 = -(i11 * fe0 + i21 * fe1)
        mu1 = -(i12 * fe0 + i22 * fe1)
        # Phi^i_kP (i coordinate, k parameter): B1 on the crossing nodes, coordinate i.
        PkP = np.zeros((2, 2, 48))
        for j in range(4):
            for d in range(2):
                PkP[d, 0, 3 * (8 + j) + d] = c1a[j]
                PkP[d, 1, 3 * (12 + j) + d] = -c1b[j]
        Pkk = np.empty((2, 2))
        for d in range(2):
            Pkk[d, 0] = sa2[d]
            Pkk[d, 1] = -sb2[d]
        mu = (mu0, mu1)
        for x in range(48):
            for y in range(48):
                v = 0.0
                for d in range(2):
                    t = 0.0
                    for k in range(2):
                        t += Pkk[d, k] * gu[k, x] * gu[k, y] + PkP[d, k, x] * gu[k, y] + gu[k, x] * PkP[d, k, y]
                    v += mu[d] * t
                phiPP[x, y] += v
        for e in range(2):
            if not edge[e]:
                continue
            for x in range(48):
                phiP[x] += fu[e] * gu[e, x]
                for y in range(48):
                    phiPP[x, y] += fuP[e, x] * gu[e, y] + gu[e, x] * fuP[e, y]
            for e2_ in range(2):
                if not edge[e2_]:
                    continue
                for x in range(48):
                    for y in range(48):
                        phiPP[x, y] += fuu[e, e2_] * gu[e, x] * gu[e2_, y]
            for k in range(2):
                for x in range(48):
                    phiFP[k, x] += fuu[k, e] * gu[e, x]
    # K = phi_FF^-1 over the free parameters.
    k11 = k12 = k22 = 0.0
    if free_a and free_b:
        det2 = fuu[0, 0] * fuu[1, 1] - fuu[0, 1] * fuu[0, 1]
        if fuu[0, 0] > 0.0 and det2 > 1e-14 * max(fuu[0, 0] * fuu[1, 1], 1e-300):
            k11, k12, k22 = fuu[1, 1] / det2, -fuu[0, 1] / det2, fuu[0, 0] / det2
    elif free_a:
        if fuu[0, 0] > 0.0:
            k11 = 1.0 / fuu[0, 0]
    elif free_b:
        if fuu[1, 1] > 0.0:
            k22 = 1.0 / fuu[1, 1]
    for x in range(48):
        for y in range(48):
            corr = phiFP[0, x] * (k11 * phiFP[0, y] + k12 * phiFP[1, y]) + phiFP[1, x] * (
                k12 * phiFP[0, y] + k22 * phiFP[1, y]
            )
            E[x, y] = e2 * phiP[x] * phiP[y] + e1 * (phiPP[x, y] - corr)
    return dist


@njit(cache=True)
def _contact_terms(
    coef, seg_window, piece_seg0, piece_nseg, pa, ua, pb, ub, ua_c, ub_c, window, e1, e2,
    band, cross_i, cross_j, cross_v, m,
):  # fmt: skip
    """The designed contacts' elements (see :func:`_contact_element`)."""
    E = np.empty((48, 48))
    nodes = np.empty(16, dtype=np.int64)
    for c in range(pa.size):
        _contact_element(
            coef, seg_window, piece_seg0, piece_nseg, pa[c], ua[c], pb[c], ub[c], ua_c[c], ub_c[c], window,
            e1[c], e2[c], E, nodes,
        )  # fmt: skip
        m = _scatter(band, cross_i, cross_j, cross_v, m, nodes, E, 16)
    return m


@njit(cache=True)
def _sample_terms(
    coef, pairs, seg_window, seg_course, seg_pos, seg_active, D, R, weight, t, band, cross_i, cross_j, cross_v, m
):
    """The interpenetration term over sample pairs: e = weight hinge((D - d) / R), samples fixed."""
    q = t.size
    pts = sample_points(coef, t)
    D2 = D * D
    E = np.zeros((24, 24))
    nodes = np.empty(8, dtype=np.int64)
    M3 = np.empty((3, 3))
    nv = np.empty(3)
    for k in range(pairs.shape[0]):
        a, b = pairs[k, 0], pairs[k, 1]
        if not not_neighbours(seg_course, seg_pos, a, b, MIN_YARN_SEPARATION):
            continue
        if not (seg_active[a] or seg_active[b]):
            continue
        any_pair = False
        for i in range(q):
            for j in range(q):
                x = pts[a, i, 0] - pts[b, j, 0]
                y = pts[a, i, 1] - pts[b, j, 1]
                z = pts[a, i, 2] - pts[b, j, 2]
                d2 = x * x + y * y + z * z
                if d2 > D2:
                    continue
                if not any_pair:
                    E[:, :] = 0.0
                    any_pair = True
                d = max(np.sqrt(d2), 1e-300)
                n0, n1, n2 = x / d, y / d, z / d
                _, h1, h2 = hinge((D - d) / R, HINGE_WIDTH)
                e2 = weight * h2 / (R * R)
                e1 = -weight * h1 / R
                nv[0], nv[1], nv[2] = n0, n1, n2
                for p in range(3):
                    for r in range(3):
                        M3[p, r] = e2 * nv[p] * nv[r] + e1 * ((1.0 if p == r else 0.0) - nv[p] * nv[r]) / d
                wa = basis(t[i], 0)
                wb = basis(t[j], 0)
                for u in range(8):
                    cu = wa[u] if u < 4 else -wb[u - 4]
                    for v in range(8):
                        cv = wa[v] if v < 4 else -wb[v - 4]
                        f = cu * cv
                        for p in range(3):
                            for r in range(3):
                                E[3 * u + p, 3 * v + r] += f * M3[p, r]
        if any_pair:
            for j in range(4):
                nodes[j] = seg_window[a, j]
                nodes[4 + j] = seg_window[b, j]
            m = _scatter(band, cross_i, cross_j, cross_v, m, nodes, E, 8)
    return m


@njit(cache=True)
def hessian(
    nodes,
    seg_window,
    seg_piece,
    seg_local,
    seg_course,
    seg_pos,
    seg_active,
    piece_seg0,
    piece_nseg,
    c_pa,
    c_pb,
    c_ua,
    c_ub,
    group_segments,
    group_targets,
    R,
    D,
    ell,
    alpha,
    beta,
    gamma,
    penetration,
    curvature,
    curvature_radius,
    crossing_window,
    crossing_samples,
    crossing_iterations,
    contact_window,
    contact_grid,
    pen_t,
    gt,
    gw,
):
    """Return the Hessian of F with respect to the nodes: ``band``, ``cross_i``, ``cross_j``, ``cross_v``.

    Same arguments as :func:`knitcad.solve.kernels.energy`; see the module notes for the storage.
    """
    N = nodes.shape[0]
    coef = coefficients(nodes, seg_window)
    band = np.zeros((N, BAND, 3, 3))
    # Designed contacts.
    n_c = c_pa.size
    if n_c:
        ua_c, ub_c = crossings(
            coef, piece_seg0, piece_nseg, c_pa, c_pb, c_ua, c_ub, crossing_window, crossing_samples, crossing_iterations
        )
        ua, ub, dist = contact_minima(
            coef, piece_seg0, piece_nseg, c_pa, c_pb, ua_c, ub_c, contact_window, contact_grid
        )
    else:
        ua = ub = dist = ua_c = ub_c = np.zeros(0)
    # Interpenetration: the candidate segment pairs and the exact minima, as in energy().
    t6 = (np.arange(6) + 0.5) / 6
    pts6 = sample_points(coef, t6)
    reach = D + sample_spacing(coef, pts6)
    lo, hi = segment_boxes(coef)
    pairs = sampled_pairs(lo, hi, reach, pts6)
    qa, qu, qb, qv, qd = close_pairs_among(
        coef,
        pairs,
        pts6,
        t6,
        reach,
        seg_piece,
        seg_local,
        seg_course,
        seg_pos,
        seg_active,
        piece_seg0,
        piece_nseg,
        D,
        True,
    )
    # Room in the list of far blocks: 16 per pair element (64 per contact: 16 nodes), and a group's node pairs (a segment's
    # window and a four-segment group's nodes are consecutive: they stay in the band).
    cap = 64 * n_c + 16 * (qa.size + pairs.shape[0]) + group_segments.shape[0] * (group_segments.shape[1] + 3) ** 2 + 16
    cross_i = np.empty(cap, dtype=np.int64)
    cross_j = np.empty(cap, dtype=np.int64)
    cross_v = np.empty((cap, 3, 3))
    m = 0
    # Length groups: lengths, then each segment's factor of the Hessian of L.
    S = coef.shape[0]
    seg_len = np.zeros(S)
    G = group_segments.shape[0]
    if G:
        from_lengths = np.zeros(G)
        for g in range(G):
            for k in range(group_segments.shape[1]):
                s = group_segments[g, k]
                if s < 0:
                    continue
                for i in range(gt.size):
                    v = 0.0
                    for d in range(3):
                        v += tangent_at(coef, s, gt[i], d) ** 2
                    from_lengths[g] += gw[i] * np.sqrt(v)
        for g in range(G):
            f = 2.0 * gamma * (from_lengths[g] - group_targets[g]) / (group_targets[g] * group_targets[g])
            for k in range(group_segments.shape[1]):
                s = group_segments[g, k]
                if s >= 0:
                    seg_len[s] += f
    m = _segment_terms(
        coef,
        seg_window,
        seg_active,
        seg_len,
        band,
        cross_i,
        cross_j,
        cross_v,
        m,
        ell,
        beta,
        1.0 / (curvature_radius * R),
        curvature,
        gt,
        gw,
    )
    if G:
        m = _group_terms(
            coef, seg_window, group_segments, group_targets, gamma, band, cross_i, cross_j, cross_v, m, gt, gw
        )
    if n_c:
        e1 = np.empty(n_c)
        e2 = np.empty(n_c)
        for c in range(n_c):
            e1[c] = alpha * 2.0 * (dist[c] - D) / (R * R)
            e2[c] = alpha * 2.0 / (R * R)
        m = _contact_terms(
            coef, seg_window, piece_seg0, piece_nseg, c_pa, ua, c_pb, ub, ua_c, ub_c, contact_window, e1, e2,
            band, cross_i, cross_j, cross_v, m,
        )  # fmt: skip
    m = _sample_terms(
        coef, pairs, seg_window, seg_course, seg_pos, seg_active, D, R, alpha * penetration, pen_t,
        band, cross_i, cross_j, cross_v, m,
    )  # fmt: skip
    n_q = qa.size
    if n_q:
        e1 = np.empty(n_q)
        e2 = np.empty(n_q)
        lo_a = np.zeros(n_q)
        hi_a = np.empty(n_q)
        lo_b = np.zeros(n_q)
        hi_b = np.empty(n_q)
        for c in range(n_q):
            _, h1, h2 = hinge((D - qd[c]) / R, HINGE_WIDTH)
            e1[c] = -alpha * penetration * h1 / R
            e2[c] = alpha * penetration * h2 / (R * R)
            hi_a[c] = float(piece_nseg[qa[c]])
            hi_b[c] = float(piece_nseg[qb[c]])
        m = _pair_terms(
            coef, seg_window, piece_seg0, piece_nseg, qa, qu, qb, qv, lo_a, hi_a, lo_b, hi_b, e1, e2,
            band, cross_i, cross_j, cross_v, m,
        )  # fmt: skip
    return band, cross_i[:m], cross_j[:m], cross_v[:m]


@njit(cache=True)
def to_dense(band, cross_i, cross_j, cross_v):
    """The Hessian in the kernels' storage as a dense symmetric (3 N, 3 N) array."""
    N, K = band.shape[0], band.shape[1]
    out = np.zeros((3 * N, 3 * N))
    for i in range(N):
        for k in range(K):
            j = i + k
            if j >= N:
                break
            for p in range(3):
                for q in range(3):
                    v = band[i, k, p, q]
                    if v == 0.0:
                        continue
                    out[3 * i + p, 3 * j + q] += v
                    if k > 0:
                        out[3 * j + q, 3 * i + p] += v
    for m in range(cross_i.size):
        i, j = cross_i[m], cross_j[m]
        for p in range(3):
            for q in range(3):
                v = cross_v[m, p, q]
                out[3 * i + p, 3 * j + q] += v
                out[3 * j + q, 3 * i + p] += v
    return out


@njit(cache=True)
def merge_blocks(cross_i, cross_j, cross_v, n_nodes):
    """The far blocks with each node pair once: (i, j) sorted, duplicates summed.

    Many sample pairs and contacts add to the same two nodes' block (jersey
    16 x 16: 84,480 blocks); merged here, the variables' CSR is assembled from
    a fraction of the entries.
    """
    m = cross_i.size
    key = cross_i * n_nodes + cross_j
    order = np.argsort(key, kind="mergesort")
    out_i = np.empty(m, dtype=np.int64)
    out_j = np.empty(m, dtype=np.int64)
    out_v = np.zeros((m, 3, 3))
    u = -1
    last = -1
    for t in range(m):
        e = order[t]
        if key[e] != last:
            u += 1
            last = key[e]
            out_i[u] = cross_i[e]
            out_j[u] = cross_j[e]
        for p in range(3):
            for q in range(3):
                out_v[u, p, q] += cross_v[e, p, q]
    return out_i[: u + 1], out_j[: u + 1], out_v[: u + 1]


@njit(cache=True)
def to_variable_csr(band, cross_i, cross_j, cross_v, var, fac, n):
    """The Hessian over the free variables, CSR, where each node coordinate is at most one variable.

    ``var`` (3 N,) int: the variable node coordinate r is ``fac[r]`` times
    (-1 for a constant coordinate), so M^T H M has the entry
    fac[r] fac[c] H[r, c] at (var[r], var[c]). Returns ``indptr`` (n + 1,),
    ``indices`` and ``data``, duplicates summed, columns sorted in each row.
    """
    N, K = band.shape[0], band.shape[1]
    cross_i, cross_j, cross_v = merge_blocks(cross_i, cross_j, cross_v, N)
    cap = 2 * 9 * (N * K + cross_i.size)
    rows = np.empty(cap, dtype=np.int64)
    cols = np.empty(cap, dtype=np.int64)
    vals = np.empty(cap)
    m = 0
    for i in range(N):
        for k in range(K):
            j = i + k
            if j >= N:
                break
            for p in range(3):
                a = var[3 * i + p]
                if a < 0:
                    continue
                for q in range(3):
                    v = band[i, k, p, q]
                    if v == 0.0:
                        continue
                    b = var[3 * j + q]
                    if b < 0:
                        continue
                    w = fac[3 * i + p] * fac[3 * j + q] * v
                    rows[m], cols[m], vals[m] = a, b, w
                    m += 1
                    if k > 0:
                        rows[m], cols[m], vals[m] = b, a, w
                        m += 1
    for e in range(cross_i.size):
        i, j = cross_i[e], cross_j[e]
        for p in range(3):
            a = var[3 * i + p]
            if a < 0:
                continue
            for q in range(3):
                b = var[3 * j + q]
                if b < 0:
                    continue
                w = fac[3 * i + p] * fac[3 * j + q] * cross_v[e, p, q]
                rows[m], cols[m], vals[m] = a, b, w
                m += 1
                rows[m], cols[m], vals[m] = b, a, w
                m += 1
    # Counting sort by row, then each row's entries by column, duplicates summed.
    count = np.zeros(n + 1, dtype=np.int64)
    for e in range(m):
        count[rows[e] + 1] += 1
    start = np.cumsum(count)
    fill = start[:-1].copy()
    c_sorted = np.empty(m, dtype=np.int64)
    v_sorted = np.empty(m)
    for e in range(m):
        r = rows[e]
        c_sorted[fill[r]] = cols[e]
        v_sorted[fill[r]] = vals[e]
        fill[r] += 1
    indptr = np.zeros(n + 1, dtype=np.int64)
    indices = np.empty(m, dtype=np.int64)
    data = np.empty(m)
    where = -np.ones(n, dtype=np.int64)  # position of a column in the current row's output
    nnz = 0
    for r in range(n):
        first = nnz
        for e in range(start[r], start[r + 1]):
            c = c_sorted[e]
            if where[c] >= first:
                data[where[c]] += v_sorted[e]
            else:
                where[c] = nnz
                indices[nnz] = c
                data[nnz] = v_sorted[e]
                nnz += 1
        # Insertion sort of the row by column (a few dozen entries).
        for t in range(first + 1, nnz):
            c, v = indices[t], data[t]
            u = t - 1
            while u >= first and indices[u] > c:
                indices[u + 1] = indices[u]
                data[u + 1] = data[u]
                u -= 1
            indices[u + 1] = c
            data[u + 1] = v
        indptr[r + 1] = nnz
    return indptr, indices[:nnz], data[:nnz]

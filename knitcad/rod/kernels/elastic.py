"""Compiled elastic energy of the yarns: stretching per segment and bending per Gauss point.

Conventions: ``nodes`` (N, 3) control points; ``window`` (S, 4) the node
indices of each active segment; a Gauss rule ``gt``, ``gw`` (q,) on [0, 1].
Per segment: reference length ``L0`` (S,), reference arc-length weights
``ws`` (S, q) (``gw`` times the built curve's speed) and reference curvature
magnitudes ``k0`` (S, q). The Hessian is returned as COO triplets over node
coordinates (index ``3 node + axis``), one dense 12 x 12 block per segment.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ...solve.kernels.segments import basis


@njit(cache=True)
def _curvature2(d1, d2, g, H):
    """Return K = |d1 x d2|^2 / |d1|^6 (the squared curvature); fill its gradient g (6,) and Hessian H (6, 6).

    Uses n = |d1|^2 |d2|^2 - (d1 . d2)^2 = |d1 x d2|^2 and q = |d1|^2.
    """
    q = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    p = d2[0] * d2[0] + d2[1] * d2[1] + d2[2] * d2[2]
    m = d1[0] * d2[0] + d1[1] * d2[1] + d1[2] * d2[2]
    n = q * p - m * m
    if n < 0.0:
        n = 0.0
    gn = np.empty(6)
    gq = np.zeros(6)
    for i in range(3):
        gn[i] = 2.0 * p * d1[i] - 2.0 * m * d2[i]
        gn[3 + i] = 2.0 * q * d2[i] - 2.0 * m * d1[i]
        gq[i] = 2.0 * d1[i]
    Hn = np.zeros((6, 6))
    for i in range(3):
        for j in range(3):
            Hn[i, j] = -2.0 * d2[i] * d2[j]
            Hn[3 + i, 3 + j] = -2.0 * d1[i] * d1[j]
            # d/d(d2_j) of (2 p d1_i - 2 m d2_i) = 4 d2_j d1_i - 2 d1_j d2_i - 2 m delta_ij
            Hn[i, 3 + j] = 4.0 * d1[i] * d2[j] - 2.0 * d2[i] * d1[j]
        Hn[i, i] += 2.0 * p
        Hn[3 + i, 3 + i] += 2.0 * q
        Hn[i, 3 + i] -= 2.0 * m
    for i in range(3):
        for j in range(3):
            Hn[3 + j, i] = Hn[i, 3 + j]
    q3 = q * q * q
    K = n / q3
    a = 1.0 / q3
    b = -3.0 * n / (q3 * q)
    for i in range(6):
        g[i] = a * gn[i] + b * gq[i]
    c = -3.0 / (q3 * q)
    d = 12.0 * n / (q3 * q * q)
    for i in range(6):
        for j in range(6):
            H[i, j] = a * Hn[i, j] + c * (gn[i] * gq[j] + gq[i] * gn[j]) + d * gq[i] * gq[j]
    for i in range(3):
        H[i, i] += 2.0 * b
    return K


@njit(cache=True)
def curvature2(d1, d2):
    """K, its gradient (6,) and Hessian (6, 6) with respect to (d1, d2): for tests."""
    g = np.empty(6)
    H = np.empty((6, 6))
    K = _curvature2(d1, d2, g, H)
    return K, g, H


@njit(cache=True)
def _mismatch(d1, d2, t0, k0v):
    """Return |R^T kappa - kappa0|^2 (complex-analytic in d1, d2): the curvature pulled back by the minimal rotation.

    kappa = (d1 x d2) x d1 / |d1|^4, t = d1 / |d1|; R turns t0 into t about
    t0 x t, and R^T kappa = kappa - (kappa . t0) (t + t0) / (1 + t . t0).
    Written with sums of squares only (no abs, no conjugate), so that a
    complex step through it differentiates it exactly.
    """
    q = d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2]
    sp = np.sqrt(q)
    c0 = d1[1] * d2[2] - d1[2] * d2[1]
    c1 = d1[2] * d2[0] - d1[0] * d2[2]
    c2 = d1[0] * d2[1] - d1[1] * d2[0]
    k0 = (c1 * d1[2] - c2 * d1[1]) / (q * q)
    k1 = (c2 * d1[0] - c0 * d1[2]) / (q * q)
    k2 = (c0 * d1[1] - c1 * d1[0]) / (q * q)
    t_0, t_1, t_2 = d1[0] / sp, d1[1] / sp, d1[2] / sp
    kt = k0 * t0[0] + k1 * t0[1] + k2 * t0[2]
    den = 1.0 + t_0 * t0[0] + t_1 * t0[1] + t_2 * t0[2]
    p0 = k0 - kt * (t_0 + t0[0]) / den - k0v[0]
    p1 = k1 - kt * (t_1 + t0[1]) / den - k0v[1]
    p2 = k2 - kt * (t_2 + t0[2]) / den - k0v[2]
    return p0 * p0 + p1 * p1 + p2 * p2


@njit(cache=True)
def _mismatch_grad(D, t0, k0v, g):
    """Fill g (6,) with the gradient of :func:`_mismatch` over D = (d1, d2), by complex step (exact to rounding)."""
    h = 1e-30
    z = np.empty(6, dtype=np.complex128)
    for i in range(6):
        for j in range(6):
            z[j] = D[j]
        z[i] = D[i] + 1j * h
        g[i] = _mismatch(z[:3], z[3:], t0, k0v).imag / h
    return _mismatch(D[:3].astype(np.complex128), D[3:].astype(np.complex128), t0, k0v).real


@njit(cache=True)
def _mismatch2(d1, d2, t0, k0v, g, H):
    """Value, gradient (complex step) and Hessian (central differences of that gradient) of :func:`_mismatch`.

    The differences are taken with a step of 1e-5 of |d1| and |d2|: the
    Hessian is exact to about 1e-9 relative, which is what the Newton steps
    need; the energy and the forces are exact.
    """
    D = np.empty(6)
    for i in range(3):
        D[i] = d1[i]
        D[3 + i] = d2[i]
    f = _mismatch_grad(D, t0, k0v, g)
    s1 = np.sqrt(d1[0] ** 2 + d1[1] ** 2 + d1[2] ** 2)
    s2 = np.sqrt(d2[0] ** 2 + d2[1] ** 2 + d2[2] ** 2) + 1e-3 * s1
    gp = np.empty(6)
    gm = np.empty(6)
    for j in range(6):
        hj = 1e-5 * (s1 if j < 3 else s2)
        D[j] += hj
        _mismatch_grad(D, t0, k0v, gp)
        D[j] -= 2.0 * hj
        _mismatch_grad(D, t0, k0v, gm)
        D[j] += hj
        for i in range(6):
            H[i, j] = (gp[i] - gm[i]) / (2.0 * hj)
    for i in range(6):
        for j in range(i + 1, 6):
            a = 0.5 * (H[i, j] + H[j, i])
            H[i, j] = a
            H[j, i] = a
    return f


# Second-order forward differentiation ("jets") of the bending mismatch: each intermediate is a row of
# a workspace, (value, gradient (6), Hessian (6 x 6) row-major) over D = (d1, d2). The complex-step
# version above (_mismatch2) took 78 evaluations a Gauss point and was the elastic kernel's cost
# (jersey 16 x 16 as-built: 1.3 s of a 2.0 s evaluation); the jets give the same value and gradient
# and the exact Hessian in one pass (tests/rod/test_energy.py holds the two equal).
_JET = 43


@njit(cache=True)
def _jvar(W, o, i, x):
    """Jet ``o`` = the variable ``i`` (0..5) with value ``x``."""
    for k in range(_JET):
        W[o, k] = 0.0
    W[o, 0] = x
    W[o, 1 + i] = 1.0


@njit(cache=True)
def _jmul(W, a, b, o):
    """Jet o = a * b (o may not be a or b)."""
    va, vb = W[a, 0], W[b, 0]
    W[o, 0] = va * vb
    for i in range(6):
        W[o, 1 + i] = va * W[b, 1 + i] + vb * W[a, 1 + i]
    for i in range(6):
        gai, gbi = W[a, 1 + i], W[b, 1 + i]
        for j in range(6):
            k = 7 + 6 * i + j
            W[o, k] = va * W[b, k] + vb * W[a, k] + gai * W[b, 1 + j] + gbi * W[a, 1 + j]


@njit(cache=True)
def _jlin(W, a, ca, b, cb, c0, o):
    """Jet o = ca a + cb b + c0 (b < 0: no b; o may be a or b)."""
    for k in range(_JET):
        x = ca * W[a, k]
        if b >= 0:
            x += cb * W[b, k]
        W[o, k] = x
    W[o, 0] += c0


@njit(cache=True)
def _jpow(W, a, o, kind):
    """Jet o = 1 / a (kind 0) or sqrt(a) (kind 1) (o may not be a)."""
    x = W[a, 0]
    if kind == 0:
        f0 = 1.0 / x
        f1 = -f0 * f0
        f2 = 2.0 * f0 * f0 * f0
    else:
        f0 = np.sqrt(x)
        f1 = 0.5 / f0
        f2 = -0.25 / (f0 * x)
    W[o, 0] = f0
    for i in range(6):
        W[o, 1 + i] = f1 * W[a, 1 + i]
    for i in range(6):
        for j in range(6):
            k = 7 + 6 * i + j
            W[o, k] = f1 * W[a, k] + f2 * W[a, 1 + i] * W[a, 1 + j]


@njit(cache=True)
def _mismatch_jet(d1, d2, t0, k0v, g, H, W):
    """Value, gradient g (6,) and exact Hessian H (6, 6) of :func:`_mismatch` over D = (d1, d2).

    ``W`` is a workspace of at least 32 jets ((32, 43) float).
    """
    U, V = 0, 3  # u = d1 (rows 0-2), v = d2 (rows 3-5)
    for i in range(3):
        _jvar(W, U + i, i, d1[i])
        _jvar(W, V + i, 3 + i, d2[i])
    T = 6  # scratch
    Q, M, IQ, IQ2, MQ2, SQ, IS = 8, 9, 10, 11, 12, 13, 14
    # q = u . u, m = u . v
    _jmul(W, U, U, Q)
    for i in range(1, 3):
        _jmul(W, U + i, U + i, T)
        _jlin(W, Q, 1.0, T, 1.0, 0.0, Q)
    _jmul(W, U, V, M)
    for i in range(1, 3):
        _jmul(W, U + i, V + i, T)
        _jlin(W, M, 1.0, T, 1.0, 0.0, M)
    _jpow(W, Q, IQ, 0)
    _jmul(W, IQ, IQ, IQ2)
    _jmul(W, M, IQ2, MQ2)
    _jpow(W, Q, SQ, 1)
    _jpow(W, SQ, IS, 0)
    K, TT = 15, 18  # kappa (3 rows), t (3 rows)
    for i in range(3):
        # kappa_i = v_i / q - m u_i / q^2
        _jmul(W, V + i, IQ, K + i)
        _jmul(W, MQ2, U + i, T)
        _jlin(W, K + i, 1.0, T, -1.0, 0.0, K + i)
        _jmul(W, U + i, IS, TT + i)
    C, DEN, IDEN, A = 21, 22, 23, 24
    # c = kappa . t0, den = 1 + t . t0, a = c / den
    _jlin(W, K, t0[0], K + 1, t0[1], 0.0, C)
    _jlin(W, C, 1.0, K + 2, t0[2], 0.0, C)
    _jlin(W, TT, t0[0], TT + 1, t0[1], 1.0, DEN)
    _jlin(W, DEN, 1.0, TT + 2, t0[2], 0.0, DEN)
    _jpow(W, DEN, IDEN, 0)
    _jmul(W, C, IDEN, A)
    P, F = 25, 28
    for i in range(3):
        # p_i = kappa_i - a (t_i + t0_i) - k0v_i
        _jlin(W, TT + i, 1.0, -1, 0.0, t0[i], T)
        _jmul(W, A, T, P + i)
        _jlin(W, K + i, 1.0, P + i, -1.0, -k0v[i], P + i)
    _jmul(W, P, P, F)
    for i in range(1, 3):
        _jmul(W, P + i, P + i, T)
        _jlin(W, F, 1.0, T, 1.0, 0.0, F)
    for i in range(6):
        g[i] = W[F, 1 + i]
        for j in range(6):
            H[i, j] = 0.5 * (W[F, 7 + 6 * i + j] + W[F, 7 + 6 * j + i])
    return W[F, 0]


@njit(cache=True)
def mismatch_derivatives(d1, d2, t0, k0v):
    """(f, g, H) of the mismatch by jets and by complex step / differences (:func:`_mismatch2`): for tests."""
    g = np.empty(6)
    H = np.empty((6, 6))
    W = np.empty((32, _JET))
    f = _mismatch_jet(d1, d2, t0, k0v, g, H, W)
    g2 = np.empty(6)
    H2 = np.empty((6, 6))
    f2 = _mismatch2(d1, d2, t0, k0v, g2, H2)
    return f, g, H, f2, g2, H2


@njit(cache=True)
def elastic_energy(nodes, window, L0, ws, k0, t0, k0v, vector, gt, gw, EA, EI, eps, hessian):
    """Stretching and bending energy of the active segments, their gradients and Hessian.

    Stretching: EA (L - L0)^2 / (2 L0) per segment, L = sum_q gw |C'(t_q)|.
    Bending: sum_q (EI / 2) ws (s - k0)^2 with s = sqrt(K + eps^2), K the
    squared curvature, k0 the natural curvature magnitude (0: straight);
    or, with ``vector``, sum_q (EI / 2) ws |R^T kappa - kappa0|^2 with the
    reference tangents ``t0`` and curvature vectors ``k0v`` (S, q, 3)
    (:func:`_mismatch`).

    Returns (E_stretch, E_bend, grad_stretch (N, 3), grad_bend (N, 3),
    rows, cols, vals); the triplets are empty unless ``hessian``.
    """
    S = window.shape[0]
    q = gt.size
    Gs = np.zeros_like(nodes)
    Gb = np.zeros_like(nodes)
    nblock = S * 144 if hessian else 0
    rows = np.empty(nblock, dtype=np.int64)
    cols = np.empty(nblock, dtype=np.int64)
    vals = np.zeros(nblock)
    w1 = np.empty((q, 4))
    w2 = np.empty((q, 4))
    for i in range(q):
        a0, a1, a2, a3 = basis(gt[i], 1)
        w1[i, 0], w1[i, 1], w1[i, 2], w1[i, 3] = a0, a1, a2, a3
        b0, b1, b2, b3 = basis(gt[i], 2)
        w2[i, 0], w2[i, 1], w2[i, 2], w2[i, 3] = b0, b1, b2, b3
    es = 0.0
    eb = 0.0
    P = np.empty((4, 3))
    d1 = np.empty(3)
    d2 = np.empty(3)
    gK = np.empty(6)
    HK = np.empty((6, 6))
    jets = np.empty((32, _JET))
    for s in range(S):
        for j in range(4):
            for d in range(3):
                P[j, d] = nodes[window[s, j], d]
        gL = np.zeros(12)
        HL = np.zeros((12, 12))
        Hb = np.zeros((12, 12))
        gB = np.zeros(12)
        L = 0.0
        for i in range(q):
            for d in range(3):
                d1[d] = w1[i, 0] * P[0, d] + w1[i, 1] * P[1, d] + w1[i, 2] * P[2, d] + w1[i, 3] * P[3, d]
                d2[d] = w2[i, 0] * P[0, d] + w2[i, 1] * P[1, d] + w2[i, 2] * P[2, d] + w2[i, 3] * P[3, d]
            sp = np.sqrt(d1[0] * d1[0] + d1[1] * d1[1] + d1[2] * d1[2])
            L += gw[i] * sp
            for j in range(4):
                for d in range(3):
                    gL[3 * j + d] += gw[i] * w1[i, j] * d1[d] / sp
            if hessian:
                for j in range(4):
                    for k in range(4):
                        c = gw[i] * w1[i, j] * w1[i, k] / sp
                        for a in range(3):
                            for b in range(3):
                                v = -d1[a] * d1[b] / (sp * sp)
                                if a == b:
                                    v += 1.0
                                HL[3 * j + a, 3 * k + b] += c * v
            # Bending at this Gauss point.
            wq = EI * ws[s, i]
            if vector:
                K = _mismatch_jet(d1, d2, t0[s, i], k0v[s, i], gK, HK, jets)
                eb += 0.5 * wq * K
                f1 = 0.5 * wq
                kk = 0.0
                sk = 1.0
            else:
                K = _curvature2(d1, d2, gK, HK)
                sk = np.sqrt(K + eps * eps)
                kk = k0[s, i]
                eb += 0.5 * wq * (sk - kk) ** 2
                f1 = 0.5 * wq * (1.0 - kk / sk)  # df/dK
            for j in range(4):
                for d in range(3):
                    gB[3 * j + d] += f1 * (w1[i, j] * gK[d] + w2[i, j] * gK[3 + d])
            if hessian:
                f2 = 0.25 * wq * kk / (sk * sk * sk)  # d2f/dK2
                for j in range(4):
                    for k in range(4):
                        for a in range(3):
                            for b in range(3):
                                h11 = f1 * HK[a, b] + f2 * gK[a] * gK[b]
                                h12 = f1 * HK[a, 3 + b] + f2 * gK[a] * gK[3 + b]
                                h21 = f1 * HK[3 + a, b] + f2 * gK[3 + a] * gK[b]
                                h22 = f1 * HK[3 + a, 3 + b] + f2 * gK[3 + a] * gK[3 + b]
                                Hb[3 * j + a, 3 * k + b] += (
                                    w1[i, j] * w1[i, k] * h11
                                    + w1[i, j] * w2[i, k] * h12
                                    + w2[i, j] * w1[i, k] * h21
                                    + w2[i, j] * w2[i, k] * h22
                                )
        dL = L - L0[s]
        es += 0.5 * EA * dL * dL / L0[s]
        fs = EA * dL / L0[s]
        for j in range(4):
            n = window[s, j]
            for d in range(3):
                Gs[n, d] += fs * gL[3 * j + d]
                Gb[n, d] += gB[3 * j + d]
        if hessian:
            base = 144 * s
            for j in range(4):
                for k in range(4):
                    for a in range(3):
                        for b in range(3):
                            e = base + (3 * j + a) * 12 + 3 * k + b
                            rows[e] = 3 * window[s, j] + a
                            cols[e] = 3 * window[s, k] + b
                            vals[e] = (EA / L0[s] * gL[3 * j + a] * gL[3 * k + b] + fs * HL[3 * j + a, 3 * k + b]) + Hb[
                                3 * j + a, 3 * k + b
                            ]
    return es, eb, Gs, Gb, rows, cols, vals

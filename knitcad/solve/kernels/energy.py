"""Compiled cost function: F and its gradient with respect to the control points.

The terms are documented in :func:`knitcad.solve.energy.energy_function`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .closest import close_pairs_among
from .contacts import contact_minima, crossings, pair_gradient, window_gradient
from .segments import (
    HINGE_WIDTH,
    MIN_YARN_SEPARATION,
    coefficients,
    hinge,
    not_neighbours,
    sample_points,
    sample_spacing,
    sampled_pairs,
    scatter,
    second_at,
    segment_boxes,
    tangent_at,
)

# Indices into the terms vector returned by energy().
T_CONTACT, T_PENETRATION, T_BENDING, T_CURVATURE, T_LENGTH = 0, 1, 2, 3, 4


@njit(cache=True)
def _penetration(coef, pairs, seg_window, seg_course, seg_pos, seg_active, node_grad, D, R, weight, t):
    """Return weight * sum of ((D - d) / R)^2 over sample pairs closer than D, and scatter its gradient.

    ``pairs`` (m, 2) are candidate segment pairs, a superset of those within D.
    """
    q = t.size
    pts = sample_points(coef, t)
    e = 0.0
    D2 = D * D
    for k in range(pairs.shape[0]):
        a, b = pairs[k, 0], pairs[k, 1]
        if not not_neighbours(seg_course, seg_pos, a, b, MIN_YARN_SEPARATION):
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
                h0, h1, _ = hinge((D - d) / R, HINGE_WIDTH)
                e += weight * h0
                g = -weight * h1 / R / max(d, 1e-300)
                scatter(node_grad, seg_window, a, t[i], 0, g * x, g * y, g * z)
                scatter(node_grad, seg_window, b, t[j], 0, -g * x, -g * y, -g * z)
    return e


@njit(cache=True)
def _bending(coef, seg_window, seg_active, node_grad, curv_grad, ell, kappa_max, w_curv, gt, gw):
    """Return the bending energy and the curvature barrier, and scatter their gradients.

    Bending: ell * int kappa^2 ds; barrier: w_curv * int (kappa^2 / kappa_max^2 - 1)_+^2 dt.
    """
    e_bend = 0.0
    e_curv = 0.0
    km2 = kappa_max * kappa_max
    for s in range(coef.shape[0]):
        if not seg_active[s]:
            continue
        for i in range(gt.size):
            t = gt[i]
            d1x, d1y, d1z = tangent_at(coef, s, t, 0), tangent_at(coef, s, t, 1), tangent_at(coef, s, t, 2)
            d2x, d2y, d2z = second_at(coef, s, t, 0), second_at(coef, s, t, 1), second_at(coef, s, t, 2)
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
            s52 = sp**-2.5
            wq = ell * gw[i]
            e_bend += wq * n * s52
            f1 = wq * 2.0 * s52
            f2 = wq * 5.0 * n * s52 / sp
            scatter(node_grad, seg_window, s, t, 1, f1 * ax - f2 * d1x, f1 * ay - f2 * d1y, f1 * az - f2 * d1z)
            scatter(node_grad, seg_window, s, t, 2, f1 * bx, f1 * by, f1 * bz)
            k2 = n / (sp * sp * sp)
            excess = k2 / km2 - 1.0
            if excess > 0.0:
                e_curv += w_curv * excess * excess * gw[i]
                dphi = w_curv * 2.0 * excess / km2 * gw[i]
                g1 = dphi * 2.0 / (sp * sp * sp)
                g2 = dphi * 6.0 * n / (sp * sp * sp * sp)
                scatter(curv_grad, seg_window, s, t, 1, g1 * ax - g2 * d1x, g1 * ay - g2 * d1y, g1 * az - g2 * d1z)
                scatter(curv_grad, seg_window, s, t, 2, g1 * bx, g1 * by, g1 * bz)
    return e_bend, e_curv


@njit(cache=True)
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
                    v += tangent_at(coef, s, t, d) ** 2
                out[g] += gw[i] * np.sqrt(v)
    return out


@njit(cache=True)
def _length(coef, seg_window, node_grad, group_segments, targets, gt, gw):
    """Sum over groups ((L - L0) / L0)^2 and its gradient."""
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
                v0, v1, v2 = tangent_at(coef, s, t, 0), tangent_at(coef, s, t, 1), tangent_at(coef, s, t, 2)
                f = coefg * gw[i] / np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
                scatter(node_grad, seg_window, s, t, 1, f * v0, f * v1, f * v2)
    return e


@njit(cache=True)
def energy(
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
    """Return F, its gradient with respect to the nodes (N, 3), and the five terms.

    The terms (contact, penetration, bending, curvature, length) are
    unweighted except the penetration (weighted by ``penetration``) and the
    barrier (by ``curvature``).
    """
    coef = coefficients(nodes, seg_window)
    Gd = np.zeros_like(nodes)
    terms = np.zeros(5)
    # Designed contacts, two-sided, at their XY crossings.
    if c_pa.size:
        ua_c, ub_c = crossings(
            coef, piece_seg0, piece_nseg, c_pa, c_pb, c_ua, c_ub, crossing_window, crossing_samples, crossing_iterations
        )
        ua, ub, dist = contact_minima(
            coef, piece_seg0, piece_nseg, c_pa, c_pb, ua_c, ub_c, contact_window, contact_grid
        )
        dE = np.empty(dist.size)
        for c in range(dist.size):
            dev = (dist[c] - D) / R
            terms[T_CONTACT] += dev * dev
            dE[c] = 2.0 * dev / R
        pair_gradient(coef, seg_window, piece_seg0, piece_nseg, Gd, c_pa, ua, c_pb, ub, dist, dE)
        window_gradient(
            coef, seg_window, piece_seg0, piece_nseg, Gd, c_pa, c_pb, ua, ub, dist, ua_c, ub_c, contact_window, dE
        )
    # Interpenetration anywhere: over sample pairs (smooth) and over the exact
    # local minima, for what falls between samples.
    # One sweep of segment boxes serves both, at the wider reach.
    t6 = (np.arange(6) + 0.5) / 6
    pts6 = sample_points(coef, t6)
    reach = D + sample_spacing(coef, pts6)
    lo, hi = segment_boxes(coef)
    pairs = sampled_pairs(lo, hi, reach, pts6)
    terms[T_PENETRATION] = _penetration(
        coef, pairs, seg_window, seg_course, seg_pos, seg_active, Gd, D, R, penetration, pen_t
    )
    pa, ua, pb, ub, dist = close_pairs_among(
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
    dE = np.empty(dist.size)
    for c in range(dist.size):
        h0, h1, _ = hinge((D - dist[c]) / R, HINGE_WIDTH)
        terms[T_PENETRATION] += penetration * h0
        dE[c] = -penetration * h1 / R
    pair_gradient(coef, seg_window, piece_seg0, piece_nseg, Gd, pa, ua, pb, ub, dist, dE)
    Gb = np.zeros_like(nodes)
    Gc = np.zeros_like(nodes)
    terms[T_BENDING], terms[T_CURVATURE] = _bending(
        coef, seg_window, seg_active, Gb, Gc, ell, 1.0 / (curvature_radius * R), curvature, gt, gw
    )
    Gl = np.zeros_like(nodes)
    if group_segments.shape[0]:
        terms[T_LENGTH] = _length(coef, seg_window, Gl, group_segments, group_targets, gt, gw)
    G = alpha * Gd + beta * Gb + Gc + gamma * Gl
    f = (
        alpha * (terms[T_CONTACT] + terms[T_PENETRATION])
        + beta * terms[T_BENDING]
        + terms[T_CURVATURE]
        + gamma * terms[T_LENGTH]
    )
    return f, G, terms

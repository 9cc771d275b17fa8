"""The cost function F = alpha F_distance + beta F_bending + gamma F_length.

Pure numpy. Every term returns its value and its exact gradient with respect
to the control points; :func:`total_energy` pulls the sum back to the free
variables, in the ``fun(x) -> (f, grad)`` form scipy's ``jac=True`` expects.

Terms (R = yarn radius, D = 2 R + contact gap):

* F_distance = sum over designed contacts ((d - D) / R)^2
  + penetration * sum over close sample pairs (max(0, D - d) / R)^2.
  For a contact, d is the exact local minimum distance between the two
  centrelines near their crossing in the XY projection (Newton-refined closest
  points; by the envelope theorem its gradient is that of |C_a(u_a) - C_b(u_b)|
  at the fixed minimizing parameters). Designed contacts are the crossings in
  the XY projection between different yarns; a contact that separates costs,
  and an interpenetration anywhere costs ``penetration`` times more.
* F_bending = ell * sum over splines of the integral of curvature^2 over arc
  length (ell = course spacing, to make it dimensionless); beside it, with its
  own weight, a barrier on curvature above 1 / (curvature_radius * R) that
  keeps the swept tube from folding.
* F_length = sum over length groups ((L - L0) / L0)^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .curveset import CurveSet
from scipy.spatial import cKDTree

from .proximity import MIN_YARN_SEPARATION, ClosePairs, _derivatives, find_close_pairs, refine_closest, segment_coefficients
from .spline import FloatArray, gauss_points, segment_weights


@dataclass(frozen=True)
class EnergyWeights:
    """Weights of the cost function; part of the cache key.

    ``alpha``, ``beta``, ``gamma`` as in the paper (distance, bending, length);
    ``penetration``: how much more an interpenetration costs than a separated
    contact; ``curvature``: weight of the curvature barrier, active where the
    radius of curvature drops below ``curvature_radius`` R.
    """

    alpha: float = 1.0e3
    beta: float = 1.0
    gamma: float = 1.0e3
    penetration: float = 100.0
    curvature: float = 1.0e3
    curvature_radius: float = 1.35


DEFAULT_WEIGHTS = EnergyWeights()


@dataclass(frozen=True)
class Contact:
    """A designed contact: two pieces and seed parameters of their closest points."""

    piece_a: int
    u_a: float
    piece_b: int
    u_b: float


@dataclass(frozen=True)
class EnergyTerms:
    distance: float
    contact: float
    penetration: float
    bending: float
    curvature: float
    length: float
    total: float


_GT, _GW = gauss_points(1)  # 10 Gauss points per segment
_W1 = segment_weights(_GT, 1)
_W2 = segment_weights(_GT, 2)


def _scatter(node_grad: FloatArray, cs: CurveSet, seg: np.ndarray, w: FloatArray, vec: FloatArray) -> None:
    """node_grad[window(seg)] += w[:, j] * vec for each of the 4 window nodes."""
    idx = cs.seg_window[seg]  # (m, 4)
    contrib = w[:, :, None] * vec[:, None, :]  # (m, 4, 3)
    np.add.at(node_grad, idx.reshape(-1), contrib.reshape(-1, 3))


def bending_terms(cs: CurveSet, nodes: FloatArray, node_grad: FloatArray, curv_grad: FloatArray, ell: float, kappa_max: float, w_curv: float) -> tuple[float, float]:
    """Bending energy and curvature barrier of the active segments."""
    act = np.flatnonzero(cs.seg_active)
    win = nodes[cs.seg_window[act]]  # (s, 4, 3)
    d1 = np.einsum("qj,sjd->sqd", _W1, win)
    d2 = np.einsum("qj,sjd->sqd", _W2, win)
    c = np.cross(d1, d2)
    n = np.einsum("sqd,sqd->sq", c, c)
    s = np.einsum("sqd,sqd->sq", d1, d1)
    d2xc = np.cross(d2, c)
    cxd1 = np.cross(c, d1)
    # Bending: f = n s^-5/2 (kappa^2 |C'|), integrated with the Gauss weights.
    s52 = s ** -2.5
    f = n * s52
    e_bend = ell * float((f @ _GW).sum())
    wq = (ell * _GW)[None, :, None]
    g1 = wq * (2.0 * s52[..., None] * d2xc - 5.0 * (n * s52 / s)[..., None] * d1)
    g2 = wq * (2.0 * s52[..., None] * cxd1)
    # Curvature barrier on kappa^2 = n s^-3 above kappa_max^2.
    k2 = n / s**3
    excess = np.maximum(0.0, k2 / kappa_max**2 - 1.0)
    e_curv = w_curv * float(((excess**2) @ _GW).sum())
    dphi = (w_curv * 2.0 * excess / kappa_max**2 * _GW[None, :])[..., None]
    c1 = dphi * (2.0 * s[..., None] ** -3 * d2xc - 6.0 * (n / s**4)[..., None] * d1)
    c2 = dphi * (2.0 * s[..., None] ** -3 * cxd1)
    idx = cs.seg_window[act].reshape(-1)
    gwin = np.einsum("qj,sqd->sjd", _W1, g1) + np.einsum("qj,sqd->sjd", _W2, g2)
    np.add.at(node_grad, idx, gwin.reshape(-1, 3))
    cwin = np.einsum("qj,sqd->sjd", _W1, c1) + np.einsum("qj,sqd->sjd", _W2, c2)
    np.add.at(curv_grad, idx, cwin.reshape(-1, 3))
    return e_bend, e_curv


def _group_segments(cs: CurveSet) -> np.ndarray:
    """Global segment indices of every length group: (g, k) int (k = longest group, -1 padded)."""
    k = max((g.n_segments for g in cs.length_groups), default=0)
    out = -np.ones((len(cs.length_groups), k), dtype=np.int64)
    for i, g in enumerate(cs.length_groups):
        out[i, : g.n_segments] = cs.piece_seg0[g.piece] + g.first_segment + np.arange(g.n_segments)
    return out


def _segment_speed(cs: CurveSet, nodes: FloatArray, seg: np.ndarray) -> tuple[FloatArray, FloatArray]:
    d1 = np.einsum("qj,sjd->sqd", _W1, nodes[cs.seg_window[seg]])
    return d1, np.linalg.norm(d1, axis=2)


def group_lengths(cs: CurveSet, nodes: FloatArray) -> FloatArray:
    """Current length of every length group: (g,) float."""
    if not cs.length_groups:
        return np.zeros(0)
    groups = _group_segments(cs)
    _, speed = _segment_speed(cs, nodes, np.maximum(groups.reshape(-1), 0))
    seg_len = (speed @ _GW).reshape(groups.shape)
    return np.where(groups >= 0, seg_len, 0.0).sum(axis=1)


def length_term(cs: CurveSet, nodes: FloatArray, node_grad: FloatArray) -> float:
    """sum over groups ((L - L0) / L0)^2 and its gradient."""
    if not cs.length_groups:
        return 0.0
    groups = _group_segments(cs)
    flat = np.maximum(groups.reshape(-1), 0)
    valid = (groups.reshape(-1) >= 0).astype(float)
    d1, speed = _segment_speed(cs, nodes, flat)
    seg_len = (speed @ _GW) * valid
    L = seg_len.reshape(groups.shape).sum(axis=1)
    target = np.array([g.target for g in cs.length_groups])
    rel = (L - target) / target
    coef = np.repeat(2.0 * rel / target, groups.shape[1]) * valid  # per segment
    gd1 = coef[:, None, None] * _GW[None, :, None] * d1 / speed[..., None]
    gwin = np.einsum("qj,sqd->sjd", _W1, gd1)
    np.add.at(node_grad, cs.seg_window[flat].reshape(-1), gwin.reshape(-1, 3))
    return float(rel @ rel)


class ContactState:
    """Last parameters found for each contact (crossing and closest points).

    A warm start for the next evaluation: Newton's method converges to the
    same point from there in one or two steps instead of a dozen. Results do
    not depend on it beyond round-off, since both iterations run to convergence.
    """

    def __init__(self) -> None:
        self.crossing: tuple[FloatArray, FloatArray] | None = None
        self.closest: tuple[FloatArray, FloatArray] | None = None


#: Half-width (segments) of the windows around a contact's seed in which its
#: XY crossing is sought, and polyline samples per segment for the search.
CROSSING_WINDOW = 1.25
CROSSING_SAMPLES = 16


def track_crossings(
    cs: CurveSet,
    nodes: FloatArray,
    contacts: tuple[Contact, ...],
    start: tuple[FloatArray, FloatArray] | None = None,
    iterations: int = 8,
) -> tuple[FloatArray, FloatArray]:
    """Parameters (u_a, u_b) where each contact's two curves cross in the XY
    projection, within fixed windows around the contact's seed.

    Dense polylines of the two windows give the crossing nearest the seed;
    Newton's method on C_a,xy(u_a) = C_b,xy(u_b) polishes it. The result
    depends on the control points only -- never on earlier evaluations -- and
    moves smoothly with them (a transversal crossing), so the contact it
    defines does too. ``start`` is accepted for API compatibility and ignored.
    """
    del start
    m = len(contacts)
    pa = np.array([c.piece_a for c in contacts])
    pb = np.array([c.piece_b for c in contacts])
    sa0 = np.array([c.u_a for c in contacts], dtype=float)
    sb0 = np.array([c.u_b for c in contacts], dtype=float)
    na_seg = cs.piece_n_segments[pa].astype(float)
    nb_seg = cs.piece_n_segments[pb].astype(float)
    lo_a, hi_a = np.maximum(sa0 - CROSSING_WINDOW, 0.0), np.minimum(sa0 + CROSSING_WINDOW, na_seg)
    lo_b, hi_b = np.maximum(sb0 - CROSSING_WINDOW, 0.0), np.minimum(sb0 + CROSSING_WINDOW, nb_seg)
    k = int(2 * CROSSING_WINDOW * CROSSING_SAMPLES) + 1
    g = np.linspace(0.0, 1.0, k)
    ua_grid = lo_a[:, None] + g[None, :] * (hi_a - lo_a)[:, None]  # (m, k)
    ub_grid = lo_b[:, None] + g[None, :] * (hi_b - lo_b)[:, None]
    coef = segment_coefficients(cs, nodes)
    A, _, _ = _derivatives(cs, coef, np.repeat(pa, k), ua_grid.reshape(-1))
    B, _, _ = _derivatives(cs, coef, np.repeat(pb, k), ub_grid.reshape(-1))
    A = A[:, :2].reshape(m, k, 2)
    B = B[:, :2].reshape(m, k, 2)
    a0, da = A[:, :-1, None, :], (A[:, 1:] - A[:, :-1])[:, :, None, :]  # (m, k-1, 1, 2)
    b0, db = B[:, None, :-1, :], (B[:, 1:] - B[:, :-1])[:, None, :, :]  # (m, 1, k-1, 2)
    rel = b0 - a0
    den = da[..., 0] * db[..., 1] - da[..., 1] * db[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        ta = (rel[..., 0] * db[..., 1] - rel[..., 1] * db[..., 0]) / den
        tb = (rel[..., 0] * da[..., 1] - rel[..., 1] * da[..., 0]) / den
    hit = (np.abs(den) > 1e-14) & (ta >= 0) & (ta <= 1) & (tb >= 0) & (tb <= 1)
    step_a = ((hi_a - lo_a) / (k - 1))[:, None, None]
    step_b = ((hi_b - lo_b) / (k - 1))[:, None, None]
    ia = np.arange(k - 1)[None, :, None]
    ib = np.arange(k - 1)[None, None, :]
    cand_a = lo_a[:, None, None] + (ia + np.nan_to_num(ta)) * step_a
    cand_b = lo_b[:, None, None] + (ib + np.nan_to_num(tb)) * step_b
    dist = np.where(hit, np.abs(cand_a - sa0[:, None, None]) + np.abs(cand_b - sb0[:, None, None]), np.inf)
    flat = dist.reshape(m, -1)
    best = np.argmin(flat, axis=1)
    found = np.isfinite(flat[np.arange(m), best])
    ua = np.where(found, cand_a.reshape(m, -1)[np.arange(m), best], sa0)
    ub = np.where(found, cand_b.reshape(m, -1)[np.arange(m), best], sb0)
    for _ in range(iterations):
        ca, da1, _ = _derivatives(cs, coef, pa, ua)
        cb, db1, _ = _derivatives(cs, coef, pb, ub)
        r = (ca - cb)[:, :2]
        j11, j21 = da1[:, 0], da1[:, 1]
        j12, j22 = -db1[:, 0], -db1[:, 1]
        det = j11 * j22 - j12 * j21
        det = np.where(np.abs(det) < 1e-12, 1e-12, det)
        sa = np.clip(-(j22 * r[:, 0] - j12 * r[:, 1]) / det, -0.1, 0.1)
        sb = np.clip(-(-j21 * r[:, 0] + j11 * r[:, 1]) / det, -0.1, 0.1)
        ua = np.clip(ua + sa, lo_a, hi_a)
        ub = np.clip(ub + sb, lo_b, hi_b)
    return ua, ub


#: Half-width, in segment parameters, of the window around a contact's XY
#: crossing in which its closest points are sought.
CONTACT_WINDOW = 0.35
_GRID = np.linspace(0.0, 1.0, 9)


def crossing_distances(cs: CurveSet, nodes: FloatArray, contacts: tuple[Contact, ...]) -> ClosePairs:
    """Distance between the two curves at each contact's XY crossing: the
    separation in Z of the two points that coincide in the projection.

    A smooth function of the control points (the crossing moves smoothly),
    with no minimum to search for: this is what the contact term of the
    energy holds at 2R + gap. Where the crossing is oblique, the exact closest
    points lie beside it and a little closer; the interpenetration term keeps
    those at 2R + gap too, and the checks measure them
    (:func:`contact_distances`).
    """
    if not contacts:
        z = np.zeros(0)
        zi = np.zeros(0, dtype=np.int64)
        return ClosePairs(zi, z, zi, z, np.zeros((0, 3)), np.zeros((0, 3)), z)
    pa = np.array([c.piece_a for c in contacts])
    pb = np.array([c.piece_b for c in contacts])
    ua, ub = track_crossings(cs, nodes, contacts)
    pa_pt, _, _ = cs.evaluate(nodes, pa, ua)
    pb_pt, _, _ = cs.evaluate(nodes, pb, ub)
    return ClosePairs(pa, ua, pb, ub, pa_pt, pb_pt, np.linalg.norm(pa_pt - pb_pt, axis=1))


def contact_distances(
    cs: CurveSet,
    nodes: FloatArray,
    contacts: tuple[Contact, ...],
    state: ContactState | None = None,
    crossings: tuple[FloatArray, FloatArray] | None = None,
) -> ClosePairs:
    """Refined closest points of the designed contacts.

    Each contact follows its crossing in the XY projection
    (:func:`track_crossings`); its distance is the minimum 3-D distance
    between the two curves over a window of parameters centred on that
    crossing. The window moves smoothly with the crossing, so the minimum over
    it is continuous even where it holds two local minima that trade places (a
    single Newton seed could hop between them from one evaluation to the
    next). A 9 x 9 grid picks the basin; Newton's method, clamped to the
    window, finishes. ``crossings``: the result of :func:`track_crossings`
    for these nodes, when the caller has it already.
    """
    if not contacts:
        z = np.zeros(0)
        zi = np.zeros(0, dtype=np.int64)
        return ClosePairs(zi, z, zi, z, np.zeros((0, 3)), np.zeros((0, 3)), z)
    m = len(contacts)
    pa = np.array([c.piece_a for c in contacts])
    pb = np.array([c.piece_b for c in contacts])
    ua0, ub0 = crossings if crossings is not None else track_crossings(cs, nodes, contacts)
    if state is not None:
        state.crossing = (ua0, ub0)
    lo_a = np.maximum(ua0 - CONTACT_WINDOW, 0.0)
    hi_a = np.minimum(ua0 + CONTACT_WINDOW, cs.piece_n_segments[pa])
    lo_b = np.maximum(ub0 - CONTACT_WINDOW, 0.0)
    hi_b = np.minimum(ub0 + CONTACT_WINDOW, cs.piece_n_segments[pb])
    q = _GRID.size
    ga = lo_a[:, None] + _GRID[None, :] * (hi_a - lo_a)[:, None]  # (m, q)
    gb = lo_b[:, None] + _GRID[None, :] * (hi_b - lo_b)[:, None]
    A, _, _ = cs.evaluate(nodes, np.repeat(pa, q), ga.reshape(-1))
    B, _, _ = cs.evaluate(nodes, np.repeat(pb, q), gb.reshape(-1))
    d2 = ((A.reshape(m, q, 1, 3) - B.reshape(m, 1, q, 3)) ** 2).sum(axis=3).reshape(m, -1)
    # Seeds: the crossing itself and the three best grid points (a window can
    # hold a shallow valley running to its edge besides the contact's basin);
    # the smallest refined distance is the window's minimum.
    n_best = 3
    best = np.argsort(d2, axis=1)[:, :n_best]  # (m, n_best)
    rows = np.repeat(np.arange(m), n_best)
    seeds_a = np.concatenate([ua0[:, None], ga[rows, best.reshape(-1) // q].reshape(m, n_best)], axis=1)
    seeds_b = np.concatenate([ub0[:, None], gb[rows, best.reshape(-1) % q].reshape(m, n_best)], axis=1)
    s = n_best + 1
    rep = lambda v: np.repeat(v, s)  # noqa: E731
    ua, ub = refine_closest(
        cs, nodes, rep(pa), seeds_a.reshape(-1), rep(pb), seeds_b.reshape(-1),
        bounds=(rep(lo_a), rep(hi_a), rep(lo_b), rep(hi_b)),
    )
    pa_pt, _, _ = cs.evaluate(nodes, rep(pa), ua)
    pb_pt, _, _ = cs.evaluate(nodes, rep(pb), ub)
    dist = np.linalg.norm(pa_pt - pb_pt, axis=1).reshape(m, s)
    pick = np.arange(m) * s + np.argmin(dist, axis=1)
    return ClosePairs(pa, ua[pick], pb, ub[pick], pa_pt[pick], pb_pt[pick], dist.min(axis=1))


def _window_gradient(
    cs: CurveSet,
    nodes: FloatArray,
    node_grad: FloatArray,
    contacts: tuple[Contact, ...],
    cp: ClosePairs,
    dE_dd: FloatArray,
    crossings: tuple[FloatArray, FloatArray],
) -> None:
    """The part of a contact's gradient that comes from its window moving.

    Where a contact's closest point sits on an edge of its window, and that
    edge is the XY crossing +- CONTACT_WINDOW (not the end of the yarn), the
    closest point moves with the crossing: d depends on the control points
    also through u_cross. Implicit differentiation of C_a,xy(u_a) =
    C_b,xy(u_b) gives du_cross = -J^-1 (W_a dP_a - W_b dP_b)_xy with
    J = [C_a,xy', -C_b,xy'].
    """
    if not contacts:
        return
    ua_c, ub_c = crossings
    eps = 1e-9
    n_a = cs.piece_n_segments[cp.piece_a]
    n_b = cs.piece_n_segments[cp.piece_b]
    on_a = ((np.abs(cp.u_a - (ua_c - CONTACT_WINDOW)) < eps) & (ua_c - CONTACT_WINDOW > 0.0)) | (
        (np.abs(cp.u_a - (ua_c + CONTACT_WINDOW)) < eps) & (ua_c + CONTACT_WINDOW < n_a))
    on_b = ((np.abs(cp.u_b - (ub_c - CONTACT_WINDOW)) < eps) & (ub_c - CONTACT_WINDOW > 0.0)) | (
        (np.abs(cp.u_b - (ub_c + CONTACT_WINDOW)) < eps) & (ub_c + CONTACT_WINDOW < n_b))
    idx = np.flatnonzero(on_a | on_b)
    if idx.size == 0:
        return
    pa, pb = cp.piece_a[idx], cp.piece_b[idx]
    # dd/du at the closest points.
    da, _, _ = cs.evaluate(nodes, pa, cp.u_a[idx], 1)
    db, _, _ = cs.evaluate(nodes, pb, cp.u_b[idx], 1)
    unit = (cp.point_a[idx] - cp.point_b[idx]) / np.maximum(cp.distance[idx], 1e-300)[:, None]
    lam_a = np.where(on_a[idx], dE_dd[idx] * np.einsum("md,md->m", unit, da), 0.0)
    lam_b = np.where(on_b[idx], -dE_dd[idx] * np.einsum("md,md->m", unit, db), 0.0)
    # J at the crossing and mu = -J^-T lambda.
    ca1, sa, wa = cs.evaluate(nodes, pa, ua_c[idx], 1)
    cb1, sb, wb = cs.evaluate(nodes, pb, ub_c[idx], 1)
    J = np.stack([np.stack([ca1[:, 0], -cb1[:, 0]], axis=1), np.stack([ca1[:, 1], -cb1[:, 1]], axis=1)], axis=1)
    lam = np.stack([lam_a, lam_b], axis=1)
    mu = -np.linalg.solve(np.transpose(J, (0, 2, 1)), lam[:, :, None])[:, :, 0]  # (k, 2)
    vec = np.concatenate([mu, np.zeros((mu.shape[0], 1))], axis=1)
    _, sa0, wa0 = cs.evaluate(nodes, pa, ua_c[idx])
    _, sb0, wb0 = cs.evaluate(nodes, pb, ub_c[idx])
    _scatter(node_grad, cs, sa0, wa0, vec)
    _scatter(node_grad, cs, sb0, wb0, -vec)


def _pair_gradient(cs: CurveSet, nodes: FloatArray, node_grad: FloatArray, pairs: ClosePairs, dE_dd: FloatArray) -> None:
    if pairs.size == 0:
        return
    _, sa, wa = cs.evaluate(nodes, pairs.piece_a, pairs.u_a)
    _, sb, wb = cs.evaluate(nodes, pairs.piece_b, pairs.u_b)
    diff = pairs.point_a - pairs.point_b
    unit = diff / np.maximum(pairs.distance, 1e-300)[:, None]
    vec = dE_dd[:, None] * unit
    _scatter(node_grad, cs, sa, wa, vec)
    _scatter(node_grad, cs, sb, wb, -vec)


#: Samples per segment for the interpenetration term.
PENETRATION_SAMPLES = 12
_PT = (np.arange(PENETRATION_SAMPLES) + 0.5) / PENETRATION_SAMPLES
_PW = segment_weights(_PT, 0)


def penetration_term(cs: CurveSet, nodes: FloatArray, node_grad: FloatArray, D: float, R: float, weight: float) -> float:
    """weight * sum over sample pairs closer than D of ((D - d) / R)^2.

    Pairs of samples on different yarns, or on one yarn far apart along it
    (:data:`~knitcad.proximity.MIN_YARN_SEPARATION`), at least one on an active
    piece. A sum over sample pairs (rather than over local minima of the
    distance, which appear and vanish) is continuously differentiable, which
    the quasi-Newton line search needs; the designed contacts' exact minima are
    held by the contact term, and the final checks measure exact minima.
    """
    q = PENETRATION_SAMPLES
    pts = np.einsum("qj,sjd->sqd", _PW, nodes[cs.seg_window]).reshape(-1, 3)
    pairs = cKDTree(pts).query_pairs(D, output_type="ndarray")
    if pairs.size == 0:
        return 0.0
    sa, sb = pairs[:, 0] // q, pairs[:, 1] // q
    keep = (cs.seg_course[sa] != cs.seg_course[sb]) | (np.abs(cs.seg_pos[sa] - cs.seg_pos[sb]) >= MIN_YARN_SEPARATION)
    keep &= cs.seg_active[sa] | cs.seg_active[sb]
    pairs, sa, sb = pairs[keep], sa[keep], sb[keep]
    if pairs.size == 0:
        return 0.0
    diff = pts[pairs[:, 0]] - pts[pairs[:, 1]]
    d = np.linalg.norm(diff, axis=1)
    pen = (D - d) / R
    e = weight * float(pen @ pen)
    vec = (-2.0 * weight * pen / R / np.maximum(d, 1e-300))[:, None] * diff
    wa = _PW[pairs[:, 0] % q]
    wb = _PW[pairs[:, 1] % q]
    _scatter(node_grad, cs, sa, wa, vec)
    _scatter(node_grad, cs, sb, wb, -vec)
    return e


def total_energy(
    x: FloatArray,
    cs: CurveSet,
    contacts: tuple[Contact, ...],
    radius: float,
    contact_distance: float,
    ell: float,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
    with_terms: bool = False,
    state: ContactState | None = None,
):
    """F(x) and its gradient (n,); with ``with_terms`` also an :class:`EnergyTerms`."""
    nodes = cs.nodes(x)
    R, D = radius, contact_distance
    Gd = np.zeros_like(nodes)  # gradient of F_distance
    # Designed contacts: two-sided.
    # The crossings are found once and serve both the distances and the
    # gradient of the windows they centre.
    crossings = track_crossings(cs, nodes, contacts) if contacts else None
    cp = contact_distances(cs, nodes, contacts, state, crossings)
    dev = (cp.distance - D) / R
    e_contact = float(dev @ dev)
    _pair_gradient(cs, nodes, Gd, cp, 2.0 * dev / R)
    if crossings is not None:
        _window_gradient(cs, nodes, Gd, contacts, cp, 2.0 * dev / R, crossings)
    # Interpenetration anywhere (designed contacts included): over sample
    # pairs (smooth), and over the exact local minima for what falls between
    # samples (a minimum can appear or vanish below 2R + gap, a small jump in
    # F near the optimum, which the restarts in minimize_energy get past).
    e_pen = penetration_term(cs, nodes, Gd, D, R, weights.penetration)
    close = find_close_pairs(cs, nodes, D)
    pen = np.maximum(0.0, D - close.distance) / R
    e_pen += weights.penetration * float(pen @ pen)
    _pair_gradient(cs, nodes, Gd, close, -weights.penetration * 2.0 * pen / R)
    G = weights.alpha * Gd
    Gb = np.zeros_like(nodes)
    Gc = np.zeros_like(nodes)
    e_bend, e_curv = bending_terms(cs, nodes, Gb, Gc, ell, 1.0 / (weights.curvature_radius * R), weights.curvature)
    G += weights.beta * Gb + Gc
    Gl = np.zeros_like(nodes)
    e_len = length_term(cs, nodes, Gl)
    G += weights.gamma * Gl
    e_dist = e_contact + e_pen
    f = weights.alpha * e_dist + weights.beta * e_bend + e_curv + weights.gamma * e_len
    grad = cs.pull_back(G)
    if with_terms:
        terms = EnergyTerms(
            distance=e_dist, contact=e_contact, penetration=e_pen, bending=e_bend,
            curvature=e_curv, length=e_len, total=f,
        )
        return f, grad, terms
    return f, grad

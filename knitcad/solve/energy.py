"""The cost function F = alpha F_distance + beta F_bending + gamma F_length.

numpy, with the loops compiled in :mod:`knitcad.solve.kernels` (numba). Every
term has its exact gradient with respect to the control points;
:func:`total_energy` pulls the sum back to the free variables, in the
``fun(x) -> (f, grad)`` form scipy's ``jac=True`` expects.

Terms (R = yarn radius, D = 2 R + contact gap):

* F_distance = sum over designed contacts ((d - D) / R)^2
  + penetration * sum over close sample pairs hinge((D - d) / R), where
  hinge(t) is max(0, t)^2 with its corner rounded over HINGE_WIDTH = 1e-3
  (:func:`knitcad.solve.kernels.segments.hinge`: twice differentiable, for
  the Newton minimizer).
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

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.sparse as sp

from .._types import FloatArray, IntArray
from ..geometry.curveset import CurveSet
from ..geometry.spline import gauss_points
from . import kernels
from .minimize import Stationarity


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

#: Default tolerance of :func:`energy_stationarity`: the largest residual
#: force on a control point, in units of alpha / R (see docs/minimizer.md).
STATIONARITY_TOLERANCE = 1e-9


def energy_stationarity(
    radius: float, weights: EnergyWeights, tolerance: float = STATIONARITY_TOLERANCE
) -> Stationarity:
    """The stationarity criterion of the cost function: ``(R / alpha) max_i |dF/dx_i| <= tolerance``.

    F is dimensionless and the free variables are control-point
    coordinates (mm), so dF/dx is a force per unit of F and has units of
    1/mm. A designed contact off its distance by delta pulls on its
    control points with dF/dx ~ 2 alpha delta / R^2 (the derivative of
    alpha ((d - D) / R)^2); R / alpha times the gradient is therefore
    2 delta / R: the residual force expressed as the contact deviation
    that would exert it, in R. It is the same number for any fabric size
    (a max-norm, a per-coordinate force), any yarn radius (the geometry
    scales with R; F is invariant under a uniform scaling, dF/dx scales as
    1/R) and any weights (F scales with them, and so does alpha). The
    derivation and the measurements that set the default are in
    ``docs/minimizer.md``.

    Parameters
    ----------
    radius : float
        Yarn radius R (mm).
    weights : EnergyWeights
        The weights of the F being minimized (its alpha).
    tolerance : float
        Largest scaled gradient accepted.

    Returns
    -------
    Stationarity
        ``scale = R / alpha``.
    """
    return Stationarity(
        tolerance=float(tolerance), scale=float(radius) / float(weights.alpha), meaning="(R / alpha) max |dF/dx|"
    )


@dataclass(frozen=True)
class Contact:
    """A designed contact: where two pieces cross in the XY projection.

    Attributes
    ----------
    piece_a, piece_b : int
        Indices of the two pieces in their :class:`~knitcad.geometry.curveset.CurveSet`.
    u_a, u_b : float
        Piece parameters of the crossing, the seeds of its closest points.
    a_in_front : bool
        Whether piece a has the larger Z at the crossing.
    """

    piece_a: int
    u_a: float
    piece_b: int
    u_b: float
    a_in_front: bool = False


@dataclass(frozen=True)
class ClosePairs:
    """Local minima of the distance between two curves of a :class:`CurveSet`.

    Attributes
    ----------
    piece_a, piece_b : (m,) int
        Pieces of each pair.
    u_a, u_b : (m,) float
        Piece parameters of the closest points.
    point_a, point_b : (m, 3) float
        The closest points.
    distance : (m,) float
        Their distance.
    """

    piece_a: IntArray
    u_a: FloatArray
    piece_b: IntArray
    u_b: FloatArray
    point_a: FloatArray
    point_b: FloatArray
    distance: FloatArray

    @property
    def size(self) -> int:
        """Number of pairs."""
        return int(self.distance.size)


@dataclass(frozen=True)
class EnergyTerms:
    """The cost function's terms at one point, unweighted but for the penetration and barrier.

    Attributes
    ----------
    distance : float
        Contact plus penetration.
    contact, penetration, bending, curvature, length : float
        The terms (see :func:`energy_function`).
    total : float
        F, weighted.
    """

    distance: float
    contact: float
    penetration: float
    bending: float
    curvature: float
    length: float
    total: float


#: Gauss rule of the bending and length integrals: 10 points per segment.
_GT, _GW = gauss_points(1)

#: Half-width (segments) of the windows around a contact's seed in which its
#: XY crossing is sought, and polyline samples per segment for the search.
CROSSING_WINDOW = 1.25
CROSSING_SAMPLES = 16
#: Newton polishing steps of a crossing.
CROSSING_ITERATIONS = 8

#: Half-width, in segment parameters, of the window around a contact's XY
#: crossing in which its closest points are sought, and the grid that picks
#: the basins to refine.
CONTACT_WINDOW = 0.35
CONTACT_GRID = 9

#: Samples per segment for the interpenetration term.
PENETRATION_SAMPLES = 12
_PT = (np.arange(PENETRATION_SAMPLES) + 0.5) / PENETRATION_SAMPLES


def _contact_arrays(contacts: tuple[Contact, ...]) -> tuple[np.ndarray, np.ndarray, FloatArray, FloatArray]:
    m = len(contacts)
    pa = np.fromiter((c.piece_a for c in contacts), dtype=np.int64, count=m)
    pb = np.fromiter((c.piece_b for c in contacts), dtype=np.int64, count=m)
    ua = np.fromiter((c.u_a for c in contacts), dtype=float, count=m)
    ub = np.fromiter((c.u_b for c in contacts), dtype=float, count=m)
    return pa, pb, ua, ub


def group_lengths(cs: CurveSet, nodes: FloatArray) -> FloatArray:
    """Current length of every length group: (g,) float."""
    if not cs.length_groups:
        return np.zeros(0)
    coef = kernels.coefficients(nodes, cs.seg_window)
    return kernels.group_lengths(coef, cs.group_segments, _GT, _GW)


def track_crossings(cs: CurveSet, nodes: FloatArray, contacts: tuple[Contact, ...]) -> tuple[FloatArray, FloatArray]:
    """Return the parameters (u_a, u_b), both (m,), where each contact's curves cross in XY.

    Each crossing is sought within a fixed window around the contact's seed.

    Dense polylines of the two windows give the crossing nearest the seed;
    Newton's method on C_a,xy(u_a) = C_b,xy(u_b) polishes it. The result
    depends on the control points only -- never on earlier evaluations -- and
    moves smoothly with them (a transversal crossing), so the contact it
    defines does too.
    """
    pa, pb, ua, ub = _contact_arrays(contacts)
    coef = kernels.coefficients(nodes, cs.seg_window)
    return kernels.crossings(
        coef, cs.piece_seg0, cs.piece_n_segments, pa, pb, ua, ub, CROSSING_WINDOW, CROSSING_SAMPLES, CROSSING_ITERATIONS
    )


def contact_distances(cs: CurveSet, nodes: FloatArray, contacts: tuple[Contact, ...]) -> ClosePairs:
    """Refined closest points of the designed contacts.

    Each contact follows its crossing in the XY projection
    (:func:`track_crossings`); its distance is the minimum 3-D distance
    between the two curves over a window of parameters centred on that
    crossing. The window moves smoothly with the crossing, so the minimum over
    it is continuous even where it holds two local minima that trade places (a
    single Newton seed could hop between them from one evaluation to the
    next). A 9 x 9 grid picks the basin; Newton's method, clamped to the
    window, finishes.
    """
    pa, pb, _, _ = _contact_arrays(contacts)
    if not contacts:
        z = np.zeros(0)
        return ClosePairs(pa, z, pb, z, np.zeros((0, 3)), np.zeros((0, 3)), z)
    ua0, ub0 = track_crossings(cs, nodes, contacts)
    coef = kernels.coefficients(nodes, cs.seg_window)
    ua, ub, dist = kernels.contact_minima(
        coef, cs.piece_seg0, cs.piece_n_segments, pa, pb, ua0, ub0, CONTACT_WINDOW, CONTACT_GRID
    )
    pa_pt, _, _ = cs.evaluate(nodes, pa, ua)
    pb_pt, _, _ = cs.evaluate(nodes, pb, ub)
    return ClosePairs(pa, ua, pb, ub, pa_pt, pb_pt, dist)


def total_energy(
    x: FloatArray,
    cs: CurveSet,
    contacts: tuple[Contact, ...],
    radius: float,
    contact_distance: float,
    ell: float,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
    with_terms: bool = False,
) -> tuple[Any, ...]:
    """F(x) and its gradient (n,); with ``with_terms`` also an :class:`EnergyTerms`.

    One-off form of :func:`energy_function` (which see for the terms).
    """
    return energy_function(cs, contacts, radius, contact_distance, ell, weights)(x, with_terms)


def _static_arguments(
    cs: CurveSet,
    contacts: tuple[Contact, ...],
    radius: float,
    contact_distance: float,
    ell: float,
    weights: EnergyWeights,
) -> tuple[Any, ...]:
    """The kernel arguments after the nodes, shared by :func:`kernels.energy` and :func:`kernels.hessian`."""
    pa, pb, ua, ub = _contact_arrays(contacts)
    w = weights
    return (
        *cs.segment_tables,
        pa,
        pb,
        ua,
        ub,
        cs.group_segments,
        cs.group_targets,
        float(radius),
        float(contact_distance),
        float(ell),
        float(w.alpha),
        float(w.beta),
        float(w.gamma),
        float(w.penetration),
        float(w.curvature),
        float(w.curvature_radius),
        CROSSING_WINDOW,
        CROSSING_SAMPLES,
        CROSSING_ITERATIONS,
        CONTACT_WINDOW,
        CONTACT_GRID,
        _PT,
        _GT,
        _GW,
    )


def node_hessian(band: FloatArray, cross_i: IntArray, cross_j: IntArray, cross_v: FloatArray) -> sp.csr_matrix:
    """The symmetric (3 N, 3 N) sparse matrix of a Hessian in the kernels' storage (:mod:`.kernels.hessian`).

    Parameters
    ----------
    band : (N, BAND, 3, 3) float
        Upper-triangle blocks of nodes ``i`` and ``i + k``.
    cross_i, cross_j : (m,) int
        Farther blocks, ``cross_i < cross_j``.
    cross_v : (m, 3, 3) float
        Their values.

    Returns
    -------
    scipy.sparse.csr_matrix
        Both triangles, duplicates summed, all-zero blocks dropped.
    """
    N, K = band.shape[:2]
    ar = np.arange(3)
    rows, cols, vals = [], [], []

    def add(i: IntArray, j: IntArray, blocks: FloatArray, mirror: bool) -> None:
        keep = np.abs(blocks).reshape(len(i), 9).max(axis=1) > 0.0
        i, j, blocks = i[keep], j[keep], blocks[keep]
        r = (3 * i[:, None, None] + ar[None, :, None]) + 0 * ar[None, None, :]
        c = (3 * j[:, None, None] + ar[None, None, :]) + 0 * ar[None, :, None]
        rows.append(r.ravel())
        cols.append(c.ravel())
        vals.append(blocks.ravel())
        if mirror:
            rows.append(c.ravel())
            cols.append(r.ravel())
            vals.append(blocks.ravel())

    for k in range(K):
        i = np.arange(N - k)
        add(i, i + k, band[: N - k, k], mirror=k > 0)
    if cross_i.size:
        add(np.asarray(cross_i), np.asarray(cross_j), np.asarray(cross_v), mirror=True)
    n = 3 * N
    h = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n))
    return h.tocsr()


def pull_back_hessian(cs: CurveSet, h_nodes: sp.csr_matrix) -> Any:
    """A Hessian over the nodes (3 N, 3 N) -> over the free variables (n, n): M^T H M.

    Dense (an ndarray) when the curve set's affine map is dense (the cells:
    a few dozen variables), else scipy sparse CSR.
    """
    m = cs.matrix
    if sp.issparse(m):
        return (m.T @ (h_nodes @ m)).tocsr()
    m = np.asarray(m)
    return np.asarray(m.T @ (h_nodes @ m))


def _selection(matrix: Any) -> tuple[IntArray, FloatArray] | None:
    """For an affine map whose every row holds at most one variable: (variable or -1, factor) per row."""
    if not sp.issparse(matrix):
        return None
    csr = sp.csr_matrix(matrix)
    per_row = np.diff(csr.indptr)
    if per_row.max(initial=0) > 1:
        return None
    var = -np.ones(csr.shape[0], dtype=np.int64)
    fac = np.zeros(csr.shape[0])
    rows = np.flatnonzero(per_row)
    var[rows] = csr.indices[csr.indptr[rows]]
    fac[rows] = csr.data[csr.indptr[rows]]
    return var, fac


def energy_function(
    cs: CurveSet,
    contacts: tuple[Contact, ...],
    radius: float,
    contact_distance: float,
    ell: float,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
) -> Callable[..., tuple[Any, ...]]:
    """Return ``fun(x, with_terms=False) -> (f, grad[, terms])`` for one problem.

    Its kernel arguments are prepared once (an optimizer calls it hundreds of
    times). The terms, computed by :func:`knitcad.solve.kernels.energy` (R = radius,
    D = contact_distance):

    * contacts: ((d - D) / R)^2 per designed contact, d the minimum over the
      window of :func:`contact_distances`. Its gradient is the envelope
      theorem's (the gradient of |C_a(u_a) - C_b(u_b)| at the fixed minimizing
      parameters), plus, where the minimum sits on an edge of its window that
      is the crossing +- CONTACT_WINDOW (not a yarn end), the part from the
      window moving with the crossing: implicit differentiation of
      C_a,xy(u_a) = C_b,xy(u_b) gives du_cross = -J^-1 (W_a dP_a - W_b dP_b)_xy
      with J = [C_a,xy', -C_b,xy'].
    * interpenetration anywhere (designed contacts included): ``penetration``
      times hinge((D - d) / R) over sample pairs closer than D (the square
      of the depth, its corner at d = D rounded over 1e-3 R so that F is
      twice differentiable there: a designed contact sits at d = D, where
      the plain square's curvature jumps from 0 to 2; see
      :func:`knitcad.solve.kernels.segments.hinge`), and over the exact
      local minima below D, for what falls between samples (a minimum can
      appear or vanish below D, a small jump in F, which the trust region
      of the minimizer steps around).
    * bending and the curvature barrier over the active segments, and the
      length groups, by a 10-point Gauss rule per segment.
    """
    static = _static_arguments(cs, contacts, radius, contact_distance, ell, weights)

    def fun(x: FloatArray, with_terms: bool = False) -> tuple[Any, ...]:
        f, G, t = kernels.energy(cs.nodes(x), *static)
        grad = cs.pull_back(G)
        if not with_terms:
            return float(f), grad
        terms = EnergyTerms(
            distance=float(t[kernels.T_CONTACT] + t[kernels.T_PENETRATION]),
            contact=float(t[kernels.T_CONTACT]),
            penetration=float(t[kernels.T_PENETRATION]),
            bending=float(t[kernels.T_BENDING]),
            curvature=float(t[kernels.T_CURVATURE]),
            length=float(t[kernels.T_LENGTH]),
            total=float(f),
        )
        return float(f), grad, terms

    return fun


def hessian_function(
    cs: CurveSet,
    contacts: tuple[Contact, ...],
    radius: float,
    contact_distance: float,
    ell: float,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
) -> Callable[[FloatArray], Any]:
    """Return ``hess(x)``: the Hessian of :func:`energy_function`'s F with respect to the free variables.

    ``hess(x)`` is an (n, n) scipy sparse CSR matrix (an ndarray for a
    dense affine map). Term by term (:func:`knitcad.solve.kernels.hessian`):

    * bending and the curvature barrier: exact, from the second derivatives
      of |C' x C''|^2 / |C'|^5 and |C' x C''|^2 / |C'|^6 with respect to
      C' and C'' at every Gauss point;
    * the length groups: exact, 2 gamma / L0^2 grad L grad L^T plus
      2 gamma (L - L0) / L0^2 times the Hessian of L;
    * a distance d between closest points (designed contacts, the exact
      minima of the interpenetration term): e'' grad d grad d^T + e' d2d,
      with the closest points' motion with the control points included by
      implicit differentiation of dd/du = 0 (a parameter on the bound of its
      interval stays there). Exact where the minimum lies inside its
      window; where it sits on the edge of a contact's window, the window is
      taken as fixed (its motion with the crossing, a first-order effect
      kept in the gradient, is left out here);
    * interpenetration over sample pairs: exact (the samples are at fixed
      parameters).

    F is not twice differentiable everywhere: the squared hinges
    (interpenetration, the curvature barrier) have a second derivative that
    jumps where they switch on, and an exact minimum below D can appear or
    vanish. The Hessian is then the one of the side the point is on; the
    trust region of :func:`knitcad.solve.minimize.minimize` takes care of
    the rest.
    """
    static = _static_arguments(cs, contacts, radius, contact_distance, ell, weights)
    selection = _selection(cs.matrix)
    dense_map = None if sp.issparse(cs.matrix) else np.asarray(cs.matrix)
    n = cs.n_free

    def hess(x: FloatArray) -> Any:
        band, ci, cj, cv = kernels.hessian(cs.nodes(x), *static)
        if selection is not None:
            # The relaxation's map: each node coordinate is one variable or none.
            indptr, indices, data = kernels.to_variable_csr(band, ci, cj, cv, selection[0], selection[1], n)
            return sp.csr_matrix((data, indices, indptr), shape=(n, n))
        if dense_map is not None:
            h = kernels.to_dense(band, ci, cj, cv)
            return dense_map.T @ (h @ dense_map)
        return pull_back_hessian(cs, node_hessian(band, ci, cj, cv))

    return hess

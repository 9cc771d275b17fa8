"""One equilibrium of the rod model: the energy minimized over the free unknowns, to a stated force tolerance.

The adapter between the rod model and the package's minimizer
(:mod:`knitcad.solve.minimize`, the minimizer issue's second-order
minimizer). It gets the energy with its exact sparse Hessian on the free unknowns
(the prescribed lattice component and the gauge sliced out), a stationarity
test on the largest force in N, and a cap on the step of any unknown.

The equilibrium test (:class:`ForceTolerance`): the largest generalized
force on a free unknown, max |dE/dz_i| (N), at most ``relative`` times the
typical force of the state (the largest, over the unknowns, of the sum of
the magnitudes of the terms' forces there: what must balance) plus
``absolute`` (N). The residual is reported with every state.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._types import FloatArray, IntArray
from .energy import Evaluation, RodEnergy
from .options import ForceTolerance


@dataclass(frozen=True)
class Equilibrium:
    """An equilibrium state (or the best state reached).

    Attributes
    ----------
    z : (n_z,) float
        The unknowns.
    evaluation : Evaluation
        Energy and derivatives there.
    residual : float
        max |dE/dz_i| over the free unknowns, N.
    typical : float
        The state's typical force, N.
    limit : float
        The tolerance the residual was held to, N.
    iterations : int
        Newton iterations.
    converged : bool
        residual <= limit.
    message : str
        The minimizer's.
    """

    z: FloatArray
    evaluation: Evaluation
    residual: float
    typical: float
    limit: float
    iterations: int
    converged: bool
    message: str


def _check(ev: Evaluation, free: IntArray, tol: ForceTolerance) -> tuple[float, float, float]:
    g = ev.gradient[free]
    residual = float(np.abs(g).max()) if g.size else 0.0
    typical = float(ev.typical[free].max()) if g.size else 0.0
    return residual, typical, tol.limit(typical)


def minimize_free(
    energy: RodEnergy, z0: FloatArray, free: IntArray, tol: ForceTolerance, trust_radius: float
) -> Equilibrium:
    """Minimize E over ``z[free]`` from ``z0`` (the other entries prescribed) until the forces balance.

    Runs the package's trust-region Newton method (:func:`knitcad.solve.minimize.minimize`) on
    the free unknowns, the fixed ones sliced out of the gradient and the sparse Hessian, to the
    stationarity ``max |dE/dz_i| <= ForceTolerance.limit(typical)`` (N). The typical force is
    the state's own, so the limit is set from the start and checked again at the end (and the
    run continued with the end's limit when that is stricter).

    Parameters
    ----------
    energy : RodEnergy
        The model.
    z0 : (n_z,) float
        Start; its entries outside ``free`` are the prescribed values.
    free : (k,) int
        Indices of the free unknowns.
    tol : ForceTolerance
        The equilibrium test.
    trust_radius : float
        Largest change of any free unknown in one Newton step (mm; the minimizer's
        ``max_step``): no control point moves farther in one iteration, so a yarn cannot jump
        through another between two evaluations (it would have to cross the contact energy's
        barrier, which no descent does).

    Returns
    -------
    Equilibrium
        The state reached and whether it passes ``tol``.
    """
    from threadpoolctl import threadpool_limits

    from ..solve.minimize import NewtonOptions, Stationarity, minimize

    z = np.array(z0, dtype=float)
    memo: dict[str, Any] = {}

    def at(y: FloatArray) -> Evaluation:
        if memo.get("y") is None or not np.array_equal(memo["y"], y):
            zz = z.copy()
            zz[free] = y
            memo["y"] = y.copy()
            memo["ev"] = energy.evaluate(zz, hessian=True)
        ev: Evaluation = memo["ev"]
        return ev

    def fun(y: FloatArray) -> tuple[float, FloatArray]:
        ev = at(y)
        return ev.energy, ev.gradient[free]

    def hess(y: FloatArray) -> Any:
        H = at(y).hessian
        assert H is not None
        return H[free][:, free]

    options = NewtonOptions(max_step=trust_radius, max_iterations=tol.max_iterations)
    y = z[free].copy()
    ev = at(y)
    r, typ, lim = _check(ev, free, tol)
    nit = 0
    message = "already in equilibrium"
    for attempt in range(STABILITY_RETRIES + 3):
        if r > lim:
            crit = Stationarity(tolerance=lim, meaning="max |dE/dz| over the free unknowns, N")
            # One BLAS thread: the dense Cholesky of a cell's few hundred unknowns gains nothing from
            # more, and with several the rounding (so the branch taken where the path bifurcates, as
            # the garter cell's rest state does) changed from run to run.
            with threadpool_limits(limits=1, user_api="blas"):
                res = minimize(fun, y, hess, stationarity=crit, options=options)
            y = res.x
            nit += res.nit
            message = res.message
            ev = at(y)
            r, typ, lim = _check(ev, free, tol)
            if not res.converged:
                break
            if r > lim:
                continue  # the state's typical force fell: hold it to its own, stricter limit
        # A stationary point that is not a minimum (a symmetric state the iterates never left:
        # the gradient along the symmetry-breaking direction is zero there): step down its most
        # negative curvature and minimize again, so the path follows stable equilibria.
        v = _unstable_direction(ev, free) if attempt < STABILITY_RETRIES else None
        if v is None:
            break
        y = y + (STABILITY_KICK * trust_radius / float(np.abs(v).max())) * v
        ev = at(y)
        r, typ, lim = _check(ev, free, tol)
        message += " (after leaving an unstable equilibrium)"
    z[free] = y
    return Equilibrium(z, ev, r, typ, lim, nit, r <= lim, message)


#: Times an unstable equilibrium is left along its most negative curvature.
STABILITY_RETRIES = 3
#: The step down that curvature, as a fraction of the trust radius (largest component).
STABILITY_KICK = 0.2
#: Negative curvature below this fraction of the largest diagonal entry counts as instability.
STABILITY_THRESHOLD = 1e-9


def _unstable_direction(ev: Evaluation, free: IntArray) -> FloatArray | None:
    """The eigenvector of the free Hessian's most negative eigenvalue, or None if it is positive semi-definite.

    First a sparse LDL^T factorization of H + tau I (tau the threshold below, times the largest
    diagonal entry): all its pivots positive means no eigenvalue below -tau, the common case,
    at the cost of one Newton factorization (a dense eigen-decomposition of every equilibrium cost
    8 s at 3000 unknowns). Only otherwise the eigenvector: dense for up to :data:`DENSE_EIGEN`
    unknowns, else Lanczos (ARPACK, smallest algebraic).
    """
    H = ev.hessian
    if H is None or free.size == 0:
        return None
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla
    from threadpoolctl import threadpool_limits

    Hf = H[free][:, free].tocsc()
    scale = float(np.abs(Hf.diagonal()).max())
    if scale <= 0.0:
        return None
    tau = STABILITY_THRESHOLD * scale
    try:
        lu = spla.splu(
            (Hf + sp.identity(free.size, format="csc") * tau).tocsc(),
            permc_spec="MMD_AT_PLUS_A",
            diag_pivot_thresh=0.0,
            options={"SymmetricMode": True},
        )
        if np.all(lu.perm_r == lu.perm_c) and np.all(lu.U.diagonal() > 0.0):
            return None
    except RuntimeError:  # exactly singular at -tau: an eigenvalue there, look at it
        pass
    with threadpool_limits(limits=1, user_api="blas"):
        if free.size <= DENSE_EIGEN:
            Hd = np.asarray(Hf.toarray())
            w, V = np.linalg.eigh(0.5 * (Hd + Hd.T))
            lam, vec = float(w[0]), np.asarray(V[:, 0])
        else:
            try:
                w, V = spla.eigsh(0.5 * (Hf + Hf.T), k=1, which="SA", maxiter=20 * free.size, tol=1e-8)
            except spla.ArpackNoConvergence:
                return None
            lam, vec = float(w[0]), np.asarray(V[:, 0])
    if lam >= -tau:
        return None
    return vec


#: Free unknowns up to which the unstable direction is found by a dense eigen-decomposition.
DENSE_EIGEN = 4000

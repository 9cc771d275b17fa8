"""One equilibrium of the rod model: the energy minimized over the free unknowns, to a stated force tolerance.

The adapter between the rod model and the package's minimizer
(:mod:`knitcad.solve.minimize`, the minimizer issue's second-order
minimizer). What the rod model needs from it is listed in
``NEEDS_FROM_MINIMIZER.md``: an objective with an exact sparse Hessian,
fixed (prescribed) variables, and a stop on the largest force (N) below a
tolerance set relative to the forces of the state. Until that minimizer's
API is on this branch, :func:`minimize_free` runs scipy's exact trust-region
Newton method (``trust-exact``) with the same stop; nothing here is a
minimizer of its own.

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


@dataclass(frozen=True)
class ForceTolerance:
    """When an equilibrium is reached.

    Attributes
    ----------
    relative : float
        Largest free force over the state's typical force.
    absolute : float
        Floor, N (a state with no force at all, the as-built cell at rest).
    max_iterations : int
        Newton iterations allowed.
    """

    relative: float = 1e-7
    absolute: float = 1e-9
    max_iterations: int = 200

    def limit(self, typical: float) -> float:
        """The largest force accepted, N, for a state whose typical force is ``typical``."""
        return self.relative * typical + self.absolute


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
        Largest Newton step (2-norm of the change of the free unknowns, mm): no control point
        moves farther in one iteration, so a yarn cannot jump through another between two
        evaluations (it would have to cross the contact energy's barrier, which no descent does).

    Returns
    -------
    Equilibrium
        The state reached and whether it passes ``tol``.
    """
    from scipy.optimize import minimize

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

    def fun(y: FloatArray) -> float:
        return at(y).energy

    def jac(y: FloatArray) -> FloatArray:
        return at(y).gradient[free]

    def hess(y: FloatArray) -> FloatArray:
        H = at(y).hessian
        assert H is not None
        return np.asarray(H[free][:, free].toarray())

    def callback(intermediate_result: Any) -> None:
        r, _, lim = _check(at(intermediate_result.x), free, tol)
        if r <= lim:
            raise StopIteration

    ev = at(z[free])
    r, typ, lim = _check(ev, free, tol)
    if r <= lim:
        return Equilibrium(z, ev, r, typ, lim, 0, True, "already in equilibrium")
    res = minimize(
        fun,
        z[free],
        jac=jac,
        hess=hess,
        method="trust-exact",
        callback=callback,
        options={
            "gtol": 1e-300,
            "maxiter": tol.max_iterations,
            "initial_trust_radius": 0.5 * trust_radius,
            "max_trust_radius": trust_radius,
        },
    )
    z[free] = res.x
    ev = at(res.x)
    r, typ, lim = _check(ev, free, tol)
    nit = int(res.nit)
    message = str(res.message)
    # A stationary point that is not a minimum (a symmetric state the iterates never left: the
    # gradient along the symmetry-breaking direction is zero there): step down its most negative
    # curvature and minimize again, so the path follows stable equilibria.
    for _ in range(STABILITY_RETRIES):
        if r > lim:
            break
        v = _unstable_direction(ev, free)
        if v is None:
            break
        y = res.x + (STABILITY_KICK * trust_radius / float(np.abs(v).max())) * v
        res = minimize(
            fun,
            y,
            jac=jac,
            hess=hess,
            method="trust-exact",
            callback=callback,
            options={
                "gtol": 1e-300,
                "maxiter": tol.max_iterations,
                "initial_trust_radius": 0.5 * trust_radius,
                "max_trust_radius": trust_radius,
            },
        )
        z[free] = res.x
        ev = at(res.x)
        r, typ, lim = _check(ev, free, tol)
        nit += int(res.nit)
        message = f"{res.message} (after leaving an unstable equilibrium)"
    return Equilibrium(z, ev, r, typ, lim, nit, r <= lim, message)


#: Times an unstable equilibrium is left along its most negative curvature.
STABILITY_RETRIES = 3
#: The step down that curvature, as a fraction of the trust radius (largest component).
STABILITY_KICK = 0.2
#: Negative curvature below this fraction of the largest diagonal entry counts as instability.
STABILITY_THRESHOLD = 1e-9


def _unstable_direction(ev: Evaluation, free: IntArray) -> FloatArray | None:
    """The eigenvector of the free Hessian's most negative eigenvalue, or None if it is positive semi-definite."""
    H = ev.hessian
    if H is None or free.size > 4000:
        return None
    Hf = np.asarray(H[free][:, free].toarray())
    w, V = np.linalg.eigh(0.5 * (Hf + Hf.T))
    if w[0] >= -STABILITY_THRESHOLD * float(np.abs(np.diag(Hf)).max()):
        return None
    return np.asarray(V[:, 0])

"""The one minimizer of knitcad: trust-region Newton on a sparse Hessian, to a stated stationarity.

Every centreline knitcad writes (the eight unit cells, free-edge and periodic
relaxation) and the mechanics stage's equilibria come out of
:func:`minimize`. The problem is given as

* ``fun(x) -> (f, grad)``: the objective and its gradient (n,), scipy's
  ``jac=True`` form;
* ``hess(x) -> H``: its Hessian, (n, n), a scipy sparse matrix or a dense
  ndarray, symmetric (it may be indefinite away from a minimum);
* a :class:`Stationarity`: converged means ``scale * max_i |w_i g_i| <=
  tolerance`` -- a residual force, never "the optimizer stopped".

The method (``method="newton"``): Newton steps with Levenberg-Marquardt
damping, a trust region in the damping parameter. Each iteration solves
``(H + mu Dm) p = -g`` by a Cholesky factorization, ``Dm`` the diagonal of
``|H|`` (Marquardt's scaling: the damping is dimensionless, so variables of
different units -- positions, angles -- are damped alike); a factorization
that fails (H + mu Dm not positive definite, where H is indefinite) raises
mu before any evaluation. The step is accepted when the actual decrease of
F is at least ``eta`` times the decrease the quadratic model predicts;
mu then falls (Nielsen's rule, ``mu *= max(1/3, 1 - (2 rho - 1)^3)``), and
rises by a doubling factor when it is not. Far from the minimum mu is
large and the steps are short, scaled gradient steps; near it mu -> 0 and
the steps are Newton's, which converge quadratically.

Why this method (the measurements are in ``docs/minimizer.md``): the
energies here have a few very soft directions (a periodic jersey cell's legs
slide in X against bending alone) beside stiff contacts, a condition number
of 1e7 and more, on which L-BFGS-B crawls (jersey 1 x 1: 6,600 iterations to
its minimum) and on which Krylov methods (scipy's trust-krylov, trust-ncg)
need hundreds of Hessian products per step; a sparse Cholesky factorization
costs a few gradient evaluations, is exact whatever the condition number, and
says when H is not positive definite.

Non-smooth objectives: F needs to be continuously differentiable (C1) for
the ratio test and the quadratic model to mean anything. Squared hinges
(max(0, t)^2) are fine: their second derivative jumps, the model is then
first-order accurate across the kink, and the ratio test shortens the step.
A jump in F itself (a term that appears or vanishes) can block the run: no
step across it lowers F enough. The run then ends without converging, and
says so (``converged`` False, the message naming the cause); do not put
non-C1 terms (absolute values, plain max) into an objective, smooth them.

``method="l-bfgs-b"`` runs scipy's L-BFGS-B (gradient only, no Hessian) to
the same stationarity test, for callers without second derivatives.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import minimize as scipy_minimize
from threadpoolctl import threadpool_limits

from .._types import FloatArray

#: ``fun(x) -> (f, grad)``: the objective and its gradient (n,).
Objective = Callable[[FloatArray], tuple[float, FloatArray]]
#: ``hess(x) -> H``: the (n, n) Hessian, scipy sparse or dense.
Hessian = Callable[[FloatArray], Any]
#: ``callback(x, f, grad)``, called after every accepted step.
Callback = Callable[[FloatArray, float, FloatArray], None]


@dataclass(frozen=True)
class Stationarity:
    """When a minimization has converged.

    The stationarity measure of a gradient g (n,) is
    ``scale * max_i |w_i g_i|`` (``w`` = ``variable_weights``, 1 when
    None); the run has converged when it is at or below ``tolerance``. A
    max-norm, so it does not grow with the number of variables; ``scale``
    makes it dimensionless (for knitcad's cost function
    :func:`knitcad.solve.energy.energy_stationarity`: R / alpha, see
    ``docs/minimizer.md``; for a mechanics problem in N and mm: one over a
    reference force).

    Attributes
    ----------
    tolerance : float
        The largest scaled gradient accepted.
    scale : float
        Factor on the gradient's max-norm.
    variable_weights : (n,) float, optional
        Per-variable factors (e.g. a lever arm for a rotation variable, so
        that its gradient is a force like the others').
    meaning : str
        What the scaled gradient is, for reports.
    """

    tolerance: float = 1e-8
    scale: float = 1.0
    variable_weights: FloatArray | None = field(default=None, compare=False)
    meaning: str = "max |dF/dx|"

    def measure(self, grad: FloatArray) -> float:
        """The stationarity measure of ``grad`` (n,)."""
        g = np.asarray(grad, dtype=float)
        if self.variable_weights is not None:
            g = g * self.variable_weights
        return float(self.scale * np.abs(g).max()) if g.size else 0.0

    def met(self, grad: FloatArray) -> bool:
        """Whether ``grad`` is stationary to the tolerance."""
        return self.measure(grad) <= self.tolerance

    def as_dict(self) -> dict[str, Any]:
        """Return the criterion as report.json states it."""
        return {"tolerance": self.tolerance, "scale": self.scale, "meaning": self.meaning}


@dataclass(frozen=True)
class NewtonOptions:
    """Settings of the trust-region Newton method (see the module notes).

    Attributes
    ----------
    max_iterations : int
        Accepted steps at most.
    max_evaluations : int
        Evaluations of ``fun`` at most.
    initial_damping : float
        mu at the start (dimensionless: relative to the diagonal of H).
    eta : float
        Least ratio of actual to predicted decrease for a step to be accepted.
    max_step : float or None
        Largest ``|p_i|`` of a step (in the variables' units, after
        ``step_weights``); a longer one is treated as rejected and mu rises.
        None: no cap.
    step_weights : (n,) float, optional
        Per-variable factors for ``max_step`` (default 1).
    max_damping : float
        mu above which no step is found: the run ends (not converged unless
        stationary).
    solver : str
        Linear solver of ``(H + mu Dm) p = -g``: ``"auto"`` (dense Cholesky
        for n <= :data:`DENSE_LIMIT`, else CHOLMOD when cvxopt is installed,
        else SuperLU), ``"dense"``, ``"cholmod"`` (CHOLMOD's supernodal
        Cholesky through cvxopt, its symbolic analysis reused while the
        sparsity pattern stays), ``"sparse"`` (SuperLU on the symmetric
        pattern, positive definiteness read from its pivots).
    globalization : str
        ``"trust-region"`` (the radius persists between iterations) or
        ``"line-search"`` (every iteration starts from ``max_step`` and
        backtracks): measured, the trust region needs fewer evaluations.
    """

    max_iterations: int = 500
    max_evaluations: int = 5000
    initial_damping: float = 1e-3
    eta: float = 1e-4
    max_step: float | None = None
    step_weights: FloatArray | None = field(default=None, compare=False)
    max_damping: float = 1e12
    solver: str = "auto"
    globalization: str = "trust-region"


_DEBUG = bool(os.environ.get("KNITCAD_MINIMIZE_DEBUG"))

#: Smallest non-zero damping tried.
MU_MIN = 1e-8

#: F's rounding, in units of eps |F|: below it a predicted decrease is noise.
F_PRECISION = 1e4

#: Variables up to which the Newton system is solved dense (LAPACK Cholesky).
DENSE_LIMIT = 300


@dataclass(frozen=True)
class MinimizeResult:
    """Outcome of :func:`minimize`.

    Attributes
    ----------
    x : (n,) float
        The point reached.
    fun : float
        F there.
    gradient_norm : float
        The stationarity measure there (:meth:`Stationarity.measure`).
    tolerance : float
        The tolerance it is held to.
    converged : bool
        ``gradient_norm <= tolerance``.
    message : str
        How the run ended.
    method : str
        ``"newton"`` (trust-region Newton, sparse Hessian) or ``"l-bfgs-b"``.
    nit, nfev, nhev : int
        Iterations (accepted steps), evaluations of ``fun`` and of ``hess``.
    seconds : float
        Time taken.
    stationarity : Stationarity
        The criterion.
    last_step : float
        max |p_i| of the last accepted step (for Newton near the minimum, an
        estimate of the distance to it).
    restarts : int
        Runs started over (L-BFGS-B after a failed line search).
    stopped : bool
        Whether a caller's test ended the run (no longer used; kept for readers).
    trace : tuple of (int, float, float)
        (evaluations, F, gradient_norm) after every accepted step.
    timings : dict
        Seconds spent in ``fun``, ``hess`` and the linear solver
        (``factorize``; ``factorizations`` counts them).
    """

    x: FloatArray
    fun: float
    gradient_norm: float
    tolerance: float
    converged: bool
    message: str
    method: str = "newton"
    nit: int = 0
    nfev: int = 0
    nhev: int = 0
    seconds: float = 0.0
    stationarity: Stationarity = field(default_factory=Stationarity)
    last_step: float = math.nan
    restarts: int = 0
    stopped: bool = False
    trace: tuple[tuple[int, float, float], ...] = field(default=(), repr=False)
    timings: dict[str, float] = field(default_factory=dict, repr=False)

    @property
    def success(self) -> bool:
        """Same as :attr:`converged` (the name of scipy's result)."""
        return self.converged

    def summary(self) -> dict[str, Any]:
        """Return the run as report.json states it (every minimization: the same keys)."""
        return {
            "method": self.method,
            "iterations": self.nit,
            "evaluations": self.nfev,
            "hessian_evaluations": self.nhev,
            "final_energy": self.fun,
            "gradient_norm": self.gradient_norm,
            "tolerance": self.tolerance,
            "stationarity": self.stationarity.meaning,
            "converged": self.converged,
            "message": self.message,
            "seconds": self.seconds,
        }


class _Cholmod:
    """CHOLMOD's supernodal Cholesky (through cvxopt), its symbolic analysis kept while the pattern is.

    Measured on the relaxation's Hessians (docs/minimizer.md): 5 to 6 times
    faster than SuperLU's LU of the same matrix (jersey 16 x 16, n = 10,768:
    49 against 190 ms; 32 x 32: 225 against 1,209 ms), and a matrix that is
    not positive definite is found at its first bad pivot (12 ms).
    """

    def __init__(self) -> None:
        from cvxopt import cholmod

        self._cholmod = cholmod
        self._a: Any = None
        self._rows = self._cols = np.zeros(0, dtype=np.int64)
        self._data: FloatArray = np.zeros(0)
        self._symbolic: Any = None

    def _take(self, a: Any) -> None:
        """Read a new matrix's lower triangle, once for all the shifts tried on it.

        The diagonal is always in the pattern (its entries appended, cvxopt sums
        duplicates), so a shift never changes it; the symbolic analysis is
        redone only when the Hessian's own pattern changed.
        """
        csr = sp.csr_matrix(a)
        csr.sum_duplicates()
        n = csr.shape[0]
        rows = np.repeat(np.arange(n, dtype=np.int64), np.diff(csr.indptr))
        cols = csr.indices.astype(np.int64)
        lower = cols <= rows
        diag = np.arange(n, dtype=np.int64)
        rows, cols = np.concatenate([rows[lower], diag]), np.concatenate([cols[lower], diag])
        if not (np.array_equal(self._rows, rows) and np.array_equal(self._cols, cols)):
            self._symbolic = None
        self._a, self._rows, self._cols, self._data = a, rows, cols, csr.data[lower]

    def factor(self, a: Any, shift: FloatArray | None) -> Callable[[FloatArray], FloatArray] | None:
        """Factor ``a`` (+ diag(shift)); return its solve, or None where it is not positive definite."""
        from cvxopt import matrix, spmatrix

        if a is not self._a:
            self._take(a)
        n = a.shape[0]
        diag = np.zeros(n) if shift is None else np.asarray(shift, dtype=float)
        s = spmatrix(matrix(np.concatenate([self._data, diag])), matrix(self._rows), matrix(self._cols), (n, n))
        if self._symbolic is None:
            self._symbolic = self._cholmod.symbolic(s)
        try:
            self._cholmod.numeric(s, self._symbolic)
        except ArithmeticError:  # a pivot <= 0: not positive definite
            return None
        symbolic, cholmod = self._symbolic, self._cholmod

        def solve(b: FloatArray) -> FloatArray:
            x = matrix(np.asarray(b, dtype=float).copy())
            cholmod.solve(symbolic, x)
            return np.asarray(x).reshape(-1)

        return solve


def _cholmod_available() -> bool:
    try:
        import cvxopt.cholmod  # noqa: F401
    except ImportError:
        return False
    return True


class _Factor:
    """A Cholesky-like factorization of a symmetric matrix, or None where it is not positive definite."""

    def __init__(self, a: Any, solver: str) -> None:
        self.solve: Callable[[FloatArray], FloatArray] | None = None
        if solver == "dense":
            dense = a.toarray() if sp.issparse(a) else np.asarray(a)
            try:
                c = scipy.linalg.cho_factor(dense, check_finite=False)
            except np.linalg.LinAlgError:
                return
            self.solve = lambda b: scipy.linalg.cho_solve(c, b, check_finite=False)
            return
        # SuperLU with symmetric ordering and diagonal pivots only: then
        # U's diagonal holds the pivots of an LDL^T factorization, and the
        # matrix is positive definite exactly when they all are.
        csc = sp.csc_matrix(a)
        try:
            lu = spla.splu(
                csc,
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
        except RuntimeError:  # exactly singular
            return
        if not (np.all(lu.perm_r == lu.perm_c) and np.all(lu.U.diagonal() > 0.0)):
            return
        self.solve = lu.solve


def _diagonal(h: Any) -> FloatArray:
    return np.asarray(h.diagonal() if sp.issparse(h) else np.diag(h), dtype=float)


def _shifted(h: Any, shift: FloatArray) -> Any:
    if sp.issparse(h):
        return (h + sp.diags(shift)).tocsc()
    out = np.array(h, dtype=float)
    out[np.diag_indices_from(out)] += shift
    return out


def _hess_vec(h: Any, p: FloatArray) -> FloatArray:
    return np.asarray(h @ p).reshape(-1)


def minimize(
    fun: Objective,
    x0: FloatArray,
    hess: Hessian | None = None,
    *,
    stationarity: Stationarity | None = None,
    options: NewtonOptions | None = None,
    method: str = "newton",
    callback: Callback | None = None,
) -> MinimizeResult:
    """Minimize ``fun`` from ``x0`` until it is stationary (see the module notes).

    Parameters
    ----------
    fun : callable
        ``fun(x) -> (f, grad)``, grad (n,).
    x0 : (n,) float
        Start point.
    hess : callable, optional
        ``hess(x) -> H`` (n, n), sparse or dense, symmetric; required for
        ``method="newton"``.
    stationarity : Stationarity, optional
        The convergence criterion (default: ``Stationarity()``, the raw
        max-norm below 1e-8).
    options : NewtonOptions, optional
        Settings of the Newton method (L-BFGS-B uses ``max_iterations`` and
        ``max_evaluations``).
    method : str
        ``"newton"`` or ``"l-bfgs-b"``.
    callback : callable, optional
        ``callback(x, f, grad)`` after every accepted step.

    Returns
    -------
    MinimizeResult
        The point reached, whether it is stationary, and how the run went.

    Raises
    ------
    ValueError
        An unknown method, or Newton without ``hess``.
    """
    crit = stationarity if stationarity is not None else Stationarity()
    opts = options if options is not None else NewtonOptions()
    if method == "l-bfgs-b":
        return _lbfgsb(fun, np.asarray(x0, dtype=float), crit, opts, callback)
    if method != "newton":
        raise ValueError(f"unknown method {method!r}: use 'newton' or 'l-bfgs-b'")
    if hess is None:
        raise ValueError("method 'newton' needs hess(x); without second derivatives use method='l-bfgs-b'")
    # One BLAS thread: the dense systems are small, and threads spinning on
    # small updates slowed the L-BFGS-B relaxations threefold on 2 busy cores.
    with threadpool_limits(limits=1, user_api="blas"):
        return _newton(fun, hess, np.asarray(x0, dtype=float), crit, opts, callback)


def _newton(
    fun: Objective,
    hess: Hessian,
    x0: FloatArray,
    crit: Stationarity,
    opts: NewtonOptions,
    callback: Callback | None,
) -> MinimizeResult:
    t0 = time.perf_counter()
    x = x0.copy()
    f, g = fun(x)
    f = float(f)
    nfev, nhev, nit = 1, 0, 0
    n = x.size
    solver = opts.solver
    if solver == "auto":
        solver = "dense" if n <= DENSE_LIMIT else ("cholmod" if _cholmod_available() else "sparse")
    chol = _Cholmod() if solver == "cholmod" else None
    mu = float(opts.initial_damping)
    radius = math.inf if opts.max_step is None else float(opts.max_step)
    gnorm = crit.measure(g)
    trace = [(nfev, f, gnorm)]
    last_step = math.nan
    message = ""
    # F's rounding: a sum of thousands of terms, some of them from iterative
    # solves (closest points), jitters above eps |F|. Near the minimum of
    # garter 3 x 4 (R + 25 %) the last Newton step (8e-7 R) predicted a
    # decrease of 5e-14 and F rose by 7e-13 along it, about 10 eps |F|: the
    # run stalled at a gradient of 1.7e-9 with 8 eps |F| as the threshold.
    # F_PRECISION leaves room for larger fabrics' longer sums.
    tiny = F_PRECISION * np.finfo(float).eps
    sw = opts.step_weights
    factorizations = 0
    t_fun = t_hess = t_fact = 0.0
    line_search = opts.globalization == "line-search"
    lowered = True
    while True:
        if gnorm <= crit.tolerance:
            message = f"stationary: gradient {gnorm:.3g} <= {crit.tolerance:.3g} ({crit.meaning})"
            break
        if nit >= opts.max_iterations or nfev >= opts.max_evaluations:
            message = f"stopped after {nit} iterations and {nfev} evaluations, gradient {gnorm:.3g} above {crit.tolerance:.3g}"
            break
        t1 = time.perf_counter()
        h = hess(x)
        t_hess += time.perf_counter() - t1
        nhev += 1
        dm = np.abs(_diagonal(h))
        dm = np.maximum(dm, 1e-12 * max(float(dm.max()) if dm.size else 1.0, 1e-300))
        # Damping shaped like the step bound (identity, or the step weights
        # squared), scaled to the Hessian: mu is then dimensionless.
        dm = np.full(n, float(np.median(dm))) if sw is None else float(np.median(dm)) * sw * sw
        # The least damping that makes H + mu Dm positive definite (tried:
        # the last one's quarter, or the last one itself when its quarter
        # failed last time, then up by fours): the Newton step of the
        # convexified model.
        if lowered:
            mu = mu / 4.0 if mu / 4.0 >= MU_MIN else 0.0
        first = mu
        p = None
        while mu <= opts.max_damping:
            t1 = time.perf_counter()
            if chol is not None:
                solve = chol.factor(h, mu * dm if mu > 0.0 else None)
            else:
                solve = _Factor(_shifted(h, mu * dm) if mu > 0.0 else h, solver).solve
            factorizations += 1
            if solve is not None:
                p = -np.asarray(solve(g)).reshape(-1)
                t_fact += time.perf_counter() - t1
                break
            t_fact += time.perf_counter() - t1
            if _DEBUG:
                print(f"  it {nit} mu {mu:.2e} not positive definite")
            mu = max(4.0 * mu, MU_MIN)
        if p is None:
            message = f"H + mu D is not positive definite up to mu = {opts.max_damping:g}; gradient {gnorm:.3g}"
            break
        lowered = mu == first
        hp = _hess_vec(h, p)
        gp, php = float(g @ p), float(p @ hp)
        accepted = False
        length = float(np.abs(p if sw is None else p * sw).max()) if n else 0.0
        cap = math.inf if opts.max_step is None else float(opts.max_step)
        if line_search:
            radius = cap
        t = 1.0 if length <= radius else radius / length
        while nfev < opts.max_evaluations:
            step = t * p
            predicted = -(t * gp + 0.5 * t * t * php)
            x_new = x + step
            t1 = time.perf_counter()
            f_new, g_new = fun(x_new)
            t_fun += time.perf_counter() - t1
            f_new = float(f_new)
            nfev += 1
            actual = f - f_new
            if not np.isfinite(f_new):
                rho = -math.inf
            elif predicted <= tiny * max(abs(f), 1.0):
                # At F's precision limit the ratio is noise: take the step if
                # it does not raise F beyond its rounding and lowers the
                # gradient (the stationarity measure decides, as it does at
                # the end).
                ok = crit.measure(g_new) < gnorm and actual >= -tiny * max(abs(f), 1.0)
                rho = 1.0 if ok else -math.inf
            else:
                rho = actual / predicted
            if _DEBUG:
                print(
                    f"  it {nit} mu {mu:.2e} |p| {t * length:.2e} radius {radius:.2e} pred {predicted:.3e} "
                    f"act {actual:.3e} rho {rho:.3f} g {crit.measure(g_new):.2e}"
                )
            if rho > opts.eta:
                accepted = True
                if not line_search:
                    if rho < 0.25:
                        radius = 0.25 * t * length
                    elif rho > 0.75 and t * length >= 0.99 * radius:
                        radius = min(3.0 * radius, cap)
                x, f, g = x_new, f_new, g_new
                last_step = t * length
                break
            if t * length <= 1e-15 * (1.0 + float(np.abs(x).max())):
                break
            # Back along the direction: the minimizer of the quadratic through
            # F(0), F'(0) and F(t), kept within [0.1 t, 0.5 t] (a wall of the
            # interpenetration term makes F(t) huge and the quadratic's guess
            # far too short).
            slope = t * gp
            curv = f_new - f - slope
            guess = -slope / (2.0 * curv) * t if np.isfinite(f_new) and curv > 0.0 else 0.1 * t
            t = min(max(guess, 0.1 * t), 0.5 * t)
            radius = t * length
        if not accepted:
            message = (
                f"no step lowers F (step {radius:.3g}): F is not smooth here or at its precision limit; "
                f"gradient {gnorm:.3g} above {crit.tolerance:.3g}"
            )
            break
        nit += 1
        gnorm = crit.measure(g)
        trace.append((nfev, f, gnorm))
        if callback is not None:
            callback(x, f, g)
    return MinimizeResult(
        x=x,
        fun=f,
        gradient_norm=gnorm,
        tolerance=crit.tolerance,
        converged=gnorm <= crit.tolerance,
        message=message,
        method="newton",
        nit=nit,
        nfev=nfev,
        nhev=nhev,
        seconds=time.perf_counter() - t0,
        stationarity=crit,
        last_step=last_step,
        trace=tuple(trace),
        timings={"fun": t_fun, "hess": t_hess, "factorize": t_fact, "factorizations": float(factorizations)},
    )


#: Restarts of L-BFGS-B allowed after a failed line search.
MAX_RESTARTS = 4


def _lbfgsb(
    fun: Objective, x0: FloatArray, crit: Stationarity, opts: NewtonOptions, callback: Callback | None
) -> MinimizeResult:
    """Run scipy's L-BFGS-B, stopped by the stationarity test, restarted after a failed line search."""
    t0 = time.perf_counter()
    state: dict[str, Any] = {"nfev": 0, "best": None}
    trace: list[tuple[int, float, float]] = []

    def counted(x: FloatArray) -> tuple[float, FloatArray]:
        f, g = fun(x)
        state["nfev"] += 1
        if crit.met(g):
            state["best"] = (x.copy(), float(f), np.asarray(g).copy())
            raise StopIteration
        return f, g

    x = x0
    nit, restart, message = 0, 0, ""
    for restart in range(MAX_RESTARTS + 1):  # noqa: B007 (read after the loop)
        with threadpool_limits(limits=1, user_api="blas"):
            try:
                res = scipy_minimize(
                    counted,
                    x,
                    jac=True,
                    method="L-BFGS-B",
                    options={
                        "maxiter": max(opts.max_iterations - nit, 1),
                        "maxfun": max(opts.max_evaluations - state["nfev"], 1),
                        "maxcor": 30,
                        "ftol": 0.0,
                        "gtol": 0.0,
                    },
                )
            except StopIteration:
                break
        nit += int(res.nit)
        x = res.x
        message = str(res.message)
        if nit >= opts.max_iterations or state["nfev"] >= opts.max_evaluations or "ABNORMAL" not in message:
            break
    if state["best"] is not None:
        x, f, g = state["best"]
    else:
        f, g = fun(x)
        state["nfev"] += 1
    gnorm = crit.measure(g)
    trace.append((state["nfev"], float(f), gnorm))
    if callback is not None:
        callback(x, float(f), g)
    converged = gnorm <= crit.tolerance
    if converged:
        message = f"stationary: gradient {gnorm:.3g} <= {crit.tolerance:.3g} ({crit.meaning})"
    else:
        message = f"L-BFGS-B ended ({message}) with the gradient {gnorm:.3g} above {crit.tolerance:.3g}"
    return MinimizeResult(
        x=np.asarray(x, dtype=float),
        fun=float(f),
        gradient_norm=gnorm,
        tolerance=crit.tolerance,
        converged=converged,
        message=message,
        method="l-bfgs-b",
        nit=nit,
        nfev=state["nfev"],
        nhev=0,
        seconds=time.perf_counter() - t0,
        stationarity=crit,
        restarts=restart,
        trace=tuple(trace),
    )

"""The minimizer's linear solvers and the Hessian's sparse assembly.

The Newton method must not depend on which factorization solves its systems:
CHOLMOD (through cvxopt), SuperLU and dense LAPACK Cholesky give the same
steps to rounding, so the same iterates and the same minimum. Tolerances: the
systems here have condition numbers below 1e4, so solutions agree to 1e-10
relative; the minimum of the chained Rosenbrock function is x = 1 exactly.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from numpy.testing import assert_allclose

from knitcad.solve.kernels.hessian import merge_blocks, to_dense, to_variable_csr
from knitcad.solve.minimize import NewtonOptions, Stationarity, _Cholmod, minimize

N = 400  # above DENSE_LIMIT, so "auto" takes a sparse solver


def _rosenbrock(x: np.ndarray) -> tuple[float, np.ndarray]:
    a, b = x[:-1], x[1:]
    f = float(np.sum(100.0 * (b - a * a) ** 2 + (1.0 - a) ** 2))
    g = np.zeros_like(x)
    g[:-1] += -400.0 * a * (b - a * a) - 2.0 * (1.0 - a)
    g[1:] += 200.0 * (b - a * a)
    return f, g


def _rosenbrock_hessian(x: np.ndarray) -> sp.csr_matrix:
    a, b = x[:-1], x[1:]
    d = np.zeros_like(x)
    d[:-1] += 1200.0 * a * a - 400.0 * b + 2.0
    d[1:] += 200.0
    off = -400.0 * a
    return sp.diags([off, d, off], [-1, 0, 1], format="csr")


@pytest.mark.parametrize("solver", ["cholmod", "sparse", "dense"])
def test_every_solver_reaches_the_chained_rosenbrock_minimum(solver: str) -> None:
    # (The classic start, -1.2 and 1 alternating, leads to the chained
    # function's second, local minimum near x_0 = -1.)
    x0 = np.linspace(-0.5, 1.5, N)
    res = minimize(
        _rosenbrock,
        x0,
        _rosenbrock_hessian,
        stationarity=Stationarity(tolerance=1e-9),
        options=NewtonOptions(solver=solver),
    )
    assert res.converged, res.message
    assert_allclose(res.x, 1.0, atol=1e-9)


def test_solvers_take_the_same_steps() -> None:
    # Rounding differences grow along the path (the runs to the minimum take
    # 289 to 308 steps): compare the first ten.
    x0 = np.linspace(-1.5, 1.5, N)
    runs = [
        minimize(_rosenbrock, x0, _rosenbrock_hessian, options=NewtonOptions(solver=s, max_iterations=10))
        for s in ("cholmod", "sparse")
    ]
    assert runs[0].nit == runs[1].nit
    assert_allclose(runs[0].x, runs[1].x, rtol=0, atol=1e-8)


def test_cholmod_says_when_a_matrix_is_not_positive_definite() -> None:
    rng = np.random.default_rng(3)
    m = sp.random(200, 200, density=0.02, random_state=rng)
    a = (m @ m.T + sp.eye(200)).tocsr()
    chol = _Cholmod()
    solve = chol.factor(a, None)
    assert solve is not None
    b = rng.standard_normal(200)
    assert_allclose(a @ solve(b), b, atol=1e-10)
    # The same pattern shifted down past its least eigenvalue: refused, and the
    # kept symbolic analysis still serves the next positive definite matrix.
    least = float(np.linalg.eigvalsh(a.toarray()).min())
    assert chol.factor(a, np.full(200, -2.0 * least)) is None
    solve = chol.factor(a, np.full(200, 3.0))
    assert solve is not None
    assert_allclose((a + 3.0 * sp.eye(200)) @ solve(b), b, atol=1e-10)


@pytest.mark.parametrize("n_blocks", [0, 1, 50])
def test_merged_far_blocks_sum_to_the_same_hessian(n_blocks: int) -> None:
    rng = np.random.default_rng(n_blocks)
    n_nodes = 30
    band = rng.standard_normal((n_nodes, 7, 3, 3))
    ci = rng.integers(0, 10, n_blocks).astype(np.int64)
    cj = rng.integers(20, n_nodes, n_blocks).astype(np.int64)  # i < j, beyond the band
    cv = rng.standard_normal((n_blocks, 3, 3))
    mi, mj, mv = merge_blocks(ci, cj, cv, n_nodes)
    assert len(set(zip(mi.tolist(), mj.tolist()))) == mi.size  # each node pair once
    assert_allclose(to_dense(band, mi, mj, mv), to_dense(band, ci, cj, cv), atol=1e-12)
    var = np.arange(3 * n_nodes, dtype=np.int64)
    var[::7] = -1  # some coordinates are not variables
    free = var >= 0
    var[free] = np.arange(int(free.sum()))
    fac = np.where(free, 1.0, 0.0)
    indptr, indices, data = to_variable_csr(band, ci, cj, cv, var, fac, int(free.sum()))
    csr = sp.csr_matrix((data, indices, indptr), shape=(int(free.sum()),) * 2)
    full = to_dense(band, ci, cj, cv)[np.ix_(free, free)]
    assert_allclose(csr.toarray(), full, atol=1e-12)

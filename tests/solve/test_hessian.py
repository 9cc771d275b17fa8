"""Exact Hessians of every energy term, checked against finite differences of the exact gradient.

As the gradients are checked against finite differences of F
(``test_energy.py``), the Hessian's products H v are checked against central
differences of the gradient, (g(x + h v) - g(x - h v)) / 2 h, along random
unit directions v.

Steps: h = 1e-4, 3e-5 and 1e-5 mm, and the best of the three counts. The
truncation error is O(h^2 g''') <= 1e-8 relative here. The round-off is the
gradient's own noise over h: the closest points and XY crossings behind the
distance terms are Newton solutions that stop when a step moves less than
1e-13 in parameter, so the gradient is smooth only to about 1e-10 relative
-- a solve that takes one step more or less on one side of the difference
puts a jump of that size into it, 1e-5 of the product at h = 1e-5 now and
then (measured on the fabric below: 1e-8 at two of the three steps, 2.5e-5
at the third, a different one for each direction; 2e-6 at best for the
periodic cell with every term weighted, whose interpenetration curvature is
1e5 times the rest). A correct Hessian agrees
to 1e-5 at one step at least; a wrong or missing term (errors of order 1:
the window-edge part of a contact was 0.07 relative at the optimized cells
before it was in) agrees at none.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

import knitcad
from knitcad.knit.assembly import assemble, initial_unit_cells
from knitcad.knit.pattern import resolve_pattern
from knitcad.knit.unit_cells import ALL_CONTEXTS, unit_cell_map
from knitcad.params import FabricParams
from knitcad.solve.energy import (
    CONTACT_WINDOW,
    DEFAULT_WEIGHTS,
    EnergyWeights,
    contact_distances,
    energy_function,
    hessian_function,
    track_crossings,
)
from knitcad.solve.relax import fabric_problem
from knitcad.solve.unit_cells import optimize_unit_cell, unit_cell_contacts, unit_cell_curveset

PARAMS = FabricParams()
R, D, C = PARAMS.yarn_radius, PARAMS.contact_distance, PARAMS.course_spacing

# One term at a time, the others weighted zero (as test_energy.py).
TERMS = {
    "contact": EnergyWeights(alpha=1.0, beta=0.0, gamma=0.0, penetration=0.0, curvature=0.0),
    "penetration": EnergyWeights(alpha=1.0, beta=0.0, gamma=0.0, penetration=100.0, curvature=0.0),
    "bending": EnergyWeights(alpha=0.0, beta=1.0, gamma=0.0, curvature=0.0),
    # A tight curvature limit so the barrier is active on the initial cells.
    "curvature": EnergyWeights(alpha=0.0, beta=0.0, gamma=0.0, curvature=10.0, curvature_radius=8.0),
    "length": EnergyWeights(alpha=0.0, beta=0.0, gamma=1.0),
    "total": DEFAULT_WEIGHTS,
}

H_STEPS = (1e-4, 3e-5, 1e-5)
REL_TOL = 1e-5


def _dense(h):
    return h.toarray() if sp.issparse(h) else np.asarray(h)


def _worst_product_error(fun, hess, x, n_dirs=3, seed=0):
    """Largest, over random unit directions v, of the best |H v - FD(v)| / |FD(v)| over the steps."""
    h = _dense(hess(x))
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(n_dirs):
        v = rng.normal(size=x.size)
        v /= np.linalg.norm(v)
        hv = h @ v
        best = np.inf
        for step in H_STEPS:
            fd = (fun(x + step * v)[1] - fun(x - step * v)[1]) / (2 * step)
            best = min(best, float(np.linalg.norm(hv - fd) / max(np.linalg.norm(fd), 1e-300)))
        worst = max(worst, best)
    return worst, h


def _cell_problem(index, weights):
    cmap = unit_cell_map(ALL_CONTEXTS[index], PARAMS)
    cs = unit_cell_curveset(cmap)
    contacts = unit_cell_contacts(cs, cs.nodes(cmap.x0))
    args = (cs, contacts, R, D, C, weights)
    return cmap, cs, contacts, energy_function(*args), hessian_function(*args)


@pytest.mark.parametrize("term", list(TERMS))
@pytest.mark.parametrize("index", [0, 3, 6])
def test_cell_hessians(term, index):
    cmap, _, _, fun, hess = _cell_problem(index, TERMS[term])
    # A perturbed point, so penetrations and contact deviations are non-zero.
    x = cmap.x0 + np.random.default_rng(index).normal(0.0, 0.05, cmap.n_free)
    err, h = _worst_product_error(fun, hess, x)
    assert np.abs(h).max() > 0.0, "the term must be active at the test point"
    np.testing.assert_allclose(h, h.T, rtol=0, atol=1e-12 * np.abs(h).max())
    assert err < REL_TOL, f"{term} Hessian relative error {err:.2e}"


@pytest.mark.parametrize("index", [0, 5])
def test_cell_hessian_at_the_optimum_with_contacts_on_their_window_edges(index):
    """At an optimized cell a contact's minimum sits on its window's edge, which moves with the crossing.

    Its second derivative then has the crossing's own second derivatives in
    it (implicit differentiation twice); left out, the product was 7 % off.
    """
    res = optimize_unit_cell(ALL_CONTEXTS[index], PARAMS, check=False)
    _, cs, contacts, fun, hess = _cell_problem(index, TERMS["contact"])
    x = res.minimization.x
    nodes = cs.nodes(x)
    ua_c, ub_c = track_crossings(cs, nodes, contacts)
    cp = contact_distances(cs, nodes, contacts)
    on_edge = np.minimum(
        np.minimum(np.abs(cp.u_a - ua_c - CONTACT_WINDOW), np.abs(cp.u_a - ua_c + CONTACT_WINDOW)),
        np.minimum(np.abs(cp.u_b - ub_c - CONTACT_WINDOW), np.abs(cp.u_b - ub_c + CONTACT_WINDOW)),
    )
    assert on_edge.min() < 1e-9, "the case this test is for: a minimum on a window edge"
    err, _ = _worst_product_error(fun, hess, x)
    assert err < REL_TOL, f"contact Hessian relative error {err:.2e} at the optimum"


@pytest.mark.parametrize("term", list(TERMS))
def test_fabric_hessians(term):
    fabric = assemble(resolve_pattern("kp;pk"), initial_unit_cells(PARAMS))
    prob = fabric_problem(fabric)
    args = (prob.curveset, prob.contacts, R, D, C, TERMS[term])
    fun, hess = energy_function(*args), hessian_function(*args)
    x = prob.x0 + np.random.default_rng(1).normal(0.0, 0.01, prob.x0.size)
    err, h = _worst_product_error(fun, hess, x)
    assert sp.issparse(hess(x)), "a fabric's Hessian is sparse"
    assert np.abs(h).max() > 0.0
    assert err < REL_TOL, f"{term} Hessian relative error {err:.2e}"


def test_periodic_cell_hessian_counts_the_images():
    """The images carry no variables of their own: their terms fold onto the active pieces' variables."""
    model = knitcad.build("kp", periodic=True, relax=False, require_valid=False)
    prob = fabric_problem(model.assembled)
    args = (prob.curveset, prob.contacts, R, D, C, DEFAULT_WEIGHTS)
    fun, hess = energy_function(*args), hessian_function(*args)
    x = prob.x0 + np.random.default_rng(2).normal(0.0, 0.01, prob.x0.size)
    err, _ = _worst_product_error(fun, hess, x)
    assert err < REL_TOL, f"periodic Hessian relative error {err:.2e}"

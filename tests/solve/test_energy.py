"""Exact gradients of every energy term, checked against finite differences."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import check_grad

from knitcad.knit.assembly import assemble, initial_unit_cells
from knitcad.knit.pattern import resolve_pattern
from knitcad.knit.unit_cells import ALL_CONTEXTS, unit_cell_map
from knitcad.params import FabricParams
from knitcad.solve.energy import EnergyWeights, total_energy
from knitcad.solve.relax import fabric_problem
from knitcad.solve.unit_cells import unit_cell_contacts, unit_cell_curveset

PARAMS = FabricParams()

# One term at a time: the others weighted zero.
TERMS = {
    "contact": EnergyWeights(alpha=1.0, beta=0.0, gamma=0.0, penetration=0.0, curvature=0.0),
    "penetration": EnergyWeights(alpha=1.0, beta=0.0, gamma=0.0, penetration=100.0, curvature=0.0),
    "bending": EnergyWeights(alpha=0.0, beta=1.0, gamma=0.0, curvature=0.0),
    # A tight curvature limit so the barrier is active on the initial cells.
    "curvature": EnergyWeights(alpha=0.0, beta=0.0, gamma=0.0, curvature=10.0, curvature_radius=8.0),
    "length": EnergyWeights(alpha=0.0, beta=0.0, gamma=1.0),
    "total": EnergyWeights(),
}

# Central finite differences of step h have truncation error O(h^2 f''') and
# round-off O(eps f / h); h = 1e-6 mm keeps both near 1e-7 relative here, so
# 1e-5 relative leaves margin while a wrong term (errors of order 1) fails.
REL_TOL = 1e-5


def _rel_check(fun, grad, x):
    err = check_grad(fun, grad, x, epsilon=1e-6)
    return err / max(np.linalg.norm(grad(x)), 1e-12)


@pytest.mark.parametrize("term", list(TERMS))
@pytest.mark.parametrize("index", [0, 3, 6])
def test_cell_gradients(term, index):
    ctx = ALL_CONTEXTS[index]
    cmap = unit_cell_map(ctx, PARAMS)
    cs = unit_cell_curveset(cmap)
    contacts = unit_cell_contacts(cs, cs.nodes(cmap.x0))
    w = TERMS[term]
    args = (cs, contacts, PARAMS.yarn_radius, PARAMS.contact_distance, PARAMS.course_spacing, w)
    # A perturbed point, so penetrations and contact deviations are non-zero.
    x = cmap.x0 + np.random.default_rng(index).normal(0.0, 0.05, cmap.n_free)
    f, g = total_energy(x, *args)
    assert np.linalg.norm(g) > 0.0, "the term must be active at the test point"
    rel = _rel_check(lambda y: total_energy(y, *args)[0], lambda y: total_energy(y, *args)[1], x)
    assert rel < REL_TOL, f"{term} gradient relative error {rel:.2e}"


@pytest.mark.parametrize("term", ["contact", "penetration", "bending", "length"])
def test_fabric_gradients(term):
    fabric = assemble(resolve_pattern("kp;pk"), initial_unit_cells(PARAMS))
    prob = fabric_problem(fabric)
    w = TERMS[term]
    args = (prob.curveset, prob.contacts, PARAMS.yarn_radius, PARAMS.contact_distance, PARAMS.course_spacing, w)
    x = prob.x0 + np.random.default_rng(1).normal(0.0, 0.01, prob.x0.size)
    assert np.linalg.norm(total_energy(x, *args)[1]) > 0.0
    rel = _rel_check(lambda y: total_energy(y, *args)[0], lambda y: total_energy(y, *args)[1], x)
    assert rel < REL_TOL, f"{term} gradient relative error {rel:.2e}"

"""Fabric relaxation: the locks hold exactly, the energy falls, optimal fabrics stay put."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import knitcad
from knitcad.knit.assembly import APEX, NECK_LEFT, NODES_PER_STITCH, SINKER
from knitcad.solve.energy import energy_function, energy_stationarity, hessian_function
from knitcad.solve.relax import RELAX_CONTACT_STIFFENING, fabric_problem


@pytest.fixture(scope="module")
def paper() -> knitcad.FabricModel:
    return knitcad.build("paper")


def test_the_problem_counts_variables_locks_and_contacts(paper) -> None:
    prob = fabric_problem(paper.assembled)
    n_cols, n_rows = paper.pattern.shape
    n_nodes = NODES_PER_STITCH * n_cols + 3
    # Interior nodes free in x, y, z, except per stitch: sinker and apex locked
    # in x and y, both necks in y; the end sinker locked in x and y.
    per_course = 3 * (n_nodes - 2) - n_cols * (2 + 2 + 1 + 1) - 2
    assert prob.x0.size == n_rows * per_course
    # Every pair of courses crosses 4 times per column.
    assert len(prob.contacts) == 4 * n_cols * (n_rows - 1)


def test_relaxation_lowers_the_energy_and_keeps_the_locks(paper) -> None:
    r = paper.relaxation
    assert r is not None and r.minimization.success, r.minimization.message
    assert r.energy.total <= r.initial_energy.total
    for before, after in zip(paper.assembled.courses, r.centrelines.courses):
        p0, p1 = before.control_points[1:-1], after.control_points[1:-1]
        for kind, axes in ((SINKER, [0, 1]), (APEX, [0, 1]), (NECK_LEFT, [1])):
            np.testing.assert_array_equal(p1[kind::NODES_PER_STITCH][:, axes], p0[kind::NODES_PER_STITCH][:, axes])


def test_relaxation_reaches_a_minimum() -> None:
    """The relaxed jersey 3 x 3 is a minimum of F: stationary, and its Hessian positive semi-definite.

    Stationarity recomputed here from the problem itself, not read from the
    minimizer: (R / alpha) max |dF/dx| at the relaxed variables below the
    tolerance (``energy_stationarity``). A minimum, not a saddle: the
    Hessian's smallest eigenvalue is not negative beyond rounding (1e-9 of
    the largest; the one energy-free motion, a Z translation of the whole
    fabric, is a zero eigenvalue). The cells' necks are locked and the
    relaxation frees their X, so the minimum lies well away from the
    assembly (the necks spread by about 2 R): it is the minimum that is
    tested, not a small move.
    """
    f = knitcad.build("jersey:3x3")
    r = f.relaxation
    assert r is not None and r.minimization.converged, r.minimization.message
    prob = fabric_problem(f.assembled)
    p = f.params
    w = replace(
        f.weights,
        alpha=RELAX_CONTACT_STIFFENING * f.weights.alpha,
        gamma=RELAX_CONTACT_STIFFENING * f.weights.gamma,
        curvature=RELAX_CONTACT_STIFFENING * f.weights.curvature,
    )
    args = (prob.curveset, prob.contacts, p.yarn_radius, p.contact_distance, p.course_spacing, w)
    _, g = energy_function(*args)(r.minimization.x)
    crit = energy_stationarity(p.yarn_radius, w)
    assert crit.measure(g) <= crit.tolerance
    h = hessian_function(*args)(r.minimization.x).toarray()
    lam = np.linalg.eigvalsh(0.5 * (h + h.T))
    assert lam[0] >= -1e-9 * lam[-1]

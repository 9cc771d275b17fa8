"""Fabric relaxation: the locks hold exactly, the energy falls, optimal fabrics stay put."""

from __future__ import annotations

import numpy as np
import pytest

import knitcad
from knitcad.knit.assembly import APEX, NECK_LEFT, NODES_PER_STITCH, SINKER
from knitcad.solve.relax import fabric_problem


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


def test_a_single_cell_fabric_moves_little() -> None:
    # Every jersey stitch uses one cell, optimized against replicas of itself,
    # so the relaxation only polishes: 0.10 mm (0.13 R) at most on jersey 3 x 3
    # when measured; a fifth of R is the bound.
    f = knitcad.build("jersey:3x3")
    moved = max(
        float(np.abs(a.control_points - b.control_points).max()) for a, b in zip(f.assembled.courses, f.yarns.courses)
    )
    assert moved < 0.2 * f.params.yarn_radius

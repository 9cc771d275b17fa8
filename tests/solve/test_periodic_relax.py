"""Periodic relaxation: the same energy with periodic images, the same requirements.

The relaxed centrelines of a periodic cell are periodic by construction (the
nodes beyond the period are the period's own, shifted); the stitch spacing
stays exact; the contacts across the cell boundary are measured like the
others and meet the same tolerances (``solve/centreline_checks.py``).
"""

from __future__ import annotations

import numpy as np
import pytest

import knitcad
from knitcad.knit.assembly import APEX, NODES_PER_STITCH, SINKER, assemble, repeat_periodic
from knitcad.knit.pattern import parse_pattern
from knitcad.params import DEFAULT_TOLERANCES, FabricParams
from knitcad.solve.energy import DEFAULT_WEIGHTS, energy_function
from knitcad.solve.relax import fabric_problem, relax_fabric

PARAMS = FabricParams()
R, W, C = PARAMS.yarn_radius, PARAMS.wale_spacing, PARAMS.course_spacing
CELLS = ["k", "kk;kk", "kp", "kp;pk"]


@pytest.fixture(scope="module", params=CELLS)
def cell(request):
    return knitcad.build(request.param, periodic=True)


def test_relaxed_cell_meets_the_requirements(cell) -> None:
    g = cell.measurements
    assert g.passed, g.failures
    assert g.max_contact_deviation <= DEFAULT_TOLERANCES.contact * R
    assert g.min_gap >= -DEFAULT_TOLERANCES.interpenetration * R
    assert g.min_curvature_radius > DEFAULT_TOLERANCES.min_curvature_radius * R
    assert g.max_length_deviation <= DEFAULT_TOLERANCES.length
    # Four contacts per stitch, with the courses of the repeat or across its boundary.
    n, m = cell.pattern.shape
    assert len(g.contacts) == 4 * n * m
    assert any(c.shift_b != (0, 0) for c in g.contacts)


def test_relaxed_centrelines_are_periodic_to_1e9(cell) -> None:
    px = cell.yarns.periods.x
    for c in cell.centrelines:
        s = c.spline
        n = float(s.n_segments)
        p0, p1 = s.evaluate(np.array([0.0, n]))
        t0, t1 = s.tangent(np.array([0.0, n]))
        np.testing.assert_allclose(p1 - p0, [px, 0.0, 0.0], atol=1e-9 * px)
        np.testing.assert_allclose(t1, t0, atol=1e-9 * np.linalg.norm(t0))


def test_stitch_spacing_and_apex_tangent_exact(cell) -> None:
    for j, c in enumerate(cell.centrelines):
        cp = c.control_points
        for i in range(cell.pattern.n_cols):
            base = 1 + NODES_PER_STITCH * i
            np.testing.assert_allclose(cp[base + SINKER, :2], [i * W, j * C], atol=1e-9)
            assert cp[base + APEX, 0] == pytest.approx((i + 0.5) * W, abs=1e-9)
            # The nodes either side of the apex share Y and Z: the tangent is along X.
            np.testing.assert_allclose(cp[base + APEX + 1, 1:], cp[base + APEX - 1, 1:], atol=1e-12)


def test_cell_energy_is_that_of_its_repeats() -> None:
    """A 2 x 2 repeat of the rib cell, as assembled, costs exactly four times the cell: each interaction once."""
    lib = knitcad.api.load_or_optimize_unit_cells(PARAMS)
    f = []
    for spec in ("kp;pk", "kpkp;pkpk;kpkp;pkpk"):
        prob = fabric_problem(assemble(parse_pattern(spec), lib.cells, periodic=True))
        fun = energy_function(prob.curveset, prob.contacts, R, PARAMS.contact_distance, C, DEFAULT_WEIGHTS)
        f.append(fun(prob.x0)[0])
        assert len(prob.contacts) == 4 * len(spec.replace(";", ""))
    assert f[1] == pytest.approx(4.0 * f[0], rel=1e-12)


@pytest.mark.slow
def test_paper_cell_meets_the_requirements() -> None:
    m = knitcad.build("paper", periodic=True)
    assert m.measurements.passed, m.measurements.failures
    assert len(m.measurements.contacts) == 64


def _node_distance(a, b) -> float:
    """Largest distance between the control points of two fabrics' courses, matched in order."""
    return max(float(np.linalg.norm(p - q, axis=1).max()) for p, q in zip(a.polygons, b.polygons))


def test_jersey_cells_of_two_repeat_sizes_relax_alike() -> None:
    """Jersey 2 x 2 relaxes to jersey 1 x 1 tiled 2 x 2 (``scripts/periodic_repeats.py``).

    The 2 x 2 cell is relaxed as its smallest repeat and repeated, so the two
    agree to the rounding of the translations (coordinates up to 2 periods,
    about 50 mm, to 1e-16 relative: 1e-14 mm); 1e-9 R leaves that margin
    a million times over and would still catch any change of shape. Relaxed as
    a whole, with the default stop, they were 0.016 R apart.
    """
    small = knitcad.build("jersey:1x1", periodic=True)
    big = knitcad.build("jersey:2x2", periodic=True)
    assert big.relaxation is not None and small.relaxation is not None
    tiled = repeat_periodic(small.relaxation.centrelines, 2, 2)
    assert _node_distance(big.relaxation.centrelines, tiled) <= 1e-9 * R
    assert big.relaxation.energy.total == pytest.approx(4.0 * small.relaxation.energy.total, rel=1e-12)
    assert big.relaxation.n_contacts == 4 * small.relaxation.n_contacts == 16


def test_a_start_that_breaks_the_smaller_period_is_relaxed_whole() -> None:
    """Only a start that repeats the smaller cell takes the shortcut: a perturbed one is relaxed as given."""
    lib = knitcad.api.load_or_optimize_unit_cells(PARAMS)
    fabric = assemble(parse_pattern("kk;kk"), lib.cells, periodic=True)
    polys = [p.copy() for p in fabric.polygons]
    polys[1][5, 2] += 0.01 * R  # a leg node of course 1 only
    res = relax_fabric(fabric.with_polygons(polys))
    assert res.n_free == 160 and res.minimization.nit > 0


def test_jersey_repeat_sizes_share_the_minimum() -> None:
    """Relaxed as a whole to stationarity, jersey 2 x 2 reaches jersey 1 x 1's minimum, tiled.

    The check behind the smallest-repeat shortcut: the 1 x 1 minimum is the
    2 x 2's, not a saddle it would leave to buckle into a state of period 2.
    Both are Newton minima to the default stationarity tolerance; the one
    energy-free motion of a periodic cell, a Z translation of the whole
    fabric, is removed (its mean over the nodes). The 1e-3 R bound is the
    issue's target (before the Newton minimizer, L-BFGS-B's stops left the two
    0.016 R apart, and each 2.4 R from its minimum).
    """
    lib = knitcad.api.load_or_optimize_unit_cells(PARAMS)
    small = relax_fabric(assemble(parse_pattern("k"), lib.cells, periodic=True))
    big = relax_fabric(assemble(parse_pattern("kk;kk"), lib.cells, periodic=True), smallest_repeat=False)
    assert small.minimization.converged and big.minimization.converged, big.minimization.message
    tiled = repeat_periodic(small.centrelines, 2, 2)
    diff = np.concatenate([p - q for p, q in zip(big.centrelines.polygons, tiled.polygons)])
    diff[:, 2] -= diff[:, 2].mean()
    assert float(np.linalg.norm(diff, axis=1).max()) <= 1e-3 * R
    assert big.energy.total == pytest.approx(4.0 * small.energy.total, rel=1e-9)

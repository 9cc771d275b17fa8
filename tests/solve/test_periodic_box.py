"""The cell box of a periodic fabric, and the centreline pieces it cuts, from the centrelines alone."""

from __future__ import annotations

import numpy as np
import pytest

import knitcad
from knitcad.geometry.spline import gauss_points
from knitcad.solve.periodic_box import (
    EDGE_CLEARANCE,
    MIN_SLOPE,
    centreline_pieces,
    chain_point,
    period_chain,
    plane_crossings,
    sub_chain,
)

R = knitcad.FabricParams().yarn_radius


def _length(bez: np.ndarray) -> float:
    from knitcad.geometry.spline import bernstein

    t, w = gauss_points(4)
    d1 = np.einsum("qj,sjd->sqd", bernstein(t, 1), bez)
    return float((np.linalg.norm(d1, axis=2) @ w).sum())


@pytest.fixture(scope="module", params=["k", "kp", "kp;pk"])
def model(request):
    return knitcad.build(request.param, periodic=True)


def test_box_is_at_the_apex_and_cuts_cleanly(model) -> None:
    choice = model.box
    box = choice.box
    assert box.x0 == pytest.approx(0.5 * model.params.wale_spacing)
    assert box.periods == model.yarns.periods
    assert choice.min_slope >= MIN_SLOPE
    assert choice.edge_clearance >= EDGE_CLEARANCE * R
    # Every Y cut is farther from every designed contact than three yarn radii.
    assert choice.contact_clearance > 3.0 * R
    pts = np.array([c.point for c in model.measurements.contacts])
    for cut in choice.cuts:
        assert np.min(np.linalg.norm(pts - cut.point, axis=1)) >= choice.contact_clearance - 1e-12


def test_pieces_partition_each_course(model) -> None:
    box = model.box.box
    pieces = centreline_pieces(model.yarns, box)
    names = [p.name for p in pieces]
    assert len(set(names)) == len(names)
    for j, path in enumerate(model.yarns.courses):
        chain = period_chain(path, box.periods)
        mine = sorted((p for p in pieces if p.course == j), key=lambda p: p.u0)
        assert mine[0].u0 == 0.0 and mine[-1].u1 == chain.shape[0]
        for a, b in zip(mine[:-1], mine[1:]):
            assert a.u1 == b.u0
        total = sum(_length(p.bezier) for p in mine)
        assert total == pytest.approx(_length(chain), rel=1e-12)
    for p in pieces:
        lo = p.bezier[:, [0, 3], :2].reshape(-1, 2).min(axis=0)
        hi = p.bezier[:, [0, 3], :2].reshape(-1, 2).max(axis=0)
        # The centreline stays in the box (its end points on the faces, to rounding).
        assert lo[0] >= box.x0 - 1e-9 and hi[0] <= box.x0 + box.periods.x + 1e-9
        assert lo[1] >= box.y0 - 1e-9 and hi[1] <= box.y0 + box.periods.y + 1e-9
        for end, face in ((p.bezier[0, 0], p.start_face), (p.bezier[-1, 3], p.end_face)):
            axis, value = box.planes[face]
            assert end[axis] == pytest.approx(value, abs=1e-9)


def test_crossings_and_sub_chains_are_exact() -> None:
    m = knitcad.build("k", periodic=True)
    chain = period_chain(m.centrelines[0], m.yarns.periods)
    y = 0.4 * m.params.course_spacing
    us = plane_crossings(chain, 1, y)
    assert us.size == 2
    for u in us:
        assert chain_point(chain, u)[1] == pytest.approx(y, abs=1e-12)
    piece = sub_chain(chain, us[0], us[1])
    np.testing.assert_allclose(piece[0, 0], chain_point(chain, us[0]), atol=1e-12)
    np.testing.assert_allclose(piece[-1, 3], chain_point(chain, us[1]), atol=1e-12)
    np.testing.assert_allclose(piece[1:, 0], piece[:-1, 3], atol=1e-12)

"""Periodic cells' topology: every cell context wraps around, no edge cases.

Exact facts about the contexts (``placement(..., periodic=True)``) and the
assembled (un-optimized) polygons: the curve at x + n W is the curve at x.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from knitcad.geometry.spline import CatmullRom
from knitcad.knit.assembly import assemble, initial_unit_cells, tiling
from knitcad.knit.pattern import Stitch, parse_pattern, resolve_pattern
from knitcad.knit.unit_cells import Relation, iter_placements, placement
from knitcad.params import FabricParams

PARAMS = FabricParams()
SAME, DIFF = Relation.SAME, Relation.DIFFERENT


def _relation(a: Stitch, b: Stitch) -> Relation:
    return SAME if a is b else DIFF


@pytest.mark.parametrize("spec", ["pppk;ppkp;pkpp;kpkp", "kp;pk", "kpp;ppk", "k"])
def test_contexts_wrap_around(spec: str) -> None:
    pat = parse_pattern(spec)
    n, m = pat.n_cols, pat.n_rows
    for i, j in itertools.product(range(n), range(m)):
        ctx = placement(pat, i, j, periodic=True).context
        centre = pat.stitch(i, j)
        assert ctx.below is _relation(centre, pat.stitch(i, (j - 1) % m))
        assert ctx.above is _relation(centre, pat.stitch(i, (j + 1) % m))
        assert ctx.left is _relation(centre, pat.stitch((i - 1) % n, j))


def test_bottom_row_sees_the_top_row_of_the_repeat_below() -> None:
    # Column 0: k over p at the seam (row 0 k, top row p): the free-edge rule
    # says "same" below the bottom row; the periodic one sees the purl.
    pat = parse_pattern("kk;pk")
    assert placement(pat, 0, 0).context.below is SAME
    assert placement(pat, 0, 0, periodic=True).context.below is DIFF
    assert placement(pat, 0, 1, periodic=True).context.above is DIFF
    assert placement(pat, 0, 1, periodic=True).context.left is DIFF  # column 0's left is column 1


def test_periodic_placements_cover_the_repeat_once() -> None:
    pat = resolve_pattern("paper")
    got = list(iter_placements(pat, periodic=True))
    assert [(i, j) for i, j, _ in got] == [(i, j) for j in range(4) for i in range(4)]
    # The head of row 3 is held by the cell of row 0 of the repeat above.
    assert placement(pat, 2, 4, periodic=True) == placement(pat, 2, 0, periodic=True)


def test_one_stitch_is_its_own_neighbour() -> None:
    pat = parse_pattern("k")
    ctx = placement(pat, 0, 0, periodic=True).context
    assert (ctx.below, ctx.above, ctx.left) == (SAME, SAME, SAME)


@pytest.mark.parametrize("spec", ["k", "kp;pk", "pppk;ppkp;pkpp;kpkp"])
def test_assembled_courses_are_periodic(spec: str) -> None:
    """Positions and tangents at x and x + n W agree to 1e-12 mm (exact up to the one addition)."""
    pat = parse_pattern(spec)
    fab = assemble(pat, initial_unit_cells(PARAMS), periodic=True)
    px = pat.n_cols * PARAMS.wale_spacing
    assert fab.periods is not None and fab.periods.x == px and fab.periods.y == pat.n_rows * PARAMS.course_spacing
    for c in fab.courses:
        s = CatmullRom(c.control_points)
        n = s.n_segments
        p0, p1 = s.evaluate(np.array([0.0, float(n)]))
        t0, t1 = s.tangent(np.array([0.0, float(n)]))
        np.testing.assert_allclose(p1 - p0, [px, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(t1, t0, atol=1e-12)
        assert n == 16 * pat.n_cols


def test_free_edge_assembly_is_unchanged_by_default() -> None:
    pat = resolve_pattern("paper")
    cells = initial_unit_cells(PARAMS)
    assert assemble(pat, cells).periods is None
    # The interior stitches of a fabric and of a periodic cell use the same cells.
    free, per = assemble(pat, cells), assemble(pat, cells, periodic=True)
    np.testing.assert_array_equal(free.courses[1].control_points[17:50], per.courses[1].control_points[17:50])


def test_tiling_repeats_the_period() -> None:
    pat = parse_pattern("kp;pk")
    fab = assemble(pat, initial_unit_cells(PARAMS), periodic=True)
    tiled = tiling(fab, 3)
    assert len(tiled.courses) == 6 and tiled.pattern.shape == (6, 6)
    px, py = fab.periods.x, fab.periods.y  # type: ignore[union-attr]
    own = fab.courses[1].control_points
    yarn = tiled.courses[3].control_points  # course 1 of the centre row of repeats
    np.testing.assert_allclose(yarn[1 + 32 : 1 + 64], own[1:-2], atol=1e-12)
    np.testing.assert_allclose(yarn[1:33], own[1:-2] - [px, 0, 0], atol=1e-12)
    np.testing.assert_allclose(
        tiled.courses[0].control_points[33:65], fab.courses[0].control_points[1:-2] - [0, py, 0], atol=1e-12
    )

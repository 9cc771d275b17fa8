"""Structural facts about the unit cells (knitcad.knit.unit_cells) and their context rules.

Everything here is on the UN-OPTIMIZED cells (``initial_unit_cells(FabricParams())``
and ``unit_cell_map(...).x0``), so every identity is an exact consequence of the
coefficient tables, the links and the locks.

Tolerances: coordinates are O(10) mm (W = 21.2). Links are reflections
(negation, or ``W - x``) applied by one affine map, so they hold to the last
bit or within one rounding of an O(10) number (~2e-15); ``EXACT = 1e-12`` is a
few hundred ulp of the largest coordinate and still far below anything
geometric. Where a test says "exactly" (round trips of free variables) it
compares with ``==``: reading back a coordinate that the map copies with
weight 1.0 involves no arithmetic that could round.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from knitcad.knit.assembly import assemble, initial_unit_cells
from knitcad.knit.pattern import Pattern, Stitch, resolve_pattern
from knitcad.knit.unit_cells import (
    ALL_CONTEXTS,
    HEAD_COEFFS,
    N_FREE,
    Relation,
    UnitCellContext,
    iter_placements,
    placement,
    unit_cell_map,
)
from knitcad.params import FabricParams

EXACT = 1e-12
K, P = Stitch.KNIT, Stitch.PURL
PARAMS = FabricParams()
SAME, DIFF = Relation.SAME, Relation.DIFFERENT


def _rel(centre: Stitch, other: Stitch) -> Relation:
    return SAME if other is centre else DIFF


# ---------------------------------------------------------------------------
# placement: all 16 combinations of centre and below / above / left
# ---------------------------------------------------------------------------

COMBOS = list(itertools.product((K, P), repeat=4))  # (centre, below, above, left)


def _combo_id(combo: tuple[Stitch, ...]) -> str:
    c, b, a, l = (s.symbol for s in combo)
    return f"C{c}-B{b}-A{a}-L{l}"


def _pattern_3x3(centre: Stitch, below: Stitch, above: Stitch, left: Stitch, fill: str, seed: int) -> Pattern:
    """3 x 3 pattern with stitch (1, 1) = centre and the named neighbours.

    The other five stitches (corners and the right neighbour) are filled
    with all-knit, all-purl or random stitches: the cell must not depend on
    them."""
    rng = np.random.default_rng(seed)
    rows = []
    for j in range(3):
        row = []
        for i in range(3):
            if fill == "knit":
                row.append(K)
            elif fill == "purl":
                row.append(P)
            else:
                row.append(K if rng.random() < 0.5 else P)
        rows.append(row)
    rows[1][1] = centre
    rows[0][1] = below
    rows[2][1] = above
    rows[1][0] = left
    return Pattern(rows)


@pytest.mark.parametrize("fill", ["knit", "purl", "random"])
@pytest.mark.parametrize("combo", COMBOS, ids=[_combo_id(c) for c in COMBOS])
def test_placement_all_16_combinations(combo, fill):
    centre, below, above, left = combo
    pat = _pattern_3x3(centre, below, above, left, fill, seed=COMBOS.index(combo))
    pl = placement(pat, 1, 1)
    ctx = pl.context

    exp_below, exp_above, exp_left = _rel(centre, below), _rel(centre, above), _rel(centre, left)
    assert (ctx.below, ctx.above, ctx.left) == (exp_below, exp_above, exp_left)

    # index: bit 2 below differs, bit 1 above differs, bit 0 left differs.
    exp_index = 4 * (exp_below is DIFF) + 2 * (exp_above is DIFF) + (exp_left is DIFF)
    assert ctx.index == exp_index
    assert ALL_CONTEXTS[exp_index] == ctx
    assert UnitCellContext.from_index(exp_index) == ctx

    # Names are in the purl frame: a neighbour that differs from the centre
    # is written K, one that is the same P, whatever the centre really is.
    b = "K" if below is not centre else "P"
    a = "K" if above is not centre else "P"
    l = "K" if left is not centre else "P"
    assert ctx.triple == f"{b}P{a}"
    assert ctx.name == f"{b}P{a}/L{l}"
    assert ctx.triple in {"PPP", "PPK", "KPK", "KPP"}

    # Knit = Z-mirror of the purl cell.
    assert pl.z_sign == (-1 if centre is K else 1)
    assert pl.knit == (centre is K)


def test_placement_worked_example_ppk():
    # Knit centre, knit below, purl above, knit left: below SAME, above
    # DIFFERENT, left SAME -> triple 'PPK' (purl frame), index 2, Z-mirrored.
    pat = _pattern_3x3(K, K, P, K, "knit", 0)
    pl = placement(pat, 1, 1)
    assert pl.context.triple == "PPK"
    assert pl.context.name == "PPK/LP"
    assert pl.context.index == 2
    assert pl.z_sign == -1


def test_contexts_are_eight_and_indexed_stably():
    assert len(ALL_CONTEXTS) == 8
    assert len(set(ALL_CONTEXTS)) == 8
    assert [c.index for c in ALL_CONTEXTS] == list(range(8))
    assert {c.triple for c in ALL_CONTEXTS} == {"PPP", "PPK", "KPK", "KPP"}
    assert len({c.name for c in ALL_CONTEXTS}) == 8
    with pytest.raises(ValueError):
        UnitCellContext.from_index(8)
    with pytest.raises(ValueError):
        UnitCellContext.from_index(-1)


# ---------------------------------------------------------------------------
# Edge rules
# ---------------------------------------------------------------------------

EDGE_PATTERNS = ["jersey:5x4", "rib1x1:6x4", "garter:4x6", "seed:5x5", "paper", "kp;pk", "k", "pkkp;kppk;kkpp"]


@pytest.mark.parametrize("spec", EDGE_PATTERNS)
def test_bottom_row_below_is_same(spec):
    pat = resolve_pattern(spec)
    for i in range(pat.n_cols):
        assert placement(pat, i, 0).context.below is SAME


@pytest.mark.parametrize("spec", EDGE_PATTERNS)
def test_left_edge_left_is_same(spec):
    pat = resolve_pattern(spec)
    for j in range(pat.n_rows + 1):
        assert placement(pat, 0, j).context.left is SAME


@pytest.mark.parametrize("spec", EDGE_PATTERNS)
def test_top_row_above_is_same(spec):
    # The top course's heads hold no loop: they lie as if a stitch of the
    # same kind were pulled through them.
    pat = resolve_pattern(spec)
    for i in range(pat.n_cols):
        assert placement(pat, i, pat.n_rows - 1).context.above is SAME


@pytest.mark.parametrize("spec", EDGE_PATTERNS)
def test_virtual_row_above_top_is_copy_of_top_row(spec):
    """Row j = n_rows has a placement, that of a copy of the top row.

    Proof by construction: extend the pattern by a real copy of its top row;
    the new top row's placement must equal the virtual row's placement.
    """
    pat = resolve_pattern(spec)
    top = pat.n_rows - 1
    ext = Pattern(pat.rows + (pat.rows[top],))
    for i in range(pat.n_cols):
        virtual = placement(pat, i, pat.n_rows)
        assert virtual == placement(ext, i, ext.n_rows - 1)
        # Its centre is the top row's stitch, and both vertical neighbours
        # count as the same (the stitch below it *is* the top row).
        assert virtual.z_sign == (-1 if pat.stitch(i, top) is K else 1)
        assert virtual.context.below is SAME
        assert virtual.context.above is SAME
        assert virtual.context.left is _rel(pat.stitch(i, top), pat.get(i - 1, top) or pat.stitch(i, top))


@pytest.mark.parametrize("spec", EDGE_PATTERNS)
def test_iter_placements_covers_rows_0_to_n_rows(spec):
    pat = resolve_pattern(spec)
    got = list(iter_placements(pat))
    assert [(i, j) for i, j, _ in got] == [(i, j) for j in range(pat.n_rows + 1) for i in range(pat.n_cols)]
    for i, j, pl in got:
        assert pl == placement(pat, i, j)


# ---------------------------------------------------------------------------
# unit_cell_map: free variables, links, locks
# ---------------------------------------------------------------------------

CONTEXT_IDS = [c.name for c in ALL_CONTEXTS]
EXPECTED_NAMES = tuple(f"{node}.{c}" for node in ("leg2", "leg3", "leg4", "head2", "head3", "head4") for c in "xyz") + (
    "head5.z",
)


def _random_x(m, seed: int) -> np.ndarray:
    # Perturbations of O(W) on every free variable: far from x0, so a link
    # that held only at the initial point would show.
    rng = np.random.default_rng(seed)
    return np.asarray(m.x0) + rng.normal(scale=5.0, size=m.n_free)


@pytest.mark.parametrize("ctx", ALL_CONTEXTS, ids=CONTEXT_IDS)
def test_cell_map_has_19_free_variables(ctx):
    m = unit_cell_map(ctx, PARAMS)
    assert N_FREE == 19
    assert m.n_free == N_FREE
    assert m.matrix.shape == (42, N_FREE)
    assert m.offset.shape == (42,)
    assert m.names == EXPECTED_NAMES
    # No variable is dead or redundant: the map is injective.
    assert np.linalg.matrix_rank(m.matrix) == N_FREE


@pytest.mark.parametrize("ctx", ALL_CONTEXTS, ids=CONTEXT_IDS)
def test_cell_map_round_trip_is_exact(ctx):
    m = unit_cell_map(ctx, PARAMS)
    np.testing.assert_array_equal(m.free_from_nodes(m.nodes(m.x0)), m.x0)
    for seed in range(3):
        x = _random_x(m, seed)
        np.testing.assert_array_equal(m.free_from_nodes(m.nodes(x)), x)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("ctx", ALL_CONTEXTS, ids=CONTEXT_IDS)
def test_cell_map_links_hold_for_random_x(ctx, seed):
    m = unit_cell_map(ctx, PARAMS)
    W = PARAMS.wale_spacing
    nd = m.nodes(_random_x(m, seed))
    leg, head = nd.leg, nd.head
    f_left = -1.0 if ctx.left is DIFF else 1.0
    f_above = -1.0 if ctx.above is DIFF else 1.0
    f_below = -1.0 if ctx.below is DIFF else 1.0

    # leg 0 = leg 2 mirrored in x = 0 (z flipped iff the left neighbour differs).
    np.testing.assert_allclose(leg[0], [-leg[2, 0], leg[2, 1], f_left * leg[2, 2]], rtol=0, atol=EXACT)
    # head 6 = head 4 mirrored in the centre plane x = W / 2.
    np.testing.assert_allclose(head[6], [W - head[4, 0], head[4, 1], head[4, 2]], rtol=0, atol=EXACT)
    # leg 6 follows head 2 (z flipped iff the stitch above differs).
    np.testing.assert_allclose(leg[6], [head[2, 0], head[2, 1], f_above * head[2, 2]], rtol=0, atol=EXACT)
    # head 0 follows leg 4 (z flipped iff the stitch below differs).
    np.testing.assert_allclose(head[0], [leg[4, 0], leg[4, 1], f_below * leg[4, 2]], rtol=0, atol=EXACT)
    # head 1 is leg 5 of the cell below: same x, y.
    np.testing.assert_allclose(head[1, :2], leg[5, :2], rtol=0, atol=EXACT)


@pytest.mark.parametrize("ctx", ALL_CONTEXTS, ids=CONTEXT_IDS)
def test_cell_map_locks_hold_for_random_x(ctx):
    m = unit_cell_map(ctx, PARAMS)
    W, C, R = PARAMS.wale_spacing, PARAMS.course_spacing, PARAMS.yarn_radius
    ref = m.nodes(m.x0)
    for seed in range(5):
        nd = m.nodes(_random_x(m, seed))
        # Sinker (leg 1): on the column boundary x = 0 at y = 0, and its z is
        # canonical: on the mid-plane iff the left neighbour differs.
        assert nd.leg[1, 0] == 0.0 and nd.leg[1, 1] == 0.0
        assert nd.leg[1, 2] == (0.0 if ctx.left is DIFF else R)
        # Apex (head 5): on the centre plane x = W / 2, y fixed (C kept).
        assert abs(nd.head[5, 0] - W / 2) <= EXACT
        assert nd.head[5, 1] == ref.head[5, 1]
        assert abs(nd.head[5, 1] - HEAD_COEFFS[-1, 1] * C) <= EXACT
        # Neck (leg 5) fixed entirely; on the mid-plane iff the stitch above differs.
        np.testing.assert_array_equal(nd.leg[5], ref.leg[5])
        assert nd.leg[5, 2] == (0.0 if ctx.above is DIFF else -R)
        # Head 1 (the neck of the course below) is fixed too; its z depends
        # only on the relation to the stitch below.
        np.testing.assert_array_equal(nd.head[1], ref.head[1])
        assert nd.head[1, 2] == (0.0 if ctx.below is DIFF else -R)
    # The locked coordinates are independent of x: their rows of the map are zero.
    locked_rows = []
    for spline, node, coords in (("leg", 1, "xyz"), ("leg", 5, "xyz"), ("head", 1, "xyz"), ("head", 5, "xy")):
        for c in coords:
            r = 3 * (node + (0 if spline == "leg" else 7)) + "xyz".index(c)
            locked_rows.append(r)
    assert not np.any(m.matrix[locked_rows])


@pytest.mark.parametrize("ctx", ALL_CONTEXTS, ids=CONTEXT_IDS)
def test_initial_cells_are_the_x0_nodes(ctx):
    cells = initial_unit_cells(PARAMS)
    m = unit_cell_map(ctx, PARAMS)
    ref = m.nodes(m.x0)
    np.testing.assert_array_equal(cells.nodes[ctx.index].leg, ref.leg)
    np.testing.assert_array_equal(cells.nodes[ctx.index].head, ref.head)
    assert cells.optimized is False


# ---------------------------------------------------------------------------
# Initial loop length against Peirce
# ---------------------------------------------------------------------------

# Peirce's l = 2C + W + 5.94 d is a model of a relaxed plain-knit loop; the
# un-optimized cells are a hand-made starting shape, not a relaxed one, so we
# ask only for the same size: within 25 %. The variations (R + 25 %, C + 25 %,
# W - 25 %) check that the initial shape scales with the parameters roughly
# as Peirce's loop does, not merely at the defaults.
PEIRCE_TOL = 0.25
_D = FabricParams()
PEIRCE_CASES = {
    "defaults": _D,
    "R+25%": _D.scaled(yarn_radius=1.25 * _D.yarn_radius),
    "C+25%": _D.scaled(course_spacing=1.25 * _D.course_spacing),
    "W-25%": _D.scaled(wale_spacing=0.75 * _D.wale_spacing),
}


@pytest.mark.parametrize("params", list(PEIRCE_CASES.values()), ids=list(PEIRCE_CASES))
def test_initial_loop_length_near_peirce(params):
    fab = assemble(resolve_pattern("jersey:5x4"), initial_unit_cells(params))
    lengths = fab.courses[1].stitch_lengths()
    loop = lengths[2]  # interior stitch (i = 2, j = 1)
    peirce = params.peirce_loop_length
    rel = loop / peirce - 1.0
    assert abs(rel) <= PEIRCE_TOL, (
        f"initial loop length {loop:.3f} vs Peirce {peirce:.3f}: {100 * rel:+.1f} % "
        f"(allowed +-{100 * PEIRCE_TOL:.0f} %)"
    )
    # Jersey's interior stitches are identical (one cell, translated).
    np.testing.assert_allclose(lengths[1:-1], loop, rtol=1e-12)
    # And no loop may be shorter than the jamming length l/d ~ 16.7.
    assert loop / params.diameter > 16.7

"""Structural facts about the assembled fabric (knitcad.knit.assembly.assemble) on the
UN-OPTIMIZED cells.

Tolerances: coordinates are O(10..100) mm (a 6-column course spans 127 mm).
Assembly only negates z, adds multiples of W and C and reflects x in planes,
so identities that follow from the construction are held to 1e-12 absolute
(~100 ulp of the largest coordinate); tangents, which go through the
Bezier conversion (divisions by 6, then x3), are compared to 1e-9 relative to
their own size, as asked, which is still ~1e6 ulp of slack on an identity.
The XY crossings come from dense polylines (24 samples per segment), good to
~1/24 of a segment in parameter; the tests use only their counts, their
columns, the ordering of their heights and the Z order, none of which is
near a resolution limit on these cells (crossing heights differ by 0.55 C, Z
gaps at a crossing are > R).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from cases import assemble_spec

from knitcad.geometry.curveset import CurvePiece, CurveSet
from knitcad.knit.assembly import (
    APEX,
    NECK_LEFT,
    NECK_RIGHT,
    NODES_PER_STITCH,
    SINKER,
    UnitCellSet,
    assemble,
)
from knitcad.knit.pattern import Pattern, Stitch
from knitcad.knit.unit_cells import ALL_CONTEXTS, UnitCellNodes, placement, unit_cell_map
from knitcad.params import FabricParams
from knitcad.solve.proximity import xy_crossings

EXACT = 1e-12
TANGENT_REL = 1e-9
PARAMS = FabricParams()
W, C, R = PARAMS.wale_spacing, PARAMS.course_spacing, PARAMS.yarn_radius
K, P = Stitch.KNIT, Stitch.PURL

SPECS = ["jersey:5x4", "rib1x1:6x4", "garter:4x6", "seed:5x5", "paper"]
MIXED_ROW_SPECS = ["rib1x1:6x4", "seed:5x5", "paper"]


def curveset(polys) -> tuple[CurveSet, np.ndarray]:
    """One CurvePiece per polygon, identity map: nodes = x."""
    pieces, start = [], 0
    for j, poly in enumerate(polys):
        pieces.append(CurvePiece(start=start, n_nodes=poly.shape[0], course=j, pos0=0.0, label=f"p{j}"))
        start += poly.shape[0]
    cs = CurveSet(matrix=sp.identity(3 * start, format="csr"), offset=np.zeros(3 * start), pieces=tuple(pieces))
    x = np.concatenate(polys).reshape(-1)
    return cs, cs.nodes(x)


def node(i: int, kind: int) -> int:
    """Index in a course polygon of node ``kind`` of column ``i`` (the phantom is node 0)."""
    return 1 + NODES_PER_STITCH * i + kind


# ---------------------------------------------------------------------------
# Courses: one per row, 16 segments per stitch
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("spec", SPECS)
def test_one_yarn_per_row(spec, initial_unit_cells):
    pat, fab = assemble_spec(spec, initial_unit_cells)
    assert len(fab.courses) == pat.n_rows
    n = pat.n_cols
    for j, c in enumerate(fab.courses):
        assert c.name == f"course_{j:02d}"
        assert c.course == j
        assert c.control_points.shape == (16 * n + 3, 3)
        assert c.n_segments == 16 * n == NODES_PER_STITCH * n
        assert c.n_stitches == n
        np.testing.assert_array_equal(c.stitch_breaks, 16 * np.arange(n + 1))
        assert c.bezier.shape == (16 * n, 4, 3)
        for i in range(n):
            assert c.stitch_bezier(i).shape == (16, 4, 3)
    assert len({c.name for c in fab.courses}) == pat.n_rows


# ---------------------------------------------------------------------------
# C1 everywhere
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("spec", SPECS)
def test_courses_are_c1_at_every_joint(spec, initial_unit_cells):
    pat, fab = assemble_spec(spec, initial_unit_cells)
    for c in fab.courses:
        bez = c.bezier
        # Positions: the end of segment k is the start of segment k + 1.
        np.testing.assert_allclose(bez[:-1, 3], bez[1:, 0], rtol=0, atol=EXACT)
        # First derivatives from the Bezier form, left and right of every
        # integer parameter (sinkers, necks, apexes, every other node).
        left = 3.0 * (bez[:-1, 3] - bez[:-1, 2])
        right = 3.0 * (bez[1:, 1] - bez[1:, 0])
        scale = np.linalg.norm(left, axis=1)
        # A zero tangent would make "C1" meaningless (a cusp): none here.
        assert scale.min() > 0.05 * R
        err = np.linalg.norm(left - right, axis=1) / scale
        assert err.max() <= TANGENT_REL, f"{c.name}: worst tangent jump {err.max():.3g} at u = {err.argmax() + 1}"
        # And the Bezier form is the Catmull-Rom curve (spot check at joints).
        u = np.arange(1, c.n_segments)
        np.testing.assert_allclose(c.spline.evaluate(u, 1), right, rtol=0, atol=EXACT * 10)


@pytest.mark.parametrize("spec", SPECS)
def test_apex_and_sinker_tangents(spec, initial_unit_cells):
    """The apex is the top of the head: tangent exactly along +X. The sinker
    is the bottom of the arch: tangent has no Y component and runs +X. The
    yarn leaves both fabric edges along X."""
    pat, fab = assemble_spec(spec, initial_unit_cells)
    n = pat.n_cols
    for c in fab.courses:
        sp_ = c.spline
        apex_u = 16 * np.arange(n) + APEX
        t = sp_.evaluate(apex_u, 1)
        assert np.all(t[:, 0] > 0)
        np.testing.assert_allclose(t[:, 1:], 0.0, rtol=0, atol=EXACT)
        sink_u = 16 * np.arange(n + 1) + SINKER
        t = sp_.evaluate(sink_u, 1)
        assert np.all(t[:, 0] > 0)
        np.testing.assert_allclose(t[:, 1], 0.0, rtol=0, atol=EXACT)
        # Ends: the phantom points mirror the neighbours, so z' = 0 there too.
        np.testing.assert_allclose(t[[0, -1], 1:], 0.0, rtol=0, atol=EXACT)


# ---------------------------------------------------------------------------
# W and C kept
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("spec", SPECS)
def test_apex_and_sinker_positions(spec, initial_unit_cells):
    pat, fab = assemble_spec(spec, initial_unit_cells)
    n = pat.n_cols
    apex_y = []
    for j, c in enumerate(fab.courses):
        cp = c.control_points
        for i in range(n):
            assert abs(cp[node(i, APEX), 0] - (i + 0.5) * W) <= EXACT
            assert abs(cp[node(i, SINKER), 0] - i * W) <= EXACT
            assert abs(cp[node(i, SINKER), 1] - j * C) <= EXACT
        assert abs(cp[node(n, SINKER), 0] - n * W) <= EXACT  # end sinker
        assert abs(cp[node(n, SINKER), 1] - j * C) <= EXACT
        ys = cp[[node(i, APEX) for i in range(n)], 1]
        # One apex height per course, whatever the stitches.
        np.testing.assert_allclose(ys, ys[0], rtol=0, atol=EXACT)
        apex_y.append(ys[0])
    # Consecutive courses' apexes are exactly C apart (the wale spacing of
    # the heads is the course spacing).
    np.testing.assert_allclose(np.diff(apex_y), C, rtol=0, atol=EXACT)


@pytest.mark.parametrize("spec", SPECS)
def test_mirror_symmetry_about_each_column_centre(spec, initial_unit_cells):
    """Right half of every stitch is the left half mirrored in x = (i + 1/2) W."""
    pat, fab = assemble_spec(spec, initial_unit_cells)
    for c in fab.courses:
        cp = c.control_points
        for i in range(pat.n_cols):
            a = node(i, APEX)
            left = cp[a - 7 : a]  # l2 .. h4
            right = cp[a + 1 : a + 8][::-1]  # l2' .. h4'
            np.testing.assert_allclose(right[:, 0], 2 * (i + 0.5) * W - left[:, 0], rtol=0, atol=EXACT)
            np.testing.assert_allclose(right[:, 1:], left[:, 1:], rtol=0, atol=EXACT)


# ---------------------------------------------------------------------------
# Equal rows are translated copies
# ---------------------------------------------------------------------------


def row_signature(pat: Pattern, j: int):
    """What course j's polygon is built from: the placements of its legs'
    cells (row j) and of its heads' cells (row j + 1, virtual above the top)."""
    return tuple((placement(pat, i, j), placement(pat, i, j + 1)) for i in range(pat.n_cols))


def test_jersey_all_rows_are_copies(initial_unit_cells):
    """Jersey: the edge rules make every neighbour SAME at the bottom (no
    row below), at the top (virtual row = copy) and at the left edge, so
    every course -- bottom and top included -- is course 0 shifted by jC."""
    pat, fab = assemble_spec("jersey:5x4", initial_unit_cells)
    sigs = {row_signature(pat, j) for j in range(pat.n_rows)}
    assert len(sigs) == 1
    base = fab.courses[0].control_points
    for j, c in enumerate(fab.courses):
        np.testing.assert_allclose(c.control_points, base + [0.0, j * C, 0.0], rtol=0, atol=EXACT)


def perturbed_cells(seed: int = 7) -> UnitCellSet:
    """A UnitCellSet whose eight cells all differ (each context moved randomly by
    up to ~R off its x0), with links and locks intact: unlike the initial
    initial_unit_cells, where several contexts happen to share their assembled nodes, a
    row built from different cells cannot come out equal by accident."""
    rng = np.random.default_rng(seed)
    nodes = []
    for ctx in ALL_CONTEXTS:
        m = unit_cell_map(ctx, PARAMS)
        nodes.append(m.nodes(np.asarray(m.x0) + rng.uniform(-R, R, size=m.n_free)))
    return UnitCellSet(params=PARAMS, nodes=tuple(nodes), optimized=False)


# Expected number of pairs of rows (j < j') that must be exact copies. Course
# j's polygon is built from the cells of rows j (its legs) and j + 1 (its
# heads), so a row is "interior" for this purpose only if row j - 1 exists
# (bottom row: below treated as SAME) and row j + 1 is not the top row (the
# top row's above is SAME, and the row above the top is virtual).
COPY_PAIRS = {
    # jersey: every neighbour SAME everywhere, edges included -> C(4, 2).
    "jersey:5x4": 6,
    # 1x1 rib: rows all equal and vertical neighbours SAME -> C(4, 2).
    "rib1x1:6x4": 6,
    # garter K P K P K P: only rows 1 and 3 (row 2's twin, row 4, takes its
    # heads from the top row 5; rows 0 and 5 are edge rows).
    "garter:4x6": 1,
    # seed, 5 rows: rows 1, 2 are the only interior ones, of opposite parity.
    "seed:5x5": 0,
    # paper: no two rows alike.
    "paper": 0,
    # Taller versions so that garter and seed have several copy classes:
    # garter 8 rows: {1, 3, 5} and {2, 4} -> 3 + 1.
    "garter:4x8": 4,
    # seed 7 rows: {1, 3} and {2, 4} -> 2.
    "seed:5x7": 2,
}


@pytest.mark.parametrize("which", ["initial", "perturbed"])
@pytest.mark.parametrize("spec", list(COPY_PAIRS))
def test_rows_with_equal_placements_are_shifted_copies(spec, which, initial_unit_cells):
    """Rows j, j' whose leg cells (rows j, j') and head cells (rows j + 1,
    j' + 1) have the same placements are exact copies shifted by (j' - j) C.
    With distinct cells (perturbed), rows with different signatures are not."""
    cs = initial_unit_cells if which == "initial" else perturbed_cells()
    pat, fab = assemble_spec(spec, cs)
    sig = [row_signature(pat, j) for j in range(pat.n_rows)]
    pairs = 0
    for j in range(pat.n_rows):
        for jj in range(j + 1, pat.n_rows):
            a = fab.courses[j].control_points
            b = fab.courses[jj].control_points
            shifted = a + [0.0, (jj - j) * C, 0.0]
            if sig[j] == sig[jj]:
                np.testing.assert_allclose(b, shifted, rtol=0, atol=EXACT)
                pairs += 1
            elif which == "perturbed":
                assert np.abs(b - shifted).max() > 1e-3
    assert pairs == COPY_PAIRS[spec]


@pytest.mark.parametrize("spec", ["garter:4x6", "seed:5x5"])
def test_interior_rows_of_the_same_kind_are_copies(spec, initial_unit_cells):
    """On the initial initial_unit_cells, rows two apart in garter and seed are copies
    shifted by 2C whenever neither is an edge row by its *legs* (row 0, the
    top row): the initial head nodes h2..A do not depend on the context, so
    here even row n - 2 (whose heads come from the top row's initial_unit_cells) copies
    row n - 4. After optimization only the pairs of the rule above must be."""
    pat, fab = assemble_spec(spec, initial_unit_cells)
    for j in range(1, pat.n_rows - 3):
        a = fab.courses[j].control_points
        b = fab.courses[j + 2].control_points
        np.testing.assert_allclose(b, a + [0.0, 2 * C, 0.0], rtol=0, atol=EXACT)


# ---------------------------------------------------------------------------
# Knit and purl are Z-mirrors
# ---------------------------------------------------------------------------


def test_jersey_and_reverse_jersey_are_z_mirrors(initial_unit_cells):
    _, knit = assemble_spec("jersey:5x4", initial_unit_cells)
    _, purl = assemble_spec("reverse-jersey:5x4", initial_unit_cells)
    for a, b in zip(knit.courses, purl.courses):
        np.testing.assert_allclose(b.control_points, a.control_points * [1.0, 1.0, -1.0], rtol=0, atol=EXACT)


@pytest.mark.parametrize("spec", SPECS)
def test_swapping_knit_and_purl_mirrors_any_pattern(spec, initial_unit_cells):
    """Every relation (same / different) is invariant under swapping k and p,
    so the swapped pattern is the Z-mirror of the original, cell for cell."""
    pat, fab = assemble_spec(spec, initial_unit_cells)
    swapped = Pattern(tuple(tuple(P if s is K else K for s in row) for row in pat.rows))
    fab2 = assemble(swapped, initial_unit_cells)
    for a, b in zip(fab.courses, fab2.courses):
        np.testing.assert_allclose(b.control_points, a.control_points * [1.0, 1.0, -1.0], rtol=0, atol=EXACT)


# ---------------------------------------------------------------------------
# Interlock, in the XY projection
# ---------------------------------------------------------------------------


def interlock_report(cs, nodes, upper: int, lower: int, pat: Pattern, j: int, columns) -> list[str]:
    """Problems with the interlock of course ``upper`` (row j) through course
    ``lower`` (row j - 1), column by column; empty when interlocked.

    In column i (x in [iW, (i + 1) W)): exactly four XY crossings; the two
    highest (nearest the head of (i, j - 1)) have the upper course in front
    iff (i, j) is knit; the two lower ones the reverse.
    """
    problems = []
    crossings = xy_crossings(cs, nodes, upper, lower)
    for i in columns:
        inside = [c for c in crossings if i * W <= c.point[0] < (i + 1) * W]
        if len(inside) != 4:
            problems.append(f"column {i}: {len(inside)} crossings, expected 4")
            continue
        inside.sort(key=lambda c: -c.point[1])
        knit = pat.stitch(i, j) is K
        head = [c.a_in_front for c in inside[:2]]
        sinker = [c.a_in_front for c in inside[2:]]
        if head != [knit, knit]:
            problems.append(f"column {i}: at the head of ({i}, {j - 1}) course {j} in front = {head}, expected {knit}")
        if sinker != [not knit, not knit]:
            problems.append(
                f"column {i}: at the legs of course {j - 1} course {j} in front = {sinker}, expected {not knit}"
            )
        # The two pairs are separated in height (not one tangle of four).
        if min(c.point[1] for c in inside[:2]) <= max(c.point[1] for c in inside[2:]):
            problems.append(f"column {i}: head and sinker crossings not separated in y")
    return problems


def interlocked(cs, nodes, upper, lower, pat, j, columns) -> bool:
    return not interlock_report(cs, nodes, upper, lower, pat, j, columns)


@pytest.mark.parametrize("spec", SPECS)
def test_adjacent_courses_interlock(spec, initial_unit_cells):
    pat, fab = assemble_spec(spec, initial_unit_cells)
    cs, nodes = curveset(fab.polygons)
    interior = range(1, pat.n_cols - 1)
    for j in range(1, pat.n_rows):
        problems = interlock_report(cs, nodes, j, j - 1, pat, j, interior)
        assert not problems, f"{spec}, courses {j}/{j - 1}: " + "; ".join(problems)


@pytest.mark.parametrize("spec", SPECS)
def test_adjacent_courses_interlock_in_edge_columns_too(spec, initial_unit_cells):
    """Not required by the docs (edges are a modelling choice), but with the
    edge rules used the edge columns interlock like the interior ones."""
    pat, fab = assemble_spec(spec, initial_unit_cells)
    cs, nodes = curveset(fab.polygons)
    edges = sorted({0, pat.n_cols - 1})
    for j in range(1, pat.n_rows):
        problems = interlock_report(cs, nodes, j, j - 1, pat, j, edges)
        assert not problems, f"{spec}, courses {j}/{j - 1}: " + "; ".join(problems)


@pytest.mark.parametrize("spec", SPECS)
def test_interlock_crossings_belong_to_the_column_stitches(spec, initial_unit_cells):
    """Each column's four crossings are between stitch i of course j and
    stitch i of course j - 1 (parameters in segments 16 i .. 16 (i + 1)),
    and come in mirror pairs about the column centre."""
    pat, fab = assemble_spec(spec, initial_unit_cells)
    cs, nodes = curveset(fab.polygons)
    for j in range(1, pat.n_rows):
        crossings = xy_crossings(cs, nodes, j, j - 1)
        assert len(crossings) == 4 * pat.n_cols
        for i in range(pat.n_cols):
            inside = [c for c in crossings if i * W <= c.point[0] < (i + 1) * W]
            for c in inside:
                assert 16 * i <= c.u_a <= 16 * (i + 1)
                assert 16 * i <= c.u_b <= 16 * (i + 1)
            xs = np.sort([c.point[0] for c in inside])
            # Mirror pairs; tolerance = polyline resolution (1/24 segment of
            # ~3 mm, far below the ~9 mm between the crossings).
            np.testing.assert_allclose(xs + xs[::-1], 2 * (i + 0.5) * W, atol=0.05)


def test_interlock_check_rejects_stacked_courses(initial_unit_cells):
    """Negative controls: the check must fail for courses that are not linked."""
    pat, fab = assemble_spec("jersey:5x4", initial_unit_cells)
    polys = list(fab.polygons)
    j = 2
    upper, lower = polys[j], polys[j - 1]
    columns = range(1, pat.n_cols - 1)

    # The real pair passes (so the failures below are due to the change).
    cs, nodes = curveset([upper, lower])
    assert interlocked(cs, nodes, 0, 1, pat, j, columns)

    # 1. Lower course moved down by 3C: the courses no longer overlap.
    cs, nodes = curveset([upper, lower - [0.0, 3 * C, 0.0]])
    assert not interlocked(cs, nodes, 0, 1, pat, j, columns)

    # 2. Same XY projection, but the upper course lies wholly in front: the
    #    four crossings per column are still there, the alternation is not.
    cs, nodes = curveset([upper + [0.0, 0.0, 10 * R], lower])
    assert len(xy_crossings(cs, nodes, 0, 1)) == 4 * pat.n_cols
    assert not interlocked(cs, nodes, 0, 1, pat, j, columns)

    # 3. A straight course through the lower course's heads, in front.
    xs = np.linspace(-W, (pat.n_cols + 1) * W, 16 * pat.n_cols + 3)
    straight = np.stack([xs, np.full_like(xs, (j - 1 + 1.9) * C), np.full_like(xs, 3 * R)], axis=1)
    cs, nodes = curveset([straight, lower])
    assert not interlocked(cs, nodes, 0, 1, pat, j, columns)


# ---------------------------------------------------------------------------
# Sinkers cross the mid-plane between unlike stitches
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("spec", SPECS)
def test_sinker_crosses_midplane_iff_neighbours_differ(spec, initial_unit_cells):
    pat, fab = assemble_spec(spec, initial_unit_cells)
    crossings = 0
    for j, c in enumerate(fab.courses):
        cp = c.control_points
        for i in range(1, pat.n_cols):
            s = node(i, SINKER)
            before, at, after = cp[s - 1, 2], cp[s, 2], cp[s + 1, 2]
            # The curve around the sinker: segments 16 i - 1 .. 16 i + 1.
            u = np.linspace(16 * i - 1, 16 * i + 1, 81)
            z = c.spline.evaluate(u)[:, 2]
            if pat.stitch(i - 1, j) is not pat.stitch(i, j):
                crossings += 1
                assert at == 0.0
                assert before * after < 0, f"course {j}, sinker {i}: z {before} -> {after} does not change side"
                assert z.min() < 0 < z.max()
            else:
                assert abs(at) >= 0.5 * R  # canonical side: R off the mid-plane
                assert np.all(np.sign(z) == np.sign(at)), f"course {j}, sinker {i} leaves its side"
    if spec in MIXED_ROW_SPECS:
        assert crossings > 0


# ---------------------------------------------------------------------------
# Cells' exterior links agree with the assembled neighbours
# ---------------------------------------------------------------------------


@pytest.mark.parametrize("spec", SPECS)
def test_cell_links_match_assembled_neighbours(spec, initial_unit_cells):
    """With the initial initial_unit_cells, every exterior link of a cell lands on the
    node that the assembly actually puts next to it, so the tangent a cell
    was shaped with is the tangent the fabric has: leg 0 = the mirrored left
    neighbour's l2', leg 6 = the head h2 above, head 0 = the l4 of the course
    below, head 1 = that course's neck l5, head 6 = the mirrored h4'."""
    pat, fab = assemble_spec(spec, initial_unit_cells)

    def world(pts, pl, i, j):
        out = np.array(pts, dtype=float)
        out[:, 2] *= pl.z_sign
        out[:, 0] += i * W
        out[:, 1] += j * C
        return out

    for j in range(pat.n_rows + 1):
        for i in range(pat.n_cols):
            pl = placement(pat, i, j)
            cn: UnitCellNodes = initial_unit_cells.nodes[pl.context.index]
            if j < pat.n_rows:  # legs of course j
                cp = fab.courses[j].control_points
                leg = world(cn.leg, pl, i, j)
                np.testing.assert_allclose(leg[1:6], cp[node(i, SINKER) : node(i, NECK_LEFT) + 1], atol=EXACT)
                np.testing.assert_allclose(leg[0], cp[node(i, SINKER) - 1], atol=EXACT)
                np.testing.assert_allclose(leg[6], cp[node(i, NECK_LEFT) + 1], atol=EXACT)
            if j >= 1:  # head of course j - 1
                cp = fab.courses[j - 1].control_points
                head = world(cn.head, pl, i, j - 1)
                np.testing.assert_allclose(head[0:6], cp[node(i, NECK_LEFT) - 1 : node(i, APEX) + 1], atol=EXACT)
                np.testing.assert_allclose(head[6], cp[node(i, APEX) + 1], atol=EXACT)
                # The right neck is the left one mirrored.
                a = cp[node(i, NECK_RIGHT)]
                b = cp[node(i, NECK_LEFT)]
                np.testing.assert_allclose([2 * (i + 0.5) * W - a[0], a[1], a[2]], b, atol=EXACT)

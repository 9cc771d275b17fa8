"""The periodic cell's hexahedral mesh: conformal cut faces, node pairs, the deck's periodic boundary conditions."""

from __future__ import annotations

import re

import numpy as np
import pytest

import knitcad
from knitcad.errors import ParameterError
from knitcad.fea.abaqus import LoadCase, PeriodicStep, write_inp
from knitcad.fea.hexmesh import SweepSettings
from knitcad.fea.hexquality import hex20_jacobians
from knitcad.fea.periodic import PAIR_MATCH, CellInput, cell_contact_pairs, mesh_periodic_cell, piece_samples
from knitcad.solve.periodic_box import centreline_pieces

R = 0.75

#: The acceptance cells (the paper's 4 x 4 cell is in test_paper_cell_mesh, marked slow).
CELLS = ["jersey:1x1", "jersey:2x2", "rib1x1:2x1", "seed:2x2"]


@pytest.fixture(scope="module")
def cells() -> dict[str, knitcad.FabricModel]:
    return {p: knitcad.build(p, periodic=True) for p in CELLS}


def _cut_face_nodes(mesh, box, tol: float) -> dict[str, np.ndarray]:
    """Every node lying on each box plane (to tol)."""
    return {
        name: np.flatnonzero(np.abs(mesh.nodes[:, axis] - value) < tol) for name, (axis, value) in box.planes.items()
    }


def _piece_volume(mesh, course) -> float:
    """Volume of a 20-node piece: Simpson's rule on det J at the 27 points (-1, 0, 1)^3 of hex20_jacobians."""
    w1 = np.array([1.0, 4.0, 1.0]) / 3.0
    w = np.einsum("i,j,k->ijk", w1, w1, w1).ravel()
    det = hex20_jacobians(mesh.nodes, course.elements)
    return float(det @ w) if det.ndim == 1 else float((det * w).sum())


@pytest.mark.parametrize("pattern", CELLS)
@pytest.mark.parametrize("element_type", ["C3D20R", "C3D8"])
def test_every_cut_face_node_has_its_partner_one_period_on(cells, pattern: str, element_type: str) -> None:
    cell = cells[pattern]
    box = cell.box.box
    mesh = mesh_periodic_cell(cell.yarns, box, R, SweepSettings(element_type=element_type))
    pairs = mesh.periodic
    assert pairs is not None
    per = box.periods
    # Exactly the period translation, by construction (the acceptance bound is 1e-9 of the period).
    dx = mesh.nodes[pairs.x_pairs[:, 0]] - mesh.nodes[pairs.x_pairs[:, 1]] - per.vector(1, 0)
    dy = mesh.nodes[pairs.y_pairs[:, 0]] - mesh.nodes[pairs.y_pairs[:, 1]] - per.vector(0, 1)
    assert np.abs(dx).max() / per.x <= PAIR_MATCH and np.abs(dy).max() / per.y <= PAIR_MATCH
    assert pairs.max_mismatch <= PAIR_MATCH
    # Every node on a box face is in a pair, on the right side, and no node is on two faces.
    on = _cut_face_nodes(mesh, box, 1e-9 * per.x)
    np.testing.assert_array_equal(np.sort(pairs.x_pairs[:, 0]), on["x1"])
    np.testing.assert_array_equal(np.sort(pairs.x_pairs[:, 1]), on["x0"])
    np.testing.assert_array_equal(np.sort(pairs.y_pairs[:, 0]), on["y1"])
    np.testing.assert_array_equal(np.sort(pairs.y_pairs[:, 1]), on["y0"])
    assert np.unique(np.concatenate(list(on.values()))).size == sum(v.size for v in on.values())
    # One section per X face per course, one per Y cut.
    ns = mesh.section.n_nodes
    assert pairs.x_pairs.shape[0] == ns * len(cell.yarns.courses)
    assert pairs.y_pairs.shape[0] == ns * len(cell.box.cuts)
    # Nothing outside the box, every element valid.
    x0, y0 = box.x0, box.y0
    assert mesh.nodes[:, 0].min() >= x0 - 1e-9 * per.x and mesh.nodes[:, 0].max() <= x0 + per.x + 1e-9 * per.x
    assert mesh.nodes[:, 1].min() >= y0 - 1e-9 * per.y and mesh.nodes[:, 1].max() <= y0 + per.y + 1e-9 * per.y
    assert mesh.min_scaled_jacobian > 0.5
    # The pieces are the STEP solids' pieces, in the same order.
    assert [c.name for c in mesh.courses] == [p.name for p in centreline_pieces(cell.yarns, box)]


@pytest.mark.parametrize("pattern", ["jersey:1x1", "seed:2x2"])
def test_piece_volumes_are_the_cut_tube(cells, pattern: str) -> None:
    """Each piece holds pi R^2 L of its centreline (an oblique cut gains on one side what it loses on the other).

    The quadratic O-grid's area is 0.11 % below pi R^2 (its boundary is 0.0008 R off the circle; measured
    0.11 % on every piece); 0.5 % leaves room for the oblique cut's curvature effect, and a misplaced cut
    section (a shift of one station, 2R) would change a 12 R piece by 15 %.
    """
    cell = cells[pattern]
    box = cell.box.box
    mesh = mesh_periodic_cell(cell.yarns, box, R)
    from knitcad.cad.solids import bezier_length

    for course, piece in zip(mesh.courses, centreline_pieces(cell.yarns, box)):
        expected = np.pi * R * R * bezier_length(piece.bezier)
        assert _piece_volume(mesh, course) == pytest.approx(expected, rel=5e-3), course.name


def test_cut_sections_lie_on_the_tube(cells) -> None:
    """Nodes on the circle of a tilted cut section stay at R from the centreline (moved along the yarn, not across)."""
    cell = cells["jersey:2x2"]
    box = cell.box.box
    mesh = mesh_periodic_cell(cell.yarns, box, R)
    on_y = np.concatenate([mesh.periodic.y_pairs[:, 0], mesh.periodic.y_pairs[:, 1]])
    from scipy.spatial import cKDTree

    samples = np.concatenate(piece_samples(CellInput(cell.yarns, box, np.zeros((0, 3))), per_segment=4000))
    # A node moved along the yarn past the cut has its foot on the yarn's continuation across the face.
    per = box.periods
    tree = cKDTree(np.concatenate([samples + per.vector(0, k) for k in (-1, 0, 1)]))
    d, _ = tree.query(mesh.nodes[on_y])
    # The section's outer nodes are at R (measured 7e-8 R off, the dense samples' spacing); a node moved
    # across the yarn instead of along it by the tilt would be 1e-2 R off.
    outer = d[d > 0.9 * R]
    assert outer.size > 0
    np.testing.assert_allclose(outer, R, rtol=1e-5)


def test_contact_pairs_follow_the_designed_contacts(cells) -> None:
    cell = cells["jersey:2x2"]
    points = np.array([c.point for c in cell.geometry.contacts])
    pairs = cell_contact_pairs(CellInput(cell.yarns, cell.box.box, points), R)
    pieces = centreline_pieces(cell.yarns, cell.box.box)
    assert pairs and all(a < b < len(pieces) for a, b in pairs)
    # Every pair is of two different yarns (a yarn's pieces meet only end to end) or one yarn and its image.
    for a, b in pairs:
        pa, pb = pieces[a], pieces[b]
        assert (pa.course, pa.source) != (pb.course, pb.source) or pa.name != pb.name


def test_periodic_deck_ties_every_pair_to_its_reference_node(cells, tmp_path) -> None:
    cell = cells["jersey:1x1"]
    box = cell.box.box
    mesh = mesh_periodic_cell(cell.yarns, box, R)
    points = np.array([c.point for c in cell.geometry.contacts])
    inp = CellInput(cell.yarns, box, points)
    deck = write_inp(
        mesh,
        tmp_path / "cell.inp",
        contact_pairs=cell_contact_pairs(inp, R),
        step=PeriodicStep(LoadCase.STRAIN_XX, 0.01),
        centrelines=piece_samples(inp),
    )
    text = deck.path.read_text()
    pairs = mesh.periodic
    n_eq = 3 * (pairs.x_pairs.shape[0] + pairs.y_pairs.shape[0])
    assert text.count("*EQUATION") == n_eq
    ref_x, ref_y = mesh.n_nodes + 1, mesh.n_nodes + 2
    rows = re.findall(r"\*EQUATION\n3\n(\d+), (\d), 1\., (\d+), (\d), -1\., (\d+), (\d), -1\.", text)
    assert len(rows) == n_eq
    dep_x = {int(r[0]) for r in rows if int(r[4]) == ref_x}
    dep_y = {int(r[0]) for r in rows if int(r[4]) == ref_y}
    assert dep_x == set((pairs.x_pairs[:, 0] + 1).tolist()) and dep_y == set((pairs.y_pairs[:, 0] + 1).tolist())
    assert all(r[1] == r[3] == r[5] for r in rows)
    # The fixed node is in no equation, and no contact face touches a cut face.
    fix = deck.periodic_nodes["PBC_FIX"]
    in_eq = {int(r[k]) for r in rows for k in (0, 2)}
    assert fix not in in_eq
    assert re.search(r"\*BOUNDARY\nPBC_FIX, 1, 3\nREF_X, 1, 1, 0\.212\nREF_X, 2, 2\nREF_X, 3, 3\nREF_Y, 3, 3\n", text)
    assert deck.surface_faces and all(v > 0 for v in deck.surface_faces.values())


@pytest.mark.parametrize(
    ("load", "prescribed"),
    [
        (LoadCase.STRAIN_XX, {("REF_X", 1): 0.01 * 21.2, ("REF_X", 2): 0.0, ("REF_X", 3): 0.0, ("REF_Y", 3): 0.0}),
        (LoadCase.STRAIN_YY, {("REF_Y", 2): 0.01 * 12.8, ("REF_Y", 3): 0.0, ("REF_X", 2): 0.0, ("REF_X", 3): 0.0}),
        (
            LoadCase.STRAIN_XY,
            {("REF_X", 1): 0.0, ("REF_X", 2): 0.0, ("REF_X", 3): 0.0, ("REF_Y", 1): 0.01 * 12.8, ("REF_Y", 2): 0.0,
             ("REF_Y", 3): 0.0},
        ),
    ],
)  # fmt: skip
def test_each_load_case_prescribes_its_reference_freedoms(cells, load: LoadCase, prescribed: dict) -> None:
    step = PeriodicStep(load, 0.01)
    got = step.prescribed(cells["jersey:1x1"].yarns.periods)
    assert got.keys() == prescribed.keys()
    for k, v in prescribed.items():
        assert got[k] == pytest.approx(v, rel=1e-12)


def test_free_edge_loads_do_not_combine_with_a_periodic_mesh(cells, tmp_path) -> None:
    cell = cells["jersey:1x1"]
    mesh = mesh_periodic_cell(cell.yarns, cell.box.box, R)
    from knitcad.fea.abaqus import StaticStep

    with pytest.raises(ParameterError, match="do not combine with --periodic"):
        write_inp(mesh, tmp_path / "a.inp", contact_pairs=[], step=StaticStep())
    with pytest.raises(ParameterError, match="strain-xx, strain-yy or strain-xy"):
        PeriodicStep(LoadCase.SMALL, 0.01)
    assert not (tmp_path / "a.inp").exists()


def test_a_jump_of_a_free_strain_cuts_the_curve_where_contact_was_lost() -> None:
    """The measured failure: jersey 1 x 1's lateral strain jumped from -0.0006 to -0.74 in one increment."""
    from knitcad.fea.curve import ForceStrainCurve
    from knitcad.fea.pipeline import _sane_part

    e = np.array([0.0, 0.001, 0.002, 0.003])
    curve = ForceStrainCurve(
        strain=e, force=e * 10, force_per_width=e, across=12.8, balance=np.zeros(3), load="strain-xx",
        free_strains={"yy": np.array([0.0, -0.0004, -0.0006, -0.74]), "xy": np.zeros(4)},
    )  # fmt: skip
    cut, lost = _sane_part(curve, 0.01)
    assert lost == ("yy", -0.74, 0.003)
    np.testing.assert_array_equal(cut.strain, e[:3])
    assert cut.free_strains["yy"].size == 3 and cut.balance.size == 2
    same, none = _sane_part(cut, 0.01)
    assert none is None and same is cut

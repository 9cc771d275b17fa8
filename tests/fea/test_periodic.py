"""The periodic cell's hexahedral mesh: conformal cut faces, its node pairs, piece volumes, designed contacts."""

from __future__ import annotations

import numpy as np
import pytest

from knitcad.fea.hexquality import hex20_jacobians
from knitcad.fea.hexsettings import HexSettings
from knitcad.fea.periodic import (
    PeriodicCellInput,
    mesh_periodic_cell,
    periodic_cell_contact_pairs,
    piece_samples,
)
from knitcad.fea.periodic_pairs import PAIR_MATCH
from knitcad.params import FabricParams
from knitcad.solve.periodic_box import centreline_pieces

R = FabricParams().yarn_radius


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


@pytest.mark.parametrize("element_type", ["C3D20R", "C3D8"])
def test_every_cut_face_node_has_its_partner_one_period_on(
    periodic_cells, periodic_pattern: str, element_type: str
) -> None:
    cell = periodic_cells[periodic_pattern]
    box = cell.box.box
    mesh = mesh_periodic_cell(cell.yarns, box, R, HexSettings(element_type=element_type))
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
def test_piece_volumes_are_the_cut_tube(periodic_cells, pattern: str) -> None:
    """Each piece holds pi R^2 L of its centreline (an oblique cut gains on one side what it loses on the other).

    The quadratic O-grid's area is 0.11 % below pi R^2 (its boundary is 0.0008 R off the circle; measured
    0.11 % on every piece); 0.5 % leaves room for the oblique cut's curvature effect, and a misplaced cut
    section (a shift of one station, 2R) would change a 12 R piece by 15 %.
    """
    cell = periodic_cells[pattern]
    box = cell.box.box
    mesh = mesh_periodic_cell(cell.yarns, box, R)
    from knitcad.cad.solids import bezier_length

    for course, piece in zip(mesh.courses, centreline_pieces(cell.yarns, box)):
        expected = np.pi * R * R * bezier_length(piece.bezier)
        assert _piece_volume(mesh, course) == pytest.approx(expected, rel=5e-3), course.name


def test_cut_sections_lie_on_the_tube(periodic_cells) -> None:
    """Nodes on the circle of a tilted cut section stay at R from the centreline (moved along the yarn, not across)."""
    cell = periodic_cells["jersey:2x2"]
    box = cell.box.box
    mesh = mesh_periodic_cell(cell.yarns, box, R)
    on_y = np.concatenate([mesh.periodic.y_pairs[:, 0], mesh.periodic.y_pairs[:, 1]])
    from scipy.spatial import cKDTree

    samples = np.concatenate(piece_samples(PeriodicCellInput(cell.yarns, box, np.zeros((0, 3))), per_segment=4000))
    # A node moved along the yarn past the cut has its foot on the yarn's continuation across the face.
    per = box.periods
    tree = cKDTree(np.concatenate([samples + per.vector(0, k) for k in (-1, 0, 1)]))
    d, _ = tree.query(mesh.nodes[on_y])
    # The section's outer nodes are at R (measured 7e-8 R off, the dense samples' spacing); a node moved
    # across the yarn instead of along it by the tilt would be 1e-2 R off.
    outer = d[d > 0.9 * R]
    assert outer.size > 0
    np.testing.assert_allclose(outer, R, rtol=1e-5)


def test_contact_pairs_follow_the_designed_contacts(periodic_cells) -> None:
    cell = periodic_cells["jersey:2x2"]
    points = np.array([c.point for c in cell.measurements.contacts])
    pairs = periodic_cell_contact_pairs(PeriodicCellInput(cell.yarns, cell.box.box, points), R)
    pieces = centreline_pieces(cell.yarns, cell.box.box)
    assert pairs and all(a < b < len(pieces) for a, b in pairs)
    # Every pair is of two different yarns (a yarn's pieces meet only end to end) or one yarn and its image.
    for a, b in pairs:
        pa, pb = pieces[a], pieces[b]
        assert (pa.course, pa.source) != (pb.course, pb.source) or pa.name != pb.name

"""A periodic cell's deck: every node pair tied to its reference node, the fixed node, the followers."""

from __future__ import annotations

import re

import numpy as np

from knitcad.fea.deck import write_inp
from knitcad.fea.inp import fmt
from knitcad.fea.loadcases import NoStep, PeriodicStep
from knitcad.fea.periodic import PeriodicCellInput, mesh_periodic_cell, periodic_cell_contact_pairs, piece_samples
from knitcad.fea.periodic_bc import PeriodicConstraints
from knitcad.loads import LoadName
from knitcad.params import FabricParams

R = FabricParams().yarn_radius


def test_periodic_deck_ties_every_pair_to_its_reference_node(jersey_cell, tmp_path) -> None:
    cell = jersey_cell
    box = cell.box.box
    mesh = mesh_periodic_cell(cell.yarns, box, R)
    points = np.array([c.point for c in cell.measurements.contacts])
    inp = PeriodicCellInput(cell.yarns, box, points)
    deck = write_inp(
        mesh,
        tmp_path / "cell.inp",
        contact_pairs=periodic_cell_contact_pairs(inp, R),
        load_case=PeriodicStep(LoadName.STRAIN_XX, 0.01),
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


def test_the_constraints_do_not_depend_on_the_load(jersey_cell, jersey_hexes, tmp_path) -> None:
    """Load none: the reference nodes, equations and followers all the same, and no step."""
    cell = jersey_cell
    mesh = mesh_periodic_cell(cell.yarns, cell.box.box, R)
    strained = write_inp(mesh, tmp_path / "xx.inp", contact_pairs=[], load_case=PeriodicStep(LoadName.STRAIN_XX, 0.01))
    model = write_inp(mesh, tmp_path / "none.inp", contact_pairs=[], load_case=NoStep())
    xx, none = (tmp_path / "xx.inp").read_text(), (tmp_path / "none.inp").read_text()
    assert xx.startswith(none) and xx[len(none) :].startswith("*STEP, NLGEOM, INC=1000\n") and "*STEP" not in none
    assert model.periodic_nodes == strained.periodic_nodes
    pbc = PeriodicConstraints.of(mesh)
    assert pbc is not None and pbc.node_ids == model.periodic_nodes
    # The reference nodes at the box corners their period vectors point to, after the mesh's nodes.
    box = cell.box.box
    assert pbc.reference_ids == {"REF_X": mesh.n_nodes + 1, "REF_Y": mesh.n_nodes + 2}
    assert f"\n{mesh.n_nodes + 1}, {fmt(box.x0 + box.periods.x)}, {fmt(box.y0)}, 0.\n" in none
    # The fixed node is on no cell face (it would be constrained twice).
    assert pbc.fixed not in set(mesh.periodic.face_nodes.tolist())
    assert PeriodicConstraints.of(jersey_hexes) is None

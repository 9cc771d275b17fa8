"""The deck writer (knitcad.fea.deck.write_inp): cards, sets, element records and surfaces, read back.

What depends on the load (grips, springs, the step's boundary conditions) is
tested with each load case (tests/fea/loadcases/), the periodic constraints
in test_periodic_bc.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from knitcad.errors import ParameterError
from knitcad.fea.contact import ContactSettings
from knitcad.fea.deck import course_label, write_inp
from knitcad.fea.faces import TET_FACES
from knitcad.fea.loadcases import NoStep, PeriodicStep, SmallStep
from knitcad.fea.materials import TransverselyIsotropic
from knitcad.fea.periodic import mesh_periodic_cell
from knitcad.loads import LoadName
from knitcad.params import FabricParams

R = FabricParams().yarn_radius


def parse_deck(text: str) -> dict:
    """Minimal ABAQUS keyword parser: list of (keyword, params, data lines)."""
    cards = []
    for line in text.splitlines():
        if line.startswith("**") or not line.strip():
            continue
        if line.startswith("*"):
            head = [p.strip() for p in line[1:].split(",")]
            params = {}
            for p in head[1:]:
                k, _, v = p.partition("=")
                params[k.strip().upper()] = v.strip()
            cards.append((head[0].upper(), params, []))
        else:
            cards[-1][2].append([f.strip() for f in line.split(",") if f.strip()])
    return cards


def test_deck_written_and_reparsed(mesh2, tmp_path):
    path = tmp_path / "deck" / "chain2.inp"
    summary = write_inp(mesh2, path, contact_pairs="auto")
    assert path.is_file()
    assert not [p for p in path.parent.iterdir() if p.suffix == ".tmp"], "atomic write leaves no temp file"
    cards = parse_deck(path.read_text())
    kw = [c[0] for c in cards]
    assert kw[0] == "HEADING"
    nodes = [c for c in cards if c[0] == "NODE"]
    assert len(nodes) == 1 and len(nodes[0][2]) == mesh2.n_nodes
    elements = [c for c in cards if c[0] == "ELEMENT"]
    assert [e[1]["ELSET"] for e in elements] == ["COURSE_00", "COURSE_01"]
    assert all(e[1]["TYPE"] == "C3D4" for e in elements)
    ranges = {}
    for e, c in zip(elements, mesh2.courses):
        assert len(e[2]) == c.n_elements
        ids = [int(r[0]) for r in e[2]]
        ranges[e[1]["ELSET"]] = (min(ids), max(ids))
        assert all(len(r) == 5 for r in e[2])
        conn = np.array([[int(v) for v in r[1:]] for r in e[2]])
        assert np.array_equal(conn - 1, c.elements)
    assert summary.n_elements == mesh2.n_elements
    nsets = {c[1]["NSET"]: c for c in cards if c[0] == "NSET"}
    assert set(nsets) == {"COURSE_00_END0", "COURSE_00_END1", "COURSE_01_END0", "COURSE_01_END1"}
    for c in mesh2.courses:
        for k in range(2):
            ids = [int(v) for row in nsets[f"{c.name.upper()}_END{k}"][2] for v in row]
            assert sorted(ids) == sorted((c.cap_nodes[k] + 1).tolist())
    surfaces = {c[1]["NAME"]: c for c in cards if c[0] == "SURFACE"}
    assert set(surfaces) == {"C00_NEAR_C01", "C01_NEAR_C00"}
    for name, card in surfaces.items():
        assert card[1]["TYPE"] == "ELEMENT"
        lo, hi = ranges["COURSE_" + name[1:3]]
        assert card[2] and all(lo <= int(r[0]) <= hi and r[1] in ("S1", "S2", "S3", "S4") for r in card[2])
    # each contact face is on the surface of its course: its 3 corners are surface nodes
    c0 = mesh2.courses[0]
    surf0 = set(c0.surface_nodes.tolist())
    for r in surfaces["C00_NEAR_C01"][2]:
        el = c0.elements[int(r[0]) - 1]
        assert set(el[TET_FACES[int(r[1][1]) - 1]].tolist()) <= surf0
    pairs = [c for c in cards if c[0] == "CONTACT PAIR"]
    assert len(pairs) == 1
    assert pairs[0][1]["INTERACTION"] == "YARN_CONTACT"
    assert pairs[0][1]["TYPE"] == "SURFACE TO SURFACE"
    assert pairs[0][2] == [["C01_NEAR_C00", "C00_NEAR_C01"]]
    assert kw.count("SOLID SECTION") == 2
    for k in (
        "SURFACE INTERACTION",
        "SURFACE BEHAVIOR",
        "FRICTION",
        "MATERIAL",
        "ELASTIC",
        "STEP",
        "STATIC",
        "BOUNDARY",
        "NODE PRINT",
        "END STEP",
    ):
        assert k in kw, k
    behaviour = next(c for c in cards if c[0] == "SURFACE BEHAVIOR")
    assert behaviour[1]["PRESSURE-OVERCLOSURE"] == "LINEAR"
    assert float(behaviour[2][0][0]) == pytest.approx(summary.contact_stiffness)
    step = next(c for c in cards if c[0] == "STEP")
    assert "NLGEOM" not in step[1]
    bc = next(c for c in cards if c[0] == "BOUNDARY")[2]
    assert ["COURSE_00_END0", "1", "3"] in bc and ["COURSE_01_END1", "2", "2", "0.05"] in bc
    prints = [c for c in cards if c[0] == "NODE PRINT"]
    assert {p[1]["NSET"] for p in prints} == set(nsets)
    assert all(p[1]["TOTALS"] == "ONLY" and p[2] == [["RF"]] for p in prints)


def test_deck_explicit_pairs_and_no_step(mesh2, tmp_path):
    path = tmp_path / "model.inp"
    s = write_inp(
        mesh2,
        path,
        contact_pairs=[("course_01", "course_00")],
        load_case=NoStep(),
        contact=ContactSettings(friction=0.0, adjust=0.01),
    )
    assert s.contact_pairs == ((0, 1),)
    text = path.read_text()
    assert "*STEP" not in text and "*FRICTION" not in text
    assert "*CONTACT PAIR, INTERACTION=YARN_CONTACT, TYPE=SURFACE TO SURFACE, ADJUST=0.01" in text
    s = write_inp(mesh2, path, contact_pairs=[], load_case=NoStep())
    assert s.contact_pairs == () and "*CONTACT PAIR" not in path.read_text()


def test_orientations_follow_the_yarn(jersey_hexes, tmp_path):
    mat = TransverselyIsotropic()
    d = write_inp(jersey_hexes, tmp_path / "o.inp", contact_pairs=[], material=mat, load_case=NoStep())
    text = (tmp_path / "o.inp").read_text()
    slabs = sum(int(c.slab.max()) + 1 for c in jersey_hexes.courses)
    assert d.n_orientations == slabs == text.count("*ORIENTATION, NAME=")
    assert "*ELASTIC, TYPE=ENGINEERING CONSTANTS\n1000., 100., 100., 0.35, 0.35, 0.4, 50., 50.\n35.71428571" in text
    # Local axis 1 is the yarn tangent: orthonormal, tangent to the centreline.
    c = jersey_hexes.courses[0]
    f = c.frames
    np.testing.assert_allclose(np.einsum("mij,mkj->mik", f, f), np.broadcast_to(np.eye(3), f.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(f), 1.0, atol=1e-12)


def test_a_periodic_cell_takes_only_the_periodic_loads(jersey_cell, jersey_hexes, tmp_path) -> None:
    mesh = mesh_periodic_cell(jersey_cell.yarns, jersey_cell.box.box, R)

    with pytest.raises(ParameterError, match="do not combine with --periodic"):
        write_inp(mesh, tmp_path / "a.inp", contact_pairs=[], load_case=SmallStep())
    with pytest.raises(ParameterError, match="needs a periodic cell"):
        write_inp(jersey_hexes, tmp_path / "a.inp", contact_pairs=[], load_case=PeriodicStep(LoadName.STRAIN_XX, 0.01))
    assert not (tmp_path / "a.inp").exists()


def test_hexahedral_records_continue_on_a_second_line(jersey_hexes, tmp_path):
    """A 20-node record: its id and 15 nodes ending in a comma, then 5 nodes (16 entries a line at most)."""
    write_inp(jersey_hexes, tmp_path / "h.inp", contact_pairs=[], load_case=NoStep())
    text = (tmp_path / "h.inp").read_text()
    for c in jersey_hexes.courses:
        block = text.split(f"*ELEMENT, TYPE=C3D20R, ELSET={course_label(c.name)}\n")[1].splitlines()
        first, second = block[0].split(","), block[1].split(",")
        assert block[0].endswith(",") and len(first) == 17 and len(second) == 5
        ids = [int(v) for v in first[1:-1]] + [int(v) for v in second]
        assert ids == (c.elements[0] + 1).tolist()


def test_course_labels_are_abaqus_names():
    assert course_label("course_00") == "COURSE_00"
    assert course_label("course_00_from_above_p1") == "COURSE_00_FROM_ABOVE_P1"
    assert course_label("0 bad-name") == "C_0_BAD_NAME"
    assert len(course_label("x" * 100)) == 70


def test_bad_pairs_are_refused(jersey_hexes, mesh2, tmp_path):
    with pytest.raises(ParameterError, match="needs a tetrahedral mesh"):
        write_inp(jersey_hexes, tmp_path / "a.inp")
    with pytest.raises(ParameterError, match="two different courses"):
        write_inp(mesh2, tmp_path / "a.inp", contact_pairs=[(1, "course_01")])
    with pytest.raises(ParameterError, match="no course named 'course_07'"):
        write_inp(mesh2, tmp_path / "a.inp", contact_pairs=[(0, "course_07")])
    with pytest.raises(ParameterError, match="course index 5 out of range"):
        write_inp(mesh2, tmp_path / "a.inp", contact_pairs=[(0, 5)])
    with pytest.raises(ParameterError, match="fixed and the pulled course must differ"):
        write_inp(mesh2, tmp_path / "a.inp", contact_pairs=[], load_case=SmallStep(fixed_course=1))
    assert not (tmp_path / "a.inp").exists()


def test_the_load_decides_the_step_alone(mesh2, tmp_path):
    """Two courses, both held by the small step (no springs): its deck is the model's, then its step."""
    small = write_inp(mesh2, tmp_path / "s.inp", contact_pairs=[(0, 1)])
    none = write_inp(mesh2, tmp_path / "n.inp", contact_pairs=[(0, 1)], load_case=NoStep())
    s, n = (tmp_path / "s.inp").read_text(), (tmp_path / "n.inp").read_text()
    assert s.startswith(n) and s[len(n) :].startswith("*STEP, INC=200\n") and s.endswith("*END STEP\n")
    assert (small.load, none.load) == (LoadName.SMALL, LoadName.NONE)
    assert none.fixed_sets == none.pulled_sets == () and none.load_report == {}

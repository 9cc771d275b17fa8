"""Periodic cells' solids: the yarn in the cell box, its cut faces paired, the 3 x 3 tiling free of overlaps."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

import knitcad
from knitcad.cad import StepWriter, _occ, read_iges, read_step, validate_step_file, write_step
from knitcad.cad.periodic import FACE_MATCH
from knitcad.cli import main
from knitcad.geometry.periodic import Periods

R = knitcad.FabricParams().yarn_radius


@pytest.fixture(scope="module", params=["k", "kp"])
def model(request):
    m = knitcad.build(request.param, periodic=True)
    m.periodic_cell  # noqa: B018 (built once per module)
    return m


def test_pieces_hold_the_material_of_one_repeat(model) -> None:
    cell = model.periodic_cell
    for j, tube in enumerate(cell.courses):
        mine = [p.solid for p in cell.pieces if p.centreline.course == j]
        # Split, not approximated: the pieces' volumes add up to the tube's.
        assert sum(s.volume for s in mine) == pytest.approx(_occ.volume(tube.shape, 1e-6), rel=1e-6)
        length = sum(s.centreline_length for s in mine)
        assert length == pytest.approx(model.centrelines[j].length, rel=1e-9)
    for p in cell.pieces:
        s = p.solid
        assert _occ.is_valid(s.shape) and _occ.free_edge_count(s.shape) == 0
        assert abs(s.volume / (math.pi * R * R * s.centreline_length) - 1.0) < 2e-3
        lo, hi = _occ.bounding_box(s.shape)
        box = cell.box
        # Nothing outside the box in X and Y (beyond the boxes' own slack).
        assert lo[0] >= box.x0 - 1e-6 and hi[0] <= box.x0 + box.periods.x + 1e-6
        assert lo[1] >= box.y0 - 1e-6 and hi[1] <= box.y0 + box.periods.y + 1e-6


def test_every_cut_face_has_its_translate_opposite(model) -> None:
    cell = model.periodic_cell
    per = cell.periods
    faces = cell.faces
    assert len(faces) == 2 * len(cell.pieces)
    by_key = {(f.piece, f.face, tuple(np.round(f.centroid, 6))): f for f in faces}
    assert len(by_key) == len(faces)
    for f in faces:
        assert f.distance <= FACE_MATCH * R
        t = per.vector(1, 0) if f.face[0] == "x" else per.vector(0, 1)
        sign = 1.0 if f.face.endswith("0") else -1.0
        other = f.face[0] + ("1" if f.face.endswith("0") else "0")
        partner = [g for g in faces if g.piece == f.partner and g.face == other]
        assert any(np.linalg.norm(g.centroid - f.centroid - sign * t) < 1e-6 * R for g in partner)
        if f.face[0] == "x":
            # X cuts are the yarn's exact section: a disc of radius R on the plane, centred on the centreline.
            assert f.area == pytest.approx(math.pi * R * R, rel=1e-6)
            np.testing.assert_allclose(f.centroid, f.centre, atol=1e-6 * R)
            np.testing.assert_allclose(np.abs(f.tangent), [1.0, 0.0, 0.0], atol=1e-9)
        else:
            # Y cuts are oblique sections: an ellipse-like face of area pi R^2 / |dy/ds|.
            assert f.area == pytest.approx(math.pi * R * R / abs(f.tangent[1]), rel=2e-2)


def test_tiled_3x3_is_free_of_overlaps_and_contacts_touch(model) -> None:
    rep = model.interference()
    assert rep.passed, rep.failures
    tiled = model._tiled
    assert tiled is not None and tiled.passed
    g = tiled.measurements
    n, m = model.pattern.shape
    # Four contacts per stitch with the row below, but the patch's bottom row has none below.
    assert len(g.contacts) == 4 * (3 * n) * (3 * m - 1)
    assert g.max_contact_deviation <= 0.01 * R
    assert g.min_gap >= -1e-3 * R


def test_files_carry_one_named_solid_per_piece(model, tmp_path) -> None:
    names = [s.name for s in model.solids]
    step = model.write_step(tmp_path / "cell.step")
    got = read_step(step)
    assert [n for n, _ in got] == names
    for (_, shape), s in zip(got, model.solids):
        assert _occ.volume(shape, 1e-6) == pytest.approx(s.volume, rel=1e-6)
    assert len(read_iges(model.write_iges(tmp_path / "cell.iges"))) == len(names)
    doc = json.loads(model.write_yarns_json(tmp_path / "yarns.json").read_text())
    assert doc["format_version"] == 2
    assert doc["periodic"]["periods"] == {"x": model.yarns.periods.x, "y": model.yarns.periods.y}
    b = model.box.box
    assert doc["periodic"]["box"] == {"min": [b.x0, b.y0], "max": [b.x0 + b.periods.x, b.y0 + b.periods.y]}
    rep = model.report()
    assert rep["periodic"]["max_face_distance"] <= FACE_MATCH * R
    assert [p["name"] for p in rep["periodic"]["pieces"]] == names


def _periods(model, wale_spacing: float | None = None) -> Periods:
    p = model.pattern
    return Periods(p.n_cols * (wale_spacing or model.params.wale_spacing), p.n_rows * model.params.course_spacing)


def test_a_written_cell_passes_the_file_check_of_a_cell(model, tmp_path, capsys) -> None:
    """``knitcad check --periodic``: from the file alone, the box, every cut face paired, no overlaps."""
    step = model.write_step(tmp_path / "cell.step")
    capsys.readouterr()
    assert main(["check", str(step), "--pattern", model.pattern.to_string(), "--periodic", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["passed"] and rep["periods"] == _periods(model).as_dict()
    # Each piece is cut at both its ends, each cut face paired with its translate (as the build measured).
    assert rep["cut_faces"] == 2 * len(model.solids)
    assert rep["max_face_distance"] <= FACE_MATCH * R
    assert [s["name"] for s in rep["solids"]] == [s.name for s in model.solids]
    # The box from the file's cut planes is the build's, to the STEP file's printed digits.
    b = model.box.box
    np.testing.assert_allclose(rep["box"]["min"], [b.x0, b.y0], atol=1e-9)
    # The same file is no fabric of one solid per course.
    assert not validate_step_file(step, model.pattern.n_rows, radius=R).passed


def test_the_file_check_of_a_cell_names_what_is_wrong(model, tmp_path) -> None:
    """A piece moved 0.01 mm, or the wrong wale spacing given: the check fails and says which."""
    solids = list(model.solids)
    moved = dataclasses.replace(solids[0], shape=_occ.translated(solids[0].shape, np.array([0.0, 0.0, 0.01])))
    step = write_step([moved, *solids[1:]], tmp_path / "moved.step", writer=StepWriter.OCCT)
    rep = validate_step_file(step, model.pattern.n_rows, radius=R, periods=_periods(model))
    assert not rep.passed and rep.pairs_skipped
    assert any(f.startswith(f"{solids[0].name}: its cut face on") and "0 partners" in f for f in rep.failures)
    good = model.write_step(tmp_path / "cell.step")
    wrong = validate_step_file(good, model.pattern.n_rows, radius=R, periods=_periods(model, 21.0))
    assert not wrong.passed and "--wale-spacing" in wrong.failures[0]
    assert main(["check", str(good), "-p", model.pattern.to_string(), "--periodic", "-W", "21", "-q"]) == 1


@pytest.mark.slow
@pytest.mark.parametrize("spec", ["kk;kk", "seed:2x2", "paper"])
def test_acceptance_cells_tile(spec) -> None:
    """The rest of the acceptance set: faces paired, the 3 x 3 tiling free of overlaps, its contacts at the gap."""
    m = knitcad.build(spec, periodic=True)
    cell = m.periodic_cell
    assert cell.max_face_distance <= FACE_MATCH * R
    assert len(cell.faces) == 2 * len(cell.pieces)
    rep = m.interference()
    assert rep.passed, rep.failures
    n, rows = m.pattern.shape
    assert len(m._tiled.measurements.contacts) == 4 * (3 * n) * (3 * rows - 1)  # type: ignore[union-attr]

"""STEP/IGES export and read-back, atomic writes, clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from knitcad.cad import (
    StepWriter,
    YarnSolid,
    _occ,
    iges_entity_counts,
    iges_spline_degrees,
    make_yarn_solids,
    read_iges,
    read_step,
    write_iges,
    write_step,
)
from knitcad.cad.solids import CHECK_EPS
from knitcad.errors import CadError
from knitcad.params import FabricParams, Tolerances

R = FabricParams().yarn_radius


TOL = Tolerances()


@pytest.fixture(scope="module")
def solids(synth) -> list[YarnSolid]:
    a, b = synth.crossing_courses(2 * R + 0.005)
    return make_yarn_solids([a, b], R)


@pytest.mark.parametrize("writer", list(StepWriter))
def test_step_round_trip(solids: list[YarnSolid], tmp_path: Path, writer: StepWriter) -> None:
    out = write_step(solids, tmp_path / "fabric.step", writer=writer)
    assert out == tmp_path / "fabric.step"
    text = out.read_text(errors="replace")
    assert text.startswith("ISO-10303-21")
    assert "AUTOMOTIVE_DESIGN" in text  # AP214 schema name
    assert "PRODUCT('course_00'" in text and "PRODUCT('course_01'" in text
    assert "COLOUR_RGB" in text
    back = read_step(out)
    assert [n for n, _ in back] == ["course_00", "course_01"]
    for (_, shape), s in zip(back, solids, strict=True):
        assert shape.ShapeType().name == "TopAbs_SOLID"
        assert _occ.is_valid(shape)
        assert _occ.free_edge_count(shape) == 0
        # One face per Bezier segment and the two caps, as written.
        assert len(_occ.faces(shape)) == len(s.tube.patches) + 2
        # The poles in decimal text (7 decimals: 5e-8 mm): the volume, at the
        # same integration accuracy, survives to 1e-6 relative.
        assert _occ.volume(shape, CHECK_EPS) == pytest.approx(s.volume, rel=TOL.roundtrip_volume)
    # No temporary file left behind.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fabric.step"]


def test_direct_step_is_the_smaller_file(solids: list[YarnSolid], tmp_path: Path) -> None:
    # The same B-reps; each distinct pole written once, 7 decimals.
    direct = write_step(solids, tmp_path / "direct.step").stat().st_size
    occt = write_step(solids, tmp_path / "occt.step", writer=StepWriter.OCCT).stat().st_size
    assert direct < 0.75 * occt


def test_direct_step_needs_tubes(synth, tmp_path: Path) -> None:
    from knitcad.cad import SolidMethod, make_yarn_solid

    pipe = make_yarn_solid(synth.wavy_course(), R, method=SolidMethod.PIPE_SHELL)
    with pytest.raises(CadError, match="StepWriter.OCCT"):
        write_step([pipe], tmp_path / "p.step")
    assert read_step(write_step([pipe], tmp_path / "p.step", writer=StepWriter.OCCT))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.step"]


def test_iges_round_trip(solids: list[YarnSolid], tmp_path: Path) -> None:
    out = write_iges(solids, tmp_path / "fabric.igs")
    counts = iges_entity_counts(out)
    assert counts.get(186) == len(solids)  # one MSBO solid per course
    assert counts.get(514) == len(solids)  # one closed shell each
    assert counts.get(128, 0) >= 32 * len(solids)  # tube walls as rational B-spline surfaces
    # Every NURBS entity is cubic: curves (126) of degree 3, surfaces (128) 3 x 3.
    degrees = iges_spline_degrees(out)
    assert set(degrees) == {(126, 3), (128, 3, 3)}, degrees
    assert degrees[(128, 3, 3)] == counts[128]
    back = read_iges(out)
    assert len(back) == len(solids)
    # The file holds the checked solids themselves.
    for shape, s in zip(back, solids, strict=True):
        assert _occ.is_valid(shape)
        assert _occ.free_edge_count(shape) == 0
        assert _occ.volume(shape, CHECK_EPS) == pytest.approx(s.volume, rel=TOL.roundtrip_volume)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fabric.igs"]


def test_colours_and_overwrite(solids: list[YarnSolid], tmp_path: Path) -> None:
    target = tmp_path / "x.step"
    target.write_text("old")
    write_step(solids, target, colors=[(1.0, 0.0, 0.0), (0.0, 0.0, 1.0)])
    assert target.read_text(errors="replace").startswith("ISO-10303-21")
    with pytest.raises(CadError, match="colours"):
        write_step(solids, tmp_path / "y.step", colors=[(1.0, 0.0, 0.0)])
    assert not (tmp_path / "y.step").exists()


def test_failed_write_leaves_no_file(solids: list[YarnSolid], tmp_path: Path) -> None:
    with pytest.raises(CadError, match="does not exist"):
        write_step(solids, tmp_path / "missing" / "f.step")
    with pytest.raises(CadError, match="duplicate"):
        write_iges([solids[0], solids[0]], tmp_path / "f.igs")
    with pytest.raises(CadError, match="no solids"):
        write_step([], tmp_path / "f.step")
    assert list(tmp_path.iterdir()) == []


def test_read_errors(tmp_path: Path) -> None:
    junk = tmp_path / "junk.step"
    junk.write_text("this is not a step file\n")
    with pytest.raises(CadError, match="not a STEP file"):
        read_step(junk)
    with pytest.raises(CadError, match="not an IGES file"):
        read_iges(junk)
    with pytest.raises(CadError, match="no such file"):
        read_step(tmp_path / "absent.step")
    empty = tmp_path / "empty.igs"
    empty.write_bytes(b"")
    with pytest.raises(CadError, match="empty"):
        read_iges(empty)
    truncated = tmp_path / "trunc.step"
    truncated.write_text("ISO-10303-21;\nHEADER;\n")
    with pytest.raises(CadError):
        read_step(truncated)

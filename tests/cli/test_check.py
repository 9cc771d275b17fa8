"""``knitcad check``: a built STEP file passes; wrong counts, missing, foreign and truncated files fail in one line."""

from __future__ import annotations

import re

import pytest

from knitcad.cli import main


def test_check_built_step_passes(built, capsys):
    code = main(["check", str(built.out / "fabric.step"), "--pattern", "paper"])
    out, err = capsys.readouterr()
    assert code == 0, err
    for j in range(4):
        assert f"course_{j:02d}" in out
    assert "common volume" in out
    assert "result: passed" in out
    assert "knitcad: error" not in err


def test_check_wrong_solid_count_fails(built, capsys, error_line):
    code = main(["check", str(built.out / "fabric.step"), "--pattern", "kp;pk;kp", "--quiet"])
    out, err = capsys.readouterr()
    assert code == 1
    line = error_line(err)
    assert "4 solids" in line and "3 courses" in line


def test_check_missing_file(tmp_path, capsys, error_line):
    assert main(["check", str(tmp_path / "nope.step"), "--pattern", "paper"]) == 2
    assert "no such file" in error_line(capsys.readouterr().err)


def test_check_not_a_step_file(tmp_path, capsys, error_line):
    p = tmp_path / "text.step"
    p.write_text("this is not STEP\n")
    assert main(["check", str(p), "--pattern", "paper"]) == 2
    assert "not a STEP file" in error_line(capsys.readouterr().err)


def test_check_needs_pattern(tmp_path, capsys, error_line):
    p = tmp_path / "x.step"
    p.write_text("ISO-10303-21;\n")
    assert main(["check", str(p)]) == 2
    assert "--pattern" in error_line(capsys.readouterr().err)


def test_check_truncated_step(tmp_path, capsys, error_line):
    p = tmp_path / "trunc.step"
    p.write_text("ISO-10303-21;\nHEADER;\n")
    code = main(["check", str(p), "--pattern", "paper", "--quiet"])
    assert code == 2
    error_line(capsys.readouterr().err)


@pytest.mark.parametrize(
    ("argv", "words"),
    [
        (["--pattern", "jersey:4x4"], "its head lies in front"),
        (["--pattern", "pkpp;pppk;pkpp;kpkp"], "the file holds another pattern"),
        (["--pattern", "paper", "-R", "0.6"], "end caps are of radius 0.75 mm, not --yarn-radius 0.6"),
        (["--pattern", "paper", "-W", "20"], "end at x = 0 and 80"),
        (["--pattern", "paper", "-C", "13"], "at --course-spacing 13 is at y = 13"),
        (["--pattern", "kpkpk;pkpkp;kpkpk;pkpkp"], "the pattern's 5 columns"),
    ],
    ids=["other-pattern", "rows-swapped", "radius", "wale-spacing", "course-spacing", "width"],
)
def test_check_names_a_file_of_other_pattern_or_parameters(built, argv, words, capsys, error_line) -> None:
    """Before: only the course count was compared (a 2 x 2 kp;pk file passed as kk;kk, and with -R 0.5)."""
    assert main(["check", str(built.out / "fabric.step"), *argv, "--quiet"]) == 1
    line = error_line(capsys.readouterr().err)
    assert words in line, line


def test_a_file_of_other_parameters_is_not_interference_checked(built) -> None:
    """The booleans judge a fabric's claims; with the wrong ones given they wait (and say so)."""
    from knitcad.cad.step_validation import validate_step_file
    from knitcad.knit.pattern import resolve_pattern
    from knitcad.params import FabricParams

    pattern = resolve_pattern("paper")
    rep = validate_step_file(
        built.out / "fabric.step", pattern.n_rows, radius=0.6, pattern=pattern, params=FabricParams(yarn_radius=0.6)
    )
    assert not rep.passed and rep.pairs_skipped and rep.pairs == ()
    assert any("not those of the pattern and parameters given" in n for n in rep.notes), rep.notes
    assert all("radius 0.75 mm" in f for f in rep.failures), rep.failures


def _named_step(shape, path) -> None:
    """``shape`` (a TopoDS_Shape) written as STEP with its product named course_00, as knitcad names a course."""
    from OCP.STEPControl import STEPControl_AsIs, STEPControl_Writer

    writer = STEPControl_Writer()
    writer.Transfer(shape, STEPControl_AsIs)
    writer.Write(str(path))
    text = path.read_text()
    names = set(re.findall(r"PRODUCT\('([^']*)'", text))
    assert len(names) == 1, names
    path.write_text(text.replace(f"'{names.pop()}'", "'course_00'"))


def test_check_compares_a_solid_that_is_no_tube_and_says_so(tmp_path, capsys, error_line) -> None:
    """A valid closed solid that is not a yarn (a sphere) fails the comparison, by name, in one line."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeSphere

    path = tmp_path / "sphere.step"
    _named_step(BRepPrimAPI_MakeSphere(3.0).Shape(), path)
    assert main(["check", str(path), "--pattern", "k", "--quiet"]) == 1
    line = error_line(capsys.readouterr().err)
    assert "course_00: 0 planar faces normal to X, not the two end caps of a course" in line, line


def test_a_kernel_failure_in_the_comparison_is_a_failed_check(tmp_path, monkeypatch, capsys, error_line) -> None:
    """The kernel failing to cut a solid is a failure of the check (exit 1, named), not an internal error."""
    import knitcad
    from knitcad.cad import _occ
    from knitcad.errors import CadError

    step = knitcad.build("kp").write_step(tmp_path / "kp.step")  # one course: no pair to intersect

    def fail(*_args: object) -> None:
        raise CadError("plane section failed")

    monkeypatch.setattr(_occ, "section_centre", fail)
    assert main(["check", str(step), "--pattern", "kp", "--quiet"]) == 1
    line = error_line(capsys.readouterr().err)
    assert "cannot compare the solids with pattern" in line and "plane section failed" in line, line

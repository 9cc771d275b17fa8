"""``knitcad check``: a built STEP file passes; wrong counts, missing, foreign and truncated files fail in one line."""

from __future__ import annotations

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

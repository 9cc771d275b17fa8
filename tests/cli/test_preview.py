"""``knitcad preview``: the centrelines only (no CAD), and a bad output folder."""

from __future__ import annotations

from knitcad.cli import main


def test_preview_only_centrelines(built, tmp_path, capsys):
    target = tmp_path / "p.png"
    code = main(["preview", "--out", str(target), "--quiet"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert target.stat().st_size > 0
    assert out == "" and err == ""
    assert [p.name for p in tmp_path.iterdir()] == ["p.png"]


# bad input: fast, no optimization, nothing written


def test_preview_bad_out_dir(tmp_path, capsys, error_line, files_under):
    assert main(["preview", "--out", str(tmp_path / "missing" / "p.png")]) == 2
    error_line(capsys.readouterr().err)
    assert files_under(tmp_path) == []

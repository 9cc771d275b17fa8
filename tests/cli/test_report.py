"""``knitcad report``: the summary of a report.json, and files that are not reports."""

from __future__ import annotations

from knitcad.cli import main


def test_report_summary(built, capsys):
    code = main(["report", str(built.out / "report.json")])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "pattern: pppk;ppkp;pkpp;kpkp" in out
    assert "Munden constants" in out and "Kc" in out
    assert "interference: passed" in out
    assert "course_03" in out
    assert "timings" in out


def test_report_not_json(tmp_path, capsys, error_line):
    p = tmp_path / "r.json"
    p.write_text("{nope")
    assert main(["report", str(p)]) == 2
    error_line(capsys.readouterr().err)

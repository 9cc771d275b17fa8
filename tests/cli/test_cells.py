"""``knitcad cells``: the eight unit cells, as rows and as JSON."""

from __future__ import annotations

import json

from knitcad.cli import main


def test_cells_prints_eight_rows(built, capsys):
    code = main(["cells"])
    out, err = capsys.readouterr()
    assert code == 0, err
    lines = out.splitlines()
    sep = next(k for k, ln in enumerate(lines) if set(ln.replace(" ", "")) == {"-"})
    rows = [ln for ln in lines[sep + 1 :] if ln.strip()]
    assert len(rows) == 8, out
    assert "from cache" in out


def test_cells_json(built, capsys):
    assert main(["cells", "--json", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["from_cache"] is True
    assert len(data["cells"]) == 8
    for s in data["cells"]:
        assert {
            "context",
            "energy",
            "iterations",
            "converged",
            "min_gap",
            "contact_gaps",
            "min_curvature_radius",
            "lengths",
        } <= set(s)

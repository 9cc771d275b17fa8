"""``knitcad build PATTERN --periodic``: the cell's files, its report block, and json-only without the CAD kernel."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from knitcad.cli import main
from knitcad.io.report import read_report


def test_build_periodic_writes_the_cell(tmp_path: Path, capsys) -> None:
    out = tmp_path / "cell"
    assert main(["build", "k", "--periodic", "--out", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "fabric.iges", "fabric.step", "preview.png", "report.json", "yarns.json",
    ]  # fmt: skip
    rep = read_report(out / "report.json")
    per = rep["periodic"]
    assert per["periods"] == {"x": 21.2, "y": 12.8}
    assert per["tiled_3x3"]["passed"] and rep["interference"]["passed"]
    assert per["max_face_distance"] <= 1e-6 * 0.75
    names = [p["name"] for p in per["pieces"]]
    assert "course_00_from_above" in names and any(n.startswith("course_00_from_below") for n in names)
    assert json.loads((out / "yarns.json").read_text())["periodic"]["box"]["min"][0] == 10.6
    assert rep["status"] == "ok"


def test_build_periodic_json_only_needs_no_cad_kernel(tmp_path: Path) -> None:
    out = tmp_path / "json"
    code = (
        "import sys\nfrom knitcad.cli import main\n"
        f"rc = main(['build', 'kp', '--periodic', '--out', {str(out)!r}, '--formats', 'json', '--no-check', '--quiet'])\n"
        "assert rc == 0, rc\nassert 'OCP' not in sys.modules\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=600)
    doc = json.loads((out / "yarns.json").read_text())
    assert doc["format_version"] == 2 and doc["periodic"]["periods"]["x"] == 2 * 21.2
    assert len(doc["courses"]) == 1 and len(doc["courses"][0]["bezier_segments"]) == 32


def test_a_periodic_cell_is_not_meshed_with_free_edge_loads(tmp_path: Path) -> None:
    import pytest

    import knitcad

    cell = knitcad.build("jersey:1x1", periodic=True)
    out = tmp_path / "fea"
    with pytest.raises(knitcad.ParameterError, match="do not combine with --periodic"):
        cell.mesh(out, load="tension-course")
    assert not out.exists()
    free = knitcad.build("jersey:1x1")
    with pytest.raises(knitcad.ParameterError, match="needs a periodic cell"):
        free.mesh(out, load="strain-xx")
    assert not out.exists()


def test_mesh_periodic_writes_the_deck_and_its_pairs(tmp_path: Path, capsys) -> None:
    out = tmp_path / "cell"
    assert main(["mesh", "jersey:1x1", "--periodic", "--load", "strain-yy", "--strain", "0.02", "--out", str(out),
                 "--quiet"]) == 0  # fmt: skip
    assert sorted(p.name for p in out.iterdir()) == ["fabric.inp", "mesh.vtu", "report.json"]
    rep = read_report(out / "report.json")
    mesh = rep["mesh"]
    assert mesh["load"] == "strain-yy" and mesh["strain"] == 0.02
    assert mesh["periodic"]["max_mismatch"] <= 1e-9
    assert mesh["prescribed"]["REF_Y.u2"] == 0.02 * 12.8
    assert mesh["periodic"]["x_pairs"] > 0 and mesh["periodic"]["y_pairs"] > 0
    deck = (out / "fabric.inp").read_text()
    n_pairs = mesh["periodic"]["x_pairs"] + mesh["periodic"]["y_pairs"]
    assert deck.count("*EQUATION") == 3 * n_pairs
    assert "*NSET, NSET=REF_X" in deck and "REF_Y, 2, 2, 0.256" in deck


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--periodic", "--load", "tension-course"], "does not combine with --periodic"),
        (["--load", "strain-xx"], "add --periodic"),
        (["--periodic", "--elements", "tet"], "hexahedra only"),
    ],
)
def test_mesh_periodic_bad_combinations_exit_2(tmp_path: Path, capsys, argv: list[str], message: str) -> None:
    out = tmp_path / "bad"
    assert main(["mesh", "k", *argv, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()

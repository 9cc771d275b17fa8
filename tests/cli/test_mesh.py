"""``knitcad mesh``: options refused with exit 2 before anything is built, the deck and its report, a run cut short."""

from __future__ import annotations

import json

import pytest

from knitcad.cli import main


@pytest.mark.parametrize(
    "bad",
    [
        ["--element-size", "-1"],
        ["--element-size", "0"],
        ["--element-size", "nan"],
        ["--around", "6"],
        ["--around", "10"],
        ["--strain", "0"],
        ["--strain", "-0.01"],
        ["--strain", "nan"],
        ["--friction", "-0.1"],
        ["--friction", "nan"],
        ["--youngs-modulus", "0"],
        ["--poisson-ratio", "0.5"],
        ["--axial-modulus", "-5"],
        ["--element-type", "C3D10"],
        ["--elements", "tet", "--element-type", "C3D8I"],
        ["--run-ccx", "--load", "none"],
        ["--order", "2"],
    ],
)
def test_mesh_bad_options(bad, tmp_path, capsys, error_line):
    out = tmp_path / "m"
    assert main(["mesh", "--out", str(out), *bad]) == 2
    line = error_line(capsys.readouterr().err)
    assert bad[0] in line or "element type" in line, line
    assert not out.exists()


def test_mesh_run_ccx_with_load_none_says_why(tmp_path, capsys, error_line):
    assert main(["mesh", "jersey:2x2", "--out", str(tmp_path / "m"), "--run-ccx", "--load", "none"]) == 2
    assert "nothing to solve" in error_line(capsys.readouterr().err)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--load", "strain-yy"], "--load strain-yy is a periodic cell's load case: add --periodic"),
        (["--periodic", "--load", "small"], "--load small does not combine with --periodic: a periodic cell takes "
                                            "strain-xx, strain-yy, strain-xy or none"),
        (["--periodic", "--elements", "tet"], "--periodic meshes hexahedra only: drop --elements tet"),
    ],
)  # fmt: skip
def test_mesh_load_and_fabric_kind_words(argv, message, tmp_path, capsys, error_line):
    """The command line's words of the one load rule (knitcad.loads.check_load), exit 2, nothing written."""
    out = tmp_path / "m"
    assert main(["mesh", "k", *argv, "--out", str(out)]) == 2
    assert error_line(capsys.readouterr().err) == f"knitcad: error: {message}"
    assert not out.exists()


def test_mesh_load_choices_are_the_deck_loads(capsys):
    assert main(["mesh", "--help"]) == 0
    text = "".join(capsys.readouterr().out.split())  # argparse wraps at the terminal's width
    assert "--load{small,tension-course,tension-wale,none,strain-xx,strain-yy,strain-xy}" in text


# --------------------------------------------------------------------------
# the deck (a second build; the CalculiX run is cut short on purpose)
# --------------------------------------------------------------------------


@pytest.mark.slow
def test_mesh_writes_deck_and_quality(built, tmp_path, capsys, error_line):
    import shutil

    out = tmp_path / "m"
    have_ccx = shutil.which("ccx") is not None
    # The full 4-course contact problem takes CalculiX many minutes; a 3 s
    # timeout exercises the failure path instead: exit 1, one error line, and
    # the complete mesh and deck kept for a rerun.
    extra = ["--run-ccx", "--ccx-timeout", "3"] if have_ccx else []
    code = main(["mesh", "--out", str(out), "--quiet", *extra])
    o, e = capsys.readouterr()
    names = {p.name for p in out.iterdir()}
    # A failed run keeps the report, the deck (which holds the mesh), mesh.vtu and the
    # solver's output; a finished one everything. Hexahedra need no fabric.step.
    assert {"fabric.inp", "report.json", "mesh.vtu"} <= names
    assert "fabric.step" not in names
    assert not [n for n in names if n.startswith(".")]
    rep = json.loads((out / "report.json").read_text())
    mesh = rep["mesh"]
    assert mesh["element_type"] == "C3D20R" and mesh["n_elements"] > 0
    assert 0.5 < mesh["min_scaled_jacobian"] <= 1.0 and 1.0 <= mesh["max_aspect_ratio"] < 10
    assert len(mesh["courses"]) == 4 and all(c["max_aspect_ratio"] >= 1 for c in mesh["courses"])
    assert "*ELEMENT, TYPE=C3D20R" in (out / "fabric.inp").read_text()
    if have_ccx:
        assert code == 1
        assert "CalculiX timed out" in error_line(e)
        assert rep["calculix"]["passed"] is False
    else:
        assert code == 0 and e == ""

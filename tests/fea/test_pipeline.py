"""The mesh stage end to end (knitcad.fea.pipeline.mesh_fabric, through FabricModel.mesh): options, files, report.

The load cases' own runs are in tests/fea/loadcases/; here what the pipeline
does whatever the load: one MeshOptions with overrides, the load refused
before anything is written, the report's mesh section, a run stopped early.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import knitcad
from knitcad.cli import main
from knitcad.errors import ParameterError
from knitcad.fea.calculix import run_calculix
from knitcad.fea.options import MeshOptions
from knitcad.fea.pipeline import SolveStopped, mesh_fabric
from knitcad.loads import LoadName


def test_options_and_overrides_are_one_choice(jersey, tmp_path):
    """FabricModel.mesh(out, options, **overrides): the overrides replace fields of the options, nothing else."""
    base = MeshOptions(element_type="C3D8", around=12)
    run = jersey.mesh(tmp_path / "a", base, load="none")
    assert run.options == MeshOptions(element_type="C3D8", around=12, load=LoadName.NONE)
    assert run.mesh.element_type == "C3D8" and run.mesh.settings.around == 12 and run.deck.load is LoadName.NONE
    # The old keyword arguments are the overrides (material=None is the default material).
    old = jersey.mesh(tmp_path / "b", element_type="C3D8", around=12, load="none", material=None)
    assert old.options == run.options
    assert (tmp_path / "a" / "fabric.inp").read_text() == (tmp_path / "b" / "fabric.inp").read_text()
    with pytest.raises(TypeError, match="'elemnt_size'.*the options are the fields of MeshOptions"):
        jersey.mesh(tmp_path / "c", elemnt_size=0.5)
    assert not (tmp_path / "c").exists()


def test_the_load_is_checked_before_anything_is_written(jersey, jersey_cell, tmp_path):
    with pytest.raises(ParameterError, match="needs a periodic cell: build the fabric with periodic=True"):
        jersey.mesh(tmp_path / "a", load="strain-yy")
    with pytest.raises(ParameterError, match="do not combine with --periodic"):
        jersey_cell.mesh(tmp_path / "b", load="tension-wale")
    with pytest.raises(ParameterError, match="load must be one of small, .*strain-xy, got 'free'"):
        jersey.mesh(tmp_path / "c", load="free")
    p = jersey.params
    with pytest.raises(ParameterError, match="needs a periodic cell"):
        mesh_fabric(tmp_path / "d", jersey.centrelines, p, contact_pairs=[], n_wales=2, n_courses=2,
                    options=MeshOptions(load="strain-xx"))  # fmt: skip
    assert not any((tmp_path / d).exists() for d in "abcd")


def test_the_mesh_section_says_what_was_written(jersey, jersey_cell, tmp_path):
    """report.json's mesh section: the mesh, the contacts, and the load case's own items."""
    tension = jersey.mesh(tmp_path / "t", load="tension-wale", strain=0.02).mesh_section()
    assert tension["load"] == "tension-wale" and tension["strain"] == 0.02
    assert tension["element_type"] == "C3D20R" and tension["around"] == 8 and tension["inp"] == "fabric.inp"
    assert len(tension["grip_nodes"]) == 2 and min(tension["grip_nodes"]) > 0
    small = jersey.mesh(tmp_path / "s").mesh_section()
    assert small["load"] == "small" and "strain" not in small and "grip_nodes" not in small
    assert small["contact_pairs"] == tension["contact_pairs"] and small["contact_pairs"]
    cell = jersey_cell.mesh(tmp_path / "c", load="strain-xy", strain=0.001).mesh_section()
    assert cell["load"] == "strain-xy" and cell["courses_are"] == "pieces of the periodic cell"
    assert set(cell["periodic"]["nodes"]) == {"REF_X", "REF_Y", "PBC_FIX"}
    assert cell["prescribed"]["REF_Y.u1"] == pytest.approx(0.001 * jersey_cell.yarns.periods.y)
    default = jersey_cell.mesh(tmp_path / "d").mesh_section()
    assert default["load"] == "strain-xx"  # a periodic cell's default load


@pytest.mark.slow
def test_fabric_deck_runs_in_calculix(ccx, tmp_path):
    """A real fabric through the tetrahedral chain: STEP -> gmsh tets -> deck -> CalculiX, in equilibrium."""
    f = knitcad.build("kk;kk")
    R = f.params.yarn_radius
    run = f.mesh(tmp_path, elements="tet", element_size=R)  # R / 2 took 155 s of CalculiX for the same balance
    mesh, deck = run.mesh, run.deck
    # One element set per course, two end-cap node sets per course.
    assert len(mesh.courses) == 2
    for c in mesh.courses:
        assert c.elements.shape[0] > 100
        assert len(c.cap_nodes) == 2 and all(len(n) > 0 for n in c.cap_nodes)
    # Linear tets are straight-sided: scaled Jacobian 1 unless inverted.
    assert mesh.min_scaled_jacobian > 0.0
    text = (tmp_path / "fabric.inp").read_text()
    assert text.count("*CONTACT PAIR") >= 1
    assert "ELSET=COURSE_00" in text.upper() and "ELSET=COURSE_01" in text.upper()
    res = run_calculix(tmp_path / "fabric.inp", tmp_path / "ccx", timeout=900)
    assert set(deck.fixed_sets) == {"COURSE_00_END0", "COURSE_00_END1"}
    assert set(deck.pulled_sets) == {"COURSE_01_END0", "COURSE_01_END1"}
    fixed = res.reaction(*deck.fixed_sets)
    pulled = res.reaction(*deck.pulled_sets)
    assert np.all(np.isfinite(fixed)) and np.all(np.isfinite(pulled))
    # The top course is pulled in +Y: its grips hold it back with a force
    # along +Y on the structure's side, the bottom grips with one along -Y,
    # and, the yarns being held only there, the two balance.
    assert pulled[1] > 0.0 and fixed[1] < 0.0
    assert abs(pulled[1] + fixed[1]) <= 1e-3 * abs(pulled[1])


@pytest.mark.slow
def test_stopped_run_keeps_its_curve(ccx, jersey, tmp_path, capsys):
    """A run cut short by its timeout: exit 1, a message saying where it stopped, the curve so far kept."""
    out = tmp_path / "m"
    code = main(
        [
            "mesh",
            "jersey:2x2",
            "--out",
            str(out),
            "--quiet",
            "--load",
            "tension-course",
            "--run-ccx",
            "--ccx-timeout",
            "25",
        ]
    )
    err = capsys.readouterr().err
    assert code == 1
    assert "CalculiX timed out" in err and "converged increments" in err and "strain" in err
    names = {p.name for p in out.iterdir()}
    assert {"report.json", "fabric.inp", "curve.csv", "curve.png", "mesh.vtu"} <= names
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "failed" and rep["calculix"]["passed"] is False
    curve = rep["calculix"]["curve"]
    assert curve["strain"][0] == 0 and curve["strain_reached"] < 0.01
    # The .dat may lag the .sta by the increment the kill interrupted.
    assert rep["calculix"]["increments"] - 1 <= len(curve["force_N"]) - 1 <= rep["calculix"]["increments"]
    assert all(math.isfinite(v) for v in curve["force_N"])
    with pytest.raises(SolveStopped) as info:
        jersey.mesh(tmp_path / "api", load="tension-course", run_ccx=True, ccx_timeout=5)
    assert info.value.run.curve is not None and not info.value.run.completed

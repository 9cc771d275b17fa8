"""A periodic cell's macroscopic strains: the reference freedoms each prescribes, its curve, through CalculiX."""

from __future__ import annotations

import csv

import numpy as np
import pytest

import knitcad
from knitcad.cli import main
from knitcad.errors import ParameterError
from knitcad.fea.curve import ForceStrainCurve
from knitcad.fea.deck import write_inp
from knitcad.fea.loadcases import PeriodicStep
from knitcad.fea.loadcases.strain import LOST_CONTACT_STRAIN, sane_part
from knitcad.fea.periodic import mesh_periodic_cell
from knitcad.io.report import read_report
from knitcad.loads import LoadName
from knitcad.params import FabricParams

R = FabricParams().yarn_radius


FAST = (0.5, 1.0, 1e-8, 0.5)


BALANCE = 1e-4


@pytest.mark.parametrize(
    ("load", "prescribed"),
    [
        (LoadName.STRAIN_XX, {("REF_X", 1): 0.01 * 21.2, ("REF_X", 2): 0.0, ("REF_X", 3): 0.0, ("REF_Y", 3): 0.0}),
        (LoadName.STRAIN_YY, {("REF_Y", 2): 0.01 * 12.8, ("REF_Y", 3): 0.0, ("REF_X", 2): 0.0, ("REF_X", 3): 0.0}),
        (
            LoadName.STRAIN_XY,
            {("REF_X", 1): 0.0, ("REF_X", 2): 0.0, ("REF_X", 3): 0.0, ("REF_Y", 1): 0.01 * 12.8, ("REF_Y", 2): 0.0,
             ("REF_Y", 3): 0.0},
        ),
    ],
)  # fmt: skip
def test_each_load_case_prescribes_its_reference_freedoms(jersey_cell, load: LoadName, prescribed: dict) -> None:
    step = PeriodicStep(load, 0.01)
    got = step.prescribed(jersey_cell.yarns.periods)
    assert got.keys() == prescribed.keys()
    for k, v in prescribed.items():
        assert got[k] == pytest.approx(v, rel=1e-12)


def test_a_periodic_step_takes_only_the_strains():
    with pytest.raises(ParameterError, match="a periodic step needs strain-xx, strain-yy or strain-xy, got 'small'"):
        PeriodicStep(LoadName.SMALL, 0.01)
    with pytest.raises(ParameterError, match="strain must be a positive number"):
        PeriodicStep(LoadName.STRAIN_XX, 0.0)
    step = PeriodicStep("strain-yy", 0.01)
    assert step.load is LoadName.STRAIN_YY and step.component == "yy"
    assert step.stress_component == ("PBC_Y1", 1, "x") and step.free_components == (("PBC_X1", 0), ("PBC_Y1", 0))
    assert step.plot_labels == (
        "macroscopic strain yy (%)",
        "reference-node reaction (N)",
        "macroscopic stress N_yy (N/mm)",
    )
    assert step.csv_header == "strain,reaction_force_N,stress_N_per_mm"
    assert step.plot_title("knitcad k", "C3D20R") == "knitcad k, periodic cell: strain-yy, C3D20R"


def test_the_step_prints_the_reference_nodes_and_the_dependent_sets(jersey_cell, tmp_path):
    mesh = mesh_periodic_cell(jersey_cell.yarns, jersey_cell.box.box, R)
    d = write_inp(mesh, tmp_path / "c.inp", contact_pairs=[], load_case=PeriodicStep(LoadName.STRAIN_XY, 0.002))
    step = (tmp_path / "c.inp").read_text().split("*STEP")[1]
    py = jersey_cell.yarns.periods.y
    assert step.startswith(", NLGEOM, INC=1000\n*STATIC\n0.05, 1., 1.e-07, 0.1\n*BOUNDARY\nPBC_FIX, 1, 3\n")
    assert "REF_X, 1, 1\nREF_X, 2, 2\nREF_X, 3, 3\nREF_Y, 1, 1, " in step and "REF_Y, 2, 2\nREF_Y, 3, 3\n" in step
    assert "*NODE PRINT, NSET=REF_X\nU\n*NODE PRINT, NSET=REF_Y\nU\n*NODE PRINT, NSET=PBC_X1, TOTALS=ONLY\nRF\n" in step
    assert d.fixed_sets == ("PBC_FIX",) and d.pulled_sets == ("PBC_X1", "PBC_Y1")
    assert d.load_report == {"strain": 0.002, "prescribed": {"REF_X.u1": 0.0, "REF_X.u2": 0.0, "REF_X.u3": 0.0,
                                                             "REF_Y.u1": 0.002 * py, "REF_Y.u2": 0.0, "REF_Y.u3": 0.0}}  # fmt: skip


def test_a_jump_of_a_free_strain_cuts_the_curve_where_contact_was_lost() -> None:
    """The measured failure: jersey 1 x 1's lateral strain jumped from -0.0006 to -0.74 in one increment."""
    e = np.array([0.0, 0.001, 0.002, 0.003])
    curve = ForceStrainCurve(
        strain=e, force=e * 10, force_per_width=e, across=12.8, balance=np.zeros(3), load="strain-xx",
        free_strains={"yy": np.array([0.0, -0.0004, -0.0006, -0.74]), "xy": np.zeros(4)},
    )  # fmt: skip
    cut, lost = sane_part(curve, 0.01)
    assert lost == ("yy", -0.74, 0.003)
    np.testing.assert_array_equal(cut.strain, e[:3])
    assert cut.free_strains["yy"].size == 3 and cut.balance.size == 2
    same, none = sane_part(cut, 0.01)
    assert none is None and same is cut


def test_a_lost_contact_stops_the_run_with_its_reason(monkeypatch):
    """read_curve cuts the curve at the jump and says why (the pipeline then stops the run)."""
    e = np.array([0.0, 0.001, 0.002])
    jumped = ForceStrainCurve(
        strain=e, force=e, force_per_width=e, across=12.8, balance=np.zeros(2), load="strain-xx",
        free_strains={"yy": np.array([0.0, -0.0004, -LOST_CONTACT_STRAIN * 0.01 * 2])},
    )  # fmt: skip
    step = PeriodicStep(LoadName.STRAIN_XX, 0.01)
    monkeypatch.setattr(PeriodicStep, "curve", lambda self, result, periods: jumped)

    class Mesh:  # a periodic cell's mesh, as read_curve sees it
        periodic = type("Pairs", (), {"periods": None})()

    reading = step.read_curve(None, Mesh())
    assert reading.curve.strain.size == 2 and reading.stopped is not None
    assert reading.stopped.startswith("the free macroscopic strain yy reached -0.2 at strain 0.002 (more than 10 times")
    with pytest.raises(ParameterError, match="needs a periodic cell's mesh"):
        step.read_curve(None, object())


def test_strain_xx_gives_a_positive_linear_response_in_equilibrium(ccx, jersey_cell, tmp_path) -> None:
    run = jersey_cell.mesh(tmp_path / "xx", load="strain-xx", strain=0.001, run_ccx=True, increment=FAST)
    c = run.curve
    assert run.completed and c is not None
    np.testing.assert_allclose(c.strain, [0.0, 0.0005, 0.001], rtol=1e-9)
    assert np.all(np.diff(c.force_per_width) > 0)
    # The constraint forces balance: the fixed node and the free directions carry (almost) nothing.
    assert c.balance.max() < BALANCE
    # Before contact the cell's response is its yarn's, linear at 0.1 % strain: the two secants agree to 1 %
    # (NLGEOM's geometric stiffening over 0.05 % strain is far smaller).
    k0 = c.initial_stiffness
    assert k0 is not None and k0 > 0
    assert c.force_per_width[-1] / c.strain[-1] == pytest.approx(k0, rel=1e-2)
    # Uniaxial stress: the lateral strain is free (read back from REF_Y), the shear too.
    assert set(c.free_strains) == {"yy", "xy"}
    rows = list(csv.reader((tmp_path / "xx" / "curve.csv").open()))
    assert rows[0] == ["strain", "reaction_force_N", "stress_N_per_mm", "strain_yy", "strain_xy"]
    assert len(rows) == 4 and (tmp_path / "xx" / "curve.png").stat().st_size > 0


def test_cli_reports_the_initial_tangent_stiffness(ccx, tmp_path, capsys) -> None:
    out = tmp_path / "cli"
    argv = ["mesh", "k", "--periodic", "--load", "strain-xy", "--strain", "0.0005", "--run-ccx", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "macroscopic strain xy" in text and "initial tangent stiffness" in text
    rep = read_report(out / "report.json")
    curve = rep["calculix"]["curve"]
    assert curve["load"] == "strain-xy" and curve["strain_reached"] == pytest.approx(0.0005)
    assert curve["initial_tangent_stiffness_N_per_mm"] is not None
    assert {"curve.csv", "curve.png", "result.vtu", "fabric.inp"} <= {p.name for p in out.iterdir()}


@pytest.mark.slow
def test_two_by_two_cell_is_the_same_fabric_as_one_by_one(ccx, jersey_cell, tmp_path) -> None:
    """The consistency check of the boundary conditions: a 2 x 2 jersey cell and the 1 x 1 cell are one fabric.

    The same macroscopic strain gives the same stress per unit width (measured 0.005 % apart at 0.05 %
    strain); a wrong constraint between opposite faces (a pair tied to the wrong reference node, a
    missing direction) changes it by far more than the 1 % allowed. Two increments of 0.01 %, each
    moving the yarns by less than the designed gap, stay before contact.
    """
    big = knitcad.build("jersey:2x2", periodic=True)
    inc = FAST
    small = jersey_cell.mesh(tmp_path / "1x1", load="strain-xx", strain=0.0002, run_ccx=True, increment=inc)
    large = big.mesh(tmp_path / "2x2", load="strain-xx", strain=0.0002, run_ccx=True, increment=inc)
    assert small.curve is not None and large.curve is not None
    np.testing.assert_allclose(large.curve.strain, small.curve.strain, rtol=1e-9)
    np.testing.assert_allclose(large.curve.force_per_width[1:], small.curve.force_per_width[1:], rtol=1e-2)
    assert large.curve.initial_stiffness == pytest.approx(small.curve.initial_stiffness, rel=1e-2)
    assert large.curve.balance.max() < BALANCE
    # Along Y the loops slide freely until the designed gaps close (near 0.5 % strain): both cells carry
    # nothing there (measured 1e-16 N/mm); a pair tied to the wrong reference node would stretch yarn.
    for model, name in ((jersey_cell, "1x1_yy"), (big, "2x2_yy")):
        run = model.mesh(tmp_path / name, load="strain-yy", strain=0.0002, run_ccx=True, increment=inc)
        assert run.curve is not None and run.curve.strain_reached == pytest.approx(0.0002)
        assert np.abs(run.curve.force_per_width).max() < 1e-3 * small.curve.force_per_width[-1]

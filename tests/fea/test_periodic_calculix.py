"""A periodic cell through CalculiX: the macroscopic response from the reference nodes, in equilibrium."""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest

import knitcad
from knitcad.cli import main
from knitcad.io.report import read_report

pytestmark = pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX (ccx) not installed")

#: Two increments of S / 2: the response stays before contact (the designed gap closes near 0.25 % in X).
#: The minimum is far below the step: CalculiX may close a step with a vanishing last increment (1e-6).
FAST = (0.5, 1.0, 1e-8, 0.5)


#: Largest force of the fixed node and the free reference directions over the stress force. In equilibrium
#: it is the Newton residual, which CalculiX accepts up to 5e-3 of the mean force (its *CONTROLS default):
#: measured 7e-9 on one machine and 2.3e-6 on another (a fresh relaxation; the lateral strain, free and
#: almost without stiffness before contact, lands elsewhere). A constraint tied wrong would leave a force of
#: the stress's own order there.
BALANCE = 1e-4


@pytest.fixture(scope="module")
def jersey_cell() -> knitcad.FabricModel:
    return knitcad.build("jersey:1x1", periodic=True)


def test_strain_xx_gives_a_positive_linear_response_in_equilibrium(jersey_cell, tmp_path) -> None:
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


def test_cli_reports_the_initial_tangent_stiffness(tmp_path, capsys) -> None:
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
def test_two_by_two_cell_is_the_same_fabric_as_one_by_one(jersey_cell, tmp_path) -> None:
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

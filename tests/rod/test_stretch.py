"""The rod model's stretch: against the solid FE, its stress as the energy's derivative, garter to 20 %."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import knitcad
from knitcad.errors import ParameterError
from knitcad.rod.checks import derivative_check, work_balance
from knitcad.rod.stretch import StretchOptions, stretch

FE = json.loads((Path(__file__).parent / "fe_jersey_friction0.json").read_text())


@pytest.fixture(scope="module")
def jersey():
    return knitcad.build("k", periodic=True).yarns


def _onset(strain, stress, floor):
    """Where the stress starts to rise: the first two points above ``floor`` extrapolated back to zero."""
    i = int(np.argmax(stress > floor))
    s0, s1, n0, n1 = strain[i], strain[i + 1], stress[i], stress[i + 1]
    return float(s0 - n0 * (s1 - s0) / (n1 - n0))


def test_against_the_fe_at_half_a_percent(jersey) -> None:
    """Jersey 1 x 1, as-built, E 1000, nu 0.35, against CalculiX at friction 0 (stored, same cell).

    Along X the response at 0.5 % is the yarn's bending with the gaps open (linear in both
    models), so the stress at 0.5 % is the initial tangent times 0.5 %: within 15 %, the issue's
    target for the tangent (measured +10 %: the rod's section is rigid in its plane, and the FE's
    C3D20R sweep is 0.3 % soft in bending). Along Y both carry nothing until the loops meet: the
    strain where the stress starts to rise within 30 % (measured 0.37 % against 0.42 %; the FE's
    quadratic faces sit 0.0047-0.0050 mm apart at the contacts, not 0.0050).
    """
    xx = stretch(jersey, StretchOptions(load="strain-xx", strain=0.005, steps=10, reference="as-built"))
    fe = FE["jersey_strain-xx"]
    fe_at = float(np.interp(0.005, fe["strain"], fe["stress_N_per_mm"]))
    assert xx.stress[-1] == pytest.approx(fe_at, rel=0.15)
    yy = stretch(jersey, StretchOptions(load="strain-yy", strain=0.006, steps=24, reference="as-built"))
    assert np.all(yy.stress[yy.strain < 0.003] < 1e-12)  # the loops slide freely until they meet
    fe = FE["jersey_strain-yy"]
    fe_onset = _onset(np.array(fe["strain"]), np.array(fe["stress_N_per_mm"]), 1e-9)
    assert _onset(yy.strain, yy.stress, 1e-9) == pytest.approx(fe_onset, rel=0.30)


@pytest.fixture(scope="module")
def jersey_yy(jersey):
    """Jersey 1 x 1, naturally straight yarn, strain-yy to 15 % with states at 5 and 10 %.

    At the built 16 control points a stitch (refine 1): the identities checked hold at any
    discretization, and this one is twice as fast as the default.
    """
    opts = StretchOptions(load="strain-yy", strain=0.15, steps=15, save_at=(0.05, 0.1), refine=1)
    return stretch(jersey, opts)


def test_stress_is_the_energys_derivative(jersey, jersey_yy) -> None:
    """At three strains the stress agrees with the central difference of E* (h = 1e-4) to 1e-4."""
    assert len(jersey_yy.states) == 3
    for state in jersey_yy.states:
        check = derivative_check(jersey, jersey_yy, state, step=1e-4)
        assert check.relative_error < 1e-4, check


def test_work_of_the_stress_is_the_energy_change(jersey_yy) -> None:
    """Along the curve (no snap on it) the trapezoidal work equals E*(end) - E*(0) within 1 %."""
    assert not jersey_yy.snaps
    (balance,) = work_balance(jersey_yy)
    assert balance.energy_change > 0
    assert balance.relative_error < 0.01


def test_every_state_is_an_equilibrium(jersey_yy) -> None:
    """Residual below the tolerance at every step, and the rest state carries no stress."""
    for r in jersey_yy.records:
        assert r.residual <= r.limit
    assert abs(jersey_yy.records[0].stress) < 1e-6


@pytest.mark.slow
def test_garter_to_twenty_percent(jersey) -> None:
    """Garter (k;p) cell, straight yarn, strain-yy to 20 %: a rising stress.

    It rises at every step but where the cell skews (its free shear strain jumps by more than
    0.005 in one step), and there it falls by less than 2 % before rising again (seen once, at
    10.9 %, with the cells of an earlier geometry version; none with the current cells). At the built 16 control points a stitch (refine 1; the
    default 32 doubles the time). Slow: the rest state folds the cell by about half along Y.
    """
    garter = knitcad.build("k;p", periodic=True).yarns
    res = stretch(garter, StretchOptions(load="strain-yy", strain=0.2, steps=20, refine=1))
    assert res.completed and res.strain[-1] == pytest.approx(0.2)
    s, xy = res.stress, res.free_strain("xy")
    assert res.rest.lattice[3] < 0.8 * garter.periods.y  # folded at rest
    falls = np.flatnonzero(np.diff(s) <= 0)
    for i in falls:
        assert abs(xy[i + 1] - xy[i]) > 0.005, (res.strain[i + 1], s[i], s[i + 1])
        assert s[i] - s[i + 1] < 0.02 * s[i]
    assert len(falls) <= 2
    assert s[-1] > s[int(np.searchsorted(res.strain, 0.1))] > 0.0


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"load": "strain-xx"}, "needs a strain"),
        ({"load": "strain-xx", "strain": 0.0}, "positive"),
        ({"load": "strain-xx", "strain": float("nan")}, "positive"),
        ({"load": "free", "strain": 0.1}, "no strain"),
        ({"load": "none", "strain": 0.1}, "FE deck"),
        ({"load": "free", "loop_length": -1.0}, "loop length"),
        ({"load": "free", "loop_length": 60.0, "reference": "as-built"}, "loop length"),
        ({"load": "strain-xx", "strain": 0.1, "youngs_modulus": -1.0}, "youngs_modulus"),
        ({"load": "strain-xx", "strain": 0.1, "save_at": (0.2,)}, "save-at"),
        ({"load": "strain-xx", "strain": 0.1, "reference": "bent"}, "reference"),
    ],
)
def test_bad_options_name_what_is_wrong(kwargs, words) -> None:
    with pytest.raises(ParameterError, match=words):
        StretchOptions(**kwargs)


def test_the_finer_polygon_lies_on_the_built_curve(jersey) -> None:
    """--refine 2: every new control point is a point of the built curve, and the curves stay within 0.05 mm."""
    from knitcad.geometry.spline import CatmullRom
    from knitcad.rod.stretch import refine_polygons, refinement_deviation

    coarse = list(jersey.polygons)
    fine = refine_polygons(coarse, 2)
    assert fine[0].shape == (2 * 16 + 3, 3)
    on = CatmullRom(coarse[0]).evaluate(np.arange(32) / 2)
    np.testing.assert_allclose(fine[0][1:33], on, atol=1e-12)
    np.testing.assert_allclose(fine[0][33], fine[0][1] + [jersey.periods.x, 0, 0], atol=1e-12)
    # At matching parameters (the two parametrizations differ slightly): 0.035 mm, 0.05 R.
    assert refinement_deviation(coarse, fine, 2) < 0.05


def test_shear_holds_the_normal_stretches(jersey) -> None:
    """strain-xy: L2x driven, L1x and L2y held at their rest values; no free strain; a positive, rising N_xy."""
    res = stretch(jersey, StretchOptions(load="strain-xy", strain=0.004, steps=2, reference="as-built"))
    last = res.states[-1].lattice
    assert last[0] == pytest.approx(21.2, rel=1e-12) and last[3] == pytest.approx(12.8, rel=1e-12)
    assert last[2] == pytest.approx(0.004 * 12.8, rel=1e-12)
    assert res.records[-1].free_strains == {}
    assert 0 < res.stress[1] < res.stress[2]


def test_loop_length_sets_the_rest_state(jersey) -> None:
    """--loop-length 66 on the jersey cell (built l = 62.7 mm): the rest state has l = 66 mm within 1e-5.

    Measured a second way: the rest state's yarn paths' lengths over the stitches
    (:func:`knitcad.rod.outputs.loop_length`, the curve's own length integration), within 1e-4
    (the two integrate the same Catmull-Rom curve by different quadratures). The free cell is in
    equilibrium: every lattice component's force below the tolerance.
    """
    from knitcad.rod.outputs import loop_length

    res = stretch(jersey, StretchOptions(load="free", loop_length=66.0, refine=1))
    info = res.loop_length
    assert info["asked_mm"] == 66.0 and info["built_mm"] == pytest.approx(62.68, rel=1e-3)
    assert abs(info["rest_mm"] / 66.0 - 1.0) <= 1e-5
    assert loop_length(res.rest) == pytest.approx(66.0, rel=1e-4)
    # The natural length is longer than the built one by about 66 / 62.7 (less the yarn's strain at rest).
    assert info["natural_length_factor"] == pytest.approx(66.0 / info["built_mm"], rel=0.01)
    assert res.records[0].residual <= res.records[0].limit


def test_the_free_cell_carries_no_stress(jersey) -> None:
    """The jersey cell at rest (load free, straight yarn): every lattice force below the equilibrium tolerance.

    The rest state of ``free`` is an equilibrium with L1x, L2x and L2y free (its residual is the
    largest force on any free unknown, the lattice's included). Read a second way: the runs that
    drive each component start from the same rest state, and their stress at strain 0, the
    reaction of the prescribed component per unit width, is below the tolerance per unit width.
    """
    rest = stretch(jersey, StretchOptions(load="free", refine=1))
    r0 = rest.records[0]
    assert r0.residual <= r0.limit and r0.stress == 0.0
    lat = rest.rest.lattice
    for load, width in (("strain-xx", lat[3]), ("strain-yy", lat[0]), ("strain-xy", lat[0])):
        res = stretch(jersey, StretchOptions(load=load, strain=0.001, steps=1, refine=1))
        np.testing.assert_allclose(res.rest.lattice, lat, rtol=1e-9, atol=1e-9)
        first = res.records[0]
        assert abs(first.stress) <= first.limit / width, (load, first.stress)

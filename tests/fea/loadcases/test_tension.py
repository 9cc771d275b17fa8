"""The tension tests: grips, NLGEOM step and increments, the force-strain curve, one through CalculiX."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from knitcad.errors import MeshError, ParameterError
from knitcad.fea.deck import write_inp
from knitcad.fea.loadcases import FabricExtent, TensionStep
from knitcad.fea.options import MeshOptions
from knitcad.loads import LoadName


def _tension(jersey, load, strain=0.01):
    p = jersey.params
    return TensionStep(
        load=load, strain=strain, width=2 * p.wale_spacing, height=2 * p.course_spacing, grip=p.wale_spacing / 2
    )


def test_from_options_clamps_half_a_wale_deep(jersey):
    fabric = FabricExtent(jersey.params, 2, 2)
    t = TensionStep.from_options(LoadName.TENSION_COURSE, MeshOptions(strain=0.03), fabric)
    assert (t.width, t.height, t.grip, t.strain) == (42.4, 25.6, 10.6, 0.03)
    assert (t.gauge_length, t.across, t.axis) == (42.4, 25.6, 0)
    w = TensionStep.from_options(LoadName.TENSION_WALE, MeshOptions(increment=(0.1, 1, 1e-5, 0.1)), fabric)
    assert (w.gauge_length, w.across, w.axis, w.increment) == (25.6, 42.4, 1, (0.1, 1.0, 1e-5, 0.1))
    assert (t.csv_header, t.plot_labels[1]) == ("strain,force_N,force_per_width_N_per_mm", "grip force (N)")
    assert t.plot_title("knitcad jersey 2 x 2", "C3D20R") == "knitcad jersey 2 x 2: tension-course, C3D20R"


def test_grips_that_hold_nothing_are_refused(jersey_hexes, tmp_path):
    wide = TensionStep(LoadName.TENSION_COURSE, 0.01, width=400.0, height=25.6, grip=10.6)
    with pytest.raises(MeshError, match="grips hold no nodes"):
        write_inp(jersey_hexes, tmp_path / "t.inp", contact_pairs=[], load_case=wide)
    deep = TensionStep(LoadName.TENSION_COURSE, 0.01, width=42.4, height=25.6, grip=30.0)
    with pytest.raises(MeshError, match="grips overlap"):
        write_inp(jersey_hexes, tmp_path / "t.inp", contact_pairs=[], load_case=deep)
    assert not (tmp_path / "t.inp").exists()


def test_tension_course_deck(jersey, jersey_hexes, tmp_path):
    step = _tension(jersey, LoadName.TENSION_COURSE)
    lines = [c.spline.evaluate(np.linspace(0, c.n_segments, 400)) for c in jersey.centrelines]
    d = write_inp(jersey_hexes, tmp_path / "t.inp", contact_pairs=[(0, 1)], load_case=step, centrelines=lines)
    text = (tmp_path / "t.inp").read_text()
    x = jersey_hexes.nodes[:, 0]
    assert d.grip_nodes == (int(np.sum(x < 10.6)), int(np.sum(x > 42.4 - 10.6)))
    assert "*STEP, NLGEOM, INC=1000" in text and "\n0.05, 1., 1.e-05, 0.1\n" in text
    assert "GRIP_MOVE, 1, 1, 0.424\n" in text and "GRIP_MOVE, 2, 2\n" in text and "GRIP_FIX, 1, 3" in text
    assert "*FRICTION\n0.2, " in text and "ADJUST" not in text
    assert d.load_report == {"strain": 0.01, "grip_nodes": list(d.grip_nodes)}
    # Contact surfaces: lateral faces near the other yarn, none wholly inside a grip.
    assert set(d.surface_faces) == {"C00_NEAR_C01", "C01_NEAR_C00"}
    assert all(50 < n < 300 for n in d.surface_faces.values())
    # Wale: the higher course's upper half moves in +Y by S m C.
    dw = write_inp(
        jersey_hexes,
        tmp_path / "w.inp",
        contact_pairs=[(0, 1)],
        load_case=_tension(jersey, LoadName.TENSION_WALE),
        centrelines=lines,
    )
    wtext = (tmp_path / "w.inp").read_text()
    assert "GRIP_MOVE, 2, 2, 0.256\n" in wtext and "\n0.05, 1., 1.e-05, 0.05\n" in wtext
    assert 0 < dw.grip_nodes[0] < jersey_hexes.courses[0].elements.max() + 1


def test_increment_defaults():
    base = dict(width=42.4, height=25.6, grip=10.6)
    assert TensionStep(LoadName.TENSION_COURSE, 0.05, **base).default_increment() == (0.02, 1.0, 1e-5, 0.1)
    assert TensionStep(LoadName.TENSION_COURSE, 0.01, **base).default_increment() == (0.05, 1.0, 1e-5, 0.1)
    assert TensionStep(LoadName.TENSION_WALE, 0.05, **base).default_increment() == (0.02, 1.0, 1e-5, 0.05)
    with pytest.raises(ParameterError, match="a tension step needs tension-course or tension-wale, got 'small'"):
        TensionStep(LoadName.SMALL, 0.05, **base)
    assert TensionStep("tension-wale", 0.05, **base).load is LoadName.TENSION_WALE  # by its name


def test_tension_curve_from_totals(tmp_path):
    """Strain = S t, force along the load, per width over the extent across it; grips balance."""
    from pathlib import Path

    from knitcad.fea.calculix import CalculixResult

    t = np.array([0.25, 0.5, 1.0])
    move = np.array([[1e-12, 0.5, 0.0], [0.2, 1.0, 0.0], [0.5, 2.5, 0.0]])
    res = CalculixResult(
        jobname="j",
        workdir=Path(tmp_path),
        returncode=0,
        wall_time=1.0,
        final_time=1.0,
        reaction_forces={},
        history={"GRIP_MOVE": (t, move), "GRIP_FIX": (t, -move)},
    )
    wale = TensionStep(LoadName.TENSION_WALE, 0.04, width=42.4, height=25.6, grip=10.6)
    reading = wale.read_curve(res, None)  # a tension test's curve needs only the grips' totals
    assert reading.stopped is None
    c = reading.curve
    np.testing.assert_allclose(c.strain, [0, 0.01, 0.02, 0.04])
    np.testing.assert_allclose(c.force, [0, 0.5, 1.0, 2.5])
    np.testing.assert_allclose(c.force_per_width, c.force / 42.4)
    assert c.rising() and c.balance.max() == 0.0
    course = TensionStep(LoadName.TENSION_COURSE, 0.04, width=42.4, height=25.6, grip=10.6)
    cc = course.curve(res)
    np.testing.assert_allclose(cc.force, [0, 1e-12, 0.2, 0.5])
    np.testing.assert_allclose(cc.force_per_width, cc.force / 25.6)
    # Slack before contact: not rising from the start, rising once loaded.
    flat = course.curve(
        CalculixResult(
            "j", Path(tmp_path), 0, 1.0, 1.0, {}, {"GRIP_MOVE": (t, move * [[0, 1, 1], [1, 1, 1], [1, 1, 1]])}
        )
    )
    assert not flat.rising() and flat.rising_after_contact()
    # What `knitcad mesh` prints of the run: the strain reached and the final grip force.
    res = CalculixResult("j", Path(tmp_path), 0, 3.5, 1.0, {}, {}, increments=[(1, 1, 3, 0.25)] * 3)
    assert wale.run_lines(res, c) == [
        "  CalculiX: strain 0.04 reached in 3 increments, 3.5 s; grip force 2.5 N (0.058962 N/mm)"
    ]
    assert wale.run_lines(res, None) == ["  CalculiX: 3 increments, 3.5 s"]


@pytest.mark.slow
def test_jersey_course_tension_through_calculix(ccx, jersey, tmp_path):
    """2 x 2 jersey, tension-course to S = 0.005 with contact: force positive, growing, grips balanced."""
    # Larger increments than the default keep the test short (4 increments of 0.125 % strain).
    run = jersey.mesh(tmp_path, load="tension-course", strain=0.005, increment=(0.25, 1.0, 1e-5, 0.25), run_ccx=True)
    res, curve = run.calculix, run.curve
    assert res is not None and curve is not None and res.completed
    assert {"fabric.inp", "mesh.vtu", "result.vtu", "curve.csv", "curve.png", "fabric.dat"} <= set(run.files)
    f = curve.force
    assert np.all(np.isfinite(f)) and f[-1] > 0
    assert np.all(np.diff(f) > 0) and curve.rising()
    assert curve.strain_reached == pytest.approx(0.005)
    # Grip reactions balance (nothing else holds the fabric).
    fix = res.reaction_forces["GRIP_FIX"]
    move = res.reaction_forces["GRIP_MOVE"]
    np.testing.assert_allclose(move + fix, 0.0, atol=1e-6 * abs(move[0]) + 1e-12)
    assert abs(move[1]) < 0.05 * move[0] and abs(move[2]) < 0.05 * move[0]
    # Per unit width: divided by m C = 2 x 12.8 mm.
    np.testing.assert_allclose(curve.force_per_width, f / 25.6, rtol=1e-12)
    rows = list(csv.reader((tmp_path / "curve.csv").open()))
    assert rows[0] == ["strain", "force_N", "force_per_width_N_per_mm"]
    np.testing.assert_allclose([float(r[1]) for r in rows[1:]], f, rtol=1e-6)
    # The result VTU holds the displacement: the moving grip moved by S n W = 0.212 mm in X.
    import meshio

    m = meshio.read(tmp_path / "result.vtu")
    u = m.point_data["displacement"]
    x = run.mesh.nodes[:, 0]
    np.testing.assert_allclose(u[x > 42.4 - 10.6, 0], 0.005 * 42.4, rtol=1e-5)
    np.testing.assert_allclose(u[x < 10.6], 0.0, atol=1e-9)
    sec = run.calculix_section()
    assert sec["passed"] and sec["curve"]["strain_reached"] == pytest.approx(0.005)

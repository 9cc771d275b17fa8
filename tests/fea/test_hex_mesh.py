"""Swept hexahedral yarn meshes: section, sweep geometry, conformity, Jacobians, deck cards."""

from __future__ import annotations

import math

import numpy as np
import pytest

import knitcad
from knitcad.errors import MeshError, ParameterError
from knitcad.fea.abaqus import LoadCase, TensionStep, TransverselyIsotropic, write_inp
from knitcad.fea.calculix import read_frd_displacements
from knitcad.fea.hexmesh import HexMesh, SweepSettings, mesh_centrelines
from knitcad.fea.hexquality import HEX8_FACES, HEX20_FACES, corner_scaled_jacobians, hex20_jacobians
from knitcad.fea.section import section_mesh, section_properties
from knitcad.geometry.centreline import YarnPath
from knitcad.geometry.frames import rotation_minimizing_normals
from knitcad.geometry.spline import CatmullRom


@pytest.fixture(scope="module")
def jersey():
    return knitcad.build("jersey:2x2")


@pytest.fixture(scope="module")
def hexes(jersey) -> HexMesh:
    return mesh_centrelines(jersey.centrelines, jersey.params.yarn_radius)


@pytest.mark.parametrize("around", [8, 12, 16])
def test_section_cells_and_circle(around):
    s1, s2 = section_mesh(around, 1), section_mesh(around, 2)
    n = around // 4
    layers = s1.layout.layers
    assert s1.quads.shape[0] == n * n + layers * around
    # Corner nodes: (n+1)^2 core + layers rings of `around`; order 2 adds one node per edge.
    assert s1.n_nodes == (n + 1) ** 2 + layers * around
    assert s1.circle_nodes.size == around and s2.circle_nodes.size == 2 * around
    assert s1.outer.size == around
    # Every cell counter-clockwise.
    p = s1.xy[s1.quads]
    area = 0.5 * np.sum(p[:, :, 0] * np.roll(p[:, :, 1], -1, 1) - np.roll(p[:, :, 0], -1, 1) * p[:, :, 1], axis=1)
    assert np.all(area > 0)
    # The polygon's area and second moment fall short of the circle's; the quadratic section's hardly.
    a1, i1 = section_properties(s1)
    a2, i2 = section_properties(s2)
    assert a1 / math.pi == pytest.approx(around / (2 * math.pi) * math.sin(2 * math.pi / around), rel=1e-12)
    assert i1 < i2 < math.pi / 4
    assert 1 - a2 / math.pi < 1e-3 and 1 - i2 / (math.pi / 4) < 2e-3


def test_section_rejects_bad_around():
    for bad in (4, 6, 10, 0, -8):
        with pytest.raises(ParameterError, match="multiple of 4 and at least 8"):
            SweepSettings(around=bad)


def test_default_settings_are_the_measured_ones():
    s = SweepSettings()
    assert (s.element_type, s.around, s.order) == ("C3D20R", 8, 2)
    assert s.spacing(0.75) == 1.5
    # Quadratic section sag at 8 around: R (2 pi / 8)^4 / 512, 0.00056 mm for R = 0.75 -- below the 0.005 mm gap.
    assert s.section_sag(0.75) == pytest.approx(0.75 * (math.pi / 4) ** 4 / 512)
    assert s.section_sag(0.75) < 0.2 * knitcad.FabricParams().contact_gap


def test_section_nodes_on_the_circle_in_the_rmf_frame(jersey, hexes):
    """Every station's circle nodes lie at exactly R from the centreline, in its normal plane, RMF-oriented."""
    R = jersey.params.yarn_radius
    sec = hexes.section
    circle = sec.circle_nodes
    ns, nc = sec.n_nodes, sec.corner_nodes.size
    corner_circle = np.flatnonzero(np.isin(sec.corner_nodes, circle))  # circle nodes among the mid-station copies
    for path, course in zip(jersey.centrelines, hexes.courses):
        spline = CatmullRom(path.control_points)
        u = course.station_u
        c = spline.evaluate(u)
        t = spline.evaluate(u, 1)
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        start = int(course.elements.min())
        # Node blocks: full section at even stations, corner-only copies at the odd (mid) stations.
        offsets = np.concatenate([[0], np.cumsum([ns if k % 2 == 0 else nc for k in range(u.size)])])[:-1] + start
        for k in range(u.size):
            rows = offsets[k] + (circle if k % 2 == 0 else corner_circle)
            d = hexes.nodes[rows] - c[k]
            np.testing.assert_allclose(np.linalg.norm(d, axis=1), R, rtol=0, atol=1e-9)
            np.testing.assert_allclose(d @ t[k], 0.0, atol=1e-9)
        # The angular placement follows the rotation-minimizing frame: an independent, 4x denser RMF agrees.
        dense = np.union1d(np.linspace(0, path.n_segments, path.n_segments * 256 + 1), u)
        xd, td = spline.evaluate(dense), spline.evaluate(dense, 1)
        td /= np.linalg.norm(td, axis=1, keepdims=True)
        nd = rotation_minimizing_normals(xd, td)[np.searchsorted(dense, u)]
        x0 = sec.xy[circle[0]]
        bd = np.cross(t, nd)
        expect = c + R * (x0[0] * nd + x0[1] * bd)
        even = np.arange(0, u.size, 2)
        np.testing.assert_allclose(hexes.nodes[offsets[even] + circle[0]], expect[even], atol=1e-6)


def test_counts(jersey, hexes):
    sec = hexes.section
    assert (sec.n_nodes, sec.corner_nodes.size, sec.quads.shape[0]) == (45, 17, 12)
    total = 0
    for c in hexes.courses:
        ne = int(c.slab.max()) + 1
        assert c.n_elements == 12 * ne
        assert c.boundary_faces.shape[0] == 8 * ne
        assert c.cap_nodes[0].size == c.cap_nodes[1].size == 45
        total += (ne + 1) * 45 + ne * 17
        lo, hi = c.station_spacing
        assert hi <= 1.5 + 1e-9 and lo > 0.5 * 1.5  # 2R, refined only where the centreline bends tightly
    assert hexes.n_nodes == total
    assert np.unique(np.concatenate([c.elements.ravel() for c in hexes.courses])).size == hexes.n_nodes


def _face_keys(elements: np.ndarray, table: np.ndarray) -> np.ndarray:
    faces = elements[:, table]  # (m, 6, k)
    return np.sort(faces.reshape(-1, table.shape[1]), axis=1)


def test_conforming(hexes):
    """Each interior face (all 8 nodes) is shared by exactly two elements; the rest are the lateral faces and caps."""
    for c in hexes.courses:
        keys = _face_keys(c.elements, HEX20_FACES)
        uniq, counts = np.unique(keys, axis=0, return_counts=True)
        assert counts.max() == 2
        corner_keys = np.unique(_face_keys(c.elements, HEX8_FACES[:, :4]), axis=0)
        assert corner_keys.shape[0] == uniq.shape[0]  # the mid-edge nodes agree wherever the corners do
        n_cap = 2 * hexes.section.quads.shape[0]
        assert int(np.sum(counts == 1)) == c.boundary_faces.shape[0] + n_cap
        lateral = np.sort(c.elements[c.boundary_faces[:, 0][:, None], HEX20_FACES[c.boundary_faces[:, 1] - 1]], axis=1)
        once = uniq[counts == 1]
        assert {tuple(r) for r in lateral} <= {tuple(r) for r in once}


def test_paper_every_jacobian_positive():
    f = knitcad.build("paper")
    m = mesh_centrelines(f.centrelines, f.params.yarn_radius)
    for c in m.courses:
        assert corner_scaled_jacobians(m.nodes, c.elements).min() > 0.5
        assert hex20_jacobians(m.nodes, c.elements).min() > 0.0
    assert m.min_scaled_jacobian > 0.5 and m.max_aspect_ratio < 10


def test_tight_bend_rejected():
    """A centreline bent tighter than the yarn radius folds the elements: a MeshError, no mesh."""
    r = 0.3  # bend radius below R = 0.75
    a = np.linspace(-0.5 * math.pi, 1.5 * math.pi, 15)
    cp = np.stack([r * np.cos(a), r * np.sin(a), 0.2 * a], axis=1)
    path = YarnPath("course_00", 0, cp, np.array([0, cp.shape[0] - 3]))
    with pytest.raises(MeshError, match="non-positive Jacobian"):
        mesh_centrelines([path], 0.75, SweepSettings(element_type="C3D8"))


def _tension(jersey, load, strain=0.01):
    p = jersey.params
    return TensionStep(
        load=load, strain=strain, width=2 * p.wale_spacing, height=2 * p.course_spacing, grip=p.wale_spacing / 2
    )


def test_tension_course_deck(jersey, hexes, tmp_path):
    step = _tension(jersey, LoadCase.TENSION_COURSE)
    lines = [c.spline.evaluate(np.linspace(0, c.n_segments, 400)) for c in jersey.centrelines]
    d = write_inp(hexes, tmp_path / "t.inp", contact_pairs=[(0, 1)], step=step, centrelines=lines)
    text = (tmp_path / "t.inp").read_text()
    x = hexes.nodes[:, 0]
    assert d.grip_nodes == (int(np.sum(x < 10.6)), int(np.sum(x > 42.4 - 10.6)))
    assert "*STEP, NLGEOM, INC=1000" in text and "\n0.05, 1., 1.e-05, 0.1\n" in text
    assert "GRIP_MOVE, 1, 1, 0.424\n" in text and "GRIP_MOVE, 2, 2\n" in text and "GRIP_FIX, 1, 3" in text
    assert "*FRICTION\n0.2, " in text and "ADJUST" not in text
    # 20-node records: id + 15 nodes ending in a comma, then 5 nodes.
    first = text.split("*ELEMENT, TYPE=C3D20R, ELSET=COURSE_00\n")[1].splitlines()
    assert first[0].endswith(",") and len(first[0].split(",")) == 17 and len(first[1].split(",")) == 5
    # Contact surfaces: lateral faces near the other yarn, none wholly inside a grip.
    assert set(d.surface_faces) == {"C00_NEAR_C01", "C01_NEAR_C00"}
    assert all(50 < n < 300 for n in d.surface_faces.values())
    # Wale: the higher course's upper half moves in +Y by S m C.
    dw = write_inp(
        hexes,
        tmp_path / "w.inp",
        contact_pairs=[(0, 1)],
        step=_tension(jersey, LoadCase.TENSION_WALE),
        centrelines=lines,
    )
    wtext = (tmp_path / "w.inp").read_text()
    assert "GRIP_MOVE, 2, 2, 0.256\n" in wtext and "\n0.05, 1., 1.e-05, 0.05\n" in wtext
    assert 0 < dw.grip_nodes[0] < hexes.courses[0].elements.max() + 1


def test_increment_defaults():
    base = dict(width=42.4, height=25.6, grip=10.6)
    assert TensionStep(LoadCase.TENSION_COURSE, 0.05, **base).default_increment() == (0.02, 1.0, 1e-5, 0.1)
    assert TensionStep(LoadCase.TENSION_COURSE, 0.01, **base).default_increment() == (0.05, 1.0, 1e-5, 0.1)
    assert TensionStep(LoadCase.TENSION_WALE, 0.05, **base).default_increment() == (0.02, 1.0, 1e-5, 0.05)
    with pytest.raises(ParameterError):
        TensionStep(LoadCase.SMALL, 0.05, **base)


def test_orientations_follow_the_yarn(jersey, hexes, tmp_path):
    mat = TransverselyIsotropic()
    d = write_inp(hexes, tmp_path / "o.inp", contact_pairs=[], material=mat, step=None)
    text = (tmp_path / "o.inp").read_text()
    slabs = sum(int(c.slab.max()) + 1 for c in hexes.courses)
    assert d.n_orientations == slabs == text.count("*ORIENTATION, NAME=")
    assert "*ELASTIC, TYPE=ENGINEERING CONSTANTS\n1000., 100., 100., 0.35, 0.35, 0.4, 50., 50.\n35.71428571" in text
    # Local axis 1 is the yarn tangent: orthonormal, tangent to the centreline.
    c = hexes.courses[0]
    f = c.frames
    np.testing.assert_allclose(np.einsum("mij,mkj->mik", f, f), np.broadcast_to(np.eye(3), f.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(f), 1.0, atol=1e-12)
    with pytest.raises(ParameterError, match="unstable"):
        TransverselyIsotropic(axial_poisson=4.0)


def test_frd_reader(tmp_path):
    frd = tmp_path / "j.frd"
    frd.write_text(
        "    1C\n"
        "  100CL  101 0.500000000           2                     0    1           1\n"
        " -4  DISP        4    1\n"
        " -5  D1          1    2    1    0\n"
        " -1         1 1.00000E-01 2.00000E-02-3.00000E-03\n"
        " -1         2 4.00000E-01 5.00000E-01 6.00000E-01\n"
        " -3\n"
        "  100CL  102 1.000000000           2                     0    1           1\n"
        " -4  DISP        4    1\n"
        " -1         1-1.00000E+00 2.00000E+00 3.00000E+00\n"
        " -1         2 4.000",  # cut off by a kill: the last complete block wins
    )
    d = read_frd_displacements(frd)
    assert d is not None and d.time == 0.5
    np.testing.assert_array_equal(d.node_ids, [1, 2])
    np.testing.assert_allclose(d.values, [[0.1, 0.02, -0.003], [0.4, 0.5, 0.6]])
    assert read_frd_displacements(tmp_path / "missing.frd") is None


def test_tension_curve_from_totals(tmp_path):
    """Strain = S t, force along the load, per width over the extent across it; grips balance."""
    from pathlib import Path

    from knitcad.fea.calculix import CalculixResult
    from knitcad.fea.curve import tension_curve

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
    wale = TensionStep(LoadCase.TENSION_WALE, 0.04, width=42.4, height=25.6, grip=10.6)
    c = tension_curve(res, wale)
    np.testing.assert_allclose(c.strain, [0, 0.01, 0.02, 0.04])
    np.testing.assert_allclose(c.force, [0, 0.5, 1.0, 2.5])
    np.testing.assert_allclose(c.force_per_width, c.force / 42.4)
    assert c.rising() and c.balance.max() == 0.0
    course = TensionStep(LoadCase.TENSION_COURSE, 0.04, width=42.4, height=25.6, grip=10.6)
    cc = tension_curve(res, course)
    np.testing.assert_allclose(cc.force, [0, 1e-12, 0.2, 0.5])
    np.testing.assert_allclose(cc.force_per_width, cc.force / 25.6)
    # Slack before contact: not rising from the start, rising once loaded.
    flat = tension_curve(
        CalculixResult(
            "j", Path(tmp_path), 0, 1.0, 1.0, {}, {"GRIP_MOVE": (t, move * [[0, 1, 1], [1, 1, 1], [1, 1, 1]])}
        ),
        course,
    )
    assert not flat.rising() and flat.rising_after_contact()


@pytest.mark.parametrize("element_type", ["C3D20R", "C3D8"])
def test_an_oblique_break_puts_its_section_on_the_plane(synth, element_type):
    """A break with an axis: every node of its section on the plane y = const, the circle nodes still at R.

    The wavy course crosses y = 1.5 at about 60 degrees to the plane's normal; the sweep's stations
    either side are tilted, every element keeps a positive Jacobian.
    """
    from knitcad.fea.hexmesh import Break, sweep_yarn
    from knitcad.solve.periodic_box import chain_point, plane_crossings

    path = synth.wavy_course()
    bez = path.bezier
    crossings = plane_crossings(bez, 1, 1.5)
    u = float(crossings[np.argmin(np.abs(crossings - path.n_segments / 2))])  # far from both ends
    t = chain_point(bez, u, 1)
    assert 0.3 < abs(t[1]) / np.linalg.norm(t) < 0.9  # oblique
    R = 0.75
    settings = SweepSettings(element_type=element_type)
    section = section_mesh(settings.around, settings.order)
    y = sweep_yarn(bez, R, settings, section, breaks=[Break(u, axis=1)])
    (k,) = y.break_stations
    start = int(y.section_start[k])
    cut = y.nodes[start : start + section.n_nodes]
    np.testing.assert_allclose(cut[:, 1], 1.5, atol=1e-11)
    samples = CatmullRom(path.control_points).evaluate(np.linspace(0.0, path.n_segments, 200001))
    from scipy.spatial import cKDTree

    d, _ = cKDTree(samples).query(cut[section.circle_nodes])
    np.testing.assert_allclose(d, R, rtol=1e-4)  # on the tube: moved along the yarn, not across it
    # A cut this oblique (|dy/ds| about 0.45) shears the elements beside it: measured 0.18; the cells'
    # cuts (|dy/ds| >= 0.92) give 0.75.
    assert corner_scaled_jacobians(y.nodes, y.elements).min() > 0.1
    assert y.station_u[settings.order * k] == u
    with pytest.raises(ParameterError, match="sorted"):
        sweep_yarn(bez, R, settings, section, breaks=[Break(u + 1.0), Break(u)])
    # Too oblique for its room: an error naming the cut, not inverted elements.
    near_end = float(crossings[0])
    with pytest.raises(MeshError, match="too obliquely|could not be placed"):
        sweep_yarn(bez, R, settings, section, breaks=[Break(near_end, axis=1)])

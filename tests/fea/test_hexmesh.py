"""Hexahedral meshes of every yarn, extruded from the centrelines: placement, counts, conformity, Jacobians."""

from __future__ import annotations

import math

import numpy as np
import pytest

import knitcad
from knitcad.errors import MeshError
from knitcad.fea.hexmesh import mesh_centrelines
from knitcad.fea.hexquality import HEX8_FACES, HEX20_FACES, corner_scaled_jacobians, hex20_jacobians
from knitcad.fea.hexsettings import HexSettings
from knitcad.geometry.centreline import YarnPath
from knitcad.geometry.frames import rotation_minimizing_normals
from knitcad.geometry.spline import CatmullRom


def test_section_nodes_on_the_circle_in_the_rmf_frame(jersey, jersey_hexes):
    """Every station's circle nodes lie at exactly R from the centreline, in its normal plane, RMF-oriented."""
    R = jersey.params.yarn_radius
    sec = jersey_hexes.section
    circle = sec.circle_nodes
    ns, nc = sec.n_nodes, sec.corner_nodes.size
    corner_circle = np.flatnonzero(np.isin(sec.corner_nodes, circle))  # circle nodes among the mid-station copies
    for path, course in zip(jersey.centrelines, jersey_hexes.courses):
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
            d = jersey_hexes.nodes[rows] - c[k]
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
        np.testing.assert_allclose(jersey_hexes.nodes[offsets[even] + circle[0]], expect[even], atol=1e-6)


def test_counts(jersey, jersey_hexes):
    sec = jersey_hexes.section
    assert (sec.n_nodes, sec.corner_nodes.size, sec.quads.shape[0]) == (45, 17, 12)
    total = 0
    for c in jersey_hexes.courses:
        ne = int(c.slab.max()) + 1
        assert c.n_elements == 12 * ne
        assert c.boundary_faces.shape[0] == 8 * ne
        assert c.cap_nodes[0].size == c.cap_nodes[1].size == 45
        total += (ne + 1) * 45 + ne * 17
        lo, hi = c.station_spacing
        assert hi <= 1.5 + 1e-9 and lo > 0.5 * 1.5  # 2R, refined only where the centreline bends tightly
    assert jersey_hexes.n_nodes == total
    assert np.unique(np.concatenate([c.elements.ravel() for c in jersey_hexes.courses])).size == jersey_hexes.n_nodes


def _face_keys(elements: np.ndarray, table: np.ndarray) -> np.ndarray:
    faces = elements[:, table]  # (m, 6, k)
    return np.sort(faces.reshape(-1, table.shape[1]), axis=1)


def test_conforming(jersey_hexes):
    """Each interior face (all 8 nodes) is shared by exactly two elements; the rest are the lateral faces and caps."""
    for c in jersey_hexes.courses:
        keys = _face_keys(c.elements, HEX20_FACES)
        uniq, counts = np.unique(keys, axis=0, return_counts=True)
        assert counts.max() == 2
        corner_keys = np.unique(_face_keys(c.elements, HEX8_FACES[:, :4]), axis=0)
        assert corner_keys.shape[0] == uniq.shape[0]  # the mid-edge nodes agree wherever the corners do
        n_cap = 2 * jersey_hexes.section.quads.shape[0]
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
        mesh_centrelines([path], 0.75, HexSettings(element_type="C3D8"))

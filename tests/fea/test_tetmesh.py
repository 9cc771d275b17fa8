"""Tetrahedral meshes of STEP solids (gmsh in a child process): elements, caps, quality, failures named by stage.

The STEP files are built with CadQuery in the fixtures (conftest.py); knitcad.fea itself never imports a CAD kernel.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from knitcad.errors import MeshError
from knitcad.fea.tetmesh import tet_mesh_step
from knitcad.params import FabricParams

R = FabricParams().yarn_radius
H = R / 2  # the element size callers use


def test_mesh_one_element_set_per_course(mesh2):
    m = mesh2
    assert m.course_names == ["course_00", "course_01"]
    assert m.element_type == "C3D4"
    assert np.all(np.isfinite(m.nodes)) and m.nodes.shape[1] == 3
    seen = set()
    for c in m.courses:
        assert c.elements.ndim == 2 and c.elements.shape[1] == 4 and c.n_elements > 500
        assert c.elements.min() >= 0 and c.elements.max() < m.n_nodes
        nodes = set(np.unique(c.elements).tolist())
        assert not (nodes & seen), "courses must not share nodes"
        seen |= nodes
        # corner volumes positive (ABAQUS node order), no inverted element
        a, b, cc, d = (m.nodes[c.elements[:, i]] for i in range(4))
        vol = np.einsum("ij,ij->i", np.cross(b - a, cc - a), d - a) / 6
        assert vol.min() > 0
        # tube volume ~ pi R^2 L: the faceted mesh is a little smaller
        assert 0.9 * 27.1 < vol.sum() < 1.2 * 32.5
    assert m.n_elements == sum(c.n_elements for c in m.courses)


def test_mesh_quality(mesh2):
    assert mesh2.min_scaled_jacobian > 0
    assert mesh2.min_sicn > 0
    for c in mesh2.courses:
        assert c.min_scaled_jacobian > 0


def test_caps_found_on_their_planes(mesh2, chain2):
    _, ends = chain2
    for c, course_ends in zip(mesh2.courses, ends):
        assert len(c.cap_nodes) == 2
        assert np.allclose(c.cap_areas, math.pi * R**2, rtol=1e-3)
        assert abs(c.yarn_radius - R) < 1e-3
        # match each cap to a path end (END0 = lexicographically smaller centre)
        for k in range(2):
            ids = c.cap_nodes[k]
            assert ids.size >= 10
            p = mesh2.nodes[ids]
            dist = [np.linalg.norm(c.cap_centres[k] - e[0]) for e in course_ends]
            origin, normal = course_ends[int(np.argmin(dist))]
            assert min(dist) < 1e-6
            assert np.abs((p - origin) @ normal).max() < 1e-6
            r = np.linalg.norm((p - origin) - np.outer((p - origin) @ normal, normal), axis=1)
            assert r.max() < R + 1e-6 and r.max() > 0.99 * R
        assert tuple(np.round(c.cap_centres[0], 6)) < tuple(np.round(c.cap_centres[1], 6))
        assert not set(c.cap_nodes[0]) & set(c.cap_nodes[1])
        # boundary faces cover the yarn surface exactly: same count as gmsh's triangles
        assert c.boundary_faces.shape == (c.surface_triangles.shape[0], 2)
        assert set(np.unique(c.boundary_faces[:, 1])) <= {1, 2, 3, 4}


def test_mesh_order2(chain2):
    step, _ = chain2
    m = tet_mesh_step(step, element_size=H, order=2, timeout=120)
    assert m.element_type == "C3D10"
    assert m.min_scaled_jacobian > 0
    for c in m.courses:
        assert c.elements.shape[1] == 10
        x = m.nodes
        edges = [(0, 1), (1, 2), (2, 0), (0, 3), (1, 3), (2, 3)]  # ABAQUS C3D10 mid nodes 5..10
        for k, (i, j) in enumerate(edges):
            off = np.linalg.norm(x[c.elements[:, 4 + k]] - (x[c.elements[:, i]] + x[c.elements[:, j]]) / 2, axis=1)
            assert off.max() < 0.25 * H  # curved, but the mid node of its own edge
        assert c.surface_triangles.shape[1] == 6


def test_course_count_mismatch(chain2):
    step, _ = chain2
    with pytest.raises(MeshError, match="2 solids but 3 courses"):
        tet_mesh_step(step, element_size=H, course_names=["course_00", "course_01", "course_02"])


def test_labels_reorder_courses(tmp_path, tube_chain, step_file):
    solids, _ = tube_chain(2)
    step = step_file(tmp_path / "rev.step", solids[::-1], names=["course_01", "course_00"])
    m = tet_mesh_step(step, element_size=0.6)
    assert m.course_names == ["course_00", "course_01"]
    # course_00 is the arch whose legs end at y = 0
    assert np.allclose(m.courses[0].cap_centres[:, 1], 0.0, atol=1e-6)


def test_timeout_names_stage(chain2):
    step, _ = chain2
    with pytest.raises(MeshError, match=r"timed out after .* during stage '(start|import|volumes|caps|mesh)'"):
        tet_mesh_step(step, element_size=H, timeout=0.05)


def test_bad_step_file(tmp_path):
    bad = tmp_path / "bad.step"
    bad.write_text("ISO-10303-21;\nthis is not a STEP file\n")
    with pytest.raises(MeshError, match="stage '(import|volumes)'"):
        tet_mesh_step(bad, element_size=H, timeout=60)


def test_solid_without_caps(tmp_path, step_file):
    import cadquery as cq

    torus = cq.Solid.makeTorus(3.0, R)
    step = step_file(tmp_path / "torus.step", [torus])
    with pytest.raises(MeshError, match=r"stage 'caps'.*0 planar faces"):
        tet_mesh_step(step, element_size=H, timeout=60)


def test_fea_imports_no_cad_kernel():
    code = (
        "import sys, knitcad.fea, knitcad.fea.tetmesh, knitcad.fea.deck, knitcad.fea.pipeline, knitcad.fea.calculix\n"
        "bad = [m for m in ('cadquery', 'OCP') if m in sys.modules]\n"
        "assert not bad, bad\n"
    )
    root = Path(__file__).resolve().parents[2]
    subprocess.run([sys.executable, "-c", code], check=True, cwd=root)

"""Binary glTF export: read back by an independent reader (trimesh), against the solids and the STEP file."""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest

import knitcad
from knitcad.cad import GLB_SCALE, _occ, read_step, write_glb
from knitcad.cad.gltf import GlbExport
from knitcad.errors import CadError
from knitcad.io.palette import course_colour, linear_rgb

trimesh = pytest.importorskip("trimesh")


@pytest.fixture(scope="module")
def paper(tmp_path_factory) -> tuple[knitcad.FabricModel, Path, Path]:
    """The paper's fabric, its STEP file and its glb file (default tessellation)."""
    out = tmp_path_factory.mktemp("glb")
    fabric = knitcad.build("paper")
    step = fabric.write_step(out / "fabric.step")
    glb = fabric.write_glb(out / "fabric.glb")
    return fabric, step, glb


def _deflection(fabric: knitcad.FabricModel) -> float:
    return fabric.tolerances.tessellation * fabric.params.yarn_radius


def test_one_named_watertight_mesh_per_course(paper) -> None:
    fabric, _, glb = paper
    scene = trimesh.load(glb, file_type="glb", process=False)  # as written: no merging by the reader
    names = [c.name for c in fabric.centrelines]
    assert names == [f"course_{j:02d}" for j in range(4)]
    assert sorted(scene.geometry) == names
    for name in names:
        mesh = scene.geometry[name]
        assert mesh.is_watertight, name
        assert mesh.is_winding_consistent, name
        assert mesh.volume > 0, name  # outward normals
        assert len(mesh.faces) > 1000  # a tessellation, not a box
    # One node per course, named like its mesh (what viewers list).
    assert sorted(scene.graph.nodes_geometry) == names


def test_volumes_match_the_solids_within_the_deflection(paper) -> None:
    """Every mesh point lies within d of the surface: |V_mesh - V| <= area * d = (2 d / R) V.

    A polygon inscribed in the circle whose chords all sag by d loses (4/3) d / R
    of the section (a chord cuts 2/3 of its sag on average), so the inscribed
    mesh is short by less than that; 2 d / R bounds it for any triangle shape.
    """
    fabric, _, glb = paper
    scene = trimesh.load(glb, file_type="glb", process=False)
    d, R = _deflection(fabric), fabric.params.yarn_radius
    solid_volumes = {s.name: s.volume for s in fabric.solids}
    mesh_volumes = {name: m.volume / GLB_SCALE**3 for name, m in scene.geometry.items()}
    for name, v in solid_volumes.items():
        assert mesh_volumes[name] < v, name  # inscribed: every vertex on the convex section
        assert abs(mesh_volumes[name] / v - 1.0) <= 2.0 * d / R, name
    total_mesh, total_solid = sum(mesh_volumes.values()), sum(solid_volumes.values())
    assert abs(total_mesh / total_solid - 1.0) <= 2.0 * d / R
    # And as coarse as asked: a mesh losing less than 0.1 d / R would not have used the deflection given.
    assert abs(total_mesh / total_solid - 1.0) >= 0.1 * d / R


def test_bounding_box_is_the_step_files_in_metres(paper) -> None:
    fabric, step, glb = paper
    scene = trimesh.load(glb, file_type="glb", process=False)
    shapes = read_step(step)
    boxes = np.array([_occ.bounding_box(shape) for _, shape in shapes])
    step_box = np.array([boxes[:, 0].min(axis=0), boxes[:, 1].max(axis=0)])
    d = _deflection(fabric)
    # Within the deflection d (the mesh's vertices are on the surface; between them it sags by up to d).
    np.testing.assert_allclose(scene.bounds, step_box * GLB_SCALE, rtol=0.0, atol=d * GLB_SCALE)
    assert np.all(scene.bounds[0] >= step_box[0] * GLB_SCALE - 1e-9)  # inside the solids' box
    assert np.all(scene.bounds[1] <= step_box[1] * GLB_SCALE + 1e-9)
    assert np.ptp(scene.bounds, axis=0)[0] == pytest.approx(4 * fabric.params.wale_spacing * GLB_SCALE, rel=0.1)


def test_course_colours_of_the_palette(paper) -> None:
    _, _, glb = paper
    scene = trimesh.load(glb, file_type="glb", process=False)
    for j in range(4):
        material = scene.geometry[f"course_{j:02d}"].visual.material
        factor = np.asarray(material.baseColorFactor, dtype=float) / 255.0  # trimesh keeps 8 bits
        np.testing.assert_allclose(factor[:3], linear_rgb(course_colour(j)), atol=0.5 / 255 + 1e-9)
        assert factor[3] == 1.0


def test_file_states_metres_and_the_deflection(paper) -> None:
    fabric, _, glb = paper
    data = glb.read_bytes()
    assert data[:4] == b"glTF" and struct.unpack("<I", data[4:8])[0] == 2
    length = struct.unpack("<I", data[12:16])[0]
    tree = json.loads(data[20 : 20 + length])
    assert tree["asset"]["extras"]["units"] == "m"
    assert tree["asset"]["extras"]["chordal_deflection_mm"] == pytest.approx(_deflection(fabric))
    assert tree["asset"]["generator"].startswith("knitcad ")


def test_report_names_the_glb(paper) -> None:
    fabric, _, glb = paper
    section = fabric.report()["glb"]
    assert section["file"] == glb.name == "fabric.glb"
    assert section["units"] == "m" and section["scale"] == GLB_SCALE
    assert section["chordal_deflection"] == pytest.approx(0.05 * fabric.params.yarn_radius)
    assert section["meshes"] == 4 and section["watertight"] is True
    scene = trimesh.load(glb, file_type="glb", process=False)
    assert section["triangles"] == sum(len(m.faces) for m in scene.geometry.values())
    assert section["max_volume_deviation"] <= section["volume_bound"] == pytest.approx(0.1)


def test_finer_deflection_gets_closer(paper, tmp_path) -> None:
    """Halving d: more triangles, and a volume nearer the solid's (the error scales with d)."""
    fabric, _, _ = paper
    solids = fabric.solids[:1]
    d = _deflection(fabric)
    coarse = write_glb(solids, tmp_path / "coarse.glb", deflection=d)
    fine = write_glb(solids, tmp_path / "fine.glb", deflection=d / 2)
    assert isinstance(fine, GlbExport)
    assert fine.triangles > 1.5 * coarse.triangles
    assert abs(fine.meshes[0].volume_deviation) < 0.75 * abs(coarse.meshes[0].volume_deviation)


def test_bad_deflection_writes_nothing(paper, tmp_path) -> None:
    fabric, _, _ = paper
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(CadError, match="chordal deflection"):
            write_glb(fabric.solids, tmp_path / "x.glb", deflection=bad)
    assert list(tmp_path.iterdir()) == []


def test_failed_write_leaves_the_old_file(paper, tmp_path, monkeypatch) -> None:
    fabric, _, _ = paper
    target = tmp_path / "fabric.glb"
    target.write_bytes(b"old")

    def broken(self, *args, **kwargs):
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(trimesh.Scene, "export", broken)
    with pytest.raises(CadError, match="disk on fire"):
        write_glb(fabric.solids[:1], target, deflection=_deflection(fabric))
    assert target.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["fabric.glb"]


# -- the closed-mesh check ------------------------------------------------------


TETRA = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2]])


def test_closed_mesh_fault_accepts_a_closed_tetrahedron() -> None:
    assert _occ.closed_mesh_fault(TETRA, 4) == ""


@pytest.mark.parametrize(
    "triangles, n, words",
    [
        (TETRA[:3], 4, "bound one triangle only"),
        (np.vstack([TETRA[:3], TETRA[3, ::-1]]), 4, "same way"),
        (np.vstack([TETRA[:3], [[0, 3, 3]]]), 4, "degenerate"),
        (TETRA, 5, "used by no triangle"),
    ],
    ids=["hole", "flipped", "degenerate", "unused-vertex"],
)
def test_closed_mesh_fault_names_the_fault(triangles, n, words) -> None:
    assert words in _occ.closed_mesh_fault(triangles, n)


def test_faces_are_closed_only_once_welded(paper) -> None:
    """BRepMesh meshes each face apart: the edges two faces share are two copies until welded."""
    fabric, _, _ = paper
    solid = fabric.solids[0]
    mesh = _occ.triangulate(solid.shape, _deflection(fabric))
    assert _occ.closed_mesh_fault(mesh.triangles, len(mesh.vertices)) == ""
    faces = len(solid.tube.patches) + 2
    # Each section circle (faces - 1 of them) is shared by two faces, each seam by one face twice.
    assert mesh.welded > 2 * (faces - 1)
    assert mesh.weld_tolerance == pytest.approx(_occ.WELD_FRACTION * _deflection(fabric))
    # Welding joined copies only: no two vertices left closer than a hundred weld tolerances.
    from scipy.spatial import cKDTree

    assert not cKDTree(mesh.vertices).query_pairs(100 * mesh.weld_tolerance)


def test_courses_tessellated_in_worker_processes(paper, tmp_path) -> None:
    """Through a pool (shapes as BinTools bytes): the same meshes as in this process, to the triangle."""
    from knitcad import parallel

    fabric, _, _ = paper
    solids = fabric.solids[:2]
    d = _deflection(fabric)
    here = write_glb(solids, tmp_path / "here.glb", deflection=d)
    with parallel.ProcessPool(2) as pool:
        there = write_glb(solids, tmp_path / "there.glb", deflection=d, executor=pool, seconds=1e9)
        assert pool.started
    assert there.meshes == here.meshes
    assert (tmp_path / "there.glb").read_bytes() == (tmp_path / "here.glb").read_bytes()

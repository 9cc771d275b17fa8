"""The Python API as the README shows it."""

from __future__ import annotations

import numpy as np
import pytest

import knitcad


@pytest.fixture(scope="module")
def fabric():
    return knitcad.build("kp;pk")


def test_build_returns_centrelines_and_checks(fabric):
    assert [c.name for c in fabric.centrelines] == ["course_00", "course_01"]
    g = fabric.measurements
    R = fabric.params.yarn_radius
    assert g.passed, g.failures
    # 2 columns x 1 course pair x 4 crossings.
    assert len(g.contacts) == 8
    assert g.min_gap >= -1e-3 * R


def test_solids_and_assembly(fabric):
    solids = fabric.solids
    assert len(solids) == 2
    for s, c in zip(solids, fabric.centrelines):
        # Precise volume against pi R^2 L (0.2 %, the solid checks' tolerance).
        np.testing.assert_allclose(s.volume, np.pi * fabric.params.yarn_radius**2 * c.length, rtol=2e-3)
    asm = fabric.to_assembly()
    names = [child.name for child in asm.children]
    assert names == ["course_00", "course_01"]
    vols = sorted(child.obj.Volume() for child in asm.children)
    # cadquery's default Volume() is coarser than the precise one (docs: ~2 %).
    np.testing.assert_allclose(vols, sorted(s.volume for s in solids), rtol=0.03)


def test_report_has_versions(fabric):
    rep = fabric.report()
    assert rep["knitcad_version"] == knitcad.__version__
    assert rep["cadquery_version"] and rep["opencascade_version"]
    assert rep["status"] == "ok"


def test_mesh_creates_its_folder(fabric, tmp_path):
    out = tmp_path / "fea" / "deeper"
    run = fabric.mesh(out, element_size=fabric.params.yarn_radius)
    # Hexahedra are swept from the centrelines: no STEP round trip.
    assert (out / "fabric.inp").is_file() and (out / "mesh.vtu").is_file() and not (out / "fabric.step").exists()
    assert run.mesh.element_type == "C3D20R" and set(run.files) == {"fabric.inp", "mesh.vtu"}
    tets = fabric.mesh(tmp_path / "tet", elements="tet", element_size=fabric.params.yarn_radius)
    assert (tmp_path / "tet" / "fabric.step").is_file() and tets.mesh.element_type == "C3D4"


def test_invalid_centrelines_raise_geometry_error():
    # A curvature bound above the smallest bend radius the relaxed fabric
    # actually has (measured first, without the check) must be refused. (Not
    # a contact tolerance: the relaxation's stop uses that one, and a
    # tighter value makes it relax further and pass; on this machine's
    # numba/scipy the paper's fabric then meets the tighter tolerance.)
    loose = knitcad.build("paper", require_valid=False)
    rmin = loose.measurements.min_curvature_radius / loose.params.yarn_radius
    assert rmin > 1.2
    tight = knitcad.DEFAULT_TOLERANCES.__class__(min_curvature_radius=1.5 * rmin)
    with pytest.raises(knitcad.GeometryError, match="bends to radius"):
        knitcad.build("paper", tolerances=tight)
    f = knitcad.build("paper", tolerances=tight, require_valid=False)
    assert not f.measurements.passed

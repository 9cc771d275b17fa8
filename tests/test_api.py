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
    g = fabric.geometry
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


def test_report_has_versions_and_munden(fabric):
    rep = fabric.report()
    assert rep["knitcad_version"] == knitcad.__version__
    assert rep["cadquery_version"] and rep["opencascade_version"]
    m = rep["loop_length"]["munden"]
    l_mean = rep["loop_length"]["model_mean_per_stitch"]
    p = fabric.params
    np.testing.assert_allclose(m["Kc"], l_mean / p.course_spacing, rtol=1e-12)
    np.testing.assert_allclose(m["Kw"], l_mean / p.wale_spacing, rtol=1e-12)
    np.testing.assert_allclose(m["Ks"], m["Kc"] * m["Kw"], rtol=1e-12)
    np.testing.assert_allclose(m["Kc_over_Kw"], p.wale_spacing / p.course_spacing, rtol=1e-12)
    np.testing.assert_allclose(rep["loop_length"]["peirce"], p.peirce_loop_length, rtol=1e-12)

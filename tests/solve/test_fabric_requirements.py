"""The built fabrics meet the model's requirements, measured independently (tests/independent.py).

Each fabric's yarns.json is measured by the independent checker (dense
samples, a k-d tree and scipy.optimize on the exact cubics; no knitcad
kernel) and held to the requirements; the report's own figures, measured by
the package's kernels, must agree with it to 1e-4 R.
"""

from __future__ import annotations

import independent
import numpy as np
import pytest
from cases import PARAM_SETS

import knitcad
from knitcad.io.yarns_json import write_yarns_json
from knitcad.params import DEFAULT_TOLERANCES
from knitcad.solve.centreline_checks import half_stitch_lengths

pytestmark = pytest.mark.slow

# The paper's 4 x 4 holds all eight cells; the single-cell patterns are kept
# small (every interior stitch of them is the same cell) to keep CI short.
PATTERNS = ["paper", "jersey:3x3", "rib1x1:4x3", "garter:3x4", "seed:3x3"]
CASES = [(pattern, pset) for pset in PARAM_SETS for pattern in PATTERNS] + [
    ("rib1x1:4x4", "default"),  # the paper's figure 3
    ("jersey:4x4", "default"),  # and figure 8
]
TOL = DEFAULT_TOLERANCES
AGREE = 1e-4  # independent and package measurements agree to this, in R

_built: dict[tuple[str, str], knitcad.FabricModel] = {}


def fabric(pattern: str, pset: str) -> knitcad.FabricModel:
    key = (pattern, pset)
    if key not in _built:
        _built[key] = knitcad.build(pattern, PARAM_SETS[pset], require_valid=False)
    return _built[key]


@pytest.mark.parametrize(("pattern", "pset"), CASES)
def test_fabric_requirements(pattern, pset, tmp_path):
    f = fabric(pattern, pset)
    p = f.params
    R = p.yarn_radius
    assert f.relaxation is not None and f.relaxation.minimization.success, f.relaxation.minimization.message
    m = independent.measure(write_yarns_json(tmp_path / "yarns.json", f.yarns))
    # No two pieces of yarn closer than 2R anywhere (tolerance 1e-3 R).
    assert m.min_gap >= -TOL.interpenetration * R, m.min_gap
    # Every crossing of two courses is a contact at the target gap: 4 per
    # stitch and course pair.
    n = f.pattern
    gaps = np.array(sorted(g for _, _, g in m.crossing_gaps))
    assert gaps.size == 4 * n.n_cols * (n.n_rows - 1)
    np.testing.assert_allclose(gaps, p.contact_gap, atol=TOL.contact * R)
    assert m.min_curvature_radius > TOL.min_curvature_radius * R
    # Each spline (leg, half head) within 5 % of its target length.
    np.testing.assert_allclose(half_stitch_lengths(f.yarns), half_stitch_lengths(f.assembled), rtol=TOL.length)
    # The report's figures agree with the independent ones.
    rep = f.report()
    g = rep["geometry_checks"]
    assert g["passed"], g["failures"]
    assert abs(g["min_gap"] - m.min_gap) <= AGREE * R
    assert abs(g["min_curvature_radius"] - m.min_curvature_radius) <= AGREE * R
    np.testing.assert_allclose(sorted(c["gap"] for c in rep["contacts"]), gaps, atol=AGREE * R)
    for c in rep["courses"]:
        np.testing.assert_allclose(c["loop_length_per_stitch"], m.stitch_lengths[c["name"]], atol=AGREE * R)


@pytest.mark.parametrize("pattern", ["jersey:4x4", "paper"])
def test_stitch_spacing_is_kept_exactly(pattern):
    f = fabric(pattern, "default")
    W, C = f.params.wale_spacing, f.params.course_spacing
    for c in f.centrelines:
        pts = c.control_points[1:-1]
        sinkers = pts[0::16]
        apexes = pts[8::16]
        np.testing.assert_allclose(sinkers[:, 0], np.arange(f.pattern.n_cols + 1) * W, atol=1e-12)
        np.testing.assert_allclose(apexes[:, 0], (np.arange(f.pattern.n_cols) + 0.5) * W, atol=1e-12)
        np.testing.assert_allclose(np.diff(sinkers[:, 1]), 0.0, atol=1e-12)
        np.testing.assert_allclose(sinkers[:, 1], c.course * C, atol=1e-12)

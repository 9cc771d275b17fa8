"""The O-grid section of a yarn: cells, circle nodes, area and second moment; the rule on elements around."""

from __future__ import annotations

import math

import numpy as np
import pytest

from knitcad.errors import ParameterError
from knitcad.fea.hexsettings import HexSettings
from knitcad.fea.options import MeshOptions
from knitcad.fea.section import section_layout, section_mesh, section_properties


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


@pytest.mark.parametrize("bad", [4, 6, 10, 0, -8])
def test_bad_around_is_refused_by_every_holder(bad):
    """One rule (element_types.check_around) for the section, the hexahedral settings and the mesh options."""
    for make in (section_layout, lambda a: HexSettings(around=a), lambda a: MeshOptions(around=a)):
        with pytest.raises(ParameterError, match="multiple of 4 and at least 8"):
            make(bad)
    with pytest.raises(ParameterError, match="must be an integer"):
        HexSettings(around=8.0)

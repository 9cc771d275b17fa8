"""Which tetrahedral yarn meshes touch: the surface gap of the two-link chain, found at the designed gap."""

from __future__ import annotations

from knitcad.fea.touching import find_touching_pairs, surface_gap
from knitcad.params import FabricParams

GAP = FabricParams().contact_gap
H = FabricParams().yarn_radius / 2


def test_touching_pairs(mesh2):
    assert find_touching_pairs(mesh2, gap=GAP) == [(0, 1)]
    g = surface_gap(mesh2, 0, 1)
    assert GAP * 0.5 < g < GAP + 0.3 * H
    # a strict tolerance below the true gap finds nothing
    assert find_touching_pairs(mesh2, gap=GAP, tolerance=0.001) == []

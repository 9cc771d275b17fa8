"""The eight optimized cells meet the requirements, measured independently of the optimizer.

Each cell's own two splines and the replicas of its neighbours (the problem
the optimizer solved, from :func:`knitcad.solve.unit_cells.unit_cell_curveset`) are
measured by ``tests/independent.py`` (scipy, no knitcad kernel).
"""

from __future__ import annotations

import independent
import numpy as np
import pytest
from cases import PARAM_SETS

from knitcad.api import load_or_optimize_unit_cells
from knitcad.errors import OptimizationError
from knitcad.knit.unit_cells import ALL_CONTEXTS, unit_cell_map
from knitcad.params import DEFAULT_TOLERANCES, FabricParams
from knitcad.solve.unit_cells import unit_cell_curveset

pytestmark = pytest.mark.slow

TOL = DEFAULT_TOLERANCES


def _pieces(cs, nodes):
    return [
        independent.Course(f"piece{k}", independent.catmull_rom_to_bezier(cs.piece_nodes(nodes, k)), np.array([0, 4]))
        for k in range(len(cs.pieces))
    ]


@pytest.mark.parametrize("pset", list(PARAM_SETS))
def test_cells_meet_the_requirements(pset):
    p = PARAM_SETS[pset]
    R = p.yarn_radius
    lib = load_or_optimize_unit_cells(p)
    for ctx in ALL_CONTEXTS:
        cmap = unit_cell_map(ctx, p)
        cs = unit_cell_curveset(cmap)
        nodes = cs.nodes(cmap.free_from_nodes(lib.cells.nodes[ctx.index]))
        pieces = _pieces(cs, nodes)
        yarn = [pc.course for pc in cs.pieces]
        active = [k for k, pc in enumerate(cs.pieces) if pc.active]
        pairs = sorted({(min(a, b), max(a, b)) for a in active for b in range(len(pieces)) if yarn[a] != yarn[b]})
        gaps = np.array([g for _, _, g in independent.crossing_gaps(pieces, R, pairs=pairs)])
        name = ctx.name
        # The legs pass through the head below: at least two crossings, each a contact at the target gap.
        assert gaps.size >= 2, name
        np.testing.assert_allclose(gaps, p.contact_gap, atol=TOL.contact * R, err_msg=name)
        assert independent.min_surface_gap(pieces, R, yarns=yarn) >= -TOL.interpenetration * R, name
        own = [pieces[k] for k in active]
        assert independent.min_curvature_radius(own) > TOL.min_curvature_radius * R, name
        start = _pieces(cs, cs.nodes(cmap.x0))
        lengths = [sum(independent.stitch_lengths([c])[c.name]) for c in own]
        targets = [sum(independent.stitch_lengths([start[k]])[start[k].name]) for k in active]
        np.testing.assert_allclose(lengths, targets, rtol=TOL.length, err_msg=name)


def test_impossible_loop_names_the_requirement_and_the_amount(tmp_path, monkeypatch):
    monkeypatch.setenv("KNITCAD_CACHE", str(tmp_path))
    # Accepted by FabricParams (2R < C, W > 4 d) but far too thick a yarn for
    # the loop to pass without overlap or folding.
    p = FabricParams(wale_spacing=25.0, course_spacing=12.8, yarn_radius=3.0)
    with pytest.raises(OptimizationError) as info:
        load_or_optimize_unit_cells(p)
    msg = str(info.value)
    import re

    m = re.match(
        r"cell (\w{3}/L\w): a contact misses its target gap 0\.005 mm by ([\d.]+) mm \(([\d.]+) R; allowed 0\.01 R\)$",
        msg,
    )
    assert m, msg
    miss_mm, miss_r = float(m.group(2)), float(m.group(3))
    assert miss_r > TOL.contact
    assert miss_mm / p.yarn_radius == pytest.approx(miss_r, rel=5e-3)

"""One yarn extruded into hexahedra: breaks placed exactly, an oblique break's section on its plane."""

from __future__ import annotations

import numpy as np
import pytest

from knitcad.errors import MeshError, ParameterError
from knitcad.fea.extrude import Break, extrude_yarn
from knitcad.fea.hexquality import corner_scaled_jacobians
from knitcad.fea.hexsettings import HexSettings
from knitcad.fea.section import section_mesh
from knitcad.geometry.spline import CatmullRom


@pytest.mark.parametrize("element_type", ["C3D20R", "C3D8"])
def test_an_oblique_break_puts_its_section_on_the_plane(synth, element_type):
    """A break with an axis: every node of its section on the plane y = const, the circle nodes still at R.

    The wavy course crosses y = 1.5 at about 60 degrees to the plane's normal; the extrusion's stations
    either side are tilted, every element keeps a positive Jacobian.
    """
    from knitcad.solve.periodic_box import chain_point, plane_crossings

    path = synth.wavy_course()
    bez = path.bezier
    crossings = plane_crossings(bez, 1, 1.5)
    u = float(crossings[np.argmin(np.abs(crossings - path.n_segments / 2))])  # far from both ends
    t = chain_point(bez, u, 1)
    assert 0.3 < abs(t[1]) / np.linalg.norm(t) < 0.9  # oblique
    R = 0.75
    settings = HexSettings(element_type=element_type)
    section = section_mesh(settings.around, settings.order)
    y = extrude_yarn(bez, R, settings, section, breaks=[Break(u, axis=1)])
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
        extrude_yarn(bez, R, settings, section, breaks=[Break(u + 1.0), Break(u)])
    # Too oblique for its room: an error naming the cut, not inverted elements.
    near_end = float(crossings[0])
    with pytest.raises(MeshError, match="too obliquely|could not be placed"):
        extrude_yarn(bez, R, settings, section, breaks=[Break(near_end, axis=1)])

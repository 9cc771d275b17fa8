"""Contact settings: what they refuse, and the defaults they resolve to for a mesh."""

from __future__ import annotations

import numpy as np
import pytest

from knitcad.errors import ParameterError
from knitcad.fea.contact import ContactSettings


def test_bad_settings_are_refused():
    with pytest.raises(ParameterError, match="friction must be >= 0"):
        ContactSettings(friction=-1.0)
    with pytest.raises(ParameterError, match="stiffness must be positive"):
        ContactSettings(stiffness=0.0)
    with pytest.raises(ParameterError, match="contact type must be SURFACE TO SURFACE or NODE TO SURFACE"):
        ContactSettings(type="GENERAL")


def test_defaults_resolve_from_the_mesh(mesh2):
    """K = 10 E / h, lambda = K / 10, margin R + h, reach 3.5 R (R from the cap areas)."""
    r = ContactSettings().resolved(mesh2, 1000.0)
    h = mesh2.element_size
    radius = float(np.mean([c.yarn_radius for c in mesh2.courses]))
    assert r.stiffness == pytest.approx(10 * 1000.0 / h) and r.stick_slope == pytest.approx(r.stiffness / 10)
    assert r.margin == pytest.approx(radius + h) and r.reach == pytest.approx(3.5 * radius)
    given = ContactSettings(stiffness=5e3, stick_slope=1.0, margin=0.1, reach=2.0, adjust=0.01).resolved(mesh2, 1.0)
    assert (given.stiffness, given.stick_slope, given.margin, given.reach, given.adjust) == (5e3, 1.0, 0.1, 2.0, 0.01)

"""The hexahedral mesh's settings: the measured defaults, and what they refuse."""

from __future__ import annotations

import math

import pytest

import knitcad
from knitcad.errors import ParameterError
from knitcad.fea.hexsettings import HexSettings


def test_default_settings_are_the_measured_ones():
    s = HexSettings()
    assert (s.element_type, s.around, s.order) == ("C3D20R", 8, 2)
    assert s.spacing(0.75) == 1.5
    # Quadratic section sag at 8 around: R (2 pi / 8)^4 / 512, 0.00056 mm for R = 0.75 -- below the 0.005 mm gap.
    assert s.section_sag(0.75) == pytest.approx(0.75 * (math.pi / 4) ** 4 / 512)
    assert s.section_sag(0.75) < 0.2 * knitcad.FabricParams().contact_gap


def test_bad_settings_are_refused():
    with pytest.raises(ParameterError, match="element type must be one of C3D8, C3D8I, C3D8R, C3D20, C3D20R"):
        HexSettings(element_type="C3D4")
    with pytest.raises(ParameterError, match="element_size must be a positive number"):
        HexSettings(element_size=0.0)
    with pytest.raises(ParameterError, match="grading must be positive"):
        HexSettings(grading=math.nan)
    assert HexSettings(element_type="C3D8").order == 1 and HexSettings(element_type="C3D8").spacing(0.75) == 0.75

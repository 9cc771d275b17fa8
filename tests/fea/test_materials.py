"""The yarn materials and their deck cards."""

from __future__ import annotations

import pytest

from knitcad.errors import ParameterError
from knitcad.fea.materials import Material, TransverselyIsotropic, material_lines


def test_isotropic_cards():
    assert material_lines(Material()) == ["*MATERIAL, NAME=YARN", "*ELASTIC", "1000., 0.35"]
    assert material_lines(Material(density=1.38e-9))[-2:] == ["*DENSITY", "1.38e-09"]
    with pytest.raises(ParameterError, match="poisson_ratio must be in"):
        Material(poisson_ratio=0.5)


def test_transversely_isotropic_cards():
    m = TransverselyIsotropic()
    assert m.transverse_shear_modulus == pytest.approx(100.0 / 2.8) and m.youngs_modulus == 1000.0
    assert material_lines(m) == [
        "*MATERIAL, NAME=YARN",
        "*ELASTIC, TYPE=ENGINEERING CONSTANTS",
        "1000., 100., 100., 0.35, 0.35, 0.4, 50., 50.",
        "35.71428571",
    ]
    with pytest.raises(ParameterError, match="unstable"):
        TransverselyIsotropic(axial_poisson=4.0)
    with pytest.raises(ParameterError, match="shear modulus must be a positive number"):
        TransverselyIsotropic(shear_modulus=0.0)

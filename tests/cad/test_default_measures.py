"""Files that clients measure right with their default settings: OpenCascade's default BRepGProp rule.

FreeCAD's ``Shape.Volume`` / ``Shape.Area`` and gmsh's ``getMass`` use
``BRepGProp`` without an accuracy, a fixed Gauss rule per face (see
:mod:`knitcad.geometry.tube`); before, it read ``knitcad build k``'s solid
1.1 % short (0.98935), kp;pk's 0.65 % and 0.32 %, the paper's up to 0.4 %.
"""

from __future__ import annotations

import math

import pytest
from OCP.BRepGProp import BRepGProp
from OCP.GProp import GProp_GProps

import knitcad
from knitcad.cad import read_iges, read_step

#: Within 1e-3 of the exact tube's volume pi R^2 L and area 2 pi R L + 2 pi R^2.
DEFAULT_RULE_TOLERANCE = 1e-3


def default_volume_and_area(shape) -> tuple[float, float]:
    v, a = GProp_GProps(), GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, v)
    BRepGProp.SurfaceProperties_s(shape, a)
    return v.Mass(), a.Mass()


def _check(fabric, shapes) -> list[tuple[float, float]]:
    R = fabric.params.yarn_radius
    devs = []
    for shape, solid in zip(shapes, fabric.solids, strict=True):
        L = solid.centreline_length
        v, a = default_volume_and_area(shape)
        devs.append((v / (math.pi * R * R * L) - 1.0, a / (2 * math.pi * R * L + 2 * math.pi * R * R) - 1.0))
    worst = max(max(abs(dv), abs(da)) for dv, da in devs)
    assert worst <= DEFAULT_RULE_TOLERANCE, devs
    return devs


@pytest.mark.parametrize("spec", ["k", "kp;pk", "paper"])
def test_default_rule_measures_the_solids_and_their_files(spec, tmp_path) -> None:
    fabric = knitcad.build(spec)
    _check(fabric, [s.shape for s in fabric.solids])
    _check(fabric, [shape for _, shape in read_step(fabric.write_step(tmp_path / "f.step"))])
    _check(fabric, read_iges(fabric.write_iges(tmp_path / "f.iges")))


@pytest.mark.slow
@pytest.mark.parametrize("spec", ["jersey", "reverse-jersey", "garter", "rib1x1", "rib2x2", "seed", "jersey:16x4"])
def test_default_rule_measures_every_preset(spec, tmp_path) -> None:
    fabric = knitcad.build(spec)
    _check(fabric, [shape for _, shape in read_step(fabric.write_step(tmp_path / "f.step"))])

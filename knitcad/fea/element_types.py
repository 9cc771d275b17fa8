"""The ABAQUS element types of the two mesh families, and the section's size rule (no numpy: options use them).

Hexahedra are swept from the centrelines (:mod:`knitcad.fea.hexmesh`),
tetrahedra meshed by gmsh from the STEP solids (:mod:`knitcad.fea.tetmesh`).
"""

from __future__ import annotations

from numbers import Integral

from ..errors import ParameterError

__all__ = ["HEX_ELEMENT_TYPES", "MIN_AROUND", "TET_ELEMENT_TYPES", "check_around"]

#: ABAQUS hexahedra the extrusion writes, by nodes per element.
HEX_ELEMENT_TYPES = {"C3D8": 8, "C3D8I": 8, "C3D8R": 8, "C3D20": 20, "C3D20R": 20}
#: ABAQUS tetrahedra gmsh writes, by element order.
TET_ELEMENT_TYPES = {"C3D4": 1, "C3D10": 2}
#: The fewest element edges on the circle of a hexahedral section (4 core cells, one ring of 8).
MIN_AROUND = 8


def check_around(around: object) -> int:
    """``around`` if it is a valid count of element edges on the circle: a multiple of 4, at least 8.

    Raises
    ------
    ParameterError
        Not an integer, or too small, or not a multiple of 4.
    """
    if isinstance(around, bool) or not isinstance(around, Integral):
        raise ParameterError(f"around must be an integer, got {around!r}")
    if around < MIN_AROUND or around % 4:
        raise ParameterError(f"around must be a multiple of 4 and at least {MIN_AROUND}, got {around}")
    return int(around)

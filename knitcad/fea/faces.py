"""The faces of the elements, numbered as ABAQUS numbers them (S1, S2, ...), for tetrahedra and hexahedra."""

from __future__ import annotations

import numpy as np

from .hexquality import HEX8_FACES, HEX20_FACES

__all__ = ["TET10_FACES", "TET_FACES", "face_table"]

#: Corner nodes (0-based) of the four faces of a tetrahedron, ABAQUS S1..S4.
TET_FACES = np.array([[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]], dtype=np.int64)
#: All nodes (0-based) of the four faces of a 10-node tetrahedron: 3 corners, then 3 mid-edges.
TET10_FACES = np.array([[0, 1, 2, 4, 5, 6], [0, 3, 1, 7, 8, 4], [1, 3, 2, 8, 9, 5], [2, 3, 0, 9, 7, 6]], dtype=np.int64)


def face_table(element_type: str) -> tuple[np.ndarray, np.ndarray]:
    """(corner nodes of each face, all nodes of each face), 0-based, by ABAQUS face id - 1."""
    if element_type.startswith("C3D20"):
        return HEX8_FACES, HEX20_FACES
    if element_type.startswith("C3D8"):
        return HEX8_FACES, HEX8_FACES
    if element_type == "C3D10":
        return TET_FACES, TET10_FACES
    return TET_FACES, TET_FACES

"""The solid meshes the deck and VTU writers take: gmsh tetrahedra or swept hexahedra."""

from __future__ import annotations

from .hexmesh import HexMesh
from .tetmesh import TetMesh

__all__ = ["SolidMesh"]

#: A mesh of every yarn: :class:`~knitcad.fea.tetmesh.TetMesh` or :class:`~knitcad.fea.hexmesh.HexMesh`.
SolidMesh = TetMesh | HexMesh

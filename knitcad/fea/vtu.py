"""VTU files of the yarn meshes for ParaView: ``mesh.vtu`` and ``result.vtu``.

Written with meshio (hexahedron20 / tetra10 cells need VTK's node order and
the XML layout; meshio maps ABAQUS's order to VTK's, and for these element
types the two orders agree), atomically through :func:`knitcad.io.atomic.atomic_write`.
Cell data ``course`` holds each element's course index; the result file adds
the point data ``displacement`` (mm) at the last converged increment.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..io.atomic import atomic_write
from .meshes import SolidMesh

__all__ = ["write_vtu"]

_MESHIO_CELL = {4: "tetra", 10: "tetra10", 8: "hexahedron", 20: "hexahedron20"}


def write_vtu(mesh: SolidMesh, path: str | os.PathLike[str], displacement: np.ndarray | None = None) -> Path:
    """Write the mesh (and optionally a displacement field) as a VTU file.

    Parameters
    ----------
    mesh : TetMesh or HexMesh
    path : path-like
    displacement : (n_nodes, 3) float, optional
        Nodal displacements (NaN where unknown).

    Returns
    -------
    Path
        ``path``.
    """
    import meshio

    conn = np.concatenate([c.elements for c in mesh.courses])
    kind = _MESHIO_CELL[conn.shape[1]]
    course = np.concatenate([np.full(c.n_elements, c.index, dtype=np.int32) for c in mesh.courses])
    point_data = {} if displacement is None else {"displacement": np.asarray(displacement, dtype=float)}
    m = meshio.Mesh(mesh.nodes, [(kind, conn)], point_data=point_data, cell_data={"course": [course]})
    return atomic_write(path, lambda tmp: meshio.write(tmp, m, file_format="vtu"), suffix=".vtu")

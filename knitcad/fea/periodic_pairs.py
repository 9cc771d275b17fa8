"""The node pairs of a periodic cell's mesh: each node on a cell face and its partner one period on.

Made by :func:`knitcad.fea.periodic.mesh_periodic_cell`, held by
:attr:`knitcad.fea.hexmesh.HexMesh.periodic`, turned into ``*EQUATION``
constraints by :mod:`knitcad.fea.periodic_bc`. Its own module so that the
mesh types and the periodic mesher both import it one way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry.periodic import PeriodicBox, Periods

__all__ = ["PAIR_MATCH", "PeriodicPairs"]

#: Largest allowed distance between a node's translate and its partner, relative to the period.
PAIR_MATCH = 1e-9


@dataclass(frozen=True, eq=False)
class PeriodicPairs:
    """The node pairs of a periodic mesh's opposite faces.

    Attributes
    ----------
    box : PeriodicBox
        The cell box (periods ``box.periods``).
    x_pairs : (p, 2) int
        Rows ``(node on x = x0 + px, its partner on x = x0)``, 0-based: the
        first is the second translated by ``(px, 0, 0)``.
    y_pairs : (q, 2) int
        Rows ``(node on y = y0 + py, its partner on y = y0)``.
    piece_course : (k,) int
        The course of the repeat each course of the mesh (a piece) belongs to.
    max_mismatch : float
        Largest ``|x[dependent] - x[partner] - period| / period`` over every pair.
    """

    box: PeriodicBox
    x_pairs: np.ndarray
    y_pairs: np.ndarray
    piece_course: np.ndarray
    max_mismatch: float

    @property
    def periods(self) -> Periods:
        """The lattice."""
        return self.box.periods

    @property
    def face_nodes(self) -> np.ndarray:
        """Sorted indices of every node on a periodic cell face (either side of a pair)."""
        return np.unique(np.concatenate([self.x_pairs.ravel(), self.y_pairs.ravel()]))

    def as_dict(self) -> dict[str, Any]:
        """Return the pairs as report.json's ``mesh.periodic`` block lists them."""
        return {
            "periods": self.periods.as_dict(),
            "box": self.box.as_dict(),
            "x_pairs": int(self.x_pairs.shape[0]),
            "y_pairs": int(self.y_pairs.shape[0]),
            "max_mismatch": self.max_mismatch,
        }

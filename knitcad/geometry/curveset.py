"""Curve sets: Catmull-Rom curves whose control points are an affine function of free variables.

The common ground of cell optimization and fabric relaxation.

Pure numpy; the matrix may be a scipy sparse matrix.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._types import BoolArray, FloatArray, IntArray
from .spline import segment_weights


@dataclass(frozen=True)
class CurvePiece:
    """One curve of the set.

    ``start``/``n_nodes``: its control polygon is ``nodes[start:start + n_nodes]``.
    ``course``: yarn it belongs to (pieces of one course are one yarn).
    ``pos0``/``direction``: position along that yarn, in segments, of the
    piece's segment 0 and whether the piece runs with (+1) or against (-1) the
    yarn -- used to skip pairs of segments that are neighbours along the yarn.
    ``active``: whether the piece's own energies count and its pairs are searched
    (unit-cell optimization: the unit cell's own two splines; replicas are passive).
    ``label``: for reports.
    """

    start: int
    n_nodes: int
    course: int
    pos0: float
    direction: int = 1
    active: bool = True
    label: str = ""

    @property
    def n_segments(self) -> int:
        """Number of cubic segments of the piece."""
        return self.n_nodes - 3


@dataclass(frozen=True)
class LengthGroup:
    """Consecutive segments of one piece whose total length is held near ``target``."""

    piece: int
    first_segment: int
    n_segments: int
    target: float
    label: str = ""


@dataclass(frozen=True)
class CurveSet:
    """Curves with control points ``(matrix @ x + offset).reshape(-1, 3)``.

    ``matrix`` (3 N, n) dense array or scipy sparse matrix; ``offset`` (3 N,).
    """

    matrix: Any  # (3 N, n) dense ndarray or scipy sparse matrix
    offset: FloatArray
    pieces: tuple[CurvePiece, ...]
    length_groups: tuple[LengthGroup, ...] = ()
    # Derived segment tables, filled in __post_init__.
    seg_window: np.ndarray = field(init=False, repr=False)  # (S, 4) int node indices
    seg_piece: np.ndarray = field(init=False, repr=False)  # (S,) int
    seg_local: np.ndarray = field(init=False, repr=False)  # (S,) int
    seg_course: np.ndarray = field(init=False, repr=False)  # (S,) int
    seg_pos: np.ndarray = field(init=False, repr=False)  # (S,) float, yarn position of the segment centre
    seg_active: np.ndarray = field(init=False, repr=False)  # (S,) bool
    piece_seg0: np.ndarray = field(init=False, repr=False)  # (P,) int first global segment
    piece_n_segments: np.ndarray = field(init=False, repr=False)  # (P,) int
    group_segments: np.ndarray = field(init=False, repr=False)  # (G, k) int global segments, -1 padded
    group_targets: np.ndarray = field(init=False, repr=False)  # (G,) float target lengths

    def __post_init__(self) -> None:
        windows, piece, local, course, pos, active, seg0 = [], [], [], [], [], [], []
        total = 0
        for k, pc in enumerate(self.pieces):
            s = pc.n_segments
            seg0.append(total)
            total += s
            idx = pc.start + np.arange(s)
            windows.append(idx[:, None] + np.arange(4)[None, :])
            piece.append(np.full(s, k))
            local.append(np.arange(s))
            course.append(np.full(s, pc.course))
            pos.append(pc.pos0 + pc.direction * (np.arange(s) + 0.5))
            active.append(np.full(s, pc.active))
        cat = np.concatenate
        object.__setattr__(self, "seg_window", cat(windows).astype(np.int64))
        object.__setattr__(self, "seg_piece", cat(piece).astype(np.int64))
        object.__setattr__(self, "seg_local", cat(local).astype(np.int64))
        object.__setattr__(self, "seg_course", cat(course).astype(np.int64))
        object.__setattr__(self, "seg_pos", cat(pos).astype(float))
        object.__setattr__(self, "seg_active", cat(active).astype(bool))
        object.__setattr__(self, "piece_seg0", np.array(seg0, dtype=np.int64))
        object.__setattr__(self, "piece_n_segments", np.array([p.n_segments for p in self.pieces], dtype=np.int64))
        k = max((g.n_segments for g in self.length_groups), default=0)
        groups = -np.ones((len(self.length_groups), k), dtype=np.int64)
        for i, g in enumerate(self.length_groups):
            groups[i, : g.n_segments] = self.piece_seg0[g.piece] + g.first_segment + np.arange(g.n_segments)
        object.__setattr__(self, "group_segments", groups)
        object.__setattr__(self, "group_targets", np.array([g.target for g in self.length_groups], dtype=float))

    @property
    def n_free(self) -> int:
        """Number of free variables."""
        return int(self.matrix.shape[1])

    @property
    def n_segments(self) -> int:
        """Number of segments over all pieces."""
        return int(self.seg_window.shape[0])

    @property
    def segment_tables(
        self,
    ) -> tuple[IntArray, IntArray, IntArray, IntArray, FloatArray, BoolArray, IntArray, IntArray]:
        """The segment tables in the order the kernels take them.

        ``(seg_window, seg_piece, seg_local, seg_course, seg_pos, seg_active,
        piece_seg0, piece_n_segments)``.
        """
        return (
            self.seg_window, self.seg_piece, self.seg_local, self.seg_course,
            self.seg_pos, self.seg_active, self.piece_seg0, self.piece_n_segments,
        )  # fmt: skip

    def nodes(self, x: FloatArray) -> FloatArray:
        """Control points, (N, 3) float."""
        return np.asarray(self.matrix @ x + self.offset).reshape(-1, 3)

    def pull_back(self, node_grad: FloatArray) -> FloatArray:
        """Gradient w.r.t. nodes (N, 3) -> gradient w.r.t. x (n,)."""
        m = self.matrix
        g = node_grad.reshape(-1)
        return np.asarray(m.T @ g).reshape(-1)

    def piece_nodes(self, nodes: FloatArray, k: int) -> FloatArray:
        """Control points of piece ``k``: (n_nodes, 3) float."""
        pc = self.pieces[k]
        return nodes[pc.start : pc.start + pc.n_nodes]

    def locate(self, piece: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Piece parameters -> global segment indices and local t, both (m,)."""
        nseg = self.piece_n_segments[piece]
        k = np.clip(np.floor(u).astype(np.int64), 0, nseg - 1)
        return self.piece_seg0[piece] + k, u - k

    def evaluate(
        self, nodes: FloatArray, piece: np.ndarray, u: np.ndarray, order: int = 0
    ) -> tuple[FloatArray, np.ndarray, FloatArray]:
        """Points (or derivatives) at piece parameters.

        Returns the values (m, 3), the global segment index (m,) and the weights
        (m, 4) of the segment's window nodes (for scattering gradients).
        """
        seg, t = self.locate(piece, u)
        w = segment_weights(t, order)
        vals = np.einsum("mj,mjd->md", w, nodes[self.seg_window[seg]])
        return vals, seg, w

"""The eight unit cells: contexts, initial control points, links and locks.

Pure numpy. Conventions (``docs/geometry.md``): X along a course,
Y up the wales, Z through the thickness (+Z = technical face).

What a cell is
--------------
The cell of stitch ``(i, j)`` holds the *legs* of ``(i, j)`` (course ``j``,
from its sinker at the column boundary up to the neck) and the *head* of the
stitch below, ``(i, j - 1)`` (course ``j - 1``, from its neck up to the apex on
the column's centre plane), whose loop those legs pass through. Only the left
half is stored; the right half is its mirror in the plane ``x = W / 2``. This is
the docs' cell ("the head of (i, j) and the legs of (i, j + 1)") indexed by the
upper stitch, the one whose legs it holds.

A cell's shape depends on (docs, "the paper's unit cells"):

* the centre stitch -- a knit cell is the Z-mirror of a purl cell, so cells are
  stored for a purl centre and flipped;
* the stitch above (it decides on which side the neck of the legs runs into the
  head: the loop above is pulled through that head);
* the stitch below (it decides the side of the head's own neck);
* the stitch to the left (when it differs, the sinker loop between them must
  cross the fabric's mid-plane at the column boundary).

Below/above each same or different gives the paper's four vertical triples
(PPP, PPK, KPK, KPP, read below-centre-above for a purl centre), times the left
neighbour: eight cells.

Control points
--------------
Leg nodes 0..6 and head nodes 0..6 as in the paper. Nodes 1..5 of each spline
lie in the cell; 0 and 6 are exterior and *linked*:

* leg 0 is leg 2 reflected in the plane ``x = 0`` (and through ``z = 0`` when the
  left neighbour differs), so the tangent at the sinker (leg 1) is that of the
  mirrored left neighbour -- continuous across the column boundary;
* head 6 is head 4 reflected in ``x = W / 2``: the tangent at the apex (head 5)
  is along +X, continuous with the mirrored right half;
* leg 6 follows head 2 and head 0 follows leg 4 of the neighbouring cell above /
  below (flipped when that stitch differs; each spline is stored in the frame of
  its own course, so no shift), so the leg leaving the cell at
  leg 5 enters the head of the cell above at its head 1 with the same tangent;
* head 1 *is* leg 5 of the cell below: one point of course ``j - 1``.

Locks keep W and C exactly: leg 1 (the sinker) and head 5 (the apex) are locked
in X and Y -- they sit on the column boundary and the column centre plane -- and
the nodes two cells share (sinker, neck) are locked entirely. See
:data:`N_FREE` for the count and the reasons.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from enum import Enum

import numpy as np

from .._types import FloatArray
from ..params import FabricParams
from .pattern import Pattern, Stitch


class Relation(Enum):
    """How a neighbour stitch relates to the centre stitch."""

    SAME = "same"
    DIFFERENT = "different"


@dataclass(frozen=True)
class UnitCellContext:
    """One of the eight purl-centred cells: relations of below, above, left."""

    below: Relation
    above: Relation
    left: Relation

    @property
    def index(self) -> int:
        """0..7, stable: bit 2 = below differs, bit 1 = above differs, bit 0 = left differs."""
        return (
            4 * (self.below is Relation.DIFFERENT)
            + 2 * (self.above is Relation.DIFFERENT)
            + (self.left is Relation.DIFFERENT)
        )

    @property
    def triple(self) -> str:
        """The paper's name of the vertical triple (below, centre, above), purl centre."""
        b = "K" if self.below is Relation.DIFFERENT else "P"
        a = "K" if self.above is Relation.DIFFERENT else "P"
        return f"{b}P{a}"

    @property
    def name(self) -> str:
        """Short name, e.g. ``KPP/LK`` (vertical triple, then the left neighbour's kind)."""
        left = "K" if self.left is Relation.DIFFERENT else "P"
        return f"{self.triple}/L{left}"

    @classmethod
    def from_index(cls, index: int) -> UnitCellContext:
        """Return the context with index 0..7 (see :attr:`index`)."""
        if not 0 <= index < 8:
            raise ValueError(f"cell index must be 0..7, got {index}")

        def rel(bit: int) -> Relation:
            return Relation.DIFFERENT if index & bit else Relation.SAME

        return cls(below=rel(4), above=rel(2), left=rel(1))


ALL_CONTEXTS: tuple[UnitCellContext, ...] = tuple(UnitCellContext.from_index(k) for k in range(8))


@dataclass(frozen=True)
class UnitCellPlacement:
    """Which cell a stitch uses and how it is mirrored.

    ``z_sign`` is +1 for a purl centre (stored cell as is) and -1 for a knit
    centre (the Z-mirror of the purl cell).
    """

    context: UnitCellContext
    z_sign: int

    @property
    def knit(self) -> bool:
        """Whether the centre stitch is knit (the purl cell mirrored in Z)."""
        return self.z_sign < 0


def _relation(centre: Stitch, other: Stitch | None) -> Relation:
    # Missing neighbours (fabric edges) are treated as copies of the centre:
    # the bottom course's legs pass through no head, the top course's heads
    # lie as if a stitch of the same kind were pulled through them, and the
    # yarn ends at the left and right edges as if the fabric went on.
    if other is None or other is centre:
        return Relation.SAME
    return Relation.DIFFERENT


def placement(pattern: Pattern, i: int, j: int, periodic: bool = False) -> UnitCellPlacement:
    """Cell and mirror for stitch ``(i, j)``.

    Free edges (the default): rows above the top (``j == pattern.n_rows``)
    are virtual copies of the top row, so the top course's heads have a cell
    (heads only, no legs), and missing neighbours count as the same stitch.

    ``periodic``: the pattern is one repeat of a fabric that tiles the plane,
    so every index wraps around (row ``-1`` is the top row of the repeat
    below, column ``-1`` the last column); there are no edge cases.
    """
    if periodic:
        n, m = pattern.n_cols, pattern.n_rows
        centre = pattern.stitch(i % n, j % m)
        below: Stitch | None = pattern.stitch(i % n, (j - 1) % m)
        above: Stitch | None = pattern.stitch(i % n, (j + 1) % m)
        left: Stitch | None = pattern.stitch((i - 1) % n, j % m)
    else:
        top = pattern.n_rows - 1
        jj = min(j, top)
        centre = pattern.stitch(i, jj)
        below = pattern.get(i, j - 1) if j - 1 <= top else centre
        above = pattern.get(i, j + 1) if j + 1 <= top else None
        left = pattern.get(i - 1, jj)
    ctx = UnitCellContext(
        below=_relation(centre, below),
        above=_relation(centre, above),
        left=_relation(centre, left),
    )
    # Knit = Z-mirror of purl: on the purl cell the legs pass behind (-Z) the
    # head below; on a knit stitch they pass in front (+Z).
    return UnitCellPlacement(context=ctx, z_sign=-1 if centre is Stitch.KNIT else 1)


# ---------------------------------------------------------------------------
# Initial control points
# ---------------------------------------------------------------------------
#
# Coefficients a = (a_x, a_y, a_z), node = (a_x W, a_y C, a_z R), for the left
# half of a purl stitch, each spline in the frame of its own course (origin at
# the stitch's left column boundary, x = i W, y = j C).
#
# Derived from Peirce's plain-knit loop (F. T. Peirce, "Geometrical principles
# applicable to the design of functional fabrics", Textile Research Journal 17
# (1947) 123-147): in projection the needle loop (head) is a circular arc of
# centreline radius about W/4 centred on the wale line, joined by near-straight
# legs to the sinker arcs at the column boundaries; the loop rises about 1.8 C
# above its sinker so that the head of course j holds the legs of course j + 1
# above the sinkers of course j + 1; in the thickness the yarn bends by one
# yarn diameter between crossings (Peirce's 3-D loop: every interlacing
# displaces the two yarns by d). Nodes between crossings sit at +-R, so the two
# yarns at a crossing are about 2 R apart before optimization.
#
# Signs (purl centre): the legs pass *behind* (-Z) the head below (crossing
# "a"), and the sinker loop passes *in front* (+Z) of the legs of the course
# below where it meets them (crossing "b").
LEG_COEFFS = np.array(
    [
        # a_x,  a_y,   a_z       node
        [0.00, 0.00, 0.0],  # 1 sinker (z from the left neighbour; see below)
        [0.095, 0.09, 1.25],  # 2 sinker in front of the course below
        [0.21, 0.40, 0.0],  # 3
        [0.265, 0.72, -1.25],  # 4 leg behind the head below
        [0.245, 1.00, -1.0],  # 5 neck (z from the stitch above; see below)
    ]
)
HEAD_COEFFS = np.array(
    [
        [0.175, 1.27, -1.25],  # 2 head's neck behind the sinker of the course above
        [0.19, 1.54, 0.0],  # 3
        [0.32, 1.77, 1.25],  # 4 head in front of the legs above
        [0.50, 1.84, 1.25],  # 5 apex, on the column's centre plane
    ]
)
#: z coefficient of the sinker (leg 1) when the left neighbour is the same.
SINKER_Z_SAME = 1.0
#: z coefficient of the neck (leg 5) when the stitch above is the same (stays
#: behind: the sinker of the course above passes in front); when it differs
#: the neck crosses the mid-plane.
NECK_Z_SAME = -1.0

#: Number of free variables per cell. The paper lists 22 (X, Y, Z of leg 2-4
#: and head 2-4, Y of leg 1 and head 5, X and Z of leg 5). Following the
#: binding docs, the boundary nodes are locked in X and Y so W and C stay
#: exact. Two more locks make cells of different contexts meet exactly: the
#: sinker (leg 1) and the neck (leg 5 = head 1 of the cell above) are shared by
#: two cells, so their positions may depend only on the two stitches they
#: join, never on one cell's optimization -- they are locked to canonical
#: points (z = 0 where the two stitches differ and the yarn crosses the
#: mid-plane, a fixed side where they are the same). Otherwise the sinker of one
#: cell's mirrored right half and the next cell's sinker, or one cell's neck and
#: the head above it, would disagree once assembled. That leaves X, Y, Z of
#: leg 2, 3, 4 and head 2, 3, 4 and Z of the apex (head 5): 3 * 6 + 1 = 19.
N_FREE = 19


@dataclass(frozen=True)
class UnitCellNodes:
    """Control points of one cell in its own frame.

    ``leg`` (7, 3) float: leg nodes 0..6, course ``j`` frame.
    ``head`` (7, 3) float: head nodes 0..6, course ``j - 1`` frame.
    """

    leg: FloatArray
    head: FloatArray


@dataclass(frozen=True)
class UnitCellMap:
    """The one place where links and locks live: free vector <-> control points.

    ``nodes = (matrix @ x + offset)`` reshaped to (14, 3): rows 0..6 leg nodes
    0..6, rows 7..13 head nodes 0..6. The map is affine because every link is
    a reflection or translation and every lock a constant.
    """

    context: UnitCellContext
    params: FabricParams
    matrix: FloatArray  # (42, n_free)
    offset: FloatArray  # (42,)
    x0: FloatArray  # (n_free,) initial free variables
    names: tuple[str, ...]  # one per free variable, e.g. "leg2.x"

    @property
    def n_free(self) -> int:
        """Number of free variables."""
        return self.x0.size

    def nodes(self, x: FloatArray) -> UnitCellNodes:
        """Return the control points for free variables ``x`` (n_free,)."""
        flat = self.matrix @ np.asarray(x, dtype=float) + self.offset
        p = flat.reshape(14, 3)
        return UnitCellNodes(leg=p[:7].copy(), head=p[7:].copy())

    def free_from_nodes(self, nodes: UnitCellNodes) -> FloatArray:
        """Inverse map: read the free variables off a set of control points."""
        flat = np.concatenate([nodes.leg, nodes.head]).reshape(-1)
        x = np.empty(self.n_free)
        for k, name in enumerate(self.names):
            x[k] = flat[_flat_index(name)]
        return x


def _flat_index(name: str) -> int:
    spline, coord = name.split(".")
    row = int(spline[-1]) + (0 if spline.startswith("leg") else 7)
    return 3 * row + "xyz".index(coord)


def _neck_z(relation: Relation, params: FabricParams) -> float:
    """Z of the neck joining a stitch's legs to its head, in the legs' cell frame."""
    return 0.0 if relation is Relation.DIFFERENT else NECK_Z_SAME * params.yarn_radius


def _sinker_z(relation: Relation, params: FabricParams) -> float:
    """Z of the sinker between a stitch and its left neighbour."""
    return 0.0 if relation is Relation.DIFFERENT else SINKER_Z_SAME * params.yarn_radius


def initial_nodes(context: UnitCellContext, params: FabricParams) -> tuple[FloatArray, FloatArray]:
    """Initial interior nodes, unlinked: leg 1..5 (5, 3) and head 2..5 (4, 3)."""
    scale = np.array([params.wale_spacing, params.course_spacing, params.yarn_radius])
    leg = LEG_COEFFS * scale
    head = HEAD_COEFFS * scale
    leg[0, 2] = _sinker_z(context.left, params)
    leg[4, 2] = _neck_z(context.above, params)
    return leg, head


def unit_cell_map(context: UnitCellContext, params: FabricParams) -> UnitCellMap:
    """Build the affine free-variable map of one cell."""
    W = params.wale_spacing
    leg_init, head_init = initial_nodes(context, params)
    flip_left = -1.0 if context.left is Relation.DIFFERENT else 1.0
    flip_above = -1.0 if context.above is Relation.DIFFERENT else 1.0
    flip_below = -1.0 if context.below is Relation.DIFFERENT else 1.0

    names: list[str] = []
    for node in ("leg2", "leg3", "leg4"):
        names += [f"{node}.x", f"{node}.y", f"{node}.z"]
    for node in ("head2", "head3", "head4"):
        names += [f"{node}.x", f"{node}.y", f"{node}.z"]
    names.append("head5.z")
    col = {name: k for k, name in enumerate(names)}
    n = len(names)

    A = np.zeros((42, n))
    b = np.zeros(42)

    def row(spline: str, node: int, coord: str) -> int:
        return 3 * (node + (0 if spline == "leg" else 7)) + "xyz".index(coord)

    # Interior and boundary nodes: free coordinate -> identity, locked -> constant.
    init = {("leg", k + 1): leg_init[k] for k in range(5)}
    init.update({("head", k + 2): head_init[k] for k in range(4)})
    for (spline, number), value in init.items():
        for c, coord in enumerate("xyz"):
            name = f"{spline}{number}.{coord}"
            r = row(spline, number, coord)
            if name in col:
                A[r, col[name]] = 1.0
            else:
                b[r] = value[c]

    def link(
        dst: tuple[str, int], src: tuple[str, int], scale: tuple[float, float, float], shift: tuple[float, float, float]
    ) -> None:
        for c, coord in enumerate("xyz"):
            rd, rs = row(dst[0], dst[1], coord), row(src[0], src[1], coord)
            A[rd] = scale[c] * A[rs]
            b[rd] = scale[c] * b[rs] + shift[c]

    # Each spline is stored in the frame of its own course, so the links below
    # need no shift in y: the head (course j - 1) continues the legs of the cell
    # below (also course j - 1), and the legs (course j) continue into the head
    # held by the cell above (also course j).
    # head 1 is leg 5 of the cell below: the same canonical neck point, whose
    # z is set by the relation between the two stitches it joins.
    link(("head", 1), ("leg", 5), (1.0, 1.0, 0.0), (0.0, 0.0, _neck_z(context.below, params)))
    # leg 0: leg 2 mirrored in x = 0, through z = 0 when the left neighbour differs.
    link(("leg", 0), ("leg", 2), (-1.0, 1.0, flip_left), (0.0, 0.0, 0.0))
    # head 6: head 4 mirrored in the centre plane x = W / 2.
    link(("head", 6), ("head", 4), (-1.0, 1.0, 1.0), (W, 0.0, 0.0))
    # leg 6 follows head 2 of the cell above; head 0 follows leg 4 of the cell below.
    link(("leg", 6), ("head", 2), (1.0, 1.0, flip_above), (0.0, 0.0, 0.0))
    link(("head", 0), ("leg", 4), (1.0, 1.0, flip_below), (0.0, 0.0, 0.0))

    x0 = np.zeros(n)
    for name, k in col.items():
        which = "leg" if name.startswith("leg") else "head"
        number = int(name.split(".")[0][len(which) :])
        x0[k] = init[(which, number)]["xyz".index(name[-1])]
    A.setflags(write=False)
    b.setflags(write=False)
    x0.setflags(write=False)
    return UnitCellMap(context=context, params=params, matrix=A, offset=b, x0=x0, names=tuple(names))


def iter_placements(pattern: Pattern, periodic: bool = False) -> Iterator[tuple[int, int, UnitCellPlacement]]:
    """Every cell of a fabric: rows 0..n_rows (the last row holds heads only).

    ``periodic``: rows 0..n_rows - 1; row 0's cell holds the head of the top
    row of the repeat below.
    """
    for j in range(pattern.n_rows + (0 if periodic else 1)):
        for i in range(pattern.n_cols):
            yield i, j, placement(pattern, i, j, periodic)

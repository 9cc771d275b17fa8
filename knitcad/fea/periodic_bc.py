"""A periodic cell's deck: reference nodes, the ``*EQUATION`` of every node pair, and the floating courses' springs.

Written for every periodic cell's mesh whatever its load (the load case then
prescribes the reference nodes, :class:`~knitcad.fea.loadcases.strain.PeriodicStep`):

- two reference nodes ``REF_X``, ``REF_Y`` after the mesh nodes, at the box
  corners their period vectors point to (they belong to no element);
- one ``*EQUATION`` u(dependent) - u(partner) - u(reference) = 0 per node
  pair of opposite cell faces and direction, the dependent nodes in
  ``PBC_X1`` / ``PBC_Y1``;
- one node ``PBC_FIX`` (held by the step against rigid translation);
- springs from the floating courses to followers of the macroscopic field
  (``PBC_FOLLOW``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MeshError
from .hexmesh import HexMesh
from .inp import fmt, id_lines
from .periodic_pairs import PeriodicPairs

__all__ = ["PERIODIC_SPRING", "REFERENCE_SETS", "PeriodicConstraints"]

#: Stiffness of a floating course's spring to the macroscopic field, per E R (see _follower_lines).
#: Measured on the jersey 2 x 2 cell, strain-xx to 1 %, same increments: over the first six increments
#: 1e-3 took 8 to 49 iterations each, 1e-2 2 to 19 (1e-4, with larger increments, failed at 60 and cut
#: back twice in the first four); at 1e-2 the springs carry 10 % of the macroscopic force at 1 % (they hold
#: the second course 1.6 um from its affine place against the contacts; reported as the curve's
#: balance), and the stress is 0.83 % from the 1 x 1 cell's, the same fabric without a floating course.
PERIODIC_SPRING = 1e-2


#: Reference nodes of a periodic deck: the displacement of each is the
#: jump of the displacement across the periodic cell along one period vector.
REFERENCE_SETS = ("REF_X", "REF_Y")

#: The node sets whose total reaction the periodic load cases print (the dependent nodes, the fixed node).
DEPENDENT_SETS = ("PBC_X1", "PBC_Y1", "PBC_FIX")


@dataclass(frozen=True, eq=False)
class PeriodicConstraints:
    """The constraints of one periodic cell's mesh, and the node ids the deck gives them.

    Attributes
    ----------
    mesh : HexMesh
        The periodic cell's mesh.
    pairs : PeriodicPairs
        Its node pairs (``mesh.periodic``).
    reference_ids : dict of str to int
        ``REF_X``, ``REF_Y`` -> node id (1-based, after the mesh nodes).
    fixed : int
        The node held against rigid translation (0-based).
    anchors : (a,) int
        The floating courses' spring nodes (0-based).
    followers : (a,) int
        The node ids (1-based) of their followers, after the reference nodes.
    """

    mesh: HexMesh
    pairs: PeriodicPairs
    reference_ids: dict[str, int]
    fixed: int
    anchors: np.ndarray
    followers: np.ndarray

    @classmethod
    def of(cls, mesh: HexMesh) -> PeriodicConstraints | None:
        """The constraints of a periodic cell's mesh (None: ``mesh`` is not one)."""
        pairs = mesh.periodic
        if pairs is None:
            return None
        reference_ids = {name: mesh.n_nodes + 1 + k for k, name in enumerate(REFERENCE_SETS)}
        fixed, anchors = _periodic_anchor_nodes(mesh, pairs)
        followers = mesh.n_nodes + 1 + len(REFERENCE_SETS) + np.arange(anchors.size)
        return cls(mesh, pairs, reference_ids, fixed, anchors, followers)

    @property
    def print_sets(self) -> tuple[str, ...]:
        """The node sets whose total reaction a step prints: the dependent nodes, the fixed node, the followers."""
        return DEPENDENT_SETS + (("PBC_FOLLOW",) if self.anchors.size else ())

    @property
    def node_ids(self) -> dict[str, int]:
        """``REF_X``, ``REF_Y``, ``PBC_FIX`` -> node id (1-based), for report.json."""
        return {**self.reference_ids, "PBC_FIX": self.fixed + 1}

    def node_lines(self) -> list[str]:
        """``*NODE`` data lines of the reference nodes and the followers (after the mesh's nodes)."""
        cb = self.pairs.box
        corners = {"REF_X": (cb.x0 + cb.periods.x, cb.y0), "REF_Y": (cb.x0, cb.y0 + cb.periods.y)}
        lines = [
            f"{nid}, {fmt(corners[name][0])}, {fmt(corners[name][1])}, 0." for name, nid in self.reference_ids.items()
        ]
        # One node per floating course, moving with the macroscopic field (its spring's other end).
        for nid, a in zip(self.followers.tolist(), self.anchors.tolist()):
            lines.append(f"{nid}, " + ", ".join(fmt(v) for v in self.mesh.nodes[a]))
        return lines

    def constraint_lines(self, first_id: int, spring_stiffness: float) -> tuple[list[str], int]:
        """The node sets, the equations and the followers' springs (ids from ``first_id``); the next free id."""
        lines = _periodic_lines(self.pairs, self.reference_ids, self.fixed)
        if self.anchors.size:
            more, first_id = _follower_lines(
                self.mesh,
                self.pairs,
                self.reference_ids,
                self.fixed,
                self.anchors,
                self.followers,
                first_id,
                spring_stiffness,
            )
            lines += more
        return lines, first_id


def _periodic_anchor_nodes(mesh: HexMesh, pairs: PeriodicPairs) -> tuple[int, np.ndarray]:
    """The node fixed against rigid translation, and the nodes of the floating courses' springs (0-based ids).

    Per course of the repeat, its first anchor is the node nearest the middle
    of its longest piece, away from every cell face: the first course's is
    the fixed node, the others' get a spring. A course that no Y face cuts
    can also turn about an axis along X without straining its X pairs, so it
    gets a second anchor, its node farthest from the first in the YZ plane.
    """
    on_face = pairs.face_nodes
    on_y = pairs.y_pairs.ravel()
    cut_in_y = {
        course
        for c, course in zip(mesh.courses, pairs.piece_course.tolist())
        if np.isin(np.concatenate(c.cap_nodes), on_y).any()
    }
    best: dict[int, tuple[float, int]] = {}
    members: dict[int, list[np.ndarray]] = {}
    for c, course in zip(mesh.courses, pairs.piece_course.tolist()):
        nodes = np.setdiff1d(np.unique(c.elements), on_face)
        if nodes.size == 0:
            continue
        members.setdefault(course, []).append(nodes)
        mid = mesh.nodes[nodes].mean(axis=0)
        pick = int(nodes[np.argmin(np.linalg.norm(mesh.nodes[nodes] - mid, axis=1))])
        if course not in best or c.length > best[course][0]:
            best[course] = (c.length, pick)
    if not best:
        raise MeshError("deck: every node of the periodic mesh lies on a periodic cell face")
    order = sorted(best)
    anchors = [best[k][1] for k in order[1:]]
    for k in order:
        if k not in cut_in_y:
            nodes = np.concatenate(members[k])
            yz = mesh.nodes[nodes, 1:] - mesh.nodes[best[k][1], 1:]
            anchors.append(int(nodes[np.argmax(np.einsum("nd,nd->n", yz, yz))]))
    return best[order[0]][1], np.array(anchors, dtype=np.int64)


def _periodic_lines(pairs: PeriodicPairs, ref_ids: dict[str, int], fix: int) -> list[str]:
    """Node sets of the reference and fixed nodes, and the ``*EQUATION`` of every pair and direction."""
    lines = [
        "** periodic boundary conditions: u(dependent) - u(partner) - u(reference) = 0 for every node pair",
        "** on opposite cell faces (REF_X across X, REF_Y across Y) and every direction",
    ]
    for name, nid in ref_ids.items():
        lines += [f"*NSET, NSET={name}", str(nid)]
    lines += ["*NSET, NSET=PBC_FIX", str(fix + 1)]
    for name, rows in (("PBC_X1", pairs.x_pairs), ("PBC_Y1", pairs.y_pairs)):
        if rows.size:
            lines.append(f"*NSET, NSET={name}")
            lines.extend(id_lines(rows[:, 0] + 1))
    for name, rows in (("REF_X", pairs.x_pairs), ("REF_Y", pairs.y_pairs)):
        for dep, ind in rows.tolist():
            for d in (1, 2, 3):
                lines += ["*EQUATION", "3", f"{dep + 1}, {d}, 1., {ind + 1}, {d}, -1., {ref_ids[name]}, {d}, -1."]
    return lines


def _follower_lines(
    mesh: HexMesh,
    pairs: PeriodicPairs,
    ref_ids: dict[str, int],
    fix: int,
    anchors: np.ndarray,
    followers: np.ndarray,
    first_id: int,
    stiffness: float,
) -> tuple[list[str], int]:
    """Springs holding each floating course's anchor node to a follower node that moves with the macroscopic field.

    The follower obeys u_f = u(fixed node) + H (x_f - x_fixed) in X and Y,
    i.e. ``*EQUATION`` u_f - u_fix - (dx / px) u_REF_X - (dy / py) u_REF_Y = 0:
    the spring resists only the course's rigid motion relative to the affine
    field, which nothing else holds while the designed gaps are open. Its
    force is printed (set ``PBC_FOLLOW``) and counted in the curve's balance.
    """
    per = pairs.periods
    lines = ["** floating courses: a weak spring from one node to a follower of the macroscopic field"]
    for nid, a in zip(followers.tolist(), anchors.tolist()):
        d = mesh.nodes[a] - mesh.nodes[fix]
        terms = [(nid, 1.0), (fix + 1, -1.0)]
        terms += [(ref_ids[n], -c) for n, c in (("REF_X", d[0] / per.x), ("REF_Y", d[1] / per.y)) if abs(c) > 1e-12]
        for dof in (1, 2, 3):
            lines += ["*EQUATION", str(len(terms))]
            lines.append(", ".join(f"{node}, {dof}, {fmt(c)}" for node, c in terms))
    lines += ["*NSET, NSET=PBC_FOLLOW", *id_lines(followers.tolist())]
    eid = first_id
    for dof in (1, 2, 3):
        lines.append(f"*ELEMENT, TYPE=SPRING2, ELSET=FOLLOW_SPRING_{dof}")
        for nid, a in zip(followers.tolist(), anchors.tolist()):
            lines.append(f"{eid}, {int(a) + 1}, {nid}")
            eid += 1
        lines += [f"*SPRING, ELSET=FOLLOW_SPRING_{dof}", f"{dof}, {dof}", fmt(stiffness)]
    return lines, eid

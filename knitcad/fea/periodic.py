"""The hexahedral mesh of a periodic cell, with conformal cut faces and the node pairs that tie them.

A periodic cell (:mod:`knitcad.solve.periodic_box`) holds each course over one
X period, cut where it leaves the box in Y. Its mesh is built so that every
node on a periodic cell face has a partner on the opposite face at exactly the period
translation, by construction rather than by matching within a tolerance:

- Each course is swept once over its whole X period, apex to apex
  (:func:`~knitcad.fea.extrude.extrude_yarn` with ``closed=True``): the frame is
  twisted evenly so that it closes, and the last section *is* the first one
  translated by ``(px, 0, 0)``. Both lie on the X faces (the tangent at an
  apex is along X).
- Every Y cut of the course is a station of that extrusion (a
  :class:`~knitcad.fea.extrude.Break` with ``axis=1``) whose section lies in
  the plane ``y = y0 + k py``: each of its nodes is moved along the yarn onto
  the plane (nodes on the circle stay on the tube), the neighbouring sections
  tilted part of the way.
- The extrusion is then split at those sections into the periodic cell's pieces, each
  translated by ``-source py`` into the box (the same pieces, names and order
  as the STEP solids: :func:`~knitcad.solve.periodic_box.centreline_pieces`).
  The two pieces either side of a cut hold copies of one section, so the
  copy on ``y1`` and the copy on ``y0`` differ by ``(0, py, 0)`` to rounding.

:class:`~knitcad.fea.periodic_pairs.PeriodicPairs` lists the pairs;
:mod:`knitcad.fea.periodic_bc` turns them into ``*EQUATION`` constraints to
two reference nodes in the deck.
Pure numpy.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from .._types import FloatArray
from ..errors import MeshError, ParameterError
from ..geometry.periodic import PeriodicBox
from ..geometry.spline import bernstein
from ..knit.assembly import FabricCentrelines
from ..solve.periodic_box import CentrelinePiece, centreline_pieces, period_chain
from .extrude import Break, YarnExtrusion, extrude_yarn
from .hexmesh import HexMesh, assemble_hex_mesh
from .hexsettings import HexSettings
from .periodic_pairs import PAIR_MATCH, PeriodicPairs
from .section import section_mesh

__all__ = ["PeriodicCellInput", "mesh_periodic_cell", "periodic_cell_contact_pairs", "piece_samples"]


def _piece(y: YarnExtrusion, a: int, b: int, order: int, ns: int, nq: int, shift: FloatArray) -> YarnExtrusion:
    """Main stations ``a..b`` of a swept yarn as a yarn of their own, translated by ``shift``."""
    lo, hi = int(y.section_start[a]), int(y.section_start[b]) + ns
    keep = (y.slab >= a) & (y.slab < b)
    faces = y.boundary_faces[(y.boundary_faces[:, 0] >= a * nq) & (y.boundary_faces[:, 0] < b * nq)].copy()
    faces[:, 0] -= a * nq
    return YarnExtrusion(
        nodes=y.nodes[lo:hi] + shift,
        elements=y.elements[keep] - lo,
        boundary_faces=faces,
        cap_nodes=(np.arange(ns), np.arange(ns) + (hi - ns - lo)),
        frames=y.frames[keep],
        slab=y.slab[keep] - a,
        length=float(y.stations[b] - y.stations[a]),
        stations=y.stations[a : b + 1] - y.stations[a],
        station_u=y.station_u[order * a : order * b + 1],
        section_start=y.section_start[a : b + 1] - lo,
        break_stations=np.zeros(0, dtype=np.int64),
    )


def mesh_periodic_cell(
    fabric: FabricCentrelines, box: PeriodicBox, radius: float, settings: HexSettings | None = None
) -> HexMesh:
    """Extrude a periodic cell's courses into hexahedra with conformal cut faces (see the module notes).

    Parameters
    ----------
    fabric : FabricCentrelines
        A periodic fabric (``fabric.periods`` set).
    box : PeriodicBox
        Its cell box (:func:`knitcad.solve.periodic_box.choose_box`).
    radius : float
        Yarn radius R (mm).
    settings : HexSettings
        Element type, elements around, spacing (as for any fabric).

    Returns
    -------
    HexMesh
        One course per piece of the periodic cell (named as the STEP solids), with
        ``periodic`` holding the node pairs.

    Raises
    ------
    ParameterError
        The fabric is not periodic.
    MeshError
        A non-positive Jacobian, or a node pair off its translate by more
        than :data:`PAIR_MATCH` of the period.
    """
    settings = settings if settings is not None else HexSettings()
    periods = fabric.periods
    if periods is None:
        raise ParameterError("a periodic mesh needs a periodic fabric (build it with periodic=True)")
    t0 = time.perf_counter()
    section = section_mesh(settings.around, settings.order, settings.layers)
    ns, nq, order = section.n_nodes, section.quads.shape[0], settings.order
    pieces = centreline_pieces(fabric, box)
    parts: dict[str, YarnExtrusion] = {}
    # (dependent piece, its local nodes, partner piece, its local nodes, axis): node i of one is node i of the other.
    links: list[tuple[str, np.ndarray, str, np.ndarray, int]] = []
    for j, path in enumerate(fabric.courses):
        chain = period_chain(path, periods)
        mine: list[CentrelinePiece] = sorted((p for p in pieces if p.course == j), key=lambda p: p.u0)
        y = extrude_yarn(chain, radius, settings, section, breaks=[Break(p.u0, axis=1) for p in mine[1:]], closed=True)
        bounds = [0, *(int(i) for i in y.break_stations), y.stations.size - 1]
        for p, a, b in zip(mine, bounds[:-1], bounds[1:]):
            parts[p.name] = _piece(y, a, b, order, ns, nq, periods.vector(0, -p.source))
        for p, q in zip(mine[:-1], mine[1:]):
            end, start = parts[p.name].cap_nodes[1], parts[q.name].cap_nodes[0]
            if p.end_face == "y1":
                links.append((p.name, end, q.name, start, 1))
            else:
                links.append((q.name, start, p.name, end, 1))
        links.append(
            (mine[-1].name, parts[mine[-1].name].cap_nodes[1], mine[0].name, parts[mine[0].name].cap_nodes[0], 0)
        )
    mesh = assemble_hex_mesh([(p.name, parts[p.name]) for p in pieces], radius, settings, section, t0)
    nodes = mesh.nodes
    starts = np.cumsum([0, *(parts[p.name].nodes.shape[0] for p in pieces)])
    offsets = {p.name: int(o) for p, o in zip(pieces, starts)}
    pairs: dict[int, list[np.ndarray]] = {0: [], 1: []}
    worst = 0.0
    for dep, dep_local, ind, ind_local, axis in links:
        rows = np.stack([dep_local + offsets[dep], ind_local + offsets[ind]], axis=1)
        period = periods.x if axis == 0 else periods.y
        t = periods.vector(1, 0) if axis == 0 else periods.vector(0, 1)
        worst = max(worst, float(np.abs(nodes[rows[:, 0]] - nodes[rows[:, 1]] - t).max()) / period)
        pairs[axis].append(rows)
    if worst > PAIR_MATCH:
        raise MeshError(
            f"mesh: a cut-face node misses its partner by {worst:.3g} of the period (allowed {PAIR_MATCH:g})"
        )
    x_pairs, y_pairs = (np.concatenate(pairs[a]) if pairs[a] else np.zeros((0, 2), np.int64) for a in (0, 1))
    dependent = np.concatenate([x_pairs[:, 0], y_pairs[:, 0]])
    if (
        np.unique(dependent).size != dependent.size
        or np.intersect1d(dependent, np.concatenate([x_pairs[:, 1], y_pairs[:, 1]])).size
    ):
        raise MeshError("mesh: a cut-face node is paired twice (a cut face touches a box edge)")
    return replace(
        mesh,
        periodic=PeriodicPairs(
            box=box,
            x_pairs=x_pairs,
            y_pairs=y_pairs,
            piece_course=np.array([p.course for p in pieces], dtype=np.int64),
            max_mismatch=worst,
        ),
    )


@dataclass(frozen=True, eq=False)
class PeriodicCellInput:
    """What the periodic mesh stage needs of a periodic fabric.

    Attributes
    ----------
    fabric : FabricCentrelines
        The periodic fabric (one repeat).
    box : PeriodicBox
        Its cell box.
    contact_points : (c, 3) float
        Its designed contacts (anywhere in the plane: they are brought into the box).
    """

    fabric: FabricCentrelines
    box: PeriodicBox
    contact_points: FloatArray

    def pieces(self) -> tuple[CentrelinePiece, ...]:
        """The cell's pieces, in mesh order."""
        return centreline_pieces(self.fabric, self.box)


def _into_box(points: FloatArray, box: PeriodicBox) -> FloatArray:
    """Translate points (c, 3) by lattice vectors into the box."""
    p = np.array(points, dtype=float).reshape(-1, 3)
    per = box.periods
    p[:, 0] -= np.floor((p[:, 0] - box.x0) / per.x) * per.x
    p[:, 1] -= np.floor((p[:, 1] - box.y0) / per.y) * per.y
    return p


def periodic_cell_contact_pairs(
    periodic_cell: PeriodicCellInput, radius: float, samples: int = 32
) -> list[tuple[int, int]]:
    """The pairs of pieces (indices in mesh order) that meet at the fabric's designed contacts.

    Each designed contact, brought into the box, lies between two yarns at
    R + gap / 2 from both centrelines, and well inside the box (the cuts keep
    clear of every contact): the two pieces whose centrelines pass within
    1.25 R of it are the pair.

    Raises
    ------
    MeshError
        A contact does not lie between exactly two pieces.
    """
    from scipy.spatial import cKDTree

    trees = []
    for pts in piece_samples(periodic_cell, samples):
        trees.append(cKDTree(pts))
    pairs: set[tuple[int, int]] = set()
    for point in _into_box(periodic_cell.contact_points, periodic_cell.box):
        near = [k for k, t in enumerate(trees) if t.query(point)[0] < 1.25 * radius]
        if len(near) != 2:
            raise MeshError(
                f"mesh: the designed contact at {np.round(point, 4).tolist()} lies between {len(near)} pieces "
                "of the periodic cell, not two"
            )
        pairs.add((min(near), max(near)))
    return sorted(pairs)


def piece_samples(periodic_cell: PeriodicCellInput, per_segment: int = 32) -> list[FloatArray]:
    """(k, 3) points along each piece's centreline, in mesh order (for the deck's contact surfaces)."""
    u = np.linspace(0.0, 1.0, per_segment + 1)
    return [np.einsum("qj,sjd->sqd", bernstein(u, 0), p.bezier).reshape(-1, 3) for p in periodic_cell.pieces()]

"""The solids of a periodic cell: the yarn in the cell box, cut at its faces, and the checks that it tiles.

A periodic fabric's cell box (:mod:`knitcad.solve.periodic_box`) holds
exactly the material of one repeat. It is built in two steps, so that the
faces on opposite sides of the box are one geometry, translated:

1. **X faces, without a boolean.** Each course is swept over one X period,
   from the apex of column 0 to the same apex one period on
   (:func:`~knitcad.solve.periodic_box.period_chain`): the usual checked
   cubic NURBS tube (:func:`~knitcad.cad.solids.make_piece_solid`). The tangent at
   an apex is along X, so its end caps are the yarn's exact circular section
   lying on the planes ``x = x0`` and ``x = x0 + px``, centred on points one
   period apart.
2. **Y faces, by one split.** ``BRepAlgoAPI_Splitter`` cuts that tube with
   the planes ``y = y0 + k py`` it crosses. The part between ``y0 + k py``
   and ``y0 + (k + 1) py``, translated by ``-k py``, is in the box: ``k = 0``
   the course's own pieces, ``k = -1`` those of the same course of the
   repeat above, ``k = 1`` of the repeat below. The two parts either side of
   a plane share its section, so a cut face on ``y = y0`` and its partner on
   ``y = y0 + py`` are the same face, translated by exactly ``py``.

Every piece is checked: one valid solid, a closed shell, a volume within
``Tolerances.solid_volume`` of pi R^2 L (its centreline length L), and the
pieces of each course add up to its tube's volume (to :data:`SPLIT_VOLUME`). The cut faces are then paired
(:func:`match_faces`): each has a partner on the opposite face of the box,
with the same area and centroid plus the period, and a boundary within
1e-6 R of its own, translated.

:func:`tiled_check` is the independent test that the periodic cell tiles the plane:
the centrelines of a 3 x 3 tiling, as continuous yarns running through every
cell face, swept and held to :func:`~knitcad.cad.interference.check_interference`
and to the centreline contact measurements.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from .._types import FloatArray
from ..errors import CadError
from ..geometry.centreline import YarnPath, course_name
from ..geometry.periodic import PeriodicBox, Periods
from ..knit.assembly import FabricCentrelines, tiling
from ..params import DEFAULT_TOLERANCES, Tolerances
from ..solve.centreline_checks import CentrelineReport, measure_centrelines
from ..solve.periodic_box import (
    BoxChoice,
    CentrelinePiece,
    centreline_pieces,
    chain_point,
    period_chain,
    plane_crossings,
)
from . import _occ
from .interference import InterferenceReport, check_interference
from .solids import CHECK_EPS, YarnSolid, YarnSolidError, bezier_length, make_piece_solid, make_yarn_solids

if TYPE_CHECKING:
    from OCP.TopoDS import TopoDS_Shape

__all__ = [
    "FACE_MATCH",
    "CellPiece",
    "CutFace",
    "PeriodicCell",
    "TiledCheck",
    "match_faces",
    "periodic_cell",
    "tiled_check",
]

#: Largest distance, in R, between a cut face's boundary and its partner's, translated.
FACE_MATCH = 1e-6
#: Relative tolerance on the sum of a course's piece volumes against its tube's,
#: and the relative accuracy of those volume integrals.
SPLIT_VOLUME = 1e-6
VOLUME_EPS = 1e-6
#: Edge samples per edge in the face matching.
FACE_SAMPLES = 16
#: Opposite faces of the box.
OPPOSITE = {"x0": "x1", "y0": "y1"}


@dataclass(frozen=True)
class CutFace:
    """A face of a piece that lies on a face of the periodic cell's box.

    Attributes
    ----------
    piece : str
        The piece's name.
    face : str
        The box face: ``x0``, ``x1`` (``x = x0 + px``), ``y0``, ``y1``.
    centroid : (3,) float
        Centroid of the face.
    area : float
        Its area.
    partner : str
        The piece holding its translate on the opposite box face.
    distance : float
        Largest distance from the face's boundary, translated by the period,
        to the partner face's boundary (sampled, projected exactly).
    centre, tangent : (3,) float
        The centreline's point on the face and its unit tangent there (for a
        mesher: the section to place on the plane).
    """

    piece: str
    face: str
    centroid: FloatArray
    area: float
    partner: str
    distance: float
    centre: FloatArray
    tangent: FloatArray

    def as_dict(self) -> dict[str, Any]:
        """Return the face as report.json lists it."""
        return {
            "piece": self.piece,
            "face": self.face,
            "centroid": [float(v) for v in self.centroid],
            "area": self.area,
            "partner": self.partner,
            "distance": self.distance,
        }


@dataclass(frozen=True)
class CellPiece:
    """One solid of the periodic cell: a piece of yarn in the box.

    Attributes
    ----------
    solid : YarnSolid
        The checked solid (``tube`` None: it has planar cut faces).
    centreline : CentrelinePiece
        Its centreline in the box, cut exactly at the faces it ends on, and
        which faces those are.
    """

    solid: YarnSolid
    centreline: CentrelinePiece


@dataclass(frozen=True)
class PeriodicCell:
    """The solids of a periodic cell, and what a mesher needs to make its cut faces conformal.

    Attributes
    ----------
    box : PeriodicBox
        The cell box (periods ``box.periods``).
    choice : BoxChoice
        How the box was placed and how clear its cuts are.
    courses : tuple of YarnSolid
        Each course's tube over one X period (apex to apex), before the Y cuts.
    pieces : tuple of CellPiece
        The solids in the box, course by course: own pieces, then those from
        the repeats above and below.
    faces : tuple of CutFace
        Every cut face, each with its partner.
    """

    box: PeriodicBox
    choice: BoxChoice
    courses: tuple[YarnSolid, ...]
    pieces: tuple[CellPiece, ...]
    faces: tuple[CutFace, ...]

    @property
    def periods(self) -> Periods:
        """The lattice."""
        return self.box.periods

    @property
    def solids(self) -> list[YarnSolid]:
        """The pieces' solids, in order: what the files hold."""
        return [p.solid for p in self.pieces]

    @property
    def max_face_distance(self) -> float:
        """Largest boundary distance between a cut face and its partner (0 with no cut face)."""
        return max((f.distance for f in self.faces), default=0.0)

    def as_dict(self) -> dict[str, Any]:
        """Return the periodic cell as report.json's ``periodic`` block lists it."""
        return {
            "periods": self.periods.as_dict(),
            "box": self.box.as_dict(),
            "box_choice": self.choice.as_dict(),
            "pieces": [
                {
                    "name": p.solid.name,
                    "course": p.centreline.course,
                    "source": {0: "own", -1: "repeat above", 1: "repeat below"}[p.centreline.source],
                    "faces": [p.centreline.start_face, p.centreline.end_face],
                    "volume": p.solid.volume,
                    "centreline_length": p.solid.centreline_length,
                }
                for p in self.pieces
            ],
            "cut_faces": [f.as_dict() for f in self.faces],
            "max_face_distance": self.max_face_distance,
            "total_volume": float(sum(p.solid.volume for p in self.pieces)),
            "tube_volume": float(sum(c.volume for c in self.courses)),
        }


def _course_pieces(
    j: int, path: YarnPath, box: PeriodicBox, pieces: Sequence[CentrelinePiece], radius: float, tolerances: Tolerances
) -> tuple[YarnSolid, list[CellPiece]]:
    """Sweep one course over its X period, split it at the Y faces, and return its tube and pieces."""
    periods = box.periods
    chain = period_chain(path, periods)
    tube = make_piece_solid(chain, radius, f"{course_name(j)}_period", j, tolerances=tolerances)
    # The planes the centreline crosses: the box keeps every other plane clear of the tube (it may meet
    # a yarn only where the yarn crosses it steeply), and the count of parts is checked below.
    lo, hi = chain.reshape(-1, 3).min(axis=0) - radius, chain.reshape(-1, 3).max(axis=0) + radius
    ks = range(math.floor((lo[1] - box.y0) / periods.y), math.ceil((hi[1] - box.y0) / periods.y) + 1)
    planes = np.array([box.y0 + k * periods.y for k in ks if plane_crossings(chain, 1, box.y0 + k * periods.y).size])
    half = 2.0 * float(np.max(hi - lo)) + 10.0 * radius
    parts = _occ.split_by_planes(tube.shape, np.array([0.0, 1.0, 0.0]), planes, half) if planes.size else [tube.shape]
    mine = [p for p in pieces if p.course == j]
    if len(parts) != len(mine):
        raise YarnSolidError(
            path.name, "solid", f"the Y faces cut the tube into {len(parts)} solids, expected {len(mine)}"
        )
    total = 0.0
    out = []
    used: set[int] = set()
    rough = [_occ.rough_bounding_box(s) for s in parts]
    for cp in mine:
        # The piece's own centreline midpoint, where the course is stored, picks its part.
        point = chain_point(chain, 0.5 * (cp.u0 + cp.u1))
        near = [k for k, b in enumerate(rough) if k not in used and np.all(b[0] <= point) and np.all(point <= b[1])]
        hits = [k for k in near if _occ.inside(parts[k], point)]
        if len(hits) != 1:
            raise YarnSolidError(cp.name, "solid", f"its centreline lies in {len(hits)} of the split solids")
        used.add(hits[0])
        shape = _occ.translated(parts[hits[0]], periods.vector(0, -cp.source))
        found = _occ.solids(shape)
        if len(found) != 1 or not _occ.is_valid(found[0]):
            raise YarnSolidError(cp.name, "validity", "the cut piece is not one valid solid")
        if _occ.free_edge_count(found[0]):
            raise YarnSolidError(cp.name, "free-edges", "the cut piece's shell is not closed")
        v = _occ.volume(found[0], VOLUME_EPS)
        a = _occ.area(found[0], CHECK_EPS)
        length = bezier_length(cp.bezier)
        # An oblique cut gains on one side what it loses on the other: pi R^2 L holds to the bend's effect.
        v_exp = math.pi * radius * radius * length
        if abs(v / v_exp - 1.0) > tolerances.solid_volume:
            raise YarnSolidError(cp.name, "volume", f"volume {v:.6g} differs from pi R^2 L = {v_exp:.6g}")
        total += v
        out.append(
            CellPiece(
                solid=YarnSolid(
                    name=cp.name,
                    course=j,
                    shape=found[0],
                    volume=v,
                    area=a,
                    centreline_length=length,
                    expected_volume=v_exp,
                    expected_area=2.0 * math.pi * radius * length,
                    radius=float(radius),
                    bezier=cp.bezier,
                    surface_error=tube.surface_error,
                ),
                centreline=cp,
            )
        )
    v_tube = _occ.volume(tube.shape, VOLUME_EPS)
    if abs(total / v_tube - 1.0) > SPLIT_VOLUME:
        raise YarnSolidError(path.name, "volume", f"its pieces hold {total:.9g} of its tube's {v_tube:.9g}")
    return tube, out


def cut_faces(shape: TopoDS_Shape, box: PeriodicBox, radius: float) -> list[tuple[str, _occ.PlanarFace]]:
    """The planar faces of a solid lying on a box face (to 1e-9 R), with the box face's name."""
    out = []
    for f in _occ.planar_face_records(shape):
        for name, (axis, value) in box.planes.items():
            if (
                abs(abs(f.normal[axis]) - 1.0) < 1e-9
                and abs(f.offset * np.sign(f.normal[axis]) - value) < 1e-9 * radius
            ):
                out.append((name, f))
    return out


def face_partners(
    faces: Sequence[tuple[str, _occ.PlanarFace]], periods: Periods, radius: float
) -> list[tuple[list[int], float]]:
    """For each cut face (box face name, face): the faces that are its translate on the opposite box face.

    A partner's centroid is within :data:`FACE_MATCH` R of the face's plus the
    period and its area the same to 1e-6. The distance is the largest from
    the face's boundary, translated, to the partner's boundary (sampled,
    projected exactly); NaN unless there is exactly one partner.
    """
    shift = {"x0": periods.vector(1, 0), "y0": periods.vector(0, 1)}
    out = []
    for name, f in faces:
        low = name in shift
        other = OPPOSITE[name] if low else next(k for k, v in OPPOSITE.items() if v == name)
        t = shift[name] if low else -shift[other]
        partners = [
            k
            for k, (n2, g) in enumerate(faces)
            if n2 == other
            and np.linalg.norm(g.centroid - f.centroid - t) < FACE_MATCH * radius
            and abs(g.area - f.area) < 1e-6 * f.area
        ]
        d = math.nan
        if len(partners) == 1:
            pts = _occ.edge_points(f.face, FACE_SAMPLES) + t
            d = float(_occ.distance_to_edges(pts, faces[partners[0]][1].face).max())
        out.append((partners, d))
    return out


def match_faces(pieces: Sequence[CellPiece], box: PeriodicBox, radius: float) -> tuple[CutFace, ...]:
    """Pair every cut face with its translate on the opposite box face.

    Raises
    ------
    CadError
        A cut face has no partner (centroid within 1e-6 R of its own plus the
        period, same area), or a piece ends on a face without a planar cut there.
    """
    records = [(p, name, f) for p in pieces for name, f in cut_faces(p.solid.shape, box, radius)]
    for p in pieces:
        ends = sorted([p.centreline.start_face, p.centreline.end_face])
        got = sorted(name for q, name, _ in records if q is p)
        if got != ends:
            raise CadError(f"{p.solid.name}: ends on the box faces {ends} but has cut faces on {got}")
    out = []
    matches = face_partners([(name, f) for _, name, f in records], box.periods, radius)
    for (p, name, f), (partners, d) in zip(records, matches):
        if len(partners) != 1:
            other = OPPOSITE.get(name) or next(k for k, v in OPPOSITE.items() if v == name)
            raise CadError(f"{p.solid.name}: its cut face on {name} has {len(partners)} partners on {other}")
        q = records[partners[0]][0]
        bez = p.centreline.bezier
        at_start = p.centreline.start_face == name
        centre = bez[0, 0] if at_start else bez[-1, 3]
        tangent = (bez[0, 1] - bez[0, 0]) if at_start else (bez[-1, 3] - bez[-1, 2])
        out.append(CutFace(p.solid.name, name, f.centroid, f.area, q.solid.name, d, centre,
                           tangent / np.linalg.norm(tangent)))  # fmt: skip
    return tuple(out)


def periodic_cell(
    fabric: FabricCentrelines, choice: BoxChoice, radius: float, tolerances: Tolerances = DEFAULT_TOLERANCES
) -> PeriodicCell:
    """Build and check the solids of a periodic cell (see the module notes).

    Parameters
    ----------
    fabric : FabricCentrelines
        A periodic fabric.
    choice : BoxChoice
        Its cell box (:func:`knitcad.solve.periodic_box.choose_box`).
    radius : float
        R.
    tolerances : Tolerances
        The tube's surface tolerance and the solid checks.

    Returns
    -------
    PeriodicCell
        The checked pieces and their paired cut faces.

    Raises
    ------
    YarnSolidError
        A tube or a piece fails its checks.
    CadError
        A cut face has no partner, or a partner is farther than
        :data:`FACE_MATCH` R.
    """
    box = choice.box
    cl = centreline_pieces(fabric, box)
    tubes, pieces = [], []
    for j, path in enumerate(fabric.courses):
        tube, mine = _course_pieces(j, path, box, cl, radius, tolerances)
        tubes.append(tube)
        pieces += mine
    faces = match_faces(pieces, box, radius)
    worst = max((f.distance for f in faces), default=0.0)
    if worst > FACE_MATCH * radius:
        raise CadError(f"a cut face misses its partner by {worst:.3g} (allowed {FACE_MATCH:g} R)")
    return PeriodicCell(box=box, choice=choice, courses=tuple(tubes), pieces=tuple(pieces), faces=faces)


@dataclass(frozen=True)
class TiledCheck:
    """The 3 x 3 tiling of a periodic cell, checked.

    Attributes
    ----------
    tiling : FabricCentrelines
        The tiling's yarns (free edges at its border): for each course of
        the repeat and each row of repeats -1, 0, 1, the yarn over three X
        periods, named ``course_02@-1`` (course 2 of the repeat below).
    interference : InterferenceReport
        :func:`~knitcad.cad.interference.check_interference` on their solids.
    measurements : CentrelineReport
        Contacts and gaps measured on the tiling's centrelines.
    seconds : float
        Time taken.
    """

    tiling: FabricCentrelines
    interference: InterferenceReport
    measurements: CentrelineReport
    seconds: float

    @property
    def passed(self) -> bool:
        """No interference anywhere, every contact at its gap, no yarn closer than allowed."""
        return self.interference.passed and self.measurements.passed

    def as_dict(self) -> dict[str, Any]:
        """Return the check as report.json's ``periodic.tiled_3x3`` block lists it."""
        g = self.measurements
        return {
            "passed": self.passed,
            "yarns": len(self.tiling.courses),
            "interference_passed": self.interference.passed,
            "near_pairs": len(self.interference.pairs),
            "booleans": self.interference.booleans,
            "interference_min_gap": self.interference.min_gap,
            "contacts": len(g.contacts),
            "max_contact_deviation": g.max_contact_deviation,
            "min_gap": g.min_gap,
            "failures": list(self.interference.failures) + list(g.failures),
            "seconds": self.seconds,
        }


def tiled_check(
    fabric: FabricCentrelines,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    *,
    executor: Executor | None = None,
    tiles: int = 3,
    strict: bool = False,
) -> TiledCheck:
    """Tile a periodic fabric ``tiles`` x ``tiles`` and check the tiling (see the module notes).

    Parameters
    ----------
    fabric : FabricCentrelines
        A periodic fabric.
    tolerances : Tolerances
        As for any fabric.
    executor : Executor, optional
        Where the sweeps and booleans may run.
    tiles : int
        Cells per side (3: every face of the centre cell has a neighbour).
    strict : bool
        Booleans at every near pair (:func:`~knitcad.cad.interference.check_interference`).

    Returns
    -------
    TiledCheck
        The interference report and the centreline measurements of the tiling.
    """
    t0 = time.perf_counter()
    tiled = tiling(fabric, tiles)
    R = fabric.params.yarn_radius
    solids = make_yarn_solids(list(tiled.courses), R, tolerances=tolerances, executor=executor)
    rep = check_interference(solids, list(tiled.courses), tolerances, strict=strict, executor=executor)
    geometry = measure_centrelines(tiled, tolerances)
    # The tiling's contacts are held to the same gap as any fabric's: a
    # failure there fails the check like an overlap.
    if not geometry.passed:
        rep = replace(rep, passed=False, failures=rep.failures + tuple(f"tiled 3 x 3: {f}" for f in geometry.failures))
    return TiledCheck(tiling=tiled, interference=rep, measurements=geometry, seconds=time.perf_counter() - t0)

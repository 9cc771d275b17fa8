"""The cubic NURBS tube as an OpenCascade solid, built face by face with shared edges.

Topology of a course of s Bezier segments (no sewing, no tolerance guessing):

* s faces, one ``Geom_BSplineSurface`` (degree 3 x 3, rational in u) each,
  FORWARD (du x dv points outward for the (N, B) circle orientation); every
  other face's circle is turned half a turn (u = 0 on -N,
  :attr:`~knitcad.geometry.tube.TubePatch.turned`);
* s + 1 section circles, each two edges (u from 0 to 1/2, N to -N, and back)
  with a vertex on N and one on -N, their 3D curves the halves of the circle
  both neighbouring patches share (:attr:`~knitcad.geometry.tube.Tube.circles`),
  their pcurves the lines v = 1 on face k and v = 0 on face k + 1, shifted by
  half a turn on a turned face (exact);
* s seam edges (u = 0 of each face: through the circles' vertices on N, or on
  -N for a turned face), pcurves u = 1 and u = 0;
* two planar caps bounded by the end circles, whose pcurves on the plane are
  the exact half circles in 2D.

Every kernel call of the construction is here; :mod:`knitcad.cad.solids`
checks the result.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from OCP.BRep import BRep_Builder
from OCP.Geom import Geom_BSplineCurve, Geom_BSplineSurface, Geom_Plane
from OCP.Geom2d import Geom2d_BSplineCurve, Geom2d_Line
from OCP.gp import gp_Ax3, gp_Dir, gp_Dir2d, gp_Pnt, gp_Pnt2d
from OCP.TColgp import TColgp_Array1OfPnt, TColgp_Array1OfPnt2d, TColgp_Array2OfPnt
from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal, TColStd_Array2OfReal
from OCP.TopAbs import TopAbs_FORWARD, TopAbs_REVERSED
from OCP.TopoDS import (
    TopoDS,
    TopoDS_Edge,
    TopoDS_Face,
    TopoDS_Iterator,
    TopoDS_Shape,
    TopoDS_Shell,
    TopoDS_Solid,
    TopoDS_Vertex,
    TopoDS_Wire,
)

from .._types import FloatArray
from ..errors import CadError
from ..geometry.tube import (
    CIRCLE_KNOTS,
    CIRCLE_MULTS,
    CIRCLE_POLES,
    CIRCLE_WEIGHTS,
    HALF_KNOTS,
    HALF_MULTS,
    HALF_ROWS,
    Tube,
    TubePatch,
)

#: Tolerance of every edge, vertex and face built (model units): the shared
#: edges are exact, so this is OCCT's confusion, far below any gap.
BUILD_TOLERANCE = 1e-7
_BUILDER = BRep_Builder()


def _reals(values: FloatArray) -> TColStd_Array1OfReal:
    a = TColStd_Array1OfReal(1, len(values))
    for i, v in enumerate(np.asarray(values, dtype=float).tolist()):
        a.SetValue(i + 1, v)
    return a


def _ints(values: list[int]) -> TColStd_Array1OfInteger:
    a = TColStd_Array1OfInteger(1, len(values))
    for i, v in enumerate(values):
        a.SetValue(i + 1, int(v))
    return a


_U_KNOTS, _U_MULTS, _U_WEIGHTS = _reals(CIRCLE_KNOTS), _ints(CIRCLE_MULTS.tolist()), _reals(CIRCLE_WEIGHTS)
_V_KNOTS: dict[int, tuple[TColStd_Array1OfReal, TColStd_Array1OfInteger]] = {}


def _v_knots(spans: int) -> tuple[TColStd_Array1OfReal, TColStd_Array1OfInteger]:
    if spans not in _V_KNOTS:
        _V_KNOTS[spans] = (_reals(np.linspace(0.0, 1.0, spans + 1)), _ints([4] + [1] * (spans - 1) + [4]))
    return _V_KNOTS[spans]


def patch_surface(patch: TubePatch) -> Geom_BSplineSurface:
    """Return a patch as a degree 3 x 3 ``Geom_BSplineSurface`` (rational circle in u)."""
    poles = patch.poles
    nu, nv = poles.shape[0], poles.shape[1]
    P = TColgp_Array2OfPnt(1, nu, 1, nv)
    W = TColStd_Array2OfReal(1, nu, 1, nv)
    for i, row in enumerate(poles.tolist()):
        w = float(CIRCLE_WEIGHTS[i])
        for j, (x, y, z) in enumerate(row):
            P.SetValue(i + 1, j + 1, gp_Pnt(x, y, z))
            W.SetValue(i + 1, j + 1, w)
    vk, vm = _v_knots(patch.spans)
    return Geom_BSplineSurface(P, W, _U_KNOTS, vk, _U_MULTS, vm, 3, 3)


#: The weights of a half circle's six poles (the circle's, with the joint on -N of weight 1).
HALF_WEIGHTS = np.array([CIRCLE_WEIGHTS[i] if i < 10 else 1.0 for i in HALF_ROWS[0]])


def _half_circle(points: FloatArray, half: int) -> Geom_BSplineCurve:
    """Half ``half`` (0: N to -N, 1: -N to N) of a section circle, from its 11 points (:attr:`Tube.circles`)."""
    rows = points[list(HALF_ROWS[half])]
    A = TColgp_Array1OfPnt(1, rows.shape[0])
    for i, (x, y, z) in enumerate(rows.tolist()):
        A.SetValue(i + 1, gp_Pnt(x, y, z))
    return Geom_BSplineCurve(A, _reals(HALF_WEIGHTS), _reals(np.array(HALF_KNOTS[half])), _ints(list(HALF_MULTS)), 3)


def _seam_curve(column: FloatArray) -> Geom_BSplineCurve:
    A = TColgp_Array1OfPnt(1, column.shape[0])
    for i, (x, y, z) in enumerate(column.tolist()):
        A.SetValue(i + 1, gp_Pnt(x, y, z))
    vk, vm = _v_knots(column.shape[0] - 3)
    return Geom_BSplineCurve(A, vk, vm, 3)


def _circle_on_plane(radius: float, mirrored: bool, half: int) -> Geom2d_BSplineCurve:
    """Half ``half`` of a section circle in its cap's plane (x along N; y along B, or -B when ``mirrored``)."""
    A = TColgp_Array1OfPnt2d(1, CIRCLE_POLES.shape[0])
    sign = -1.0 if mirrored else 1.0
    for i, (a, b) in enumerate(CIRCLE_POLES.tolist()):
        A.SetValue(i + 1, gp_Pnt2d(radius * a, sign * radius * b))
    curve = Geom2d_BSplineCurve(A, _U_WEIGHTS, _U_KNOTS, _U_MULTS, 3)
    curve.Segment(*HALF_KNOTS[half][::2])
    return curve


def _line(x0: float, y0: float, dx: float, dy: float) -> Geom2d_Line:
    return Geom2d_Line(gp_Pnt2d(x0, y0), gp_Dir2d(dx, dy))


_BOTTOM, _TOP, _RIGHT, _LEFT = _line(0, 0, 1, 0), _line(0, 1, 1, 0), _line(1, 0, 0, 1), _line(0, 0, 0, 1)
#: A half circle's pcurve on a face: its edge parameter t is u, or u + 1/2 turned (u - 1/2 for the second half).
_SHIFTED = {(v, h): _line(0.5 if h == 0 else -0.5, float(v), 1, 0) for v in (0, 1) for h in (0, 1)}


def _circle_pcurve(v: int, half: int, turned: bool) -> Geom2d_Line:
    """The pcurve of half ``half`` of the circle at v = ``v`` of a face (turned or not)."""
    if not turned:
        return _TOP if v else _BOTTOM
    return _SHIFTED[(v, half)]


@dataclass(frozen=True)
class TubeSolid:
    """A course's solid and the pieces a local solid is cut from.

    Attributes
    ----------
    solid : TopoDS_Solid
        The closed solid.
    faces : list of TopoDS_Face
        The tube faces, one per Bezier segment.
    circles : list of (TopoDS_Edge, TopoDS_Edge)
        The section circles, s + 1 (the first and last bound the caps), each its
        two halves: N to -N, then -N to N.
    tube : Tube
        The geometry it was built from.
    radius : float
        R.
    """

    solid: TopoDS_Solid
    faces: list[TopoDS_Face]
    circles: list[tuple[TopoDS_Edge, TopoDS_Edge]]
    tube: Tube
    radius: float

    @classmethod
    def of(cls, solid: TopoDS_Shape, tube: Tube, radius: float) -> TubeSolid:
        """Recover the faces and circles of a solid :func:`tube_solid` built (or a BinTools copy of one).

        The shell holds the s tube faces in order, then the caps; each tube
        face's wire runs circle k (its two halves, from the face's u = 0), the
        seam, circle k + 1 backwards, the seam backwards (the order they were
        added in, which serialisation keeps).
        """
        s = len(tube.patches)
        shells = list(_children(solid))
        found = [TopoDS.Face_s(f) for f in _children(shells[0])] if len(shells) == 1 else []
        if len(found) != s + 2:
            raise CadError(f"not a tube solid of {s} faces: found {len(found)} faces")
        circles: list[tuple[TopoDS_Edge, TopoDS_Edge]] = []
        for k, (face, patch) in enumerate(zip(found[:s], tube.patches)):
            # Every circle FORWARD, as built; a turned face meets each circle's second half first.
            edges = [TopoDS.Edge_s(e.Oriented(TopAbs_FORWARD)) for w in _children(face) for e in _children(w)]
            if len(edges) != 6:
                raise CadError(f"tube face {k} has {len(edges)} edges, not 6")
            bottom, top = (edges[0], edges[1]), (edges[4], edges[3])
            if patch.turned:
                bottom, top = bottom[::-1], top[::-1]
            if k == 0:
                circles.append(bottom)
            circles.append(top)
        return cls(TopoDS.Solid_s(solid), found[:s], circles, tube, float(radius))


def _children(shape: TopoDS_Shape) -> list[TopoDS_Shape]:
    it = TopoDS_Iterator(shape)
    out = []
    while it.More():
        out.append(it.Value())
        it.Next()
    return out


def _disk(
    circle: tuple[TopoDS_Edge, TopoDS_Edge],
    centre: FloatArray,
    frame: FloatArray,
    radius: float,
    sign: float,
    pcurve: bool = True,
) -> TopoDS_Face:
    """A planar face bounded by a section circle (its two halves); ``sign`` -1: normal -T (start cap), +1: +T (end cap).

    ``pcurve``: give the edges their exact curves on the plane (else the kernel
    projects them when it needs one, and the shared edges are left unchanged).
    """
    T, N = frame[0], frame[1]
    axis = gp_Ax3(gp_Pnt(*map(float, centre)), gp_Dir(*map(float, sign * T)), gp_Dir(*map(float, N)))
    face = TopoDS_Face()
    _BUILDER.MakeFace(face, Geom_Plane(axis), BUILD_TOLERANCE)
    if pcurve:
        for half, edge in enumerate(circle):
            _BUILDER.UpdateEdge(edge, _circle_on_plane(radius, sign < 0, half), face, BUILD_TOLERANCE)
    wire = TopoDS_Wire()
    _BUILDER.MakeWire(wire)
    # The circle runs N -> B: counter-clockwise seen from +T.
    for edge in circle if sign > 0 else [e.Reversed() for e in circle[::-1]]:
        _BUILDER.Add(wire, edge)
    wire.Closed(True)
    _BUILDER.Add(face, wire)
    return face


def _closed_solid(faces: list[TopoDS_Face]) -> TopoDS_Solid:
    shell = TopoDS_Shell()
    _BUILDER.MakeShell(shell)
    for f in faces:
        _BUILDER.Add(shell, f)
    shell.Closed(True)
    solid = TopoDS_Solid()
    _BUILDER.MakeSolid(solid)
    _BUILDER.Add(solid, shell)
    return solid


def tube_solid(tube: Tube, radius: float) -> TubeSolid:
    """Build the solid of a tube: its faces sharing section circles and seams, and two caps.

    Parameters
    ----------
    tube : Tube
        The patches and section frames (:func:`knitcad.geometry.tube.tubes`).
    radius : float
        R (for the caps' circles in their planes).

    Returns
    -------
    TubeSolid
        The solid and its faces and circles.
    """
    patches = tube.patches
    on_n, on_minus_n, circles = [], [], []
    for points in tube.circles:
        ends = []
        for p in (points[0], points[10]):
            v = TopoDS_Vertex()
            _BUILDER.MakeVertex(v, gp_Pnt(*map(float, p)), BUILD_TOLERANCE)
            ends.append(v)
        halves = []
        for half, (start, end) in enumerate(((ends[0], ends[1]), (ends[1], ends[0]))):
            e = TopoDS_Edge()
            _BUILDER.MakeEdge(e, _half_circle(points, half), BUILD_TOLERANCE)
            _BUILDER.Add(e, start.Oriented(TopAbs_FORWARD))
            _BUILDER.Add(e, end.Oriented(TopAbs_REVERSED))
            _BUILDER.Range(e, *HALF_KNOTS[half][::2])
            halves.append(e)
        on_n.append(ends[0])
        on_minus_n.append(ends[1])
        circles.append((halves[0], halves[1]))
    faces = []
    for k, patch in enumerate(patches):
        face = TopoDS_Face()
        _BUILDER.MakeFace(face, patch_surface(patch), BUILD_TOLERANCE)
        starts = on_minus_n if patch.turned else on_n
        seam = TopoDS_Edge()
        _BUILDER.MakeEdge(seam, _seam_curve(patch.poles[0]), BUILD_TOLERANCE)
        _BUILDER.Add(seam, starts[k].Oriented(TopAbs_FORWARD))
        _BUILDER.Add(seam, starts[k + 1].Oriented(TopAbs_REVERSED))
        _BUILDER.Range(seam, 0.0, 1.0)
        _BUILDER.UpdateEdge(seam, _RIGHT, _LEFT, face, BUILD_TOLERANCE)
        for v, circle in ((0, circles[k]), (1, circles[k + 1])):
            for half, edge in enumerate(circle):
                _BUILDER.UpdateEdge(edge, _circle_pcurve(v, half, patch.turned), face, BUILD_TOLERANCE)
        # The face's boundary in (u, v), counter-clockwise: circle k from u = 0 (its second half
        # first on a turned face), the seam at u = 1, circle k + 1 backwards, the seam at u = 0 backwards.
        bottom = circles[k][::-1] if patch.turned else circles[k]
        top = circles[k + 1][::-1] if patch.turned else circles[k + 1]
        wire = TopoDS_Wire()
        _BUILDER.MakeWire(wire)
        for edge in (bottom[0], bottom[1], seam, top[1].Reversed(), top[0].Reversed(), seam.Reversed()):
            _BUILDER.Add(wire, edge)
        wire.Closed(True)
        _BUILDER.Add(face, wire)
        faces.append(face)
    caps = [
        _disk(circles[0], tube.centres[0], tube.frames[0], radius, -1.0),
        _disk(circles[-1], tube.centres[-1], tube.frames[-1], radius, +1.0),
    ]
    return TubeSolid(_closed_solid(faces + caps), faces, circles, tube, float(radius))


def window_solid(ts: TubeSolid, first: int, last: int) -> TopoDS_Solid:
    """Return the solid of the tube's own faces ``first .. last - 1``, closed by disks on circles ``first`` and ``last``.

    The faces and circles are those of the exported solid, shared; the disks
    are new (a boolean run on the window in non-destructive mode leaves the
    exported solid as it was).
    """
    start = _disk(ts.circles[first], ts.tube.centres[first], ts.tube.frames[first], ts.radius, -1.0, pcurve=False)
    end = _disk(ts.circles[last], ts.tube.centres[last], ts.tube.frames[last], ts.radius, +1.0, pcurve=False)
    return _closed_solid(ts.faces[first:last] + [start, end])

"""Thin, checked wrappers around the OpenCascade (OCP) calls the CAD stage uses.

Everything here takes and returns plain OCP objects (``TopoDS_Shape`` and
friends), numpy arrays, or the core's frozen geometry values
(:class:`~knitcad.geometry.tube.Tube`). Kernel failures surface as
:class:`~knitcad.errors.CadError` (or whatever the caller re-raises them as);
nothing returns a half-built shape silently.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from OCP.BinTools import BinTools
from OCP.Bnd import Bnd_Box
from OCP.BOPAlgo import BOPAlgo_ArgumentAnalyzer
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
from OCP.BRepAlgoAPI import BRepAlgoAPI_Common, BRepAlgoAPI_Splitter
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepBuilderAPI import (
    BRepBuilderAPI_MakeEdge,
    BRepBuilderAPI_MakeFace,
    BRepBuilderAPI_MakeWire,
    BRepBuilderAPI_Transform,
)
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepClass3d import BRepClass3d_SolidClassifier
from OCP.BRepGProp import BRepGProp
from OCP.BRepOffsetAPI import BRepOffsetAPI_MakePipeShell
from OCP.Geom import Geom_BezierCurve
from OCP.GeomAbs import GeomAbs_Plane
from OCP.gp import gp_Ax2, gp_Ax3, gp_Circ, gp_Dir, gp_Pln, gp_Pnt, gp_Trsf, gp_Vec
from OCP.GProp import GProp_GProps
from OCP.Message import Message, Message_Gravity
from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds
from OCP.Standard import Standard_Failure
from OCP.TColgp import TColgp_Array1OfPnt
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_IN, TopAbs_ShapeEnum, TopAbs_SOLID
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Face, TopoDS_Shape, TopoDS_Solid, TopoDS_Wire
from OCP.TopTools import TopTools_ListOfShape

from .._types import FloatArray, IntArray
from ..errors import CadError

#: Relative accuracy asked of BRepGProp's adaptive Gauss integration. On the
#: pipe faces 1e-6 and 1e-7 agree to 3e-8; on the cubic NURBS faces 1e-6 is
#: 5e-7 off the converged value (1e-7 takes twice as long), and GProp's
#: default fixed-order rule (what gmsh and FreeCAD use) 2e-3 off.
GPROP_EPS = 1e-6

__all__ = [
    "GPROP_EPS",
    "bezier_wire",
    "circle_profile",
    "pipe_solid",
    "volume",
    "area",
    "is_valid",
    "free_edge_count",
    "self_interference_faults",
    "faces",
    "face_count",
    "solids",
    "planar_faces",
    "bounding_box",
    "Common",
    "common",
    "common_volume",
    "extent_along",
    "as_shape",
    "shape_to_bytes",
    "shape_from_bytes",
    "MESH_ANGLE",
    "WELD_FRACTION",
    "Triangulation",
    "closed_mesh_fault",
    "mesh_volume",
    "quiet_occt",
    "triangulate",
]


def _pnt(p: FloatArray) -> gp_Pnt:
    return gp_Pnt(float(p[0]), float(p[1]), float(p[2]))


def bezier_wire(bezier: FloatArray) -> TopoDS_Wire:
    """A wire of one cubic Bezier edge per segment.

    ``bezier`` (s, 4, 3) float; consecutive segments must share end points
    (they do exactly for a Catmull-Rom chain). Raises :class:`CadError` if an
    edge or the wire cannot be built.
    """
    bez = np.asarray(bezier, dtype=float)
    if bez.ndim != 3 or bez.shape[1:] != (4, 3) or bez.shape[0] < 1:
        raise CadError(f"Bezier segments must have shape (s, 4, 3), got {bez.shape}")
    maker = BRepBuilderAPI_MakeWire()
    for k, seg in enumerate(bez):
        poles = TColgp_Array1OfPnt(1, 4)
        for i in range(4):
            poles.SetValue(i + 1, _pnt(seg[i]))
        try:
            edge_maker = BRepBuilderAPI_MakeEdge(Geom_BezierCurve(poles))
        except Standard_Failure as exc:  # degenerate poles
            raise CadError(f"segment {k}: cannot build a Bezier edge: {exc}") from exc
        if not edge_maker.IsDone():
            raise CadError(f"segment {k}: BRepBuilderAPI_MakeEdge failed ({edge_maker.Error()})")
        maker.Add(edge_maker.Edge())
        if not maker.IsDone():
            raise CadError(f"segment {k}: edge does not connect to the wire ({maker.Error()})")
    return maker.Wire()


def circle_profile(centre: FloatArray, normal: FloatArray, radius: float) -> TopoDS_Wire:
    """A closed circular wire of ``radius`` centred at ``centre`` (3,) in the plane with normal ``normal`` (3,)."""
    n = np.asarray(normal, dtype=float)
    if not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0.0:
        raise CadError("start tangent of the path is zero: cannot orient the profile")
    circ = gp_Circ(gp_Ax2(_pnt(np.asarray(centre, dtype=float)), gp_Dir(*map(float, n))), float(radius))
    edge = BRepBuilderAPI_MakeEdge(circ)
    if not edge.IsDone():
        raise CadError("cannot build the circular profile edge")
    wire = BRepBuilderAPI_MakeWire(edge.Edge())
    if not wire.IsDone():
        raise CadError("cannot build the circular profile wire")
    return wire.Wire()


def pipe_solid(spine: TopoDS_Wire, profile: TopoDS_Wire) -> tuple[TopoDS_Shape | None, str]:
    """Sweep ``profile`` along ``spine`` in corrected-Frenet mode and cap it.

    Returns ``(shape, "")`` on success or ``(None, stage)`` naming the failed
    stage ('sweep' or 'solid') so the caller can raise with context. Frenet
    mode is never used: it pinches the tube at inflections.
    """
    try:
        pipe = BRepOffsetAPI_MakePipeShell(spine)
        pipe.SetMode(False)  # False = corrected Frenet (GeomFill_IsCorrectedFrenet)
        pipe.Add(profile, False, False)
        pipe.Build()
    except Standard_Failure:
        return None, "sweep"
    if not pipe.IsDone():
        return None, "sweep"
    try:
        if not pipe.MakeSolid():
            return None, "solid"
        shape = pipe.Shape()
    except Standard_Failure:
        return None, "solid"
    if shape.IsNull():
        return None, "solid"
    return shape, ""


def volume(shape: TopoDS_Shape, eps: float = GPROP_EPS) -> float:
    """Precise volume by adaptive integration (not cadquery's ``Volume()``)."""
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props, eps)
    return float(props.Mass())


def area(shape: TopoDS_Shape, eps: float = GPROP_EPS) -> float:
    """Precise surface area by adaptive integration."""
    props = GProp_GProps()
    BRepGProp.SurfaceProperties_s(shape, props, eps)
    return float(props.Mass())


def is_valid(shape: TopoDS_Shape) -> bool:
    """``BRepCheck_Analyzer`` verdict."""
    return bool(BRepCheck_Analyzer(shape).IsValid())


def free_edge_count(shape: TopoDS_Shape) -> int:
    """Number of edges bounding only one face (seams handled by ShapeAnalysis)."""
    fb = ShapeAnalysis_FreeBounds(shape, False, False)
    n = 0
    for wires in (fb.GetClosedWires(), fb.GetOpenWires()):
        ex = TopExp_Explorer(wires, TopAbs_EDGE)
        while ex.More():
            n += 1
            ex.Next()
    return n


def self_interference_faults(shape: TopoDS_Shape) -> bool:
    """True if ``BOPAlgo_ArgumentAnalyzer`` (self-interference on) finds a fault."""
    analyzer = BOPAlgo_ArgumentAnalyzer()
    analyzer.SetShape1(shape)
    analyzer.SelfInterMode = True
    analyzer.StopOnFirstFaulty = True
    # OCCT's own threads: ~1.5x on two cores, with no process to spawn.
    analyzer.SetRunParallel(True)
    try:
        analyzer.Perform()
    except Standard_Failure:
        return True
    return bool(analyzer.HasFaulty())


def _explore(shape: TopoDS_Shape, kind: TopAbs_ShapeEnum) -> list[TopoDS_Shape]:
    out = []
    ex = TopExp_Explorer(shape, kind)
    while ex.More():
        out.append(ex.Current())
        ex.Next()
    return out


def faces(shape: TopoDS_Shape) -> list[TopoDS_Face]:
    return [TopoDS.Face_s(f) for f in _explore(shape, TopAbs_FACE)]


def face_count(shape: TopoDS_Shape) -> int:
    """Number of faces of a shape."""
    return len(_explore(shape, TopAbs_FACE))


def solids(shape: TopoDS_Shape) -> list[TopoDS_Solid]:
    return [TopoDS.Solid_s(s) for s in _explore(shape, TopAbs_SOLID)]


def planar_faces(shape: TopoDS_Shape) -> list[TopoDS_Face]:
    """Faces whose underlying surface is a plane (the end caps of a tube)."""
    return [f for f in faces(shape) if BRepAdaptor_Surface(f).GetType() == GeomAbs_Plane]


def bounding_box(shape: TopoDS_Shape) -> FloatArray:
    """Tight axis-aligned box ``[[xmin, ymin, zmin], [xmax, ymax, zmax]]`` (2, 3)."""
    box = Bnd_Box()
    BRepBndLib.AddOptimal_s(shape, box, False, False)
    if box.IsVoid():
        raise CadError("empty bounding box")
    xmin, ymin, zmin, xmax, ymax, zmax = box.Get()
    return np.array([[xmin, ymin, zmin], [xmax, ymax, zmax]])


def rough_bounding_box(shape: TopoDS_Shape) -> FloatArray:
    """A box (2, 3) that holds ``shape``, possibly loosely (``BRepBndLib.Add``: fast, from the poles)."""
    box = Bnd_Box()
    BRepBndLib.Add_s(shape, box, False)
    if box.IsVoid():
        raise CadError("empty bounding box")
    xmin, ymin, zmin, xmax, ymax, zmax = box.Get()
    return np.array([[xmin, ymin, zmin], [xmax, ymax, zmax]])


def _shape_list(shape: TopoDS_Shape) -> TopTools_ListOfShape:
    out = TopTools_ListOfShape()
    out.Append(shape)
    return out


@dataclass(frozen=True)
class Common:
    """The boolean common of two solids: its volume and its depth.

    ``depth`` is the common solid's extent along the direction given to
    :func:`common` (the contact normal), or, without one, along the common
    solid's thinnest principal axis (the axis of its largest moment of
    inertia); 0 when the common is empty.
    """

    volume: float
    depth: float


def common(
    a: TopoDS_Shape, b: TopoDS_Shape, direction: FloatArray | None = None, *, keep_arguments: bool = True
) -> Common:
    """Return the volume and depth of the boolean common of two solids.

    Non-destructive by default (``keep_arguments``): local solids share faces
    and edges with the written solids, which the boolean must not touch.

    OCP 7.9 does not expose ``HasErrors`` on ``BRepAlgoAPI_Common``;
    ``IsDone`` is false exactly when the builder recorded an error. A
    non-empty result must also be valid and of non-negative volume.

    Parameters
    ----------
    a, b : TopoDS_Shape
        The solids.
    direction : (3,) float, optional
        The direction along which the depth is measured.

    Raises
    ------
    CadError
        The boolean failed or returned an invalid or negative result.
    """
    try:
        op = BRepAlgoAPI_Common()
        op.SetArguments(_shape_list(a))
        op.SetTools(_shape_list(b))
        op.SetRunParallel(True)
        op.SetNonDestructive(bool(keep_arguments))
        op.Build()
    except Standard_Failure as exc:
        raise CadError(f"BRepAlgoAPI_Common raised: {exc}") from exc
    if not op.IsDone():
        raise CadError("BRepAlgoAPI_Common failed (not done)")
    result = op.Shape()
    if result.IsNull() or not _explore(result, TopAbs_SOLID):
        return Common(0.0, 0.0)
    if not is_valid(result):
        raise CadError("BRepAlgoAPI_Common returned an invalid shape")
    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(result, props, GPROP_EPS)
    v = float(props.Mass())
    if v < -1e-12:
        raise CadError(f"BRepAlgoAPI_Common returned a negative volume {v:g}")
    if v <= 0.0:
        return Common(0.0, 0.0)
    if direction is None:
        principal = props.PrincipalProperties()
        moments = principal.Moments()
        axes = (principal.FirstAxisOfInertia(), principal.SecondAxisOfInertia(), principal.ThirdAxisOfInertia())
        axis = axes[int(np.argmax(moments))]
        direction = np.array([axis.X(), axis.Y(), axis.Z()])
    return Common(v, extent_along(result, direction))


def common_volume(a: TopoDS_Shape, b: TopoDS_Shape) -> float:
    """Return the volume of the boolean common of two solids (:func:`common`)."""
    return common(a, b).volume


def extent_along(shape: TopoDS_Shape, direction: FloatArray) -> float:
    """Return the extent of ``shape`` along ``direction`` (3,): its tight box in a frame with Z along it."""
    d = np.asarray(direction, dtype=float)
    n = float(np.linalg.norm(d))
    if not (n > 0.0 and np.isfinite(n)):
        raise CadError(f"cannot measure an extent along {direction!r}")
    trsf = gp_Trsf()
    trsf.SetTransformation(gp_Ax3(gp_Pnt(0.0, 0.0, 0.0), gp_Dir(*(d / n))))  # global -> a frame with Z along d
    moved = BRepBuilderAPI_Transform(shape, trsf, True)
    if not moved.IsDone():
        raise CadError("cannot transform a shape to measure its extent")
    box = bounding_box(moved.Shape())
    return float(box[1, 2] - box[0, 2])


def as_shape(shape_or_bytes: TopoDS_Shape | bytes) -> TopoDS_Shape:
    """A shape, given one or its BinTools bytes (what crosses a process boundary)."""
    if isinstance(shape_or_bytes, bytes | bytearray):
        return shape_from_bytes(bytes(shape_or_bytes))
    return shape_or_bytes


def shape_to_bytes(shape: TopoDS_Shape) -> bytes:
    """Serialise a shape with BinTools (OCP shapes do not pickle)."""
    buf = io.BytesIO()
    BinTools.Write_s(shape, buf)
    return buf.getvalue()


def shape_from_bytes(data: bytes) -> TopoDS_Shape:
    """Inverse of :func:`shape_to_bytes`."""
    shape = TopoDS_Shape()
    try:
        BinTools.Read_s(shape, io.BytesIO(data))
    except Standard_Failure as exc:
        raise CadError(f"cannot deserialise shape: {exc}") from exc
    if shape.IsNull():
        raise CadError("deserialised shape is null")
    return shape


#: Angle (radians) between the normals of neighbouring mesh nodes that
#: BRepMesh allows by default. With the chordal deflections used here (a
#: small fraction of R) the chordal criterion is the finer one on a tube.
MESH_ANGLE = 0.5
#: Vertices of a triangulation closer than this fraction of its chordal
#: deflection are one vertex. The copies of a node on an edge two faces
#: share coincide exactly (BRepMesh discretizes the edge once); the smallest
#: mesh edge is above 1 % of the deflection.
WELD_FRACTION = 1e-4


@dataclass(frozen=True)
class Triangulation:
    """A closed triangle mesh of a solid, from ``BRepMesh_IncrementalMesh``.

    Attributes
    ----------
    vertices : (n, 3) float
        Node positions (model units), each shared by every triangle that meets it.
    triangles : (m, 3) int
        Vertex indices, counter-clockwise seen from outside.
    deflection : float
        The chordal (linear) deflection asked of BRepMesh.
    angle : float
        The angular deflection asked of BRepMesh (radians).
    weld_tolerance : float
        Distance below which the faces' nodes were merged.
    welded : int
        Face nodes merged into another face's copy.
    """

    vertices: FloatArray
    triangles: IntArray
    deflection: float
    angle: float
    weld_tolerance: float
    welded: int

    @property
    def volume(self) -> float:
        """Enclosed volume, sum(p0 . (p1 x p2)) / 6 over the triangles (divergence theorem)."""
        p0, p1, p2 = (self.vertices[self.triangles[:, k]] for k in range(3))
        return float(np.einsum("ij,ij->i", p0, np.cross(p1, p2)).sum()) / 6.0


def triangulate(shape: TopoDS_Shape, deflection: float, angle: float = MESH_ANGLE) -> Triangulation:
    """Tessellate a solid with ``BRepMesh_IncrementalMesh`` into one closed, oriented mesh.

    Each face's triangulation is taken in the face's orientation (reversed
    faces flipped), and the nodes the faces share along their edges are
    merged (:data:`WELD_FRACTION` of ``deflection``): a valid closed solid
    then gives a mesh in which every edge bounds exactly two triangles, once
    in each direction. The shape's triangulations are discarded before (so
    the mesh depends on the shape and the deflections alone) and after (so
    the shape does not hold a second copy of it).

    Parameters
    ----------
    shape : TopoDS_Shape
        A closed solid.
    deflection : float
        Chordal deflection: the largest distance BRepMesh lets a triangle
        stray from the surface (model units).
    angle : float
        Angular deflection in radians.

    Returns
    -------
    Triangulation
        The welded mesh.

    Raises
    ------
    CadError
        BRepMesh failed, a face has no triangulation, or the welded mesh is
        not closed and consistently oriented.
    """
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.BRepTools import BRepTools
    from OCP.TopAbs import TopAbs_REVERSED
    from OCP.TopLoc import TopLoc_Location
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    if not (np.isfinite(deflection) and deflection > 0.0):
        raise CadError(f"the chordal deflection must be positive, got {deflection!r}")
    BRepTools.Clean_s(shape)
    try:
        mesher = BRepMesh_IncrementalMesh(shape, float(deflection), False, float(angle), False)
    except Standard_Failure as exc:
        raise CadError(f"BRepMesh_IncrementalMesh raised: {exc}") from exc
    if not mesher.IsDone():
        raise CadError("BRepMesh_IncrementalMesh failed")
    nodes, tris, offset = [], [], 0
    for face in faces(shape):
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        if tri is None:
            raise CadError("a face has no triangulation")
        trsf = loc.Transformation()
        xyz = np.array([tri.Node(i).Transformed(trsf).Coord() for i in range(1, tri.NbNodes() + 1)], dtype=float)
        idx = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)], dtype=np.int64) - 1
        if face.Orientation() == TopAbs_REVERSED:
            idx = idx[:, ::-1]
        nodes.append(xyz.reshape(-1, 3))
        tris.append(idx.reshape(-1, 3) + offset)
        offset += len(xyz)
    if not nodes:
        raise CadError("the shape has no faces to triangulate")
    BRepTools.Clean_s(shape)  # the arrays hold the mesh now; the shape need not keep it in memory
    points, triangles = np.concatenate(nodes), np.concatenate(tris)
    weld = WELD_FRACTION * float(deflection)
    pairs = cKDTree(points).query_pairs(weld, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points), len(points)))
    n_groups, group = connected_components(graph, directed=False)
    first = np.full(n_groups, len(points), dtype=np.int64)
    np.minimum.at(first, group, np.arange(len(points)))  # each group's first node stands for it
    keep = np.unique(first)
    vertices = points[keep]
    triangles = np.searchsorted(keep, first[group])[triangles]
    mesh = Triangulation(vertices, triangles, float(deflection), float(angle), weld, len(points) - len(keep))
    problem = closed_mesh_fault(mesh.triangles, len(mesh.vertices))
    if problem:
        raise CadError(f"the tessellation is not a closed surface: {problem}")
    return mesh


def closed_mesh_fault(triangles: IntArray, n_vertices: int) -> str:
    """Return why a triangle mesh is not closed and consistently oriented ('' when it is).

    Closed and oriented: no triangle repeats a vertex, every vertex is used,
    and every directed edge ``(a, b)`` occurs exactly once, its reverse
    ``(b, a)`` exactly once too.

    Parameters
    ----------
    triangles : (m, 3) int
        Vertex indices.
    n_vertices : int
        Number of vertices.
    """
    t = np.asarray(triangles, dtype=np.int64)
    if len(t) == 0:
        return "no triangles"
    bad = (t[:, 0] == t[:, 1]) | (t[:, 1] == t[:, 2]) | (t[:, 0] == t[:, 2])
    if bad.any():
        return f"{int(bad.sum())} degenerate triangles (a vertex repeated)"
    if t.min() < 0 or t.max() >= n_vertices:
        return "vertex indices out of range"
    unused = int(np.count_nonzero(np.bincount(t.ravel(), minlength=n_vertices) == 0))
    if unused:
        return f"{unused} vertices used by no triangle"
    a = t.ravel()
    b = t[:, [1, 2, 0]].ravel()
    key = a * n_vertices + b
    key.sort()
    repeated = int(np.count_nonzero(key[1:] == key[:-1]))
    if repeated:
        return f"{repeated} edges run the same way in two triangles (flipped or non-manifold)"
    # The directed edges are distinct: the mesh is closed and oriented iff reversing them gives the same set.
    reverse = np.sort(b * n_vertices + a)
    if not np.array_equal(key, reverse):
        return f"{int(np.count_nonzero(~np.isin(reverse, key)))} edges bound one triangle only (holes)"
    return ""


def mesh_volume(shape: TopoDS_Shape, deflection: float) -> float:
    """Volume of the closed triangulation of ``shape`` (divergence theorem).

    An estimate independent of ``BRepGProp``'s surface integration: the shape
    is tessellated by :func:`triangulate` with chordal ``deflection`` d (and
    angular deflection 0.1). Every point of the mesh lies within d of the
    surface, so the volume differs by at most the area times d: 2 d / R
    relative for a tube of radius R. An inscribed circle polygon of sag d
    loses (4/3) d / R of the section's area (a chord cuts 2/3 of its sag on
    average); BRepMesh's triangles mostly sag less than d, so about a third
    of that is typical (0.35 % for d 0.01, R 0.75).
    """
    return triangulate(shape, deflection, angle=0.1).volume


@contextlib.contextmanager
def quiet_occt() -> Iterator[None]:
    """Silence OCCT's info and warning chatter on stdout for the duration of the block.

    The STEP/IGES transfer statistics go; failures are still printed.
    """
    printers = Message.DefaultMessenger_s().Printers()
    saved = []
    for k in range(1, printers.Length() + 1):
        printer = printers.Value(k)
        saved.append((printer, printer.GetTraceLevel()))
        printer.SetTraceLevel(Message_Gravity.Message_Fail)
    try:
        yield
    finally:
        for printer, level in saved:
            printer.SetTraceLevel(level)


def split_by_planes(
    solid: TopoDS_Shape, normal: FloatArray, offsets: FloatArray, half_size: float
) -> list[TopoDS_Solid]:
    """Split a solid by parallel planes ``normal . x = offset`` (``BRepAlgoAPI_Splitter``).

    Each plane is a square face of half side ``half_size`` centred on the
    solid's box, large enough to cross the whole solid. The pieces on either
    side of a plane share its section: the cut faces of neighbouring pieces
    are one geometry.

    Returns
    -------
    list of TopoDS_Solid
        The pieces (the solid itself when no plane crosses it).

    Raises
    ------
    CadError
        The splitter failed or returned an invalid piece.
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    box = rough_bounding_box(solid)  # only its centre is used: the planes reach half_size from it
    centre = 0.5 * (box[0] + box[1])
    tools = TopTools_ListOfShape()
    for off in np.asarray(offsets, dtype=float).tolist():
        origin = centre + (off - float(n @ centre)) * n
        plane = gp_Pln(gp_Pnt(*origin), gp_Dir(*n))
        face = BRepBuilderAPI_MakeFace(plane, -half_size, half_size, -half_size, half_size)
        if not face.IsDone():
            raise CadError("cannot build a cutting plane")
        tools.Append(face.Face())
    try:
        op = BRepAlgoAPI_Splitter()
        op.SetArguments(_shape_list(solid))
        op.SetTools(tools)
        op.SetNonDestructive(True)
        op.Build()
    except Standard_Failure as exc:
        raise CadError(f"BRepAlgoAPI_Splitter raised: {exc}") from exc
    if not op.IsDone():
        raise CadError("BRepAlgoAPI_Splitter failed (not done)")
    return solids(op.Shape())


def translated(shape: TopoDS_Shape, vector: FloatArray) -> TopoDS_Shape:
    """Return a copy of ``shape`` translated by ``vector`` (3,) (geometry copied: an independent shape)."""
    trsf = gp_Trsf()
    trsf.SetTranslation(gp_Vec(*(float(v) for v in vector)))
    op = BRepBuilderAPI_Transform(shape, trsf, True)
    if not op.IsDone():
        raise CadError("cannot translate a shape")
    return op.Shape()


@dataclass(frozen=True)
class PlanarFace:
    """A planar face: its plane's unit normal and offset (``normal . x = offset``), centroid and area."""

    face: TopoDS_Face
    normal: FloatArray
    offset: float
    centroid: FloatArray
    area: float


def planar_face_records(shape: TopoDS_Shape, eps: float = GPROP_EPS) -> list[PlanarFace]:
    """Every planar face of ``shape`` with its plane, centroid and area."""
    out = []
    for f in planar_faces(shape):
        pln = BRepAdaptor_Surface(f).Plane()
        d = pln.Axis().Direction()
        n = np.array([d.X(), d.Y(), d.Z()])
        o = pln.Location()
        props = GProp_GProps()
        BRepGProp.SurfaceProperties_s(f, props, eps)
        c = props.CentreOfMass()
        centroid = np.array([c.X(), c.Y(), c.Z()])
        out.append(PlanarFace(f, n, float(n @ np.array([o.X(), o.Y(), o.Z()])), centroid, float(props.Mass())))
    return out


def edge_points(shape: TopoDS_Shape, per_edge: int = 32) -> FloatArray:
    """Points along every edge of ``shape``, ``per_edge`` each at equal parameter steps: (m, 3) float."""
    pts = []
    for e in _explore(shape, TopAbs_EDGE):
        curve = BRepAdaptor_Curve(TopoDS.Edge_s(e))
        a, b = curve.FirstParameter(), curve.LastParameter()
        for t in np.linspace(a, b, per_edge):
            p = curve.Value(float(t))
            pts.append((p.X(), p.Y(), p.Z()))
    return np.asarray(pts, dtype=float).reshape(-1, 3)


def inside(solid: TopoDS_Shape, point: FloatArray, tol: float = 1e-7) -> bool:
    """Whether ``point`` (3,) lies inside ``solid`` (``BRepClass3d_SolidClassifier``)."""
    c = BRepClass3d_SolidClassifier(solid, _pnt(point), tol)
    return c.State() == TopAbs_IN


def distance_to_edges(points: FloatArray, shape: TopoDS_Shape) -> FloatArray:
    """Distance from each point (m, 3) to the nearest edge of ``shape`` (exact extrema on the curves): (m,) float."""
    from OCP.BRep import BRep_Tool
    from OCP.Extrema import Extrema_ExtPC

    curves = []
    for e in _explore(shape, TopAbs_EDGE):
        edge = TopoDS.Edge_s(e)
        if not BRep_Tool.Degenerated_s(edge):
            curves.append(BRepAdaptor_Curve(edge))
    out = np.full(len(points), np.inf)
    for k, p in enumerate(np.asarray(points, dtype=float)):
        q = _pnt(p)
        for curve in curves:
            ends = (q.Distance(curve.Value(curve.FirstParameter())), q.Distance(curve.Value(curve.LastParameter())))
            ext = Extrema_ExtPC(q, curve)
            best = min(ends)
            if ext.IsDone():
                for i in range(1, ext.NbExt() + 1):
                    best = min(best, float(np.sqrt(ext.SquareDistance(i))))
            out[k] = min(out[k], best)
    return out

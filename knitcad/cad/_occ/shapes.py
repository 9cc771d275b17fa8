"""Shapes: wires, pipes, mass properties, validity, exploring, boxes, booleans and serialization."""

from __future__ import annotations

import contextlib
import io
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from OCP.BinTools import BinTools
from OCP.Bnd import Bnd_Box
from OCP.BOPAlgo import BOPAlgo_ArgumentAnalyzer
from OCP.BRepAdaptor import BRepAdaptor_Surface
from OCP.BRepAlgoAPI import BRepAlgoAPI_Common
from OCP.BRepBndLib import BRepBndLib
from OCP.BRepBuilderAPI import (
    BRepBuilderAPI_MakeEdge,
    BRepBuilderAPI_MakeWire,
    BRepBuilderAPI_Transform,
)
from OCP.BRepCheck import BRepCheck_Analyzer
from OCP.BRepGProp import BRepGProp
from OCP.BRepOffsetAPI import BRepOffsetAPI_MakePipeShell
from OCP.Geom import Geom_BezierCurve
from OCP.GeomAbs import GeomAbs_Plane
from OCP.gp import gp_Ax2, gp_Ax3, gp_Circ, gp_Dir, gp_Pnt, gp_Trsf
from OCP.GProp import GProp_GProps
from OCP.Message import Message, Message_Gravity
from OCP.ShapeAnalysis import ShapeAnalysis_FreeBounds
from OCP.Standard import Standard_Failure
from OCP.TColgp import TColgp_Array1OfPnt
from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_ShapeEnum, TopAbs_SOLID
from OCP.TopExp import TopExp_Explorer
from OCP.TopoDS import TopoDS, TopoDS_Face, TopoDS_Shape, TopoDS_Solid, TopoDS_Wire
from OCP.TopTools import TopTools_ListOfShape

from ..._types import FloatArray
from ...errors import CadError

#: Relative accuracy asked of BRepGProp's adaptive Gauss integration. On the
#: pipe faces 1e-6 and 1e-7 agree to 3e-8; on the cubic NURBS faces 1e-6 is
#: 5e-7 off the converged value (1e-7 takes twice as long), and GProp's
#: default fixed-order rule (what gmsh and FreeCAD use) 2e-3 off.
GPROP_EPS = 1e-6


def gp_point(p: FloatArray) -> gp_Pnt:
    """A (3,) point as ``gp_Pnt``."""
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
            poles.SetValue(i + 1, gp_point(seg[i]))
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
    circ = gp_Circ(gp_Ax2(gp_point(np.asarray(centre, dtype=float)), gp_Dir(*map(float, n))), float(radius))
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


def explore(shape: TopoDS_Shape, kind: TopAbs_ShapeEnum) -> list[TopoDS_Shape]:
    """The sub-shapes of ``kind`` of ``shape``, in the explorer's order."""
    out = []
    ex = TopExp_Explorer(shape, kind)
    while ex.More():
        out.append(ex.Current())
        ex.Next()
    return out


def faces(shape: TopoDS_Shape) -> list[TopoDS_Face]:
    return [TopoDS.Face_s(f) for f in explore(shape, TopAbs_FACE)]


def face_count(shape: TopoDS_Shape) -> int:
    """Number of faces of a shape."""
    return len(explore(shape, TopAbs_FACE))


def solids(shape: TopoDS_Shape) -> list[TopoDS_Solid]:
    return [TopoDS.Solid_s(s) for s in explore(shape, TopAbs_SOLID)]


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


def shape_list(shape: TopoDS_Shape) -> TopTools_ListOfShape:
    """``shape`` as a one-element ``TopTools_ListOfShape`` (the booleans' argument type)."""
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
        op.SetArguments(shape_list(a))
        op.SetTools(shape_list(b))
        op.SetRunParallel(True)
        op.SetNonDestructive(bool(keep_arguments))
        op.Build()
    except Standard_Failure as exc:
        raise CadError(f"BRepAlgoAPI_Common raised: {exc}") from exc
    if not op.IsDone():
        raise CadError("BRepAlgoAPI_Common failed (not done)")
    result = op.Shape()
    if result.IsNull() or not explore(result, TopAbs_SOLID):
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

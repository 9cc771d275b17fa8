"""Cutting and measuring a periodic cell's pieces: planes, translations, planar faces, edges."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
from OCP.BRepAlgoAPI import BRepAlgoAPI_Splitter
from OCP.BRepBuilderAPI import (
    BRepBuilderAPI_MakeFace,
    BRepBuilderAPI_Transform,
)
from OCP.BRepClass3d import BRepClass3d_SolidClassifier
from OCP.BRepGProp import BRepGProp
from OCP.gp import gp_Dir, gp_Pln, gp_Pnt, gp_Trsf, gp_Vec
from OCP.GProp import GProp_GProps
from OCP.Standard import Standard_Failure
from OCP.TopAbs import TopAbs_EDGE, TopAbs_IN
from OCP.TopoDS import TopoDS, TopoDS_Face, TopoDS_Shape, TopoDS_Solid
from OCP.TopTools import TopTools_ListOfShape

from ..._types import FloatArray
from ...errors import CadError
from .shapes import GPROP_EPS, explore, gp_point, planar_faces, rough_bounding_box, shape_list, solids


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
        op.SetArguments(shape_list(solid))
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
    for e in explore(shape, TopAbs_EDGE):
        curve = BRepAdaptor_Curve(TopoDS.Edge_s(e))
        a, b = curve.FirstParameter(), curve.LastParameter()
        for t in np.linspace(a, b, per_edge):
            p = curve.Value(float(t))
            pts.append((p.X(), p.Y(), p.Z()))
    return np.asarray(pts, dtype=float).reshape(-1, 3)


def inside(solid: TopoDS_Shape, point: FloatArray, tol: float = 1e-7) -> bool:
    """Whether ``point`` (3,) lies inside ``solid`` (``BRepClass3d_SolidClassifier``)."""
    c = BRepClass3d_SolidClassifier(solid, gp_point(point), tol)
    return c.State() == TopAbs_IN


def distance_to_edges(points: FloatArray, shape: TopoDS_Shape) -> FloatArray:
    """Distance from each point (m, 3) to the nearest edge of ``shape`` (exact extrema on the curves): (m,) float."""
    from OCP.BRep import BRep_Tool
    from OCP.Extrema import Extrema_ExtPC

    curves = []
    for e in explore(shape, TopAbs_EDGE):
        edge = TopoDS.Edge_s(e)
        if not BRep_Tool.Degenerated_s(edge):
            curves.append(BRepAdaptor_Curve(edge))
    out = np.full(len(points), np.inf)
    for k, p in enumerate(np.asarray(points, dtype=float)):
        q = gp_point(p)
        for curve in curves:
            ends = (q.Distance(curve.Value(curve.FirstParameter())), q.Distance(curve.Value(curve.LastParameter())))
            ext = Extrema_ExtPC(q, curve)
            best = min(ends)
            if ext.IsDone():
                for i in range(1, ext.NbExt() + 1):
                    best = min(best, float(np.sqrt(ext.SquareDistance(i))))
            out[k] = min(out[k], best)
    return out

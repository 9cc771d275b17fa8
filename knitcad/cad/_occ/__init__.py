"""Thin, checked wrappers around the OpenCascade (OCP) calls the CAD stage uses.

Everything here takes and returns plain OCP objects (``TopoDS_Shape`` and
friends), numpy arrays, or the core's frozen geometry values
(:class:`~knitcad.geometry.tube.Tube`). Kernel failures surface as
:class:`~knitcad.errors.CadError` (or whatever the caller re-raises them as);
nothing returns a half-built shape silently. One module a job:
:mod:`.shapes` (wires, pipes, mass properties, validity, booleans,
serialization), :mod:`.tessellation` (closed triangle meshes),
:mod:`.cuts` (a periodic cell's planes, translations and planar faces).
"""

from __future__ import annotations

from .cuts import (
    PlanarFace,
    distance_to_edges,
    edge_points,
    inside,
    planar_face_records,
    split_by_planes,
    translated,
)
from .shapes import (
    GPROP_EPS,
    Common,
    area,
    as_shape,
    bezier_wire,
    bounding_box,
    circle_profile,
    common,
    common_volume,
    extent_along,
    face_count,
    faces,
    free_edge_count,
    is_valid,
    pipe_solid,
    planar_faces,
    quiet_occt,
    rough_bounding_box,
    self_interference_faults,
    shape_from_bytes,
    shape_to_bytes,
    solids,
    volume,
)
from .tessellation import MESH_ANGLE, WELD_FRACTION, Triangulation, closed_mesh_fault, mesh_volume, triangulate

__all__ = [
    "GPROP_EPS",
    "MESH_ANGLE",
    "WELD_FRACTION",
    "Common",
    "PlanarFace",
    "Triangulation",
    "area",
    "as_shape",
    "bezier_wire",
    "bounding_box",
    "circle_profile",
    "closed_mesh_fault",
    "common",
    "common_volume",
    "distance_to_edges",
    "edge_points",
    "extent_along",
    "face_count",
    "faces",
    "free_edge_count",
    "inside",
    "is_valid",
    "mesh_volume",
    "pipe_solid",
    "planar_face_records",
    "planar_faces",
    "quiet_occt",
    "rough_bounding_box",
    "self_interference_faults",
    "shape_from_bytes",
    "shape_to_bytes",
    "solids",
    "split_by_planes",
    "translated",
    "triangulate",
    "volume",
]

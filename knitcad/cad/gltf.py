"""Binary glTF (``.glb``): the yarn solids as triangle meshes any 3D viewer opens.

One mesh per course, named like the STEP products (``course_00`` ...), each
with its own material in the course colour of :mod:`knitcad.io.palette`
(converted to the linear ``baseColorFactor`` glTF takes). The meshes are
the B-rep solids tessellated by OpenCascade (:func:`knitcad.cad._occ.triangulate`:
``BRepMesh_IncrementalMesh`` at a chordal deflection d, the faces' nodes
welded along their shared edges), so every mesh is closed and consistently
oriented; each is checked, and its volume is held to the solid's within
2 d / R (every point of the mesh lies within d of the surface, so the volumes
differ by at most the area times d, and the area of a tube is 2 V / R).

glTF's unit is the metre: the millimetre coordinates are scaled by
:data:`GLB_SCALE` (1e-3). glTF's up axis is +Y, which is the fabric's wale
direction; the technical face (+Z) looks toward a viewer's default camera.
The file is written by trimesh and moved into place atomically
(:func:`knitcad.io.atomic.atomic_write`).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from OCP.TopoDS import TopoDS_Shape

from .._types import Progress
from .._version import __version__
from ..errors import CadError
from ..io.palette import RGB, course_colours, linear_rgb
from ..parallel import map_tasks, runs_inline
from . import _occ
from .files import check_solids, write_file
from .solids import YarnSolid

__all__ = ["GLB_SCALE", "GlbExport", "GlbMesh", "write_glb"]

#: Metres per model unit (millimetre): glTF's unit is the metre.
GLB_SCALE = 1e-3


@dataclass(frozen=True)
class GlbMesh:
    """One course's mesh in the file.

    Attributes
    ----------
    name : str
        ``course_00`` ...
    vertices, triangles : int
        Its size.
    volume : float
        Enclosed volume of the mesh, in model units (mm^3).
    solid_volume : float
        The B-rep solid's volume (``BRepGProp``), mm^3.
    """

    name: str
    vertices: int
    triangles: int
    volume: float
    solid_volume: float

    @property
    def volume_deviation(self) -> float:
        """Relative volume difference, mesh against solid."""
        return self.volume / self.solid_volume - 1.0


@dataclass(frozen=True)
class GlbExport:
    """What :func:`write_glb` wrote.

    Attributes
    ----------
    path : Path
        The file.
    deflection : float
        Chordal deflection of the tessellation, model units (mm).
    angle : float
        Angular deflection, radians.
    weld_tolerance : float
        Distance below which the faces' nodes were merged (mm).
    volume_bound : float
        The relative volume difference allowed each mesh: 2 d / R.
    meshes : tuple of GlbMesh
        One per course, in file order.
    """

    path: Path
    deflection: float
    angle: float
    weld_tolerance: float
    volume_bound: float
    meshes: tuple[GlbMesh, ...]

    @property
    def triangles(self) -> int:
        """Triangles in the file."""
        return sum(m.triangles for m in self.meshes)

    def as_dict(self) -> dict[str, Any]:
        """Return the ``glb`` section of ``report.json``."""
        return {
            "file": self.path.name,
            "units": "m",
            "scale": GLB_SCALE,
            "chordal_deflection": self.deflection,
            "angular_deflection": self.angle,
            "weld_tolerance": self.weld_tolerance,
            "watertight": True,  # checked per mesh before writing
            "meshes": len(self.meshes),
            "triangles": self.triangles,
            "vertices": sum(m.vertices for m in self.meshes),
            "max_volume_deviation": max(abs(m.volume_deviation) for m in self.meshes),
            "volume_bound": self.volume_bound,
        }


def _triangulate_task(task: tuple[str, TopoDS_Shape | bytes, float, float]) -> _occ.Triangulation:
    """One course's mesh (a task of :func:`knitcad.parallel.map_tasks`)."""
    name, shape, deflection, angle = task
    try:
        return _occ.triangulate(_occ.as_shape(shape), deflection, angle)
    except CadError as exc:
        raise CadError(f"{name}: {exc}") from exc


def write_glb(
    solids: Sequence[YarnSolid],
    path: str | os.PathLike[str],
    *,
    deflection: float,
    angle: float = _occ.MESH_ANGLE,
    colors: Sequence[RGB] | None = None,
    executor: Executor | None = None,
    seconds: float = float("inf"),
    progress: Progress | None = None,
) -> GlbExport:
    """Write the solids as a binary glTF file: one named, coloured, closed mesh per solid.

    Parameters
    ----------
    solids : sequence of YarnSolid
        The solids, in file order.
    path : str or Path
        The file to write (replaced atomically).
    deflection : float
        Chordal deflection d of the tessellation, model units (mm).
    angle : float
        Angular deflection of the tessellation, radians.
    colors : sequence of (r, g, b), optional
        One sRGB triple in [0, 1] per solid (default
        :func:`knitcad.io.palette.course_colours`).
    executor : Executor, optional
        Where the courses may be tessellated (:func:`knitcad.parallel.map_tasks`).
    seconds : float
        Estimated time of the tessellation in one process (whether workers repay).
    progress : callable, optional
        ``progress("glb", done, total)`` per course tessellated.

    Returns
    -------
    GlbExport
        The file and its meshes. Coordinates are metres (model mm times :data:`GLB_SCALE`).

    Raises
    ------
    CadError
        trimesh is missing, a solid's tessellation is not closed or misses
        its volume by more than 2 d / R, or the file cannot be written (the
        target is then left untouched).
    """
    try:
        import trimesh
        from trimesh.visual import TextureVisuals
        from trimesh.visual.material import PBRMaterial
    except ImportError as exc:  # a core dependency; an installation without it is broken
        raise CadError(f"writing glb needs trimesh (pip install trimesh): {exc}") from exc

    check_solids(solids)
    if not (isinstance(deflection, (int, float)) and 0.0 < deflection < float("inf")):
        raise CadError(f"the glb's chordal deflection must be a positive length, got {deflection!r}")
    cols = list(colors) if colors is not None else course_colours(len(solids))
    if len(cols) != len(solids):
        raise CadError(f"got {len(cols)} colours for {len(solids)} solids")
    if progress is not None:
        progress("glb", 0, len(solids))
    inline = runs_inline(executor, len(solids), seconds)
    tasks = [
        (s.name, s.shape if inline else _occ.shape_to_bytes(s.shape), float(deflection), float(angle)) for s in solids
    ]
    meshes = map_tasks(
        executor,
        _triangulate_task,
        tasks,
        seconds=seconds,
        on_result=None if progress is None else (lambda k, total: progress("glb", k, total)),
    )
    scene = trimesh.Scene()
    records = []
    bound = 0.0
    weld = 0.0
    for solid, rgb, mesh in zip(solids, cols, meshes, strict=True):
        limit = 2.0 * deflection / solid.radius
        bound, weld = max(bound, limit), mesh.weld_tolerance
        record = GlbMesh(solid.name, len(mesh.vertices), len(mesh.triangles), mesh.volume, solid.volume)
        if not abs(record.volume_deviation) <= limit:
            raise CadError(
                f"{solid.name}: the tessellation's volume {record.volume:.6g} misses the solid's "
                f"{solid.volume:.6g} by {record.volume_deviation:.3g}, beyond 2 d / R = {limit:.3g}"
            )
        records.append(record)
        material = PBRMaterial(
            name=solid.name,
            baseColorFactor=[*linear_rgb(rgb), 1.0],
            metallicFactor=0.0,
            roughnessFactor=0.6,
        )
        tm = trimesh.Trimesh(mesh.vertices * GLB_SCALE, mesh.triangles, process=False)
        tm.visual = TextureVisuals(material=material)
        scene.add_geometry(tm, geom_name=solid.name, node_name=solid.name)

    def stamp(tree: dict[str, Any]) -> None:
        tree["asset"]["generator"] = f"knitcad {__version__} (trimesh {trimesh.__version__})"
        tree["asset"]["extras"] = {"units": "m", "scale_from_mm": GLB_SCALE, "chordal_deflection_mm": deflection}

    try:
        data = scene.export(file_type="glb", include_normals=True, tree_postprocessor=stamp)
    except Exception as exc:  # noqa: BLE001 - whatever trimesh raises, the run needs one CadError
        raise CadError(f"trimesh could not write glb: {type(exc).__name__}: {exc}") from exc

    def write(tmp: str) -> None:
        Path(tmp).write_bytes(data)

    out = write_file(path, ".glb", write)
    return GlbExport(out, float(deflection), float(angle), weld, bound, tuple(records))

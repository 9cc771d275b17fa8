"""Structured hexahedral meshes of every yarn of a fabric, extruded straight from the centrelines.

A yarn is a circle of radius R swept along its centreline, so its mesh is
extruded too (:func:`knitcad.fea.extrude.extrude_yarn`: the O-grid section
at stations along the yarn, joined into hexahedra). :func:`mesh_centrelines`
extrudes every course and checks every element (a positive Jacobian at every
corner, and for 20-node elements at 27 points) before anything is written;
:class:`HexMesh` holds the result, node indices global, course by course.

Pure numpy (no gmsh, no CAD kernel).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from .._types import FloatArray
from ..errors import MeshError, ParameterError
from ..geometry.centreline import YarnPath
from .courses import CourseMeshes
from .extrude import YarnExtrusion, extrude_yarn
from .hexquality import HEX8_FACES, HEX20_FACES, aspect_ratios, corner_scaled_jacobians, hex20_jacobians
from .hexsettings import HexSettings
from .periodic_pairs import PeriodicPairs
from .section import SectionMesh, section_mesh

__all__ = ["HexCourseMesh", "HexMesh", "assemble_hex_mesh", "mesh_centrelines"]


@dataclass(frozen=True, eq=False)
class HexCourseMesh:
    """The hexahedral mesh of one yarn (one course), in a :class:`HexMesh`.

    Attributes
    ----------
    name : str
        Course name (``course_00``...).
    index : int
        Position in :attr:`HexMesh.courses`.
    elements : (m, 8) or (m, 20) int
        Node indices (0-based, into :attr:`HexMesh.nodes`), ABAQUS order.
    boundary_faces : (f, 2) int
        Rows ``(local element, face id 1..6)`` on the lateral yarn surface.
    cap_nodes : tuple of two (k,) int
        Sorted node indices of the first (END0) and last (END1) section.
    frames : (m, 3, 3) float
        Rows tangent T, RMF normal N, binormal B at each element's mid-station
        (local axes 1, 2, 3 of ``*ORIENTATION``).
    slab : (m,) int
        Station interval of each element.
    radius : float
        Yarn radius R.
    length : float
        Centreline arc length.
    station_spacing : (2,) float
        Smallest and largest station spacing.
    min_scaled_jacobian : float
        Smallest corner scaled Jacobian of the 8 corners.
    max_aspect_ratio : float
        Largest edge aspect ratio.
    min_jacobian_ratio : float
        For 20-node elements, smallest min/max of det J over 27 points per element (1 for 8-node ones).
    station_u : (k,) float
        Centreline parameter of every node station (mid-stations included for
        20-node elements), in node-block order.
    """

    name: str
    index: int
    elements: np.ndarray
    boundary_faces: np.ndarray
    cap_nodes: tuple[np.ndarray, np.ndarray]
    frames: FloatArray
    slab: np.ndarray
    radius: float
    length: float
    station_spacing: tuple[float, float]
    min_scaled_jacobian: float
    max_aspect_ratio: float
    min_jacobian_ratio: float
    station_u: FloatArray

    @property
    def n_elements(self) -> int:
        """Number of elements."""
        return int(self.elements.shape[0])

    @property
    def yarn_radius(self) -> float:
        """The yarn radius R."""
        return self.radius

    @property
    def surface_nodes(self) -> np.ndarray:
        """Sorted node indices on the lateral surface (all nodes of its faces)."""
        table = HEX20_FACES if self.elements.shape[1] == 20 else HEX8_FACES
        f = self.boundary_faces
        return np.unique(self.elements[f[:, 0][:, None], table[f[:, 1] - 1]])


@dataclass(frozen=True, eq=False)
class HexMesh(CourseMeshes[HexCourseMesh]):
    """Hexahedral meshes of all yarns of a fabric.

    Attributes
    ----------
    nodes : (n, 3) float
        All nodes, course by course.
    courses : tuple of HexCourseMesh
    settings : HexSettings
    section : SectionMesh
        The section (unit disc) every yarn uses.
    element_size : float
        The target station spacing used (mm).
    seconds : float
        Time the meshing took.
    periodic : PeriodicPairs, optional
        A periodic cell's mesh (:func:`knitcad.fea.periodic.mesh_periodic_cell`):
        its node pairs on opposite faces; each course is then a piece of the periodic cell.
    """

    nodes: FloatArray
    courses: tuple[HexCourseMesh, ...]
    settings: HexSettings
    section: SectionMesh
    element_size: float
    seconds: float = 0.0
    stats: dict = field(default_factory=dict)
    periodic: PeriodicPairs | None = None

    @property
    def element_type(self) -> str:
        """The ABAQUS element type."""
        return self.settings.element_type

    @property
    def order(self) -> int:
        """1 (8-node) or 2 (20-node)."""
        return self.settings.order

    @property
    def min_scaled_jacobian(self) -> float:
        """Smallest corner scaled Jacobian over all courses."""
        return min(c.min_scaled_jacobian for c in self.courses)

    @property
    def max_aspect_ratio(self) -> float:
        """Largest aspect ratio over all courses."""
        return max(c.max_aspect_ratio for c in self.courses)

    def quality_note(self) -> str:
        """One line of quality figures (for the deck's comment and messages)."""
        return (
            f"min scaled Jacobian {self.min_scaled_jacobian:.4g}, max aspect ratio {self.max_aspect_ratio:.4g}, "
            f"min 20-node Jacobian ratio {min(c.min_jacobian_ratio for c in self.courses):.4g}"
        )


def _checked_course(
    name: str, index: int, y: YarnExtrusion, offset: int, radius: float, settings: HexSettings
) -> HexCourseMesh:
    """Check every element of one swept yarn and return it as a course of a fabric's mesh.

    ``offset`` is the index of the yarn's first node in the fabric's node array.

    Raises
    ------
    MeshError
        An element has a non-positive Jacobian (at a corner, or for 20-node
        elements at any of 27 points).
    """
    sj = corner_scaled_jacobians(y.nodes, y.elements)
    ratio = 1.0
    if settings.order == 2:
        det = hex20_jacobians(y.nodes, y.elements)
        bad = int(np.sum(det.min(axis=1) <= 0.0))
        ratio = float((det.min(axis=1) / det.max(axis=1)).min())
    else:
        bad = int(np.sum(sj <= 0.0))
    if bad or sj.min() <= 0.0:
        raise MeshError(
            f"mesh: {name} has {max(bad, int(np.sum(sj <= 0)))} elements with a non-positive Jacobian "
            f"(min scaled Jacobian {sj.min():.3g}); use a smaller --element-size or more elements around"
        )
    ar = aspect_ratios(y.nodes, y.elements)
    spacing = np.diff(y.stations)
    return HexCourseMesh(
        name=name,
        index=index,
        elements=y.elements + offset,
        boundary_faces=y.boundary_faces,
        cap_nodes=(y.cap_nodes[0] + offset, y.cap_nodes[1] + offset),
        frames=y.frames,
        slab=y.slab,
        radius=float(radius),
        length=y.length,
        station_spacing=(float(spacing.min()), float(spacing.max())),
        min_scaled_jacobian=float(sj.min()),
        max_aspect_ratio=float(ar.max()),
        min_jacobian_ratio=ratio,
        station_u=y.station_u,
    )


def mesh_centrelines(centrelines: Sequence[YarnPath], radius: float, settings: HexSettings | None = None) -> HexMesh:
    """Extrude every course into hexahedra and check every element.

    Parameters
    ----------
    centrelines : sequence of YarnPath
        One per course, bottom first.
    radius : float
        Yarn radius R (mm).
    settings : HexSettings, optional
        Element type, elements around, spacing (default ``HexSettings()``).

    Returns
    -------
    HexMesh
        All yarns, node indices global.

    Raises
    ------
    ParameterError
        Bad settings or radius.
    MeshError
        An element has a non-positive Jacobian (at a corner, or for 20-node
        elements at any of 27 points): the centreline bends too tightly for
        the element size; nothing downstream should be written.
    """
    if not (math.isfinite(radius) and radius > 0):
        raise ParameterError(f"yarn radius must be positive, got {radius!r}")
    if not centrelines:
        raise ParameterError("no centrelines to mesh")
    settings = settings if settings is not None else HexSettings()
    settings = settings if settings is not None else HexSettings()
    t0 = time.perf_counter()
    section = section_mesh(settings.around, settings.order, settings.layers)
    extrusions = [(path.name, extrude_yarn(path.bezier, radius, settings, section)) for path in centrelines]
    return assemble_hex_mesh(extrusions, radius, settings, section, t0)


def assemble_hex_mesh(
    extrusions: Sequence[tuple[str, YarnExtrusion]],
    radius: float,
    settings: HexSettings,
    section: SectionMesh,
    started: float,
) -> HexMesh:
    """Check every extruded yarn and stack them into one mesh, in order.

    Yarn ``k``'s nodes follow yarn ``k - 1``'s (its node indices are offset
    by the node counts before it); ``started`` is the ``time.perf_counter()``
    the meshing began at.

    Raises
    ------
    MeshError
        An element has a non-positive Jacobian.
    """
    courses: list[HexCourseMesh] = []
    offset = 0
    for k, (name, y) in enumerate(extrusions):
        courses.append(_checked_course(name, k, y, offset, radius, settings))
        offset += y.nodes.shape[0]
    nodes = np.concatenate([y.nodes for _, y in extrusions])
    return HexMesh(
        nodes=nodes,
        courses=tuple(courses),
        settings=settings,
        section=section,
        element_size=settings.spacing(radius),
        seconds=time.perf_counter() - started,
        stats={"n_nodes": int(nodes.shape[0]), "n_elements": sum(c.n_elements for c in courses)},
    )

"""Structured hexahedral yarn meshes, swept directly from the centrelines.

A yarn is a circle of radius R swept along its centreline, so its mesh is
swept too: the O-grid section (:mod:`knitcad.fea.section`) is placed at
stations along the centreline in the plane normal to it, oriented by the
rotation-minimizing frame (:func:`knitcad.geometry.frames.rotation_minimizing_normals`,
the frame the B-rep solids use), and consecutive sections are joined into
hexahedra. Node ``j`` of the circle sits exactly at R from the centreline.

Stations: spaced ``element_size`` along the arc (default 2R for 20-node
elements, R for 8-node ones), closer where the centreline curves so that the
element's outer edge deviates from the true arc by at most ``max_sag``
(linear edges: h^2 k (1 + k R) / 8; quadratic: h^4 k^3 (1 + k R) / 512,
k the curvature), with a spacing change of at most ``grading`` per unit
length. The first and last sections are the end caps.

Element node order (ABAQUS/CalculiX), 0-based: 8-node: 0-3 the section cell
at station i (counter-clockwise seen along +T), 4-7 the same cell at station
i + 1; 20-node: 8-11 mid-edges of face 0-3, 12-15 of face 4-7, 16-19 the
mid-station nodes above 0-3. Every element has a positive Jacobian (checked).
Face ids: S1 = (1234) toward station i, S2 = (5876), S3..S6 the sides; the
section edge on the circle maps to S4.

Pure numpy (no gmsh, no CAD kernel).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from .._types import FloatArray
from ..errors import MeshError, ParameterError
from ..geometry.centreline import YarnPath
from ..geometry.frames import closed_normals, rotation_minimizing_normals
from ..geometry.spline import bernstein, split_parameter
from .courses import CourseMeshes
from .hexquality import HEX8_FACES, HEX20_FACES, aspect_ratios, corner_scaled_jacobians, hex20_jacobians
from .section import MIN_AROUND, SectionMesh, section_mesh

if TYPE_CHECKING:
    from .periodic import PeriodicPairs

__all__ = [
    "HEX_ELEMENT_TYPES",
    "Break",
    "HexCourseMesh",
    "HexMesh",
    "SweepSettings",
    "assemble_hex_mesh",
    "mesh_centrelines",
    "sweep_yarn",
]

#: ABAQUS hexahedra the sweep writes, by nodes per element.
HEX_ELEMENT_TYPES = {"C3D8": 8, "C3D8I": 8, "C3D8R": 8, "C3D20": 20, "C3D20R": 20}
#: The side face (ABAQUS id) of a hexahedron whose section edge lies on the circle.
_OUTER_FACE = 4


@dataclass(frozen=True)
class SweepSettings:
    """How a yarn is swept into hexahedra.

    Attributes
    ----------
    element_type : str
        One of :data:`HEX_ELEMENT_TYPES` (default C3D20R: see the README's mesh section).
    around : int
        Element edges on the circle (multiple of 4, >= 8; default 8).
    element_size : float, optional
        Target station spacing along the yarn in mm (default 2R for 20-node
        elements, R for 8-node ones).
    layers : int, optional
        Rings of the O-grid (default chosen by :func:`~knitcad.fea.section.section_layout`: 1 up to 16 around).
    max_sag : float, optional
        Bound on the deviation of an outer element edge from the true arc along
        the yarn, mm. Default: the section's own deviation from the circle
        (:meth:`section_sag`), so the surface is no coarser along the yarn than
        around it; ``math.inf`` gives uniform spacing.
    grading : float
        Largest change of the spacing per unit arc length.
    samples : int
        Dense samples per Bezier segment for arc length, curvature and frame.
    """

    element_type: str = "C3D20R"
    around: int = 8
    element_size: float | None = None
    layers: int | None = None
    max_sag: float | None = None
    grading: float = 0.25
    samples: int = 64

    def __post_init__(self) -> None:
        if self.element_type not in HEX_ELEMENT_TYPES:
            raise ParameterError(
                f"element type must be one of {', '.join(HEX_ELEMENT_TYPES)} for hexahedra, got {self.element_type!r}"
            )
        if isinstance(self.around, bool) or not isinstance(self.around, (int, np.integer)):
            raise ParameterError(f"around must be an integer, got {self.around!r}")
        if self.around < MIN_AROUND or self.around % 4:
            raise ParameterError(f"around must be a multiple of 4 and at least {MIN_AROUND}, got {self.around}")
        for name in ("element_size", "max_sag"):
            v = getattr(self, name)
            if v is not None and not (v > 0 and (math.isfinite(v) or name == "max_sag")):
                raise ParameterError(f"{name} must be a positive number, got {v!r}")
        if not (math.isfinite(self.grading) and self.grading > 0):
            raise ParameterError(f"grading must be positive, got {self.grading!r}")

    @property
    def order(self) -> int:
        """1 for 8-node elements, 2 for 20-node ones."""
        return 2 if HEX_ELEMENT_TYPES[self.element_type] == 20 else 1

    def section_sag(self, radius: float) -> float:
        """Largest distance (mm) of the discrete section boundary from the circle of radius ``radius``.

        Linear edges: the chord sag R (1 - cos(pi / N)); quadratic edges
        through the arc midpoint: h^4 k^3 / 512 with h = 2 pi R / N, k = 1 / R.
        """
        n = self.around
        if self.order == 1:
            return float(radius) * (1.0 - math.cos(math.pi / n))
        return float(radius) * (2.0 * math.pi / n) ** 4 / 512.0

    def sag_bound(self, radius: float) -> float:
        """The along-yarn deviation bound in use (mm): ``max_sag`` or :meth:`section_sag`."""
        return self.max_sag if self.max_sag is not None else self.section_sag(radius)

    def spacing(self, radius: float) -> float:
        """The target station spacing for yarn radius ``radius``."""
        if self.element_size is not None:
            return float(self.element_size)
        return (2.0 if self.order == 2 else 1.0) * float(radius)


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
    settings : SweepSettings
    section : SectionMesh
        The section (unit disc) every yarn uses.
    element_size : float
        The target station spacing used (mm).
    seconds : float
        Time the sweep took.
    periodic : PeriodicPairs, optional
        A periodic cell's mesh (:func:`knitcad.fea.periodic.mesh_periodic_cell`):
        its node pairs on opposite faces; each course is then a piece of the cell.
    """

    nodes: FloatArray
    courses: tuple[HexCourseMesh, ...]
    settings: SweepSettings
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


@dataclass(frozen=True, eq=False)
class _YarnSweep:
    """One yarn's sweep before it joins a fabric (node indices local to the yarn)."""

    nodes: FloatArray
    elements: np.ndarray
    boundary_faces: np.ndarray
    cap_nodes: tuple[np.ndarray, np.ndarray]
    frames: FloatArray
    slab: np.ndarray
    length: float
    stations: FloatArray
    station_u: FloatArray
    #: (k + 1,) int: first node of each main station's full section.
    section_start: np.ndarray
    #: (b,) int: the main station of each break.
    break_stations: np.ndarray


def _evaluate(bezier: FloatArray, u: FloatArray, order: int = 0) -> FloatArray:
    """Point or derivative (q, 3) of a Bezier chain (s, 4, 3) at global parameters u (q,)."""
    k, t = split_parameter(u, bezier.shape[0])
    return np.einsum("qj,qjd->qd", bernstein(t, order), bezier[k])


def _station_spacing(kappa: FloatArray, h: float, radius: float, max_sag: float, order: int) -> FloatArray:
    """Local target spacing (q,) from the curvature (q,)."""
    out = np.full_like(kappa, h)
    if math.isfinite(max_sag):
        k = np.maximum(kappa, 1e-12)
        if order == 1:
            hs = np.sqrt(8.0 * max_sag / (k * (1 + k * radius)))
        else:
            hs = (512.0 * max_sag / (k**3 * (1 + k * radius))) ** 0.25
        out = np.minimum(out, hs)
    return out


def _limit_grading(s: FloatArray, h: FloatArray, g: float) -> FloatArray:
    """Lower h so that h(s) <= h(s') + g |s - s'| (a forward and a backward pass)."""
    h = h.copy()
    for i in range(1, h.size):
        h[i] = min(h[i], h[i - 1] + g * (s[i] - s[i - 1]))
    for i in range(h.size - 2, -1, -1):
        h[i] = min(h[i], h[i + 1] + g * (s[i + 1] - s[i]))
    return h


@dataclass(frozen=True)
class Break:
    """A station the sweep must place, where the yarn's mesh will be cut in two.

    Attributes
    ----------
    u : float
        Centreline parameter of the station (strictly inside the chain).
    axis : int, optional
        With an axis, the station's section lies in the plane
        ``coordinate[axis] = centreline point's coordinate at u`` (a cell face
        crossing the yarn obliquely) instead of the plane normal to the yarn:
        every node of it is moved along the yarn onto that plane, keeping its
        place in the section (so nodes on the circle stay on the tube), and
        the sections either side are tilted part of the way, linearly to none
        at :data:`TILT_BLEND` times the largest shift (at least 1.5 station
        spacings) away.
    """

    u: float
    axis: int | None = None


#: How far either side of an oblique break the sections are tilted, in units
#: of the largest shift of a node along the yarn at the break.
TILT_BLEND = 3.0


@dataclass(frozen=True, eq=False)
class _Frames:
    """The sweep's frame at any centreline parameter: exact centre and tangent, normals interpolated."""

    bezier: FloatArray
    u: FloatArray
    normals: FloatArray
    ud: FloatArray
    sd: FloatArray

    def at(self, u: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Centres, unit normals and binormals (q, 3) at parameters u (q,)."""
        c = _evaluate(self.bezier, u, 0)
        t = _evaluate(self.bezier, u, 1)
        t /= np.linalg.norm(t, axis=1, keepdims=True)
        n = np.stack([np.interp(u, self.u, self.normals[:, d]) for d in range(3)], axis=1)
        n -= np.einsum("qd,qd->q", n, t)[:, None] * t
        n /= np.linalg.norm(n, axis=1, keepdims=True)
        return c, n, np.cross(t, n)

    def arc(self, u: FloatArray) -> FloatArray:
        """Arc length at parameters u."""
        return np.interp(u, self.ud, self.sd)

    def param(self, s: FloatArray) -> FloatArray:
        """Parameter at arc lengths s."""
        return np.interp(s, self.sd, self.ud)


def _onto_plane(frames: _Frames, u0: float, xy: FloatArray, axis: int) -> FloatArray:
    """Move each section point onto the plane ``coordinate[axis] = centre(u0)[axis]`` along the yarn.

    Returns the parameters (p,) at which each point ``xy`` (p, 2) of the
    section, placed in the normal plane there, lies on the plane (secant
    iterations from the tangent-line estimate).
    """
    value = float(_evaluate(frames.bezier, np.array([u0]), 0)[0, axis])
    nodes = len(xy)

    def f(u: FloatArray) -> FloatArray:
        c, n, b = frames.at(u)
        return (c + xy[:, 0:1] * n + xy[:, 1:2] * b)[:, axis] - value

    u_a = np.full(nodes, u0)
    f_a = f(u_a)
    speed = float(_evaluate(frames.bezier, np.array([u0]), 1)[0, axis])
    u_b = u0 - f_a / speed
    f_b = f(u_b)
    for _ in range(40):
        done = np.abs(f_b) < 1e-13 * max(1.0, abs(value))
        if done.all():
            return u_b
        den = np.where(done | (f_b == f_a), 1.0, f_b - f_a)
        step = np.where(done | (f_b == f_a), 0.0, f_b * (u_b - u_a) / den)
        u_a, f_a = u_b, f_b
        u_b = u_b - step
        f_b = f(u_b)
    raise MeshError(f"mesh: a section could not be placed on the cut plane (residual {np.abs(f_b).max():.3g} mm)")


def sweep_yarn(
    bezier: FloatArray,
    radius: float,
    settings: SweepSettings,
    section: SectionMesh,
    *,
    breaks: Sequence[Break] = (),
    closed: bool = False,
) -> _YarnSweep:
    """Sweep ``section`` along one centreline.

    Parameters
    ----------
    bezier : (s, 4, 3) float
        The centreline as cubic Bezier segments.
    radius : float
        Yarn radius R (mm).
    settings : SweepSettings
    section : SectionMesh
        Of ``settings.around`` and ``settings.order``.
    breaks : sequence of Break
        Stations to place exactly (stations are spaced evenly between them),
        sorted by parameter; see :class:`Break` for oblique ones.
    closed : bool
        The centreline is one period of a periodic yarn (its last tangent is
        its first): the frame is twisted evenly so that it closes
        (:func:`~knitcad.geometry.frames.closed_normals`), and the last
        section is the first one translated by the period exactly.

    Returns
    -------
    _YarnSweep
        Nodes (n, 3), elements (m, 8|20), faces, caps and frames of the yarn.
    """
    bez = np.asarray(bezier, dtype=float)
    order = settings.order
    n_seg = bez.shape[0]
    ud = np.linspace(0.0, n_seg, n_seg * settings.samples + 1)
    d1 = _evaluate(bez, ud, 1)
    d2 = _evaluate(bez, ud, 2)
    speed = np.linalg.norm(d1, axis=1)
    kappa = np.linalg.norm(np.cross(d1, d2), axis=1) / speed**3
    sd = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(ud))])
    h = _limit_grading(
        sd,
        _station_spacing(kappa, settings.spacing(radius), radius, settings.sag_bound(radius), order),
        settings.grading,
    )
    # Equidistribute: a station wherever the integral of ds / h passes an integer (rescaled to fit),
    # separately between consecutive breaks so that every break is a station.
    phi = np.concatenate([[0.0], np.cumsum(0.5 * (1 / h[1:] + 1 / h[:-1]) * np.diff(sd))])
    bu = [0.0, *(float(b.u) for b in breaks), float(n_seg)]
    if any(b1 <= b0 for b0, b1 in zip(bu[:-1], bu[1:])):
        raise ParameterError(f"sweep breaks must be sorted and inside (0, {n_seg}), got {bu[1:-1]}")
    phi_b = np.interp(np.interp(bu, ud, sd), sd, phi)
    parts, break_main = [np.zeros(1)], []
    for p0, p1 in zip(phi_b[:-1], phi_b[1:]):
        k = max(1, int(math.ceil(p1 - p0 - 1e-9)))
        parts.append(np.interp(np.linspace(p0, p1, k + 1), phi, sd)[1:])
        break_main.append(sum(len(p) for p in parts) - 1)
    s_st = np.concatenate(parts)
    s_st[0] = 0.0
    ne = s_st.size - 1
    break_main = break_main[:-1]  # the last bound is the chain's end
    if order == 2:  # mid-stations at the arc-length midpoints
        s_all = np.empty(2 * ne + 1)
        s_all[0::2] = s_st
        s_all[1::2] = 0.5 * (s_st[:-1] + s_st[1:])
    else:
        s_all = s_st
    u_all = np.interp(s_all, sd, ud)
    u_all[0], u_all[-1] = 0.0, float(n_seg)
    for b, i in zip(breaks, break_main):
        u_all[order * i] = float(b.u)
    # The frame along the union of the dense samples and the stations, so its accuracy does not depend on h.
    uu = np.union1d(ud, u_all)
    x = _evaluate(bez, uu, 0)
    t = _evaluate(bez, uu, 1)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    nrm = rotation_minimizing_normals(x, t)
    if closed:
        nrm = closed_normals(t, nrm, np.interp(uu, ud, sd))
    pos = np.searchsorted(uu, u_all)
    centre, tan, nor = x[pos], t[pos], nrm[pos]
    bin_ = np.cross(tan, nor)
    xy = section.xy * radius
    # Oblique breaks: the parameter of every node of the stations they tilt, (stations, section nodes).
    tilted: dict[int, FloatArray] = {}
    if any(b.axis is not None for b in breaks):
        frames = _Frames(bez, uu, nrm, ud, sd)
        s_nodes = np.interp(u_all, ud, sd)
        bound_s = [0.0, *(float(s_st[i]) for i in break_main), float(s_st[-1])]
        for b, i in zip(breaks, break_main):
            if b.axis is None:
                continue
            kc = order * i
            u_cut = _onto_plane(frames, float(b.u), xy, b.axis)
            shift = frames.arc(u_cut) - s_nodes[kc]
            spacing = 0.5 * (s_st[i + 1] - s_st[i - 1])
            blend = max(TILT_BLEND * float(np.abs(shift).max()), 1.5 * spacing)
            at = break_main.index(i)
            room = 0.45 * min(s_nodes[kc] - bound_s[at], bound_s[at + 2] - s_nodes[kc])
            if room < 1.5 * float(np.abs(shift).max()):
                # Sections tilted over less than this would overtake their neighbours (inverted elements).
                raise MeshError(
                    f"mesh: the cut at parameter {b.u:.4g} crosses the yarn too obliquely (nodes move "
                    f"{np.abs(shift).max():.3g} mm along it) for its distance to the next cut or end"
                )
            blend = min(blend, room)
            tilted[kc] = u_cut
            for k in range(s_all.size):
                d = abs(s_all[k] - s_nodes[kc])
                if k != kc and d < blend:
                    if k in tilted:
                        raise MeshError("mesh: two oblique cuts are too close to tilt their sections apart")
                    tilted[k] = frames.param(s_all[k] + (1.0 - d / blend) * shift)

    def place(k: int, rows: np.ndarray | slice) -> FloatArray:
        if k in tilted:
            c, n, b = frames.at(tilted[k][rows])
            return c + xy[rows, 0:1] * n + xy[rows, 1:2] * b
        return centre[k] + xy[rows, 0:1] * nor[k] + xy[rows, 1:2] * bin_[k]

    q, ns = section.quads, section.n_nodes
    nq = q.shape[0]
    if order == 1:
        nodes = np.concatenate([place(k, slice(None)) for k in range(ne + 1)])
        elements = np.concatenate([np.concatenate([q + i * ns, q + (i + 1) * ns], axis=1) for i in range(ne)])
        caps = (np.arange(ns), np.arange(ns) + ne * ns)
        block = np.arange(ne + 1) * ns
        frames_t = 0.5 * (tan[:-1] + tan[1:])
        frames_n = nor[:-1] + nor[1:]
    else:
        corner = section.corner_nodes
        cmap = np.full(ns, -1, dtype=np.int64)
        cmap[corner] = np.arange(corner.size)
        full = np.arange(ne + 1) * (ns + corner.size)  # a full section, then the corner-only mid-station
        mids = full[:-1] + ns
        blocks = []
        for i in range(ne):
            blocks += [place(2 * i, slice(None)), place(2 * i + 1, corner)]
        blocks.append(place(2 * ne, slice(None)))
        nodes = np.concatenate(blocks)
        elements = np.concatenate(
            [
                np.concatenate(
                    [q + full[i], q + full[i + 1], section.mid + full[i], section.mid + full[i + 1], cmap[q] + mids[i]],
                    axis=1,
                )
                for i in range(ne)
            ]
        )
        caps = (np.arange(ns) + full[0], np.arange(ns) + full[ne])
        block = full
        frames_t, frames_n = tan[1::2], nor[1::2]
    if closed:
        # One period of a periodic yarn: the last section is the first, translated.
        period = bez[-1, 3] - bez[0, 0]
        last = slice(int(block[ne]), int(block[ne]) + ns)
        miss = float(np.abs(nodes[last] - nodes[:ns] - period).max())
        if miss > 1e-6 * radius:
            raise MeshError(
                f"mesh: the periodic yarn's end section misses its start one period on by {miss:.3g} mm; "
                "its end tangents differ"
            )
        nodes[last] = nodes[:ns] + period
    frames_t = frames_t / np.linalg.norm(frames_t, axis=1, keepdims=True)
    frames_n = frames_n - np.einsum("qd,qd->q", frames_n, frames_t)[:, None] * frames_t
    frames_n /= np.linalg.norm(frames_n, axis=1, keepdims=True)
    slab_frames = np.stack([frames_t, frames_n, np.cross(frames_t, frames_n)], axis=1)  # (ne, 3, 3)
    slab = np.repeat(np.arange(ne), nq)
    outer = (np.arange(ne)[:, None] * nq + section.outer[None, :]).ravel()
    faces = np.stack([outer, np.full(outer.size, _OUTER_FACE)], axis=1).astype(np.int64)
    return _YarnSweep(
        nodes=nodes,
        elements=elements.astype(np.int64),
        boundary_faces=faces,
        cap_nodes=(np.sort(caps[0]), np.sort(caps[1])),
        frames=slab_frames[slab],
        slab=slab,
        length=float(sd[-1]),
        stations=s_st,
        station_u=u_all,
        section_start=np.asarray(block, dtype=np.int64),
        break_stations=np.asarray(break_main, dtype=np.int64),
    )


def _checked_course(
    name: str, index: int, y: _YarnSweep, offset: int, radius: float, settings: SweepSettings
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


def mesh_centrelines(
    centrelines: Sequence[YarnPath], radius: float, settings: SweepSettings = SweepSettings()
) -> HexMesh:
    """Sweep every course into hexahedra and check every element.

    Parameters
    ----------
    centrelines : sequence of YarnPath
        One per course, bottom first.
    radius : float
        Yarn radius R (mm).
    settings : SweepSettings
        Element type, elements around, spacing.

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
    t0 = time.perf_counter()
    section = section_mesh(settings.around, settings.order, settings.layers)
    sweeps = [(path.name, sweep_yarn(path.bezier, radius, settings, section)) for path in centrelines]
    return assemble_hex_mesh(sweeps, radius, settings, section, t0)


def assemble_hex_mesh(
    sweeps: Sequence[tuple[str, _YarnSweep]],
    radius: float,
    settings: SweepSettings,
    section: SectionMesh,
    started: float,
) -> HexMesh:
    """Check every swept yarn and stack them into one mesh, in order.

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
    for k, (name, y) in enumerate(sweeps):
        courses.append(_checked_course(name, k, y, offset, radius, settings))
        offset += y.nodes.shape[0]
    nodes = np.concatenate([y.nodes for _, y in sweeps])
    return HexMesh(
        nodes=nodes,
        courses=tuple(courses),
        settings=settings,
        section=section,
        element_size=settings.spacing(radius),
        seconds=time.perf_counter() - started,
        stats={"n_nodes": int(nodes.shape[0]), "n_elements": sum(c.n_elements for c in courses)},
    )

"""One yarn extruded into hexahedra: the O-grid section placed at stations along its centreline.

The section (:mod:`knitcad.fea.section`) is placed at stations along the
centreline in the plane normal to it, oriented by the rotation-minimizing
frame (:func:`knitcad.geometry.frames.rotation_minimizing_normals`, the frame
the B-rep solids use), and consecutive sections are joined into hexahedra.
Node ``j`` of the circle sits exactly at R from the centreline.

Stations: spaced ``element_size`` along the arc (default 2R for 20-node
elements, R for 8-node ones), closer where the centreline curves so that the
element's outer edge deviates from the true arc by at most ``max_sag``
(linear edges: h^2 k (1 + k R) / 8; quadratic: h^4 k^3 (1 + k R) / 512,
k the curvature), with a spacing change of at most ``grading`` per unit
length. The first and last sections are the end caps. A :class:`Break` is a
station placed exactly (a periodic cell's cut, its section on the cut plane).

Element node order (ABAQUS/CalculiX), 0-based: 8-node: 0-3 the section cell
at station i (counter-clockwise seen along +T), 4-7 the same cell at station
i + 1; 20-node: 8-11 mid-edges of face 0-3, 12-15 of face 4-7, 16-19 the
mid-station nodes above 0-3. Face ids: S1 = (1234) toward station i,
S2 = (5876), S3..S6 the sides; the section edge on the circle maps to S4.

Pure numpy.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from ..errors import MeshError, ParameterError
from ..geometry.frames import closed_normals, rotation_minimizing_normals
from ..geometry.spline import bernstein, split_parameter
from .hexsettings import HexSettings
from .section import SectionMesh

__all__ = ["TILT_BLEND", "Break", "YarnExtrusion", "extrude_yarn"]

#: The side face (ABAQUS id) of a hexahedron whose section edge lies on the circle.
_OUTER_FACE = 4


@dataclass(frozen=True, eq=False)
class YarnExtrusion:
    """One yarn's hexahedra before it joins a fabric (node indices local to the yarn).

    Attributes
    ----------
    nodes : (n, 3) float
    elements : (m, 8) or (m, 20) int
        ABAQUS node order.
    boundary_faces : (f, 2) int
        Rows ``(element, face id)`` on the lateral surface.
    cap_nodes : two (k,) int
        The first and the last section's nodes.
    frames : (m, 3, 3) float
        Tangent, normal, binormal of each element's slab.
    slab : (m,) int
        Station interval of each element.
    length : float
        Centreline arc length.
    stations : (k + 1,) float
        Arc length of each main station.
    station_u : (q,) float
        Centreline parameter of every node station.
    section_start : (k + 1,) int
        First node of each main station's full section.
    break_stations : (b,) int
        The main station of each break.
    """

    nodes: FloatArray
    elements: np.ndarray
    boundary_faces: np.ndarray
    cap_nodes: tuple[np.ndarray, np.ndarray]
    frames: FloatArray
    slab: np.ndarray
    length: float
    stations: FloatArray
    station_u: FloatArray
    section_start: np.ndarray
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
    """A station the extrusion must place, where the yarn's mesh will be cut in two.

    Attributes
    ----------
    u : float
        Centreline parameter of the station (strictly inside the chain).
    axis : int, optional
        With an axis, the station's section lies in the plane
        ``coordinate[axis] = centreline point's coordinate at u`` (a periodic cell face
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
    """The extrusion's frame at any centreline parameter: exact centre and tangent, normals interpolated."""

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


def extrude_yarn(
    bezier: FloatArray,
    radius: float,
    settings: HexSettings,
    section: SectionMesh,
    *,
    breaks: Sequence[Break] = (),
    closed: bool = False,
) -> YarnExtrusion:
    """Extrude ``section`` along one centreline into hexahedra.

    Parameters
    ----------
    bezier : (s, 4, 3) float
        The centreline as cubic Bezier segments.
    radius : float
        Yarn radius R (mm).
    settings : HexSettings
        Element type, spacing, sag bound, grading.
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
    YarnExtrusion
        Nodes (n, 3), elements (m, 8|20), faces, caps and frames of the yarn.

    Raises
    ------
    ParameterError
        Breaks unsorted or outside the chain.
    MeshError
        An oblique break that cannot be placed, or a periodic yarn that does not close.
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
        raise ParameterError(f"breaks must be sorted and inside (0, {n_seg}), got {bu[1:-1]}")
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
    return YarnExtrusion(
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

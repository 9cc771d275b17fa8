"""Offscreen PNG preview of a fabric: face view, oblique view and stitch chart.

Pure numpy + matplotlib (Agg canvas, no pyplot, no display needed). No CAD
kernel: the tubes are triangulated here from the centrelines, so a preview can
be drawn before (or without) the B-rep.

Conventions (``docs/knit-geometry.md``): ``X`` along a course, ``Y`` up the
wales, ``Z`` through the thickness, ``+Z`` = technical face. The face view
looks down ``-Z`` (``+Z`` toward the viewer, ``X`` right, ``Y`` up).

Rendering is a painter's algorithm: every quad of every tube goes into one
``PolyCollection``, sorted far-to-near by the view-space depth of its centroid,
shaded with a Lambert term. mplot3d is not used: it sorts per collection, not
per face, and gets interlaced yarns wrong.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from .centreline import YarnPath
from .errors import ParameterError, PatternError, UsageError
from .spline import FloatArray

__all__ = [
    "COURSE_COLOURS",
    "course_colour",
    "demo_paths",
    "oblique_rotation",
    "render_preview",
    "tube_mesh",
]

#: Qualitative palette (matplotlib "tab10"); course ``j`` gets entry ``j % 10``.
COURSE_COLOURS: tuple[tuple[float, float, float], ...] = (
    (0.122, 0.467, 0.706),  # blue
    (1.000, 0.498, 0.055),  # orange
    (0.173, 0.627, 0.173),  # green
    (0.839, 0.153, 0.157),  # red
    (0.580, 0.404, 0.741),  # purple
    (0.549, 0.337, 0.294),  # brown
    (0.890, 0.467, 0.761),  # pink
    (0.498, 0.498, 0.498),  # grey
    (0.737, 0.741, 0.133),  # olive
    (0.090, 0.745, 0.812),  # cyan
)

#: Light direction in view space (upper left, toward the viewer); unit vector.
_LIGHT = np.array([-0.35, 0.55, 1.0]) / np.linalg.norm([-0.35, 0.55, 1.0])
_AMBIENT = 0.30
_DIFFUSE = 0.70
_BACKGROUND = "white"


def course_colour(course: int) -> tuple[float, float, float]:
    """Base RGB colour (0..1) of course ``course`` in every panel."""
    return COURSE_COLOURS[int(course) % len(COURSE_COLOURS)]


def oblique_rotation(about_x_deg: float = -55.0, about_y_deg: float = 20.0) -> FloatArray:
    """World -> view rotation of the oblique panel: about ``X``, then about ``Y``.

    The view looks down the view-space ``-z`` axis (orthographic): screen
    ``x, y`` are the first two rows applied to a point, depth the third.
    """
    a, b = math.radians(about_x_deg), math.radians(about_y_deg)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(a), -math.sin(a)], [0.0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(b), 0.0, math.sin(b)], [0.0, 1.0, 0.0], [-math.sin(b), 0.0, math.cos(b)]])
    return ry @ rx


# --------------------------------------------------------------------------- tubes


def _rotation_minimizing_normals(points: FloatArray, tangents: FloatArray) -> FloatArray:
    """Reference normals along a polyline by the double-reflection method.

    Wang, Juttler, Zheng, Liu (2008), "Computation of rotation minimizing
    frames": a parallel-transported frame, so the tube does not twist.
    Sequential, so done on Python floats (about 2 us a sample).
    """
    t0 = tangents[0]
    helper = np.eye(3)[int(np.argmin(np.abs(t0)))]
    r = helper - np.dot(helper, t0) * t0
    r /= np.linalg.norm(r)
    pts = points.tolist()
    tan = tangents.tolist()
    out = [r.tolist()]
    rx, ry, rz = out[0]
    for i in range(len(pts) - 1):
        (x0, y0, z0), (x1, y1, z1) = pts[i], pts[i + 1]
        (tx, ty, tz), (ux, uy, uz) = tan[i], tan[i + 1]
        v1x, v1y, v1z = x1 - x0, y1 - y0, z1 - z0
        c1 = v1x * v1x + v1y * v1y + v1z * v1z
        if c1 > 1e-24:
            k = 2.0 / c1
            d = k * (v1x * rx + v1y * ry + v1z * rz)
            lx, ly, lz = rx - d * v1x, ry - d * v1y, rz - d * v1z
            d = k * (v1x * tx + v1y * ty + v1z * tz)
            tlx, tly, tlz = tx - d * v1x, ty - d * v1y, tz - d * v1z
        else:
            lx, ly, lz, tlx, tly, tlz = rx, ry, rz, tx, ty, tz
        v2x, v2y, v2z = ux - tlx, uy - tly, uz - tlz
        c2 = v2x * v2x + v2y * v2y + v2z * v2z
        if c2 > 1e-24:
            d = 2.0 / c2 * (v2x * lx + v2y * ly + v2z * lz)
            lx, ly, lz = lx - d * v2x, ly - d * v2y, lz - d * v2z
        # Re-orthogonalize against the new tangent (round-off only).
        d = lx * ux + ly * uy + lz * uz
        lx, ly, lz = lx - d * ux, ly - d * uy, lz - d * uz
        n = math.sqrt(lx * lx + ly * ly + lz * lz) or 1.0
        rx, ry, rz = lx / n, ly / n, lz / n
        out.append([rx, ry, rz])
    return np.array(out)


def _single_tube(path: YarnPath, radius: float, per_segment: float, sides: int) -> tuple[FloatArray, FloatArray]:
    """Quads (k, 4, 3) and unit outward normals (k, 3) of one capped tube."""
    spline = path.spline
    n_seg = spline.n_segments
    n_rings = max(int(math.floor(n_seg * per_segment + 1e-9)) + 1, 3)
    u = np.linspace(0.0, float(n_seg), n_rings)
    p = spline.evaluate(u)
    t = spline.evaluate(u, 1)
    speed = np.linalg.norm(t, axis=1)
    bad = speed < 1e-12
    if np.any(bad):  # stationary point: fall back to the chord direction
        chord = np.gradient(p, axis=0)
        t[bad] = chord[bad]
        speed = np.linalg.norm(t, axis=1)
    t = t / np.where(speed > 0, speed, 1.0)[:, None]
    r = _rotation_minimizing_normals(p, t)
    b = np.cross(t, r)
    phi = 2.0 * np.pi * np.arange(sides) / sides
    ring_n = np.cos(phi)[None, :, None] * r[:, None, :] + np.sin(phi)[None, :, None] * b[:, None, :]
    ring_v = p[:, None, :] + radius * ring_n  # (m, sides, 3)

    j0 = np.arange(sides)
    j1 = (j0 + 1) % sides
    quads = np.stack([ring_v[:-1, j0], ring_v[1:, j0], ring_v[1:, j1], ring_v[:-1, j1]], axis=2)
    normals = ring_n[:-1, j0] + ring_n[1:, j0] + ring_n[1:, j1] + ring_n[:-1, j1]
    quads = quads.reshape(-1, 4, 3)
    normals = normals.reshape(-1, 3)

    caps_q, caps_n = [], []
    for ring, centre, direction in ((ring_v[0], p[0], -t[0]), (ring_v[-1], p[-1], t[-1])):
        c = np.broadcast_to(centre, (sides, 3))
        caps_q.append(np.stack([c, ring[j0], ring[j1], c], axis=1))  # triangles as degenerate quads
        caps_n.append(np.broadcast_to(direction, (sides, 3)))
    quads = np.concatenate([quads, *caps_q])
    normals = np.concatenate([normals, *caps_n])
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    return quads, normals


def _budget(paths: Sequence[YarnPath], sides: int, max_quads: int, max_per_segment: float) -> tuple[float, int]:
    """Samples per Bezier segment and sides per ring so the quads fit ``max_quads``."""
    n_seg = sum(p.n_segments for p in paths)
    while True:
        caps = 2 * sides * len(paths)
        rings = max(max_quads - caps, 0) / sides  # ring-to-ring bands available
        per_segment = min(max_per_segment, rings / max(n_seg, 1))
        if per_segment >= 4.0 or sides <= 8:
            break
        sides = max(8, sides - 2)  # coarsen around before along
    # A path never gets fewer than 2 bands (see _single_tube); tiny budgets may be exceeded there.
    return max(per_segment, 1e-9), sides


def tube_mesh(
    paths: Sequence[YarnPath],
    radius: float,
    *,
    sides: int = 16,
    max_quads: int = 200_000,
    max_per_segment: float = 8.0,
) -> tuple[FloatArray, FloatArray, np.ndarray]:
    """Triangulated yarn tubes for drawing.

    Each centreline is sampled at up to ``max_per_segment`` equal parameter
    steps per Bezier segment, swept with rotation-minimizing frames and a
    circle of ``sides`` sides and ``radius``, and capped. Large fabrics are
    decimated (fewer samples per segment, then down to 8 sides) so the total
    stays near ``max_quads``.

    Returns quads (k, 4, 3) float, unit outward normals (k, 3) float and the
    course index of each quad (k,) int (``YarnPath.course``).
    """
    radius = _check_radius(radius)
    if sides < 3:
        raise ParameterError(f"a tube needs at least 3 sides, got {sides}")
    per_segment, sides = _budget(paths, int(sides), int(max_quads), float(max_per_segment))
    all_q, all_n, all_c = [], [], []
    for path in paths:
        q, n = _single_tube(path, radius, per_segment, sides)
        all_q.append(q)
        all_n.append(n)
        all_c.append(np.full(q.shape[0], path.course, dtype=np.int64))
    if not all_q:
        return np.empty((0, 4, 3)), np.empty((0, 3)), np.empty(0, dtype=np.int64)
    return np.concatenate(all_q), np.concatenate(all_n), np.concatenate(all_c)


def _check_radius(radius: float) -> float:
    try:
        r = float(radius)
    except (TypeError, ValueError):
        raise ParameterError(f"yarn radius must be a number, got {radius!r}") from None
    if not math.isfinite(r) or r <= 0.0:
        raise ParameterError(f"yarn radius must be positive and finite, got {radius!r}")
    return r


# --------------------------------------------------------------------------- drawing


def _draw_tubes(ax, quads: FloatArray, normals: FloatArray, colours: FloatArray, rotation: FloatArray | None) -> None:
    """Painter's algorithm: project, cull back faces, shade, sort far-to-near."""
    if rotation is not None:
        quads = quads @ rotation.T
        normals = normals @ rotation.T
    # Back faces are hidden by the front of the same closed tube anyway; drop the
    # clearly back-facing ones to halve the work (slack keeps silhouettes).
    keep = normals[:, 2] > -0.3
    quads, normals, colours = quads[keep], normals[keep], colours[keep]
    lambert = np.clip(normals @ _LIGHT, 0.0, 1.0)
    shade = (_AMBIENT + _DIFFUSE * lambert)[:, None]
    face = np.clip(colours * shade, 0.0, 1.0)
    order = np.argsort(quads[:, :, 2].mean(axis=1), kind="stable")  # far (low depth) first
    verts = quads[order][:, :, :2]
    face = face[order]
    pc = PolyCollection(verts, facecolors=face, edgecolors=face, linewidths=0.25, antialiaseds=True)
    ax.add_collection(pc)
    if len(verts):
        lo = verts.reshape(-1, 2).min(axis=0)
        hi = verts.reshape(-1, 2).max(axis=0)
        pad = 0.03 * float(max(hi - lo)) + 1e-9
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_aspect("equal", adjustable="box")
    ax.set_axis_off()


def _parse_rows(pattern_rows: Sequence[str] | str) -> list[str]:
    if isinstance(pattern_rows, str):
        pattern_rows = pattern_rows.split(";")
    rows = [str(r).strip().lower() for r in pattern_rows]
    for j, row in enumerate(rows):
        bad = sorted(set(row) - {"k", "p"})
        if bad:
            raise PatternError(f"pattern row {j} ({row!r}) has characters other than k/p: {''.join(bad)!r}")
    return rows


def _draw_chart(ax, rows: list[str]) -> None:
    """Stitch chart: row 0 at the bottom, V = knit, dash = purl, swatch = course colour."""
    n_rows = len(rows)
    n_cols = max((len(r) for r in rows), default=0)
    cells, cell_colours, knit_lines, purl_lines = [], [], [], []
    for j, row in enumerate(rows):
        base = np.array(course_colour(j))
        tint = 0.78 + 0.22 * base  # course colour, washed out, behind the symbols
        # swatch column at x in [-1, -0.15]
        cells.append([(-1.0, j), (-0.15, j), (-0.15, j + 1), (-1.0, j + 1)])
        cell_colours.append(base)
        for i, s in enumerate(row):
            cells.append([(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)])
            cell_colours.append(tint if s == "k" else 0.85 * tint)
            if s == "k":
                knit_lines.append([(i + 0.25, j + 0.78), (i + 0.5, j + 0.22), (i + 0.75, j + 0.78)])
            else:
                purl_lines.append([(i + 0.2, j + 0.5), (i + 0.8, j + 0.5)])
    ax.add_collection(PolyCollection(cells, facecolors=cell_colours, edgecolors="0.35", linewidths=0.6))
    lw = float(np.clip(40.0 / max(n_rows, n_cols, 1), 0.4, 2.5))
    if knit_lines:
        ax.add_collection(LineCollection(knit_lines, colors="0.1", linewidths=lw, capstyle="round", joinstyle="round"))
    if purl_lines:
        ax.add_collection(LineCollection(purl_lines, colors="0.1", linewidths=lw * 1.3, capstyle="round"))
    ax.set_xlim(-1.2, max(n_cols, 1) + 0.2)
    ax.set_ylim(-0.2, max(n_rows, 1) + 0.2)
    ax.set_aspect("equal", adjustable="box")
    for side in ("top", "right", "left", "bottom"):
        ax.spines[side].set_visible(False)
    rs = max(1, math.ceil(n_rows / 20))  # label at most ~20 rows / columns
    cs = max(1, math.ceil(n_cols / 16))
    ax.set_yticks(np.arange(0, n_rows, rs) + 0.5, [str(j) for j in range(0, n_rows, rs)])
    ax.set_xticks(np.arange(0, n_cols, cs) + 0.5, [str(i) for i in range(0, n_cols, cs)])
    ax.tick_params(length=0, labelsize=7)
    ax.set_xlabel("column (seen from the face)", fontsize=8)
    ax.set_ylabel("course", fontsize=8)

    handles = [
        Line2D([], [], color="0.1", marker="$V$", linestyle="none", markersize=8, label="knit (V)"),
        Line2D([], [], color="0.1", marker="_", linestyle="none", markersize=10, label="purl (dash)"),
    ]
    n_col = min(n_rows, len(COURSE_COLOURS))
    for j in range(n_col):
        handles.append(Patch(facecolor=course_colour(j), edgecolor="none", label=f"course {j}"))
    if n_rows > len(COURSE_COLOURS):
        handles.append(Patch(facecolor="none", edgecolor="none", label=f"(colours repeat every {len(COURSE_COLOURS)})"))
    ax.legend(
        handles=handles,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.1),
        ncol=min(4, len(handles)),
        fontsize=7,
        frameon=False,
    )


def _build_figure(
    paths: Sequence[YarnPath],
    radius: float,
    rows: list[str],
    title: str | None,
    dpi: float,
    max_quads: int,
    sides: int,
) -> Figure:
    quads, normals, course = tube_mesh(paths, radius, sides=sides, max_quads=max_quads)
    colours = np.array(COURSE_COLOURS)[course % len(COURSE_COLOURS)]

    fig = Figure(figsize=(16.0, 6.0), dpi=dpi, facecolor=_BACKGROUND, layout="constrained")
    FigureCanvasAgg(fig)
    ax_face, ax_obl, ax_chart = fig.subplots(1, 3, gridspec_kw={"width_ratios": [1.0, 1.0, 0.8]})
    _draw_tubes(ax_face, quads, normals, colours, None)
    ax_face.set_title("face (+Z)")
    _draw_tubes(ax_obl, quads, normals, colours, oblique_rotation())
    ax_obl.set_title("oblique")
    _draw_chart(ax_chart, rows)
    ax_chart.set_title("stitch chart")
    if title:
        fig.suptitle(title)
    return fig


def render_preview(
    paths: Sequence[YarnPath],
    radius: float,
    pattern_rows: Sequence[str] | str,
    out_path: str | os.PathLike[str],
    *,
    title: str | None = None,
    dpi: float = 110,
    max_quads: int = 200_000,
    sides: int = 16,
) -> None:
    """Write a PNG preview of the fabric to ``out_path``.

    Three panels side by side: (a) ``face (+Z)``: the yarn tubes seen from the
    technical face (``+Z`` toward the viewer, ``X`` right, ``Y`` up); (b)
    ``oblique``: the same tubes after rotating -55 deg about ``X`` and 20 deg
    about ``Y`` (:func:`oblique_rotation`), orthographic; (c) ``stitch chart``:
    ``pattern_rows[0]`` at the bottom, V = knit, dash = purl, with a swatch and a
    legend of the course colours. Course ``j`` (``YarnPath.course``) has colour
    :func:`course_colour(j) <course_colour>` in all three panels.

    ``pattern_rows`` may also be a ``;``-separated pattern string. The image is
    ``16 x 6`` inches at ``dpi`` (default 1760 x 660 pixels). Tubes have ``sides``
    sides; fabrics needing more than ``max_quads`` quads are decimated.

    The file is written atomically: rendered to a temporary file in the same
    directory, then moved over ``out_path``; on any failure no partial file is
    left and an existing ``out_path`` is untouched. An ``OSError`` while writing
    (missing or read-only directory, full disk) is raised as
    :class:`~knitcad.errors.UsageError`; other errors propagate unchanged.
    """
    paths = list(paths)
    if not paths:
        raise UsageError("render_preview: no yarn paths to draw")
    rows = _parse_rows(pattern_rows)
    fig = _build_figure(paths, radius, rows, title, float(dpi), int(max_quads), int(sides))
    _save_atomic(fig, Path(out_path))


def _save_atomic(fig: Figure, out: Path) -> None:
    directory = out.parent if str(out.parent) else Path(".")
    tmp_name: str | None = None
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=".tmp", dir=directory)
        with os.fdopen(fd, "wb") as fh:
            fig.savefig(fh, format="png", dpi=fig.dpi, facecolor=fig.get_facecolor())
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp_name, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        os.replace(tmp_name, out)
        tmp_name = None
    except OSError as exc:
        raise UsageError(f"cannot write preview {str(out)!r}: {exc}") from exc
    finally:
        if tmp_name is not None:
            try:
                os.unlink(tmp_name)
            except FileNotFoundError:
                pass


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


# --------------------------------------------------------------------------- demo geometry


def demo_paths(
    pattern_rows: Sequence[str] | str = "pppk;ppkp;pkpp;kpkp",
    *,
    wale_spacing: float = 21.2,
    course_spacing: float = 12.8,
    radius: float = 0.75,
    points_per_stitch: int = 16,
) -> list[YarnPath]:
    """Synthetic interlooped courses for demos and tests: NOT the optimized model.

    Each stitch is a closed-form loop (sinker at the column boundary, legs up,
    a head wider than the neck on the column centre), and ``Z`` follows the
    rules of ``docs/knit-geometry.md`` loosely: the legs of a knit stitch are at
    ``+Z`` (purl ``-Z``), its sinkers on the other side, and a head lies on the
    side opposite the legs of the stitch above it (the top course's heads are
    treated as if a copy of their own row lay above). ``points_per_stitch``
    control points, hence Bezier segments, per stitch.
    """
    rows = _parse_rows(pattern_rows)
    w, c, r = float(wale_spacing), float(course_spacing), _check_radius(radius)
    s = 1.05 * r  # half the Z separation at a crossing: tubes (nearly) touch
    m = int(points_per_stitch)
    paths = []
    for j, row in enumerate(rows):
        above = rows[j + 1] if j + 1 < len(rows) else row
        sign = np.array([1.0 if ch == "k" else -1.0 for ch in row])
        sign_above = np.array([1.0 if (above[i] if i < len(above) else ch) == "k" else -1.0 for i, ch in enumerate(row)])
        y_low, y_high = j * c - 0.45 * c, j * c + 1.05 * c
        pts = []
        for i in range(len(row)):
            for k in range(m):
                t = 2.0 * np.pi * k / m
                x = i * w + w * t / (2.0 * np.pi) + 0.2 * w * math.sin(2.0 * t)
                y = y_low + (y_high - y_low) * 0.5 * (1.0 - math.cos(t))
                # Z keyframes: sinker (t=0), legs (t = pi/3, 5pi/3), head (t = pi).
                z_leg = s * sign[i]
                z_head = -s * sign_above[i]
                left = -s * (sign[i] + sign[i - 1]) / 2.0 if i > 0 else -s * sign[i]
                right = -s * (sign[i] + sign[i + 1]) / 2.0 if i + 1 < len(row) else -s * sign[i]
                key_t = [0.0, np.pi / 3.0, np.pi, 5.0 * np.pi / 3.0, 2.0 * np.pi]
                key_z = [left, z_leg, z_head, z_leg, right]
                pts.append([x, y, float(np.interp(t, key_t, key_z))])
        last_sign = sign[-1]
        pts.append([len(row) * w, y_low, -s * last_sign])
        pts = np.array(pts)
        cp = np.vstack([2 * pts[0] - pts[1], pts, 2 * pts[-1] - pts[-2]])
        breaks = np.arange(len(row) + 1) * m
        paths.append(YarnPath(name=f"course_{j:02d}", course=j, control_points=cp, stitch_breaks=breaks))
    return paths

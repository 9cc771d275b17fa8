"""Offscreen PNG preview of a fabric: face view, oblique view and stitch chart.

Pure numpy + matplotlib (Agg canvas, no pyplot, no display needed). No CAD
kernel: the tubes are triangulated here from the centrelines, so a preview can
be drawn before (or without) the B-rep.

Conventions (``docs/geometry.md``): ``X`` along a course, ``Y`` up the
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
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from .._types import FloatArray
from ..errors import ParameterError, PatternError, UsageError
from ..geometry.centreline import YarnPath, course_name
from ..geometry.frames import rotation_minimizing_normals
from ..knit.pattern import Pattern
from ..params import FabricParams
from .atomic import atomic_write
from .palette import COURSE_COLOURS, course_colour

__all__ = [
    "demo_paths",
    "oblique_rotation",
    "preview_title",
    "write_preview",
    "tube_mesh",
]

#: Light direction in view space (upper left, toward the viewer); unit vector.
_LIGHT = np.array([-0.35, 0.55, 1.0]) / np.linalg.norm([-0.35, 0.55, 1.0])
_AMBIENT = 0.30
_DIFFUSE = 0.70
_BACKGROUND = "white"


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
    r = rotation_minimizing_normals(p, t)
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


def preview_title(pattern: Pattern, params: FabricParams) -> str:
    """Return the preview's title: the pattern as a person names it, the parameters below.

    First line :meth:`Pattern.label() <knitcad.knit.pattern.Pattern.label>`
    (``jersey 16 x 16``, a short literal, or the size and a hash); second
    line ``W 21.2, C 12.8, R 0.75, gap 0.005 (mm)``.
    """
    p = params
    numbers = f"W {p.wale_spacing:g}, C {p.course_spacing:g}, R {p.yarn_radius:g}, gap {p.contact_gap:g} (mm)"
    return f"{pattern.label()}\n{numbers}"


def _draw_tubes(
    ax: Axes, quads: FloatArray, normals: FloatArray, colours: FloatArray, rotation: FloatArray | None
) -> None:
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
    # An (n, 4, 2) array, not a list: matplotlib's fast path builds the paths
    # from one template (1.7 s less for the paper's 41 000 quads).
    polygons = np.ascontiguousarray(verts)
    pc = PolyCollection(polygons, facecolors=face, edgecolors=face, linewidths=0.25, antialiaseds=True)  # type: ignore[arg-type]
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


def _draw_chart(ax: Axes, rows: list[str]) -> None:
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

    handles: list[Artist] = [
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


def write_preview(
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
        raise UsageError("write_preview: no yarn paths to draw")
    rows = _parse_rows(pattern_rows)
    fig = _build_figure(paths, radius, rows, title, float(dpi), int(max_quads), int(sides))
    _save_atomic(fig, Path(out_path))


def _save_atomic(fig: Figure, out: Path) -> None:
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as fh:
            fig.savefig(fh, format="png", dpi=fig.dpi, facecolor=fig.get_facecolor())

    try:
        atomic_write(out, write)
    except OSError as exc:
        raise UsageError(f"cannot write preview {str(out)!r}: {exc}") from exc


# --------------------------------------------------------------------------- demo geometry


def demo_paths(
    pattern_rows: Sequence[str] | str = "pppk;ppkp;pkpp;kpkp",
    *,
    params: FabricParams | None = None,
    points_per_stitch: int = 16,
) -> list[YarnPath]:
    """Synthetic interlooped courses for demos and tests: NOT the optimized model.

    Each stitch is a closed-form loop (sinker at the column boundary, legs up,
    a head wider than the neck on the column centre), and ``Z`` follows the
    rules of ``docs/geometry.md`` loosely: the legs of a knit stitch are at
    ``+Z`` (purl ``-Z``), its sinkers on the other side, and a head lies on the
    side opposite the legs of the stitch above it (the top course's heads are
    treated as if a copy of their own row lay above). ``points_per_stitch``
    control points, hence Bezier segments, per stitch.
    """
    rows = _parse_rows(pattern_rows)
    p = params if params is not None else FabricParams()
    w, c, r = p.wale_spacing, p.course_spacing, p.yarn_radius
    s = 1.05 * r  # half the Z separation at a crossing: tubes (nearly) touch
    m = int(points_per_stitch)
    paths = []
    for j, row in enumerate(rows):
        above = rows[j + 1] if j + 1 < len(rows) else row
        sign = np.array([1.0 if ch == "k" else -1.0 for ch in row])
        sign_above = np.array(
            [1.0 if (above[i] if i < len(above) else ch) == "k" else -1.0 for i, ch in enumerate(row)]
        )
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
        arr = np.array(pts)
        cp = np.vstack([2 * arr[0] - arr[1], arr, 2 * arr[-1] - arr[-2]])
        breaks = np.arange(len(row) + 1) * m
        paths.append(YarnPath(name=course_name(j), course=j, control_points=cp, stitch_breaks=breaks))
    return paths

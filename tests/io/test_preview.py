"""Offscreen preview PNG: content, depth order and atomic writing."""

from __future__ import annotations

import os
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.image import imread

from knitcad.errors import PatternError, UsageError
from knitcad.geometry.centreline import YarnPath
from knitcad.io.preview import (
    COURSE_COLOURS,
    course_colour,
    demo_paths,
    oblique_rotation,
    tube_mesh,
    write_preview,
)
from knitcad.params import FabricParams

REPO = Path(__file__).resolve().parents[2]
PATTERN = "pppk;ppkp;pkpp;kpkp"
R = 0.75


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()[:24]
    assert data[:8] == b"\x89PNG\r\n\x1a\n", "not a PNG"
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def rgb(path: Path) -> np.ndarray:
    return imread(str(path))[:, :, :3].astype(float)


def classify(img: np.ndarray, n_colours: int, min_cos: float = 0.997) -> np.ndarray:
    """Per pixel: index of the course colour it is a shade of, or -1.

    Tubes are drawn as base colour x Lambert factor, so a tube pixel is a scalar
    multiple of its course colour: compare directions in RGB space.
    """
    base = np.array(COURSE_COLOURS[:n_colours])
    base = base / np.linalg.norm(base, axis=1, keepdims=True)
    norm = np.linalg.norm(img, axis=2, keepdims=True)
    unit = img / np.maximum(norm, 1e-9)
    cos = unit @ base.T  # (h, w, n)
    best = np.argmax(cos, axis=2)
    ok = (np.max(cos, axis=2) > min_cos) & (norm[:, :, 0] > 0.15) & ~np.all(img > 0.95, axis=2)
    return np.where(ok, best, -1)


def straight(course: int, start, end, n: int = 8) -> YarnPath:
    pts = np.linspace(start, end, n)
    return YarnPath(name=f"course_{course:02d}", course=course, control_points=pts, stitch_breaks=[0, n - 3])


# --------------------------------------------------------------------------- content


@pytest.fixture(scope="module")
def demo_png(tmp_path_factory) -> tuple[Path, None]:
    out = tmp_path_factory.mktemp("preview") / "preview.png"
    write_preview(demo_paths(PATTERN, params=FabricParams(yarn_radius=R)), R, PATTERN.split(";"), out, title="demo")
    return out, None


def test_png_written_with_expected_size(demo_png):
    out, _ = demo_png
    w, h = png_size(out)
    assert (1700, 600) <= (w, h) and w <= 1800 and h <= 700, (w, h)
    assert out.stat().st_size > 50_000  # a blank 1760 x 660 PNG is a few kB
    assert [p.name for p in out.parent.iterdir()] == ["preview.png"]  # no temp leftovers


def test_face_and_oblique_panels_show_every_course(demo_png):
    img = rgb(demo_png[0])
    h, w = img.shape[:2]
    for name, panel in (("face", img[:, : w // 3]), ("oblique", img[:, w // 3 : 2 * w // 3])):
        labels = classify(panel, 4)
        counts = np.bincount(labels[labels >= 0], minlength=4)
        assert np.all(counts > 2000), f"{name} panel course pixel counts {counts}"
        background = np.mean(np.all(panel > 0.95, axis=2))
        assert 0.3 < background < 0.95, f"{name} panel background fraction {background:.2f}"


def test_face_view_courses_stack_up_the_wales(demo_png):
    """Y up: course 0 is drawn lowest in the face panel, course 3 highest."""
    img = rgb(demo_png[0])
    labels = classify(img[:, : img.shape[1] // 3], 4)
    rows = [np.mean(np.nonzero(labels == j)[0]) for j in range(4)]
    assert rows[0] > rows[1] > rows[2] > rows[3]  # image row index grows downward


def test_chart_panel_has_course_swatches(demo_png):
    img = rgb(demo_png[0])
    chart = img[:, 2 * img.shape[1] // 3 :]
    labels = classify(chart, 4, min_cos=0.999)
    counts = np.bincount(labels[labels >= 0], minlength=4)
    assert np.all(counts > 500), counts
    dark = np.mean(np.all(chart < 0.25, axis=2))  # V and dash symbols, grid lines
    assert dark > 0.002


# --------------------------------------------------------------------------- depth order


@pytest.mark.parametrize("front", [0, 1])
def test_face_view_front_tube_occludes_back_tube(tmp_path, front):
    """Two straight tubes cross at the origin, one at z = +2 and one at z = -2.

    In the face view (+Z toward the viewer) the crossing shows the +Z tube,
    whichever course it is and whichever is listed first.
    """
    z = {front: 2.0, 1 - front: -2.0}
    paths = [
        straight(0, (-20.0, 0.0, z[0]), (20.0, 0.0, z[0])),  # along X
        straight(1, (0.0, -20.0, z[1]), (0.0, 20.0, z[1])),  # along Y
    ]
    out = tmp_path / "cross.png"
    write_preview(paths, R, ["k", "k"], out)
    img = rgb(out)
    labels = classify(img[:, : img.shape[1] // 3], 2)
    ys, xs = np.nonzero(labels >= 0)
    cy, cx = (ys.min() + ys.max()) // 2, (xs.min() + xs.max()) // 2  # symmetric layout: the crossing
    centre = labels[cy - 2 : cy + 3, cx - 2 : cx + 3]
    assert np.all(centre == front), centre
    # Both tubes are visible away from the crossing: along X for course 0, along Y for course 1.
    assert labels[cy, xs.min() + 10] == 0 and labels[cy, xs.max() - 10] == 0
    assert labels[ys.min() + 10, cx] == 1 and labels[ys.max() - 10, cx] == 1


def test_oblique_view_keeps_the_face_toward_the_viewer():
    m = oblique_rotation()
    assert np.allclose(m @ m.T, np.eye(3))
    assert np.isclose(np.linalg.det(m), 1.0)
    assert (m @ np.array([0.0, 0.0, 1.0]))[2] > 0.0  # +Z has positive view depth (toward viewer)


# --------------------------------------------------------------------------- tubes


def test_tube_vertices_lie_at_the_radius_of_a_straight_yarn():
    path = straight(0, (0.0, 0.0, 0.0), (30.0, 0.0, 0.0))
    quads, normals, course = tube_mesh([path], 0.5, sides=12)
    side = quads[:-24]  # the last 2 x 12 quads are the end caps
    assert np.allclose(np.hypot(side[..., 1], side[..., 2]), 0.5)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)
    assert np.all(course == 0)
    # Rotation-minimizing frames: no twist along a straight line, so each quad
    # keeps its angular position (same y, z at both ends).
    assert np.allclose(side[:, 0, 1:], side[:, 1, 1:], atol=1e-12)


def test_tube_frames_do_not_flip_on_a_curved_yarn():
    paths = demo_paths("kp;pk")
    quads, normals, _ = tube_mesh(paths, R, sides=16)
    # Neighbouring quads along the tube have nearly parallel normals (no sudden twist).
    n_bands = (quads.shape[0] // 2 - 32) // 16
    band = normals[: n_bands * 16].reshape(n_bands, 16, 3)
    dots = np.sum(band[1:] * band[:-1], axis=2)
    assert dots.min() > 0.8


def test_large_fabric_is_decimated():
    rng = np.random.default_rng(1)
    rows = ["".join(rng.choice(["k", "p"], 30)) for _ in range(16)]
    paths = demo_paths(rows)
    quads, _, _ = tube_mesh(paths, R, max_quads=50_000)
    assert quads.shape[0] <= 50_000
    assert quads.shape[0] > 25_000  # the budget is used, not wasted


# --------------------------------------------------------------------------- atomic write, errors


def test_failed_save_leaves_no_file(tmp_path, monkeypatch):
    def broken_savefig(self, fname, *args, **kwargs):
        fname.write(b"\x89PNG partial")
        raise RuntimeError("disk on fire")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / "preview.png"
    with pytest.raises(RuntimeError, match="disk on fire"):
        write_preview(demo_paths("k;k"), R, ["k", "k"], out)
    assert not out.exists()
    assert list(out_dir.iterdir()) == []


def test_failed_save_keeps_the_previous_file(tmp_path, monkeypatch):
    out = tmp_path / "preview.png"
    out.write_bytes(b"old preview")

    def broken_savefig(self, fname, *args, **kwargs):
        raise OSError("no space left on device")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    with pytest.raises(UsageError, match="cannot write preview"):
        write_preview(demo_paths("k"), R, ["k"], out)
    assert out.read_bytes() == b"old preview"
    assert [p.name for p in tmp_path.iterdir()] == ["preview.png"]


def test_missing_directory_is_a_usage_error(tmp_path):
    out = tmp_path / "no" / "such" / "dir" / "preview.png"
    with pytest.raises(UsageError, match="cannot write preview"):
        write_preview(demo_paths("k"), R, ["k"], out)
    assert not (tmp_path / "no").exists()


def test_bad_input_is_rejected(tmp_path):
    with pytest.raises(PatternError):
        write_preview(demo_paths("k"), R, ["kx"], tmp_path / "a.png")
    with pytest.raises(UsageError):
        write_preview([], R, ["k"], tmp_path / "b.png")
    assert list(tmp_path.iterdir()) == []


def test_course_colours_cycle():
    assert course_colour(0) != course_colour(1)
    assert course_colour(3) == course_colour(3 + len(COURSE_COLOURS))


# --------------------------------------------------------------------------- no display


def test_demo_script_runs_without_a_display(tmp_path):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MPLBACKEND"] = "TkAgg"  # write_preview must not depend on the default backend
    env["PYTHONPATH"] = str(REPO)
    out = tmp_path / "demo.png"
    code = (
        "import runpy, sys; sys.argv = ['preview_demo.py', sys.argv[1], 'kk;pp']; "
        f"runpy.run_path({str(REPO / 'scripts' / 'preview_demo.py')!r}, run_name='__main__')"
    )
    check = "import sys, knitcad.io.preview; assert 'cadquery' not in sys.modules and 'matplotlib.pyplot' not in sys.modules"
    proc = subprocess.run([sys.executable, "-c", code, str(out)], env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert png_size(out)[0] > 1000
    proc = subprocess.run([sys.executable, "-c", check], env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


# --------------------------------------------------------------------------- title


def test_preview_title_names_preset_and_parameters():
    from knitcad.io.preview import preview_title
    from knitcad.knit.pattern import parse_pattern, resolve_pattern

    params = FabricParams()
    assert preview_title(resolve_pattern("jersey:16x16"), params) == (
        "jersey 16 x 16\nW 21.2, C 12.8, R 0.75, gap 0.005 (mm)"
    )
    assert preview_title(parse_pattern(PATTERN), params).splitlines()[0] == PATTERN
    long = parse_pattern(";".join(["k" * 16] * 16))
    assert preview_title(long, params).splitlines()[0] == f"16 x 16 pattern {long.digest()}"


def _title_box(title: str, pattern: str):
    """The drawn title's box and the figure's, in pixels."""
    from knitcad.io.preview import _build_figure

    rows = pattern.split(";")
    paths = demo_paths(pattern, params=FabricParams(yarn_radius=R), points_per_stitch=4)
    fig = _build_figure(paths, R, rows, title, 110.0, 20_000, 8)
    fig.canvas.draw()
    return fig._suptitle.get_window_extent(), fig.bbox


def test_preview_title_of_a_large_fabric_fits_the_image():
    """jersey 16 x 16: the title is two short lines inside the image; the literal would run off both sides."""
    from knitcad.io.preview import preview_title
    from knitcad.knit.pattern import resolve_pattern

    pattern = resolve_pattern("jersey:16x16")
    box, figure = _title_box(preview_title(pattern, FabricParams()), pattern.to_string())
    assert figure.x0 < box.x0 and box.x1 < figure.x1, (box, figure)
    assert box.width < 0.5 * figure.width
    old, figure = _title_box(pattern.to_string(), pattern.to_string())
    assert old.width > figure.width  # what the title was before

"""fabric.html in a real browser: what it draws, where, and that it fetches nothing.

Each page is loaded from file:// in headless Chromium (``conftest.py``);
the page's hook ``window.knitcad`` reports the tubes it drew and their
bounding box, which are held to yarns.json's geometry as knitcad computes
it in Python.
"""

from __future__ import annotations

import io
import json

import numpy as np
import pytest
from numpy.testing import assert_allclose

import knitcad
from knitcad.geometry.spline import CatmullRom, bernstein
from knitcad.io.viewer import ViewerState, write_html
from knitcad.io.yarns_read import read_yarns_json
from knitcad.knit.assembly import FabricCentrelines, tiling
from knitcad.solve.periodic_box import centreline_pieces

R = knitcad.FabricParams().yarn_radius
#: The hook's bounding box against yarns.json's: within R / 10 (the issue's bound).
BOX_TOL = R / 10
#: The centreline the page draws against knitcad's spline: float32 coordinates
#: (offsets from the view's centre, under 100 mm here: 1e-5 mm) evaluated in
#: float64; 1e-4 mm leaves a margin of ten.
CURVE_TOL = 1e-4
#: Share of the model canvas' pixels that are not background in the face view.
#: Measured 0.20-0.21 for the paper 4 x 4 and its cell, face and back (tubes
#: 1.5 mm wide on a fabric of 85 x 64 mm framed in the canvas); 0.10 fails a
#: blank, a half-drawn or a far-off view.
PIXEL_FLOOR = 0.10


# --------------------------------------------------------------------------- fabrics


@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    """The paper's 4 x 4 fabric, built, its yarns.json and fabric.html."""
    out = tmp_path_factory.mktemp("paper")
    model = knitcad.build("paper")
    model.write_yarns_json(out / "yarns.json")
    model.write_html(out / "fabric.html")
    return model, out


@pytest.fixture(scope="module")
def cell(tmp_path_factory):
    """The paper's pattern as a periodic cell, its yarns.json and fabric.html."""
    out = tmp_path_factory.mktemp("cell")
    model = knitcad.build("paper", periodic=True)
    model.write_yarns_json(out / "yarns.json")
    model.write_html(out / "fabric.html")
    return model, out


def tube_extent(bezier: np.ndarray, per_segment: int = 32) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points (k, 3), and per point the lower and upper extent of the tube's circle (k, 3) each."""
    t = np.linspace(0.0, 1.0, per_segment + 1)
    pts = np.einsum("qj,sjd->sqd", bernstein(t, 0), bezier).reshape(-1, 3)
    der = np.einsum("qj,sjd->sqd", bernstein(t, 1), bezier).reshape(-1, 3)
    tan = der / np.linalg.norm(der, axis=1, keepdims=True)
    reach = R * np.sqrt(np.clip(1.0 - tan**2, 0.0, 1.0))
    return pts, pts - reach, pts + reach


def expected_box(beziers: list[np.ndarray], clip=None) -> np.ndarray:
    """(2, 3) corners of the tubes of R along the Bezier chains, cut to ``clip`` (a PeriodicBox) in X and Y."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for bez in beziers:
        pts, a, b = tube_extent(bez)
        if clip is not None:
            x1, y1 = clip.x0 + clip.periods.x, clip.y0 + clip.periods.y
            inside = (pts[:, 0] >= clip.x0) & (pts[:, 0] <= x1) & (pts[:, 1] >= clip.y0) & (pts[:, 1] <= y1)
            a, b = a[inside], b[inside]
        lo, hi = np.minimum(lo, a.min(axis=0)), np.maximum(hi, b.max(axis=0))
    if clip is not None:
        lo[:2] = np.maximum(lo[:2], [clip.x0, clip.y0])
        hi[:2] = np.minimum(hi[:2], [clip.x0 + clip.periods.x, clip.y0 + clip.periods.y])
    return np.stack([lo, hi])


def hook_box(opened) -> np.ndarray:
    box = opened.hook("window.knitcad.bbox")
    return np.array([box["min"], box["max"]])


def non_background_share(opened) -> float:
    """Share of the model canvas' pixels that differ from the white background (a screenshot, PNG)."""
    from matplotlib.image import imread

    # At rest: the page has drawn its full-resolution image after the last change.
    opened.page.wait_for_function("() => window.knitcad.atRest", timeout=30000)
    png = opened.page.locator("#model canvas").screenshot()
    img = imread(io.BytesIO(png), format="png")[:, :, :3]
    return float(np.mean(np.any(img < 0.96, axis=2)))


# --------------------------------------------------------------------------- free fabric


def test_paper_page_draws_every_course_where_yarns_json_has_it(paper, open_page):
    model, out = paper
    opened = open_page(out / "fabric.html")
    opened.assert_clean()
    yarns = read_yarns_json(out / "yarns.json")
    assert opened.hook("window.knitcad.tubes") == len(yarns.centrelines.courses) == 4
    assert opened.hook("window.knitcad.tubeNames()") == [c.name for c in yarns.centrelines.courses]
    want = expected_box([c.bezier for c in yarns.centrelines.courses])
    assert_allclose(hook_box(opened), want, rtol=0.0, atol=BOX_TOL)
    share = non_background_share(opened)
    assert share > PIXEL_FLOOR, share
    # The page is one file: the only request was the page itself.
    assert opened.hook("performance.getEntriesByType('resource').length") == 0


def test_drawn_centreline_is_knitcads_spline(paper, open_page):
    """The ring centres the page sweeps are knitcad's Catmull-Rom curve, phantom end points excluded."""
    model, out = paper
    opened = open_page(out / "fabric.html")
    rng = np.random.default_rng(7)
    for k, course in enumerate(model.centrelines):
        rings = opened.hook(f"window.knitcad.rings({k})")
        u = np.array(rings["u"])
        assert u[0] == 0.0 and u[-1] == course.n_segments
        assert_allclose(np.array(rings["points"]), course.spline.evaluate(u), rtol=0.0, atol=CURVE_TOL)
        # The ends are the first and last interpolated points, not the phantoms.
        assert_allclose(rings["points"][0], course.control_points[1], atol=CURVE_TOL)
        assert_allclose(rings["points"][-1], course.control_points[-2], atol=CURVE_TOL)
        us = rng.uniform(0.0, course.n_segments, 50)
        got = np.array(opened.hook(f"window.knitcad.sample({k}, {json.dumps(us.tolist())})"))
        assert_allclose(got, CatmullRom(course.control_points).evaluate(us), rtol=0.0, atol=CURVE_TOL)
    opened.assert_clean()


def test_face_and_back_buttons_turn_the_view(paper, open_page):
    model, out = paper
    opened = open_page(out / "fabric.html")
    assert_allclose(opened.hook("window.knitcad.cameraDirection()"), [0, 0, -1], atol=1e-9)
    opened.page.click("#back")
    assert_allclose(opened.hook("window.knitcad.cameraDirection()"), [0, 0, 1], atol=1e-9)
    # Seen from the back, +X runs to the left: the course's end at x = n W is on the left.
    end = model.centrelines[0].control_points[-2]
    start = model.centrelines[0].control_points[1]
    x_end = opened.hook(f"window.knitcad.project({json.dumps(end.tolist())})")[0]
    x_start = opened.hook(f"window.knitcad.project({json.dumps(start.tolist())})")[0]
    assert x_end < x_start
    assert non_background_share(opened) > PIXEL_FLOOR
    opened.page.click("#face")
    assert_allclose(opened.hook("window.knitcad.cameraDirection()"), [0, 0, -1], atol=1e-9)
    opened.assert_clean()


def test_scale_bar_is_millimetres_on_screen(paper, open_page):
    model, out = paper
    opened = open_page(out / "fabric.html")
    bar = opened.hook("window.knitcad.scaleBar")
    assert bar["mm"] in (1, 2, 5, 10, 20, 50, 100)
    label = opened.page.inner_text("#scalebar-label")
    assert label == f"{bar['mm']:g} mm"
    width = opened.page.locator("#scalebar-bar").bounding_box()["width"]
    # Two model points bar['mm'] apart in X are as far apart on screen as the bar is long.
    a = opened.hook("window.knitcad.project([0, 0, 0])")
    b = opened.hook(f"window.knitcad.project([{bar['mm']}, 0, 0])")
    assert abs((b[0] - a[0]) - width) < 1.0, (b[0] - a[0], width)


def _clear_point(model, course: int, column: int) -> tuple[np.ndarray, float]:
    """A centreline point of (course, column) whose tube no other course covers in the face view."""
    path = model.centrelines[course]
    a, b = path.stitch_breaks[column], path.stitch_breaks[column + 1]
    others = np.concatenate(
        [c.spline.evaluate(np.linspace(0, c.n_segments, 40 * c.n_segments)) for c in model.centrelines if c is not path]
    )
    for u in np.linspace(a + 0.5, b - 0.5, 61):
        p = path.spline.evaluate([u])[0]
        if np.min(np.linalg.norm(others[:, :2] - p[:2], axis=1)) > 3 * R:
            return p, float(u)
    raise AssertionError("no clear point")


@pytest.mark.parametrize("course, column", [(0, 3), (2, 1), (1, 0), (3, 2)])
def test_pointer_names_course_and_stitch(paper, open_page, course, column):
    model, out = paper
    opened = open_page(out / "fabric.html")
    p, _ = _clear_point(model, course, column)
    x, y, _ = opened.hook(f"window.knitcad.project({json.dumps(p.tolist())})")
    opened.page.mouse.move(x, y)
    opened.page.wait_for_function("() => window.knitcad.hover && true", timeout=10000)
    hover = opened.hook("window.knitcad.hover")
    kind = "knit" if model.pattern.rows[course][column].value == "k" else "purl"
    assert hover["name"] == model.centrelines[course].name
    assert (hover["column"], hover["row"], hover["kind"]) == (column, course, kind)
    text = opened.page.inner_text("#hover")
    assert text == f"{model.centrelines[course].name}: stitch column {column}, row {course}, {kind}"
    # The chart marks the same stitch.
    assert opened.page.get_attribute("#chart-mark", "visibility") == "visible"
    opened.assert_clean()


def test_chart_is_the_pattern(paper, open_page):
    model, out = paper
    opened = open_page(out / "fabric.html")
    for j, row in enumerate(model.pattern.rows):
        for i, stitch in enumerate(row):
            assert opened.page.locator(f"#chart-{i}-{j}").count() == 1
    knits = sum(s.value == "k" for row in model.pattern.rows for s in row)
    assert opened.page.locator("#chart polyline").count() == knits


# --------------------------------------------------------------------------- states


def _scaled(fabric: FabricCentrelines, sx: float) -> FabricCentrelines:
    return fabric.with_polygons([c.control_points * np.array([sx, 1.0, 1.0]) for c in fabric.courses])


def test_strain_slider_steps_through_states(paper, open_page, tmp_path):
    """Two synthetic states (the fabric, and a copy 10 % longer in X): one page, one slider."""
    model, _ = paper
    fabric = model.yarns
    stretched = _scaled(fabric, 1.1)
    states = [ViewerState(fabric, 0.0), ViewerState(stretched, 0.1)]
    page = write_html(tmp_path / "fabric.html", fabric, states=states)
    opened = open_page(page)
    assert opened.page.is_visible("#strain")
    assert opened.page.inner_text("#strain-label") == "strain 0 %"
    box0 = hook_box(opened)
    assert_allclose(box0, expected_box([c.bezier for c in fabric.courses]), atol=BOX_TOL)
    opened.page.fill("#strain", "1")
    opened.page.wait_for_function("() => window.knitcad.state === 1", timeout=30000)
    assert opened.page.inner_text("#strain-label") == "strain 10 %"
    assert opened.hook("window.knitcad.tubes") == 4
    assert_allclose(hook_box(opened), expected_box([c.bezier for c in stretched.courses]), atol=BOX_TOL)
    assert opened.hook("window.knitcad.strain") == pytest.approx(0.1)
    opened.page.fill("#strain", "0")
    opened.page.wait_for_function("() => window.knitcad.state === 0", timeout=30000)
    assert_allclose(hook_box(opened), box0, atol=1e-9)
    opened.assert_clean()


def test_one_state_has_no_slider(paper, open_page):
    _, out = paper
    opened = open_page(out / "fabric.html")
    assert not opened.page.is_visible("#strain")


# --------------------------------------------------------------------------- periodic cell


def test_cell_pieces_clipped_at_the_box_and_tiling(cell, open_page):
    model, out = cell
    yarns = read_yarns_json(out / "yarns.json")
    box = yarns.box
    assert box is not None
    pieces = centreline_pieces(yarns.centrelines, box)
    opened = open_page(out / "fabric.html")
    opened.assert_clean()
    # The cell view: one tube per piece, cut at the box.
    assert opened.hook("window.knitcad.view") == "cell"
    assert opened.hook("window.knitcad.tubes") == len(pieces) == len(model.solids)
    got = hook_box(opened)
    assert_allclose(got, expected_box([p.bezier for p in pieces], clip=box), atol=BOX_TOL)
    assert_allclose(got[:, :2], [[box.x0, box.y0], [box.x0 + box.periods.x, box.y0 + box.periods.y]], atol=1e-9)
    assert non_background_share(opened) > PIXEL_FLOOR
    assert opened.page.inner_text("#view-cell") == f"cell pieces ({len(pieces)} tubes)"
    # Toggled: the 3 x 3 tiling of whole yarns, three per course of the repeat.
    opened.page.click("#view-tiled")
    assert opened.hook("window.knitcad.view") == "tiled"
    tiled = tiling(yarns.centrelines)
    assert opened.hook("window.knitcad.tubes") == len(tiled.courses) == 3 * model.pattern.n_rows
    assert opened.hook("window.knitcad.tubeNames()") == [c.name for c in tiled.courses]
    assert_allclose(hook_box(opened), expected_box([c.bezier for c in tiled.courses]), atol=BOX_TOL)
    assert opened.page.inner_text("#view-tiled") == f"3 x 3 tiling ({len(tiled.courses)} tubes)"
    assert non_background_share(opened) > PIXEL_FLOOR
    opened.assert_clean()


# --------------------------------------------------------------------------- the guard


def test_guard_fails_a_page_that_fetches(open_page, tmp_path):
    """The request guard itself: a page loading an image and a script is caught."""
    page = tmp_path / "fetches.html"
    page.write_text(
        '<!DOCTYPE html><html><body><img src="http://example.invalid/x.png">'
        '<script src="other.js"></script><script>window.knitcad = {ready: true, errors: []}</script></body></html>'
    )
    opened = open_page(page)
    assert any(u.startswith("http://example.invalid/") for u in opened.refused)
    assert any(u.endswith("/other.js") for u in opened.refused)
    with pytest.raises(AssertionError, match="tried to fetch"):
        opened.assert_clean()

"""fabric.html without a browser: its data block, its size, its one file, and the commands that write it.

The browser side (what the page draws) is in ``tests/browser``.
"""

from __future__ import annotations

import base64
import contextlib
import io
import json
import re

import numpy as np
import pytest
from numpy.testing import assert_allclose

from knitcad.cli import main
from knitcad.errors import UsageError
from knitcad.geometry.spline import bernstein
from knitcad.io.viewer import DEFAULT_TRIANGLES, PAGE_FORMAT, ViewerState, page_data, page_html, write_html
from knitcad.io.yarns_json import write_yarns_json, yarns_document
from knitcad.io.yarns_read import read_yarns_json, yarns_from_document
from knitcad.knit.assembly import assemble, initial_unit_cells, tiling
from knitcad.knit.pattern import resolve_pattern
from knitcad.params import FabricParams
from knitcad.solve.periodic_box import CentrelinePiece, centreline_pieces, choose_box

PARAMS = FabricParams()
R = PARAMS.yarn_radius
#: float32 coordinates, as offsets from the view's centre (under 700 mm for
#: 64 x 64): 2^-24 * 700 = 4e-5 mm.
FLOAT32 = 1e-4
MB = 1e6


@pytest.fixture(scope="module")
def cells():
    return initial_unit_cells(PARAMS)


def fabric(spec: str, cells, periodic: bool = False):
    return assemble(resolve_pattern(spec), cells, periodic=periodic)


def decode(view: dict) -> list[np.ndarray]:
    """The Bezier segments (s, 4, 3) of each tube of a view, from the packed points."""
    flat = np.frombuffer(base64.b64decode(view["points"]), dtype="<f4").reshape(-1, 3) + np.array(view["origin"])
    out, at = [], 0
    for t in view["tubes"]:
        s = t["segments"]
        pts = flat[at : at + 3 * s + 1]
        at += 3 * s + 1
        idx = 3 * np.arange(s)[:, None] + np.arange(4)[None, :]
        out.append(pts[idx])
    assert at == flat.shape[0]
    return out


def stitch_of(tube: dict, segment: int) -> tuple[int, int]:
    run = [r for r in tube["stitches"] if r[0] <= segment][-1]
    return run[1], run[2]


# --------------------------------------------------------------------------- yarns.json back


@pytest.mark.parametrize("spec, periodic", [("paper", False), ("rib1x1:6x4", False), ("paper", True)])
def test_read_yarns_json_gives_back_the_centrelines(spec, periodic, cells, tmp_path):
    fab = fabric(spec, cells, periodic)
    box = choose_box(fab, np.empty((0, 3))).box if periodic else None
    write_yarns_json(tmp_path / "yarns.json", fab, box=box)
    got = read_yarns_json(tmp_path / "yarns.json")
    assert got.centrelines.pattern == fab.pattern
    assert got.centrelines.params == fab.params
    assert got.centrelines.periods == fab.periods
    assert got.box == box
    for a, b in zip(got.centrelines.courses, fab.courses):
        assert (a.name, a.course) == (b.name, b.course)
        assert np.array_equal(a.control_points, b.control_points)
        assert np.array_equal(a.stitch_breaks, b.stitch_breaks)


def test_read_yarns_json_refuses_bad_files(cells, tmp_path):
    doc = yarns_document(fabric("paper", cells))
    with pytest.raises(UsageError, match="no such file"):
        read_yarns_json(tmp_path / "missing.json")
    (tmp_path / "junk.json").write_text("{not json")
    with pytest.raises(UsageError, match="cannot read yarns.json"):
        read_yarns_json(tmp_path / "junk.json")
    with pytest.raises(UsageError, match="not a knitcad yarns file"):
        yarns_from_document({**doc, "format": "something-else"})
    with pytest.raises(UsageError, match="version 9"):
        yarns_from_document({**doc, "format_version": 9})
    edited = json.loads(json.dumps(doc))
    edited["courses"][2]["bezier_segments"][5][1][0] += 0.01
    with pytest.raises(UsageError, match="course_02: its bezier_segments are not those"):
        yarns_from_document(edited)
    short = {**doc, "courses": doc["courses"][:3]}
    with pytest.raises(UsageError, match="3 courses for a pattern of 4 rows"):
        yarns_from_document(short)
    with pytest.raises(UsageError, match="malformed"):
        yarns_from_document({k: v for k, v in doc.items() if k != "parameters"})


# --------------------------------------------------------------------------- the data block


@pytest.mark.parametrize("spec", ["paper", "seed:5x3", "jersey:3x6"])
def test_free_fabric_view_is_the_courses_bezier_segments(spec, cells):
    fab = fabric(spec, cells)
    data = page_data(fab)
    assert data["format"] == PAGE_FORMAT
    assert [v["key"] for v in data["views"]] == ["fabric"]
    assert len(data["states"]) == 1
    view = data["states"][0]["views"]["fabric"]
    assert view["clip"] is None
    assert [t["name"] for t in view["tubes"]] == [c.name for c in fab.courses]
    for got, course, tube in zip(decode(view), fab.courses, view["tubes"]):
        # Exactly yarns.json's segments (to float32): the phantom end points are not drawn.
        assert_allclose(got, yarns_document(fab)["courses"][course.course]["bezier_segments"], atol=FLOAT32)
        assert_allclose(got[0, 0], course.control_points[1], atol=FLOAT32)
        assert_allclose(got[-1, 3], course.control_points[-2], atol=FLOAT32)
        # Each segment's stitch column is the one stitch_breaks gives it.
        for k in range(course.n_segments):
            col = int(np.searchsorted(course.stitch_breaks, k, side="right") - 1)
            assert stitch_of(tube, k) == (col, 0)
        assert tube["row"] == course.course and tube["colour"] == course.course


def test_data_block_names_the_pattern_palette_and_parameters(cells):
    fab = fabric("paper", cells)
    data = page_data(fab, title="paper 4 x 4")
    assert data["title"] == "paper 4 x 4"
    assert data["pattern"] == ["pppk", "ppkp", "pkpp", "kpkp"]
    assert data["radius"] == R
    assert data["units"] == "mm"
    assert data["max_triangles"] == DEFAULT_TRIANGLES
    from knitcad.io.palette import COURSE_COLOURS

    assert data["palette"] == [list(c) for c in COURSE_COLOURS]


def test_periodic_cell_views_pieces_and_tiling(cells):
    fab = fabric("paper", cells, periodic=True)
    box = choose_box(fab, np.empty((0, 3))).box
    data = page_data(fab, box=box)
    assert [v["key"] for v in data["views"]] == ["cell", "tiled"]
    cell = data["states"][0]["views"]["cell"]
    tiled = data["states"][0]["views"]["tiled"]
    pieces = centreline_pieces(fab, box)
    assert [t["name"] for t in cell["tubes"]] == [p.name for p in pieces]
    assert cell["clip"] == {"x": [box.x0, box.x0 + box.periods.x], "y": [box.y0, box.y0 + box.periods.y]}
    assert data["views"][0]["label"] == f"cell pieces ({len(pieces)} tubes)"
    for got, piece in zip(decode(cell), pieces):
        _check_overrun(got, piece, box)
    # The tiling: knitcad's own (3 per course of the repeat), whole yarns.
    want = tiling(fab)
    assert data["views"][1]["label"] == f"3 x 3 tiling ({len(want.courses)} tubes)"
    assert [t["name"] for t in tiled["tubes"]] == [c.name for c in want.courses]
    for got, course, tube in zip(decode(tiled), want.courses, tiled["tubes"]):
        assert_allclose(got, course.bezier, atol=FLOAT32)
        j = int(course.name.split("_")[1].split("@")[0])
        assert tube["row"] == j and tube["tile_row"] == int(course.name.split("@")[1])
        n = fab.courses[j].n_segments
        # Column and tile of each segment: the period repeated three times, from tile -1.
        for k in (0, n - 1, n, 2 * n + 17):
            col = int(np.searchsorted(fab.courses[j].stitch_breaks, k % n, side="right") - 1)
            assert stitch_of(tube, k) == (col, k // n - 1)


def polyline_distance(points: np.ndarray, p: np.ndarray) -> float:
    """Distance from ``p`` to the polyline through ``points`` (k, 3)."""
    a, b = points[:-1], points[1:]
    d = b - a
    t = np.clip(np.einsum("ij,ij->i", p - a, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0.0, 1.0)
    return float(np.min(np.linalg.norm(a + t[:, None] * d - p, axis=1)))


def _check_overrun(got: np.ndarray, piece: CentrelinePiece, box) -> None:
    """A cell tube holds its piece (both cut points on it) and runs at least 3 R past each cut, out of the box."""
    t = np.linspace(0.0, 1.0, 257)
    dense = np.einsum("qj,sjd->sqd", bernstein(t), got).reshape(-1, 3)
    for end in (piece.bezier[0, 0], piece.bezier[-1, 3]):
        assert polyline_distance(dense, end) < FLOAT32
    x1, y1 = box.x0 + box.periods.x, box.y0 + box.periods.y
    for tip in (got[0, 0], got[-1, 3]):
        outside = max(box.x0 - tip[0], tip[0] - x1, box.y0 - tip[1], tip[1] - y1)
        assert outside > 0.0, tip
    # The overrun is at least 3 R of arc (its chord is a lower bound).
    for end, tip in ((piece.bezier[0, 0], got[0, 0]), (piece.bezier[-1, 3], got[-1, 3])):
        i = int(np.argmin(np.linalg.norm(dense - end, axis=1)))
        j = int(np.argmin(np.linalg.norm(dense - tip, axis=1)))
        lo, hi = sorted((i, j))
        arc = np.linalg.norm(np.diff(dense[lo : hi + 1], axis=0), axis=1).sum()
        assert arc >= 3 * R - 1e-6, arc


def test_states_are_one_more_block(cells):
    fab = fabric("paper", cells)
    stretched = fab.with_polygons([c.control_points * [1.2, 1.0, 1.0] for c in fab.courses])
    data = page_data(fab, states=[ViewerState(fab, 0.0), ViewerState(stretched, 0.2, label="20 % along X")])
    assert [s["label"] for s in data["states"]] == ["strain 0 %", "20 % along X"]
    assert [s["strain"] for s in data["states"]] == [0.0, 0.2]
    a, b = (decode(s["views"]["fabric"]) for s in data["states"])
    for x, y in zip(a, b):
        assert_allclose(y[..., 0], 1.2 * x[..., 0], atol=2 * FLOAT32)
        assert_allclose(y[..., 1:], x[..., 1:], atol=FLOAT32)


def test_states_must_match_the_fabric(cells):
    fab = fabric("paper", cells)
    other = fabric("jersey:4x4", cells)
    with pytest.raises(UsageError, match="pattern and courses"):
        page_data(fab, states=[ViewerState(fab), ViewerState(other)])
    cell = fabric("paper", cells, periodic=True)
    with pytest.raises(UsageError, match="periodic"):
        page_data(fab, states=[ViewerState(fab), ViewerState(cell)])


# --------------------------------------------------------------------------- the page


def test_page_is_one_file_that_fetches_nothing(cells, tmp_path):
    page = write_html(tmp_path / "fabric.html", fabric("paper", cells))
    text = page.read_text(encoding="utf-8")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fabric.html"]  # atomic: no temporary left
    # Every script inline; nothing the browser would fetch.
    assert len(re.findall(r"<script\b", text)) == 3
    assert not re.search(r"<script[^>]*\bsrc=", text)
    assert not re.search(r"<link\b", text)
    assert not re.search(r"\b(src|href)\s*=\s*[\"'](?!#)", text)
    # The only URLs are XML namespace names (SVG, XHTML), which no browser fetches.
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", text))
    assert urls <= {"http://www.w3.org/2000/svg", "http://www.w3.org/1999/xhtml"}, urls
    assert "default-src 'none'" in text  # and a content policy that blocks any fetch
    assert "three.js 0.187.0" in text
    data = json.loads(re.search(r'<script type="application/json" id="knitcad-data">(.*?)</script>', text, re.S)[1])
    assert data["states"][0]["views"]["fabric"]["tubes"][0]["name"] == "course_00"


def test_data_cannot_close_its_script_element(cells):
    data = page_data(fabric("paper", cells), title="</script><script>alert(1)</script> & <b>")
    html = page_html(data)
    block = html.split('id="knitcad-data">', 1)[1].split("</script>", 1)[0]
    assert json.loads(block)["title"].startswith("</script><script>")
    assert "<title>&lt;/script&gt;&lt;script&gt;alert(1)&lt;/script&gt; &amp; &lt;b&gt;, " not in html  # not periodic
    assert "<title>&lt;/script&gt;" in html


@pytest.mark.parametrize("spec, limit", [("paper", 1 * MB), ("jersey:16x16", 10 * MB), ("jersey:64x64", 10 * MB)])
def test_page_sizes(spec, limit, cells, tmp_path):
    """The issue's bounds: the paper's 4 x 4 page under 1 MB, jersey 64 x 64 under 10 MB."""
    page = write_html(tmp_path / "fabric.html", fabric(spec, cells))
    assert page.stat().st_size < limit, page.stat().st_size


def test_write_html_leaves_nothing_on_failure(cells, tmp_path, monkeypatch):
    target = tmp_path / "fabric.html"
    target.write_text("old page")
    import knitcad.io.viewer as viewer

    def broken(data):
        raise RuntimeError("template failed")

    monkeypatch.setattr(viewer, "page_html", broken)
    with pytest.raises(RuntimeError):
        write_html(target, fabric("paper", cells))
    assert target.read_text() == "old page"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fabric.html"]
    monkeypatch.undo()
    with pytest.raises(OSError):
        write_html(tmp_path / "no" / "such" / "fabric.html", fabric("paper", cells))


# --------------------------------------------------------------------------- commands


def error_line(err: str) -> str:
    """The one line a command prints on stderr for an error."""
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("knitcad: error: "), err
    assert "Traceback" not in err
    return lines[0]


def run(argv: list[str]) -> tuple[int, str, str]:
    so, se = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
        code = main(argv)
    return code, so.getvalue(), se.getvalue()


def test_view_writes_the_page_from_yarns_json(cells, tmp_path):
    fab = fabric("paper", cells)
    write_yarns_json(tmp_path / "yarns.json", fab)
    code, out, err = run(["view", str(tmp_path), "--no-open"])
    assert code == 0, err
    page = tmp_path / "fabric.html"
    assert out.strip() == str(page.resolve())
    assert "wrote" in err and page.is_file()
    # Written once: a second view opens the same file.
    mtime = page.stat().st_mtime_ns
    assert run(["view", str(tmp_path), "--no-open", "-q"])[0] == 0
    assert page.stat().st_mtime_ns == mtime
    # The page or the yarns.json itself may be given too.
    assert run(["view", str(page), "--no-open"])[1].strip() == str(page.resolve())
    assert run(["view", str(tmp_path / "yarns.json"), "--no-open"])[0] == 0


def test_view_opens_the_browser(cells, tmp_path, monkeypatch):
    opened = []
    monkeypatch.setattr("webbrowser.open", lambda url: opened.append(url) or True)
    write_yarns_json(tmp_path / "yarns.json", fabric("paper", cells))
    code, out, _ = run(["view", str(tmp_path)])
    assert code == 0
    assert opened == [(tmp_path / "fabric.html").resolve().as_uri()]
    monkeypatch.setattr("webbrowser.open", lambda url: False)
    code, _, err = run(["view", str(tmp_path)])
    assert code == 2 and "no browser" in err and "--no-open" in err


def test_view_of_a_folder_without_the_files_is_one_line_exit_2(tmp_path):
    code, out, err = run(["view", str(tmp_path), "--no-open"])
    assert code == 2 and out == ""
    line = error_line(err)
    assert "no fabric.html and no yarns.json" in line
    assert sorted(tmp_path.iterdir()) == []
    code, _, err = run(["view", str(tmp_path / "missing")])
    assert code == 2 and "no such folder" in error_line(err)
    (tmp_path / "notes.txt").write_text("x")
    code, _, err = run(["view", str(tmp_path / "notes.txt")])
    assert code == 2 and "not a folder, a fabric.html or a yarns.json" in error_line(err)


def test_view_of_a_broken_yarns_json_is_one_line_exit_2(tmp_path):
    (tmp_path / "yarns.json").write_text('{"format": "nope"}')
    code, _, err = run(["view", str(tmp_path), "--no-open"])
    assert code == 2 and "not a knitcad yarns file" in error_line(err)
    assert not (tmp_path / "fabric.html").exists()


def test_build_formats_html(tmp_path):
    code, out, err = run(
        ["build", "paper", "--out", str(tmp_path / "out"), "--formats", "json,html", "--no-check", "-q"]
    )
    assert code == 0, err
    page = tmp_path / "out" / "fabric.html"
    assert page.is_file() and page.stat().st_size < 1 * MB
    report = json.loads((tmp_path / "out" / "report.json").read_text())
    assert "fabric.html" in report["files"]
    text = page.read_text(encoding="utf-8")
    assert "<title>paper 4 x 4</title>" in text


def test_preview_html(tmp_path):
    code, out, err = run(["preview", "paper", "--out", str(tmp_path / "p.png"), "--html", str(tmp_path)])
    assert code == 0, err
    assert (tmp_path / "p.png").is_file() and (tmp_path / "fabric.html").is_file()
    assert f"wrote {tmp_path / 'p.png'} and {tmp_path / 'fabric.html'}" in out
    code, _, err = run(["preview", "paper", "--html", str(tmp_path / "nope" / "x.html")])
    assert code == 2 and "does not exist" in err

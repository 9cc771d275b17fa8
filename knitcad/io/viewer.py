"""``fabric.html``: one self-contained page that draws a fabric's yarns in 3D in any browser.

The page needs no network and no server: it opens from the file system. It
holds, inline, the vendored three.js bundle (``viewer_assets/three.bundle.js``,
see ``viewer_assets/README.md``), the viewer script (``viewer_assets/viewer.js``)
and one JSON data block, made here from the centrelines: the courses' cubic
Bezier segments (yarns.json's ``bezier_segments``; the Catmull-Rom polygon's
first and last points are phantoms and are never drawn), which the browser
sweeps into tubes of radius R.

The data block (:func:`page_data`) is a sequence of *states*, each a set of
*views*: a fabric with free edges has one view (``fabric``, a tube per
course); a periodic cell has two, ``cell`` (the pieces of yarn in the periodic cell
box, each cut at the box by clipping planes) and ``tiled`` (the 3 x 3 tiling
of whole yarns). One state is the fabric as built; more states (the strain
steps of a stretch) are more entries of the same list, and the page shows a
strain slider for them: no second viewer.

Imports nothing heavy: numpy and the package's own geometry.
"""

from __future__ import annotations

import base64
import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from .._types import FloatArray
from .._version import __version__
from ..errors import UsageError
from ..geometry.centreline import YarnPath
from ..geometry.periodic import PeriodicBox
from ..knit.assembly import APEX, FabricCentrelines, tiling
from ..solve.periodic_box import centreline_pieces, period_chain, sub_chain
from .atomic import atomic_write
from .palette import COURSE_COLOURS

__all__ = [
    "DEFAULT_TRIANGLES",
    "HEADLESS_CHROMIUM_ARGS",
    "PAGE_FORMAT",
    "ViewerState",
    "page_data",
    "page_html",
    "write_html",
]

#: Chromium's flags under which fabric.html is tested and measured (tests/browser,
#: scripts/bench_viewer.py): headless software WebGL (SwiftShader), the page
#: composited on the CPU (orbiting the paper's page, 4.0-7.3 frames a second
#: when composited through SwiftShader, 16.7-19.1 on the CPU: three runs each,
#: load average 12-13 on the 2-core machine), no sandbox (CI runs as root),
#: and none of Chromium's own background traffic.
HEADLESS_CHROMIUM_ARGS = (
    "--no-sandbox",
    "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader",
    "--disable-gpu-compositing",
    "--ignore-gpu-blocklist",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--disable-extensions",
    "--no-first-run",
    "--no-default-browser-check",
)
#: Name and version of the page's data block.
PAGE_FORMAT = "knitcad-viewer"
PAGE_FORMAT_VERSION = 1
#: Triangles the page draws at most in a frame at rest: it draws the tubes in view
#: at the finest level of detail their size on screen asks for and this budget
#: allows (the coarsest level even where it exceeds it). While the view moves,
#: the page holds itself to 20,000 (``MOTION_BUDGET`` in viewer.js).
DEFAULT_TRIANGLES = 300_000
#: Tiles per side of a periodic cell's tiled view.
TILES = 3
#: Length (in R) by which a periodic cell piece's tube runs on past each cut, beyond the
#: box face where the clipping plane cuts it: the cut at the steepest slope a
#: Y face may make (:data:`knitcad.solve.periodic_box.MIN_SLOPE`, 0.35) leaves
#: 2.7 R of the section on the far side.
CUT_OVERRUN = 3.0


@dataclass(frozen=True)
class ViewerState:
    """One state of a fabric the page can show (the strain slider's stops).

    Attributes
    ----------
    centrelines : FabricCentrelines
        The yarns in this state (same pattern and courses as the others).
    strain : float
        The macroscopic strain of the state (0 for the fabric as built).
    box : PeriodicBox, optional
        A periodic cell's box in this state.
    label : str, optional
        What the slider shows (default ``strain 1.5 %``).
    """

    centrelines: FabricCentrelines
    strain: float = 0.0
    box: PeriodicBox | None = None
    label: str | None = None

    @property
    def text(self) -> str:
        """The slider's label."""
        return self.label if self.label is not None else f"strain {100.0 * self.strain:g} %"


@dataclass(frozen=True)
class _Tube:
    """One tube of a view: its Bezier segments and what each stitch of it is."""

    name: str
    row: int
    colour: int
    bezier: FloatArray  # (s, 4, 3)
    stitches: list[list[int]]  # runs [first segment, column, tile column]
    tile_row: int | None = None


def _columns(path: YarnPath, segments: np.ndarray) -> np.ndarray:
    """Stitch column of each of the course's segment indices (taken modulo the course)."""
    n = path.n_segments
    return np.searchsorted(path.stitch_breaks, np.mod(segments, n), side="right") - 1


def _runs(columns: np.ndarray, tiles: np.ndarray) -> list[list[int]]:
    """Runs [first segment, column, tile] of equal (column, tile) along a tube."""
    runs: list[list[int]] = []
    for k, (c, a) in enumerate(zip(columns.tolist(), tiles.tolist())):
        if not runs or runs[-1][1] != c or runs[-1][2] != a:
            runs.append([k, int(c), int(a)])
    return runs


def _course_tubes(fabric: FabricCentrelines) -> list[_Tube]:
    """A tube per course: its Bezier segments as yarns.json holds them."""
    tubes = []
    for path in fabric.courses:
        seg = np.arange(path.n_segments)
        tubes.append(
            _Tube(path.name, path.course, path.course, path.bezier, _runs(_columns(path, seg), np.zeros_like(seg)))
        )
    return tubes


def _tiled_tubes(fabric: FabricCentrelines) -> list[_Tube]:
    """The 3 x 3 tiling of a periodic fabric (:func:`knitcad.knit.assembly.tiling`): whole yarns."""
    tiled = tiling(fabric, TILES)
    m = fabric.pattern.n_rows
    first = -(TILES // 2)
    tubes = []
    for k, path in enumerate(tiled.courses):
        j, b = k % m, first + k // m
        course = fabric.courses[j]
        seg = np.arange(path.n_segments)
        columns = _columns(course, seg)
        tiles = first + seg // course.n_segments
        tubes.append(_Tube(path.name, j, j, path.bezier, _runs(columns, tiles), tile_row=b))
    return tubes


def _chain_interval(chain: FloatArray, u0: float, u1: float) -> tuple[FloatArray, np.ndarray]:
    """:func:`~knitcad.solve.periodic_box.sub_chain` and the chain segment each of its segments comes from."""
    s0, s1 = int(math.floor(u0)), min(int(math.ceil(u1)) - 1, chain.shape[0] - 1)
    kept = [s for s in range(s0, s1 + 1) if min(u1 - s, 1.0) - max(u0 - s, 0.0) > 1e-12]
    return sub_chain(chain, u0, u1), np.asarray(kept, dtype=np.int64)


def _overrun(chain: FloatArray, u: float, step: int, length: float) -> float:
    """The chain parameter at least ``length`` of arc on from ``u`` (``step`` +1 forward, -1 back), whole segments.

    Counts only whole segments past the one ``u`` lies in, by their chords
    (a lower bound of their arc), so the overrun is at least ``length``
    unless the chain ends first.
    """
    run = 0.0
    if step > 0:
        s = int(math.ceil(u))
        while run < length and s < chain.shape[0]:
            run += float(np.linalg.norm(chain[s, 3] - chain[s, 0]))
            s += 1
        return float(s)
    s = int(math.floor(u)) - 1
    while run < length and s >= 0:
        run += float(np.linalg.norm(chain[s, 3] - chain[s, 0]))
        s -= 1
    return float(s + 1)


def _cell_tubes(fabric: FabricCentrelines, box: PeriodicBox) -> list[_Tube]:
    """The pieces of the periodic cell (:func:`knitcad.solve.periodic_box.centreline_pieces`), each run on past its cuts.

    The page cuts them at the box with clipping planes, so a cut face lies on
    the box face, as the periodic cell's solids do. The overrun (:data:`CUT_OVERRUN`
    R past each end) uses the period chain continued one period either way.
    """
    periods = box.periods
    R = fabric.params.yarn_radius
    tubes = []
    for piece in centreline_pieces(fabric, box):
        path = fabric.courses[piece.course]
        chain = period_chain(path, periods)
        n = chain.shape[0]
        # The chain over three periods: parameter u of the piece is u + n here.
        ext = np.concatenate([chain - periods.vector(1, 0), chain, chain + periods.vector(1, 0)])
        a = _overrun(ext, piece.u0 + n, -1, CUT_OVERRUN * R)
        b = _overrun(ext, piece.u1 + n, 1, CUT_OVERRUN * R)
        bez, segs = _chain_interval(ext, a, b)
        bez = bez + periods.vector(0, -piece.source)
        course_segs = segs - n + APEX
        tubes.append(
            _Tube(
                piece.name,
                piece.course,
                piece.course,
                bez,
                _runs(_columns(path, course_segs), np.zeros_like(course_segs)),
            )
        )
    return tubes


def _view_block(key: str, tubes: list[_Tube], clip: PeriodicBox | None) -> dict[str, Any]:
    """The data of one view: tubes, packed control points, clip box."""
    points = [np.concatenate([t.bezier[:, :3].reshape(-1, 3), t.bezier[-1:, 3]]) for t in tubes]
    allp = np.concatenate(points)
    origin = 0.5 * (allp.min(axis=0) + allp.max(axis=0))
    packed = (allp - origin).astype("<f4")
    block: dict[str, Any] = {
        "key": key,
        "origin": origin.tolist(),
        "points": base64.b64encode(packed.tobytes()).decode("ascii"),
        "tubes": [
            {
                "name": t.name,
                "row": t.row,
                "colour": t.colour,
                "segments": int(t.bezier.shape[0]),
                "stitches": t.stitches,
                "tile_row": t.tile_row,
            }
            for t in tubes
        ],
        "clip": None,
    }
    if clip is not None:
        block["clip"] = {"x": [clip.x0, clip.x0 + clip.periods.x], "y": [clip.y0, clip.y0 + clip.periods.y]}
    return block


def _views(fabric: FabricCentrelines, box: PeriodicBox | None) -> dict[str, dict[str, Any]]:
    if fabric.periods is None:
        return {"fabric": _view_block("fabric", _course_tubes(fabric), None)}
    views = {}
    if box is not None:
        views["cell"] = _view_block("cell", _cell_tubes(fabric, box), box)
    else:
        views["repeat"] = _view_block("repeat", _course_tubes(fabric), None)
    views["tiled"] = _view_block("tiled", _tiled_tubes(fabric), None)
    return views


_VIEW_LABELS = {"fabric": "fabric", "cell": "cell pieces", "repeat": "one repeat", "tiled": "3 x 3 tiling"}


def page_data(
    centrelines: FabricCentrelines,
    *,
    box: PeriodicBox | None = None,
    states: Sequence[ViewerState] | None = None,
    title: str | None = None,
    max_triangles: int = DEFAULT_TRIANGLES,
) -> dict[str, Any]:
    """The page's data block.

    Parameters
    ----------
    centrelines : FabricCentrelines
        The fabric (a periodic cell when ``centrelines.periods`` is set).
    box : PeriodicBox, optional
        A periodic cell's box (its pieces are then a view).
    states : sequence of ViewerState, optional
        The states the strain slider steps through; default one state, the
        fabric as given (strain 0). Every state has the fabric's pattern,
        courses and periodicity.
    title : str, optional
        The page's title (default the pattern's label).
    max_triangles : int
        Triangles the page draws at most in a frame (:data:`DEFAULT_TRIANGLES`).

    Returns
    -------
    dict
        ``format``, ``version``, ``title``, ``subtitle``, ``units`` (mm),
        ``radius``, ``pattern`` (rows of k/p, bottom first), ``palette``
        (sRGB in [0, 1], :mod:`knitcad.io.palette`), ``periodic``, ``views``
        (key and label of each view, the first shown first) and ``states``:
        each ``{label, strain, views: {key: view}}``, a view holding
        ``tubes`` (``name``, ``row``, ``colour``, ``segments``, ``stitches``
        runs ``[first segment, column, tile column]``, ``tile_row``),
        ``points`` (base64 little-endian float32, per tube its 3 s + 1
        Bezier control points, shared segment ends once, as offsets from
        ``origin``) and ``clip`` (the box the view is cut to, or null);
        ``max_triangles``, the page's budget per frame.

    Raises
    ------
    UsageError
        A state does not match the fabric.
    """
    all_states = list(states) if states else [ViewerState(centrelines, 0.0, box, "as built")]
    for s in all_states:
        c = s.centrelines
        if c.pattern != centrelines.pattern or len(c.courses) != len(centrelines.courses):
            raise UsageError("every state of the page must have the fabric's pattern and courses")
        if c.periodic != centrelines.periodic or (s.box is None) != (all_states[0].box is None):
            raise UsageError("every state of the page must be periodic (with a box) or not, as the first")
    p = centrelines.params
    state_blocks: list[dict[str, Any]] = [
        {"label": s.text, "strain": float(s.strain), "views": _views(s.centrelines, s.box)} for s in all_states
    ]
    first: dict[str, dict[str, Any]] = state_blocks[0]["views"]
    views = [{"key": k, "label": f"{_VIEW_LABELS[k]} ({len(v['tubes'])} tubes)"} for k, v in first.items()]
    periodic = None
    box0 = all_states[0].box
    if centrelines.periods is not None:
        periodic = {"periods": centrelines.periods.as_dict(), "box": box0.as_dict() if box0 is not None else None}
    label = title if title is not None else centrelines.pattern.label()
    if centrelines.periodic:
        label += ", periodic cell"
    return {
        "format": PAGE_FORMAT,
        "version": PAGE_FORMAT_VERSION,
        "knitcad_version": __version__,
        "title": label,
        "subtitle": f"W {p.wale_spacing:g}, C {p.course_spacing:g}, R {p.yarn_radius:g}, gap {p.contact_gap:g} (mm)",
        "units": "mm",
        "radius": p.yarn_radius,
        "pattern": centrelines.pattern.to_string().split(";"),
        "palette": [list(c) for c in COURSE_COLOURS],
        "periodic": periodic,
        "max_triangles": int(max_triangles),
        "views": views,
        "states": state_blocks,
    }


def _asset(name: str) -> str:
    return resources.files("knitcad.io").joinpath("viewer_assets", name).read_text(encoding="utf-8")


_CLOSE = re.compile(r"</(script)", re.IGNORECASE)


def page_html(data: dict[str, Any]) -> str:
    """The whole page for a data block (:func:`page_data`): template, three.js, viewer, data.

    Raises
    ------
    UsageError
        A bundled script holds ``</script`` (it would end its element early).
    """
    scripts = {"THREE": _asset("three.bundle.js"), "VIEWER": _asset("viewer.js")}
    for name, text in scripts.items():
        if _CLOSE.search(text):
            raise UsageError(f"the viewer's {name} script contains '</script' and cannot be inlined")
    # JSON inside <script>: escape '<' so no '</script' or '<!--' can appear in it.
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("<", "\\u003c")
    title = data["title"].replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    values = {"DATA": blob, "TITLE": title, "KNITCAD_VERSION": __version__, **scripts}
    # One pass, so nothing inserted is read as a placeholder.
    return re.sub(r"@(DATA|TITLE|KNITCAD_VERSION|THREE|VIEWER)@", lambda m: values[m.group(1)], _asset("page.html"))


def write_html(
    path: str | os.PathLike[str],
    fabric_centrelines: FabricCentrelines,
    *,
    box: PeriodicBox | None = None,
    states: Sequence[ViewerState] | None = None,
    title: str | None = None,
    max_triangles: int = DEFAULT_TRIANGLES,
) -> Path:
    """Write ``fabric.html``, the fabric's self-contained 3D page, atomically.

    Parameters
    ----------
    path : path-like
        The page; its directory must exist.
    fabric_centrelines : FabricCentrelines
        The fabric.
    box : PeriodicBox, optional
        A periodic cell's box.
    states : sequence of ViewerState, optional
        States for the strain slider (:func:`page_data`).
    title : str, optional
        The page's title.
    max_triangles : int
        Triangles the page draws at most in a frame at rest (:data:`DEFAULT_TRIANGLES`).

    Returns
    -------
    Path
        ``path``.
    """
    text = page_html(page_data(fabric_centrelines, box=box, states=states, title=title, max_triangles=max_triangles))

    def write(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")

    return atomic_write(path, write, suffix=".html")

"""Shared fixtures: one cell cache for the whole session, and synthetic yarn paths.

The synthetic paths exercise the CAD kernel the way the knit geometry does,
with distances known exactly by construction.
"""

from __future__ import annotations

import math
import os
from types import SimpleNamespace

import numpy as np
import pytest

from knitcad.geometry.centreline import YarnPath
from knitcad.params import FabricParams

#: The default yarn radius, R.
R = FabricParams().yarn_radius


@pytest.fixture(scope="session", autouse=True)
def _session_cell_cache(tmp_path_factory: pytest.TempPathFactory):
    """Optimized cells are cached under a session temporary directory, so the
    test run neither reads nor writes the user's cache and each parameter set
    is optimized once per session."""
    old = os.environ.get("KNITCAD_CACHE")
    os.environ["KNITCAD_CACHE"] = str(tmp_path_factory.mktemp("knitcad-cache"))
    yield
    if old is None:
        os.environ.pop("KNITCAD_CACHE", None)
    else:
        os.environ["KNITCAD_CACHE"] = old


def closed_polygon(points: np.ndarray) -> np.ndarray:
    """Catmull-Rom polygon interpolating ``points`` (n, 3), with linearly
    extrapolated end points (zero curvature at the ends)."""
    return np.vstack([2 * points[0] - points[1], points, 2 * points[-1] - points[-2]])


def wavy_course(name: str = "course_00", course: int = 0, seg_per_stitch: int = 8) -> YarnPath:
    """x = 0..80 step 2.5, y = 3 sin(x/5), z = 0.8 sin(x/7): 32 segments.

    Minimum radius of curvature ~8.4 (>> R), so the sweep is well posed.
    """
    x = np.arange(0.0, 80.0 + 1e-9, 2.5)
    pts = np.stack([x, 3 * np.sin(x / 5), 0.8 * np.sin(x / 7)], axis=1)
    cp = closed_polygon(pts)
    n_seg = cp.shape[0] - 3
    breaks = np.unique(np.r_[np.arange(0, n_seg, seg_per_stitch), n_seg])
    return YarnPath(name, course, cp, breaks)


def _rotation() -> np.ndarray:
    """A fixed, generic rotation (35 deg about X, then 25 deg about Y) so that
    the axis-aligned boxes of the crossing courses overlap."""
    a, b = math.radians(35.0), math.radians(25.0)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(b), 0, math.sin(b)], [0, 1, 0], [-math.sin(b), 0, math.cos(b)]])
    return ry @ rx


def crossing_courses(distance: float, n_stitches: int = 4, seg_per_stitch: int = 8) -> tuple[YarnPath, YarnPath]:
    """Two wavy courses whose centrelines are exactly ``distance`` apart.

    Before rotation, course A is (x, 3 sin(x/5), +d/2 + 0.004 x^2) and course
    B is (3 sin(y/5), y, -d/2 - 0.004 y^2), both sampled at uniform steps with
    the crossing (0, 0) a control point. Uniform Catmull-Rom reproduces the
    linear x (resp. y) and quadratic z exactly, so z_A >= d/2 and z_B <= -d/2
    on the curves with equality only at the crossing: the minimum distance is
    exactly d, attained at (0, 0, +-d/2). A rigid rotation keeps distances.
    The crossing lies in stitch 1 of course_00 (control point 12) and stitch 2
    of course_01 (control point 20), inside the stitch, not at a break.
    """
    rot = _rotation()
    k = np.arange(n_stitches * seg_per_stitch + 1, dtype=float)
    x = (k - 12) * 2.5
    a = np.stack([x, 3 * np.sin(x / 5), distance / 2 + 0.004 * x**2], axis=1) @ rot.T
    y = (k - 20) * 2.5
    b = np.stack([3 * np.sin(y / 5), y, -distance / 2 - 0.004 * y**2], axis=1) @ rot.T
    breaks = np.arange(n_stitches + 1) * seg_per_stitch
    return (
        YarnPath("course_00", 0, closed_polygon(a), breaks),
        YarnPath("course_01", 1, closed_polygon(b), breaks),
    )


def hairpin(name: str = "course_07", bend_radius: float = 0.5) -> YarnPath:
    """A half circle of radius ``bend_radius`` (< R): the tube must fold."""
    th = np.arange(7) * (math.pi / 6)
    pts = np.stack([bend_radius * np.cos(th), bend_radius * np.sin(th), 0 * th], axis=1)
    cp = closed_polygon(pts)
    return YarnPath(name, 7, cp, np.array([0, cp.shape[0] - 3]))


def helix_course(pitch: float, radius: float = 5.0, turns: int = 2, per_turn: int = 24) -> YarnPath:
    """A helix of ``turns`` turns: successive turns are about ``pitch`` apart,
    so stitch ``i`` (8 segments, a third of a turn) meets stitch ``i + 3``."""
    th = np.arange(turns * per_turn + 1) * (2 * np.pi / per_turn)
    pts = np.stack([radius * np.cos(th), radius * np.sin(th), pitch * th / (2 * np.pi)], axis=1)
    cp = closed_polygon(pts)
    n_seg = cp.shape[0] - 3
    return YarnPath("course_00", 0, cp, np.arange(0, n_seg + 1, 8))


def wobbly_helix(min_separation: float, max_separation: float = 3.0, radius: float = 5.0) -> YarnPath:
    """Two turns of a helix whose turns come ``min_separation`` apart at one place only.

    z = c theta + A theta sin(theta): the turns are z(theta + 2 pi) - z(theta)
    = 2 pi (c + A sin theta) apart, from ``min_separation`` (theta = 3 pi / 2:
    stitch 2 under stitch 5) to ``max_separation``. 24 points per turn, 8
    segments per stitch.
    """
    c = (max_separation + min_separation) / (4 * np.pi)
    amp = (max_separation - min_separation) / (4 * np.pi)
    th = np.arange(49) * (2 * np.pi / 24)
    pts = np.stack([radius * np.cos(th), radius * np.sin(th), c * th + amp * th * np.sin(th)], axis=1)
    cp = closed_polygon(pts)
    return YarnPath("course_00", 0, cp, np.arange(0, cp.shape[0] - 3 + 1, 8))


@pytest.fixture(scope="session")
def synth() -> SimpleNamespace:
    """The synthetic path builders: ``closed_polygon``, ``wavy_course``,
    ``crossing_courses``, ``hairpin``, ``helix_course``, ``wobbly_helix``, and the radius ``R``."""
    return SimpleNamespace(
        R=R,
        closed_polygon=closed_polygon,
        wavy_course=wavy_course,
        crossing_courses=crossing_courses,
        hairpin=hairpin,
        helix_course=helix_course,
        wobbly_helix=wobbly_helix,
    )


@pytest.fixture(scope="session")
def initial_unit_cells():
    """The eight unit cells as initialized (not optimized), at the paper's parameters."""
    from knitcad.knit.assembly import initial_unit_cells as initial

    return initial(FabricParams())

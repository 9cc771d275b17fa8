"""The cubic NURBS tube (knitcad.geometry.tube): frame and patches, pure numpy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.interpolate import BSpline

from knitcad.geometry.spline import bernstein, to_bezier
from knitcad.geometry.tube import (
    CIRCLE_KNOTS,
    CIRCLE_MULTS,
    CIRCLE_POLES,
    CIRCLE_WEIGHTS,
    SPAN_CHOICES,
    TURNED_ROWS,
    segment_frames,
    tube_patches,
)

R = 0.75


def helix_bezier(turns: float = 1.5, radius: float = 3.0, pitch: float = 4.0, n: int = 48) -> np.ndarray:
    s = np.linspace(-1.0 / n, 1.0 + 1.0 / n, n + 3) * 2 * math.pi * turns
    pts = np.stack([radius * np.cos(s), radius * np.sin(s), pitch * s / (2 * math.pi)], axis=1)
    return to_bezier(pts)


def planar_bezier(n: int = 24) -> np.ndarray:
    x = np.linspace(-1.0, n + 1.0, n + 3)
    pts = np.stack([x, 1.5 * np.sin(0.7 * x), np.zeros_like(x)], axis=1)  # radius >= 1.36 = 1.8 R
    return to_bezier(pts)


def test_frame_is_orthonormal_and_continuous() -> None:
    T, N = segment_frames(helix_bezier())
    np.testing.assert_allclose(np.linalg.norm(N, axis=2), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.einsum("sqd,sqd->sq", N, T), 0.0, atol=1e-12)
    # One frame across the joints between segments.
    np.testing.assert_allclose(N[1:, 0], N[:-1, -1], atol=1e-12)


def test_frame_of_a_planar_curve_keeps_its_angle_to_the_plane() -> None:
    # A rotation-minimizing frame never twists: along a plane curve the
    # normal keeps its angle to the plane (here it starts as its normal).
    T, N = segment_frames(planar_bezier())
    np.testing.assert_allclose(N[..., 2], N[0, 0, 2], atol=1e-10)
    assert abs(N[0, 0, 2]) == pytest.approx(1.0)


def test_frame_does_not_rotate_about_the_tangent() -> None:
    # dN/ds of a rotation-minimizing frame is parallel to T: no component
    # along B = T x N (the Frenet frame of this helix turns about T at the
    # torsion, 0.068 per mm). Central differences, O(h^2) ~ 1e-7 per mm here.
    T, N = segment_frames(helix_bezier())
    bez = helix_bezier()
    v = np.linspace(0.0, 1.0, T.shape[1])
    X = np.einsum("qj,sjd->sqd", bernstein(v, 0), bez)
    B = np.cross(T, N)
    ds = np.linalg.norm(X[:, 2:] - X[:, :-2], axis=2)
    twist = np.einsum("sqd,sqd->sq", N[:, 2:] - N[:, :-2], B[:, 1:-1]) / ds
    assert np.abs(twist).max() < 1e-5


def _surface_points(patch, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Points (len(u), len(v), 3) of a patch, evaluated independently with
    scipy (rational in u by homogeneous coordinates)."""
    tv = np.concatenate([[0.0] * 3, patch.v_knots, [1.0] * 3])
    tu = np.repeat(CIRCLE_KNOTS, CIRCLE_MULTS)
    w = CIRCLE_WEIGHTS[None, :, None]
    Q = BSpline(tv, np.moveaxis(patch.poles, 1, 0), 3)(v)  # (len(v), 10, 3)
    hom = np.concatenate([Q * w, np.broadcast_to(w, Q.shape[:2] + (1,))], axis=2)
    H = BSpline(tu, np.moveaxis(hom, 1, 0), 3)(u)  # (len(u), len(v), 4)
    return H[..., :3] / H[..., 3:]


def test_circle_is_exact_and_c1() -> None:
    tu = np.repeat(CIRCLE_KNOTS, CIRCLE_MULTS)
    hom = np.c_[CIRCLE_POLES * CIRCLE_WEIGHTS[:, None], CIRCLE_WEIGHTS]
    H = BSpline(tu, hom, 3)
    u = np.linspace(0.0, 1.0, 2001)
    h = H(u)
    np.testing.assert_allclose(np.linalg.norm(h[:, :2] / h[:, 2:], axis=1), 1.0, atol=1e-14)
    assert np.all(CIRCLE_WEIGHTS > 0)
    # Closed, and C1 in homogeneous coordinates at the knots and the seam.
    np.testing.assert_allclose(h[0], h[-1], atol=1e-14)
    d = H.derivative()
    for k in (0.25, 0.5, 0.75):
        np.testing.assert_allclose(d(k - 1e-12), d(k + 1e-12), atol=1e-9)
    np.testing.assert_allclose(d(0.0), d(1.0), atol=1e-12)


@pytest.mark.parametrize("curve", ["helix", "planar"])
@pytest.mark.parametrize("tol", [4e-4, 1e-5])
def test_tube_surface_lies_at_distance_R_from_the_centreline(curve: str, tol: float) -> None:
    bez = helix_bezier() if curve == "helix" else planar_bezier()
    tube = tube_patches(bez, R, tol * R)
    assert tube.frame_error <= tol * R
    u = np.linspace(0.0, 1.0, 37)
    v = np.linspace(0.0, 1.0, 513)
    worst_r = worst_t = 0.0
    for k, patch in enumerate(tube.patches):
        S = _surface_points(patch, u, v)
        c = bernstein(v, 0) @ bez[k]
        d1 = bernstein(v, 1) @ bez[k]
        T = d1 / np.linalg.norm(d1, axis=1)[:, None]
        rel = S - c[None]
        worst_r = max(worst_r, float(np.abs(np.linalg.norm(rel, axis=2) - R).max()))
        worst_t = max(worst_t, float(np.abs(np.einsum("uvd,vd->uv", rel, T)).max()))
    # Radius and section plane within the tolerance, measured here on twice
    # the samples the construction used (the error between its samples
    # may exceed what it saw by a little: allow 10 %), plus round-off.
    assert worst_r <= 1.1 * tol * R + 1e-12
    assert worst_t <= 1.1 * tol * R + 1e-12


def test_adjacent_patches_share_their_boundary_circle() -> None:
    """Neighbours reference the same circle points bit for bit; every other patch's circle is turned half a turn."""
    tube = tube_patches(helix_bezier(), R, 1e-5 * R)
    rows = np.array(TURNED_ROWS)
    assert [p.turned for p in tube.patches] == [k % 2 == 1 for k in range(len(tube.patches))]
    for k, p in enumerate(tube.patches):
        own = rows if p.turned else np.arange(10)
        assert np.array_equal(p.poles[:, 0], tube.circles[k][own])
        assert np.array_equal(p.poles[:, -1], tube.circles[k + 1][own])
        np.testing.assert_allclose(p.poles[0], p.poles[-1], atol=1e-12)  # each patch closes on its seam
    # A turned patch is the same surface: its u is the other's u + 1/2.
    a, b = tube.patches[0], tube.patches[1]
    u = np.linspace(0.0, 0.5, 11)
    v = np.array([0.0])
    np.testing.assert_allclose(_surface_points(b, u, v), _surface_points(a, u + 0.5, np.array([1.0])), atol=1e-12)


def test_every_face_has_at_least_five_spans() -> None:
    """40 Gauss points around the circle in OpenCascade's default rule (8 a v span): see the module notes."""
    tube = tube_patches(planar_bezier(), R, 1.0)
    assert min(p.spans for p in tube.patches) == SPAN_CHOICES[0] == 5


def test_a_tighter_tolerance_takes_more_spans() -> None:
    bez = helix_bezier()
    coarse, fine = tube_patches(bez, R, 1e-4 * R), tube_patches(bez, R, 1e-7 * R)
    assert fine.spans > coarse.spans
    assert fine.frame_error < coarse.frame_error
    # The interpolation error falls as h^4: from 5 spans to 6 it is divided by
    # about (6 / 5)^4 = 2.07.
    five = tube_patches(bez[:1], R, 1.0)
    assert five.spans == 5
    six = tube_patches(bez[:1], R, 0.999 * five.frame_error)
    assert six.spans == 6
    assert 1.5 < five.frame_error / six.frame_error < 3.0

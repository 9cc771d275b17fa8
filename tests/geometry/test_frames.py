"""The rotation-minimizing frame (knitcad.geometry.frames) on curves whose frame is known."""

from __future__ import annotations

import numpy as np
import pytest

from knitcad.geometry.frames import initial_normal, rotation_minimizing_normals


def _circle(n: int = 400, radius: float = 2.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 2 * np.pi, n + 1)
    pts = np.stack([radius * np.cos(t), radius * np.sin(t), 0 * t], axis=1)
    tan = np.stack([-np.sin(t), np.cos(t), 0 * t], axis=1)
    return pts, tan


def test_initial_normal_is_unit_and_orthogonal() -> None:
    for t in (np.array([1.0, 0, 0]), np.array([0.6, 0.8, 0.0]), np.array([1.0, 1.0, 1.0]) / np.sqrt(3)):
        n = initial_normal(t)
        assert abs(n @ t) < 1e-15 and np.linalg.norm(n) == pytest.approx(1.0)


def test_straight_line_keeps_its_normal() -> None:
    pts = np.stack([np.linspace(0, 10, 50), np.zeros(50), np.zeros(50)], axis=1)
    tan = np.tile([1.0, 0.0, 0.0], (50, 1))
    N = rotation_minimizing_normals(pts, tan, first=np.array([0.0, 0.6, 0.8]))
    np.testing.assert_allclose(N, np.tile([0.0, 0.6, 0.8], (50, 1)), atol=1e-15)


def test_plane_circle_normal_stays_out_of_plane_and_in_plane() -> None:
    # For a plane curve the binormal (here +Z) is rotation-minimizing: a frame
    # starting there stays there; one starting in the plane stays in the plane
    # (pointing at the centre) all the way round.
    pts, tan = _circle()
    N = rotation_minimizing_normals(pts, tan, first=np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(N, np.tile([0.0, 0.0, 1.0], (len(pts), 1)), atol=1e-12)
    N = rotation_minimizing_normals(pts, tan, first=-pts[0] / 2.0)
    np.testing.assert_allclose(N, -pts / 2.0, atol=1e-9)  # 4th-order accurate: 400 steps


def test_repeated_samples_carry_the_frame_over() -> None:
    pts, tan = _circle(40)
    dup = np.insert(pts, 20, pts[20], axis=0)
    dtan = np.insert(tan, 20, tan[20], axis=0)
    N = rotation_minimizing_normals(pts, tan)
    Nd = rotation_minimizing_normals(dup, dtan)
    np.testing.assert_allclose(np.delete(Nd, 20, axis=0), N, atol=1e-15)
    np.testing.assert_allclose(Nd[20], Nd[21], atol=1e-15)


def test_closed_normals_close_a_periodic_curve_with_an_even_twist() -> None:
    """One period of a twisted periodic curve: the RMF comes back turned; the closed frame does not."""
    from knitcad.geometry.frames import closed_normals

    t = np.linspace(0.0, 2.0 * np.pi, 4001)
    x = np.stack([t, np.sin(t), 0.6 * np.sin(2.0 * t + 0.7) + 0.3 * np.cos(3.0 * t)], axis=1)
    d = np.stack([np.ones_like(t), np.cos(t), 1.2 * np.cos(2.0 * t + 0.7) - 0.9 * np.sin(3.0 * t)], axis=1)
    T = d / np.linalg.norm(d, axis=1, keepdims=True)
    N = rotation_minimizing_normals(x, T)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(x, axis=0), axis=1))])
    turned = np.arccos(np.clip(N[-1] @ N[0], -1.0, 1.0))
    assert turned > 1e-3  # the RMF alone does not close on this curve
    C = closed_normals(T, N, s)
    np.testing.assert_allclose(C[-1], C[0], atol=1e-12)
    np.testing.assert_allclose(np.einsum("kd,kd->k", C, T), 0.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(C, axis=1), 1.0, atol=1e-12)
    # The correction is a rotation about the tangent growing linearly with arc length.
    angle = np.arctan2(np.einsum("kd,kd->k", np.cross(N, C), T), np.einsum("kd,kd->k", N, C))
    np.testing.assert_allclose(angle, angle[-1] * s / s[-1], atol=1e-12)

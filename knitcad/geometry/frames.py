"""The rotation-minimizing frame: one normal per sample of a curve, never twisting.

The frame the swept solids, the hexahedral yarn meshes and the preview all use
(corrected-Frenet sweeps in OpenCascade approximate the same frame).
"""

from __future__ import annotations

import numpy as np

from .._types import FloatArray


def initial_normal(tangent: FloatArray) -> FloatArray:
    """Return a unit normal to ``tangent``: the axis least aligned with it, made orthogonal.

    Parameters
    ----------
    tangent : (3,) float
        Unit tangent.

    Returns
    -------
    (3,) float
        Unit vector orthogonal to ``tangent``.
    """
    t0 = np.asarray(tangent, dtype=float)
    helper = np.eye(3)[int(np.argmin(np.abs(t0)))]
    r = helper - float(helper @ t0) * t0
    return r / np.linalg.norm(r)


def rotation_minimizing_normals(
    points: FloatArray, tangents: FloatArray, first: FloatArray | None = None
) -> FloatArray:
    """Normals of the rotation-minimizing frame along the samples of one curve.

    The double-reflection method (Wang, Juettler, Zheng and Liu, "Computation
    of rotation minimizing frames", ACM TOG 27, 2008), fourth-order accurate
    in the sample spacing; repeated points (a segment joint sampled twice)
    carry the frame over unchanged. One curve of :func:`chain_frames`.

    Parameters
    ----------
    points : (m, 3) float
        Points along the curve, in order.
    tangents : (m, 3) float
        Unit tangents at those points.
    first : (3,) float, optional
        Unit normal at ``points[0]`` (default :func:`initial_normal`).

    Returns
    -------
    (m, 3) float
        Unit normals, each orthogonal to its tangent.
    """
    T = np.asarray(tangents, dtype=float)
    N = chain_frames(np.asarray(points, dtype=float)[None], T[None])[0]
    start = initial_normal(T[0]) if first is None else np.asarray(first, dtype=float)
    angle = _angle_about(T[:1], N[:1], start[None])
    return _rotate_about(T, N, np.repeat(angle, T.shape[0]))


def _reflect_step(r: FloatArray, t: FloatArray, x0: FloatArray, x1: FloatArray, t1: FloatArray) -> FloatArray:
    """One double-reflection step for many chains at once: normals r (k, 3) at x0 -> at x1."""
    v1 = x1 - x0
    c1 = np.einsum("kd,kd->k", v1, v1)
    ok = c1 > 1e-24
    f = np.where(ok, 2.0 / np.where(ok, c1, 1.0), 0.0)[:, None]
    rl = r - f * np.einsum("kd,kd->k", v1, r)[:, None] * v1
    tl = t - f * np.einsum("kd,kd->k", v1, t)[:, None] * v1
    v2 = t1 - tl
    c2 = np.einsum("kd,kd->k", v2, v2)
    ok2 = c2 > 1e-24
    g = np.where(ok2, 2.0 / np.where(ok2, c2, 1.0), 0.0)[:, None]
    rn = rl - g * np.einsum("kd,kd->k", v2, rl)[:, None] * v2
    rn = rn - np.einsum("kd,kd->k", rn, t1)[:, None] * t1
    return rn / np.linalg.norm(rn, axis=1, keepdims=True)


def _angle_about(t: FloatArray, a: FloatArray, b: FloatArray) -> FloatArray:
    """Signed angle (k,) about unit t (k, 3) from a to b, both (k, 3) orthogonal to t."""
    return np.arctan2(np.einsum("kd,kd->k", np.cross(a, b), t), np.einsum("kd,kd->k", a, b))


def _rotate_about(t: FloatArray, v: FloatArray, angle: FloatArray) -> FloatArray:
    """Rotate v (..., 3), orthogonal to unit t (..., 3), about t by angle (...)."""
    c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
    return c * v + s * np.cross(t, v)


def chain_frames(points: FloatArray, tangents: FloatArray, chain_start: FloatArray | None = None) -> FloatArray:
    """Rotation-minimizing normals of many sampled segments at once, chained along each curve.

    Each segment is integrated by double reflection from a provisional normal,
    all segments together (one step per sample, vectorized over segments). A
    rotation-minimizing frame from another start differs by a constant
    rotation about the tangent, so each segment is then turned by the
    accumulated angle that makes it start where the previous one ended: the
    result equals :func:`rotation_minimizing_normals` along each chain.

    Parameters
    ----------
    points : (S, q + 1, 3) float
        Samples of S segments, in chain order; the last sample of a segment is
        the first of the next one in the same chain.
    tangents : (S, q + 1, 3) float
        Unit tangents at the samples.
    chain_start : (S,) bool, optional
        Where a new curve starts (default: only segment 0).

    Returns
    -------
    (S, q + 1, 3) float
        Unit normals, continuous across segment joints within each chain.
    """
    X = np.asarray(points, dtype=float)
    T = np.asarray(tangents, dtype=float)
    S, m = X.shape[0], X.shape[1]
    starts = np.zeros(S, dtype=bool) if chain_start is None else np.asarray(chain_start, dtype=bool).copy()
    starts[0] = True
    # Provisional start normals: each segment's own least-aligned axis.
    helper = np.eye(3)[np.argmin(np.abs(T[:, 0]), axis=1)]
    r = helper - np.einsum("kd,kd->k", helper, T[:, 0])[:, None] * T[:, 0]
    r /= np.linalg.norm(r, axis=1, keepdims=True)
    N = np.empty_like(X)
    N[:, 0] = r
    for i in range(m - 1):
        N[:, i + 1] = _reflect_step(N[:, i], T[:, i], X[:, i], X[:, i + 1], T[:, i + 1])
    # Turn segment k by the angle from its provisional start to the previous
    # segment's end (both in the joint's normal plane); angles add up along a chain.
    phi = np.zeros(S)
    if S > 1:
        phi[1:] = _angle_about(T[1:, 0], N[1:, 0], N[:-1, -1])
    phi[starts] = 0.0
    chain = np.cumsum(starts) - 1
    total = np.cumsum(phi)
    first = np.flatnonzero(starts)
    theta = total - total[first][chain]
    return _rotate_about(T, N, np.repeat(theta[:, None], m, axis=1))


def closed_normals(tangents: FloatArray, normals: FloatArray, arc_length: FloatArray) -> FloatArray:
    """Twist a rotation-minimizing frame of a periodic curve so that it closes.

    Along one period of a closed or periodic curve the rotation-minimizing
    frame comes back turned by the curve's total torsion angle. This spreads
    the correcting rotation about the tangent evenly over the arc length, so
    that the last normal equals the first one (the last tangent must equal
    the first: one period of a periodic curve).

    Parameters
    ----------
    tangents : (m, 3) float
        Unit tangents at the samples; ``tangents[-1]`` equals ``tangents[0]``.
    normals : (m, 3) float
        Rotation-minimizing normals at the samples.
    arc_length : (m,) float
        Arc length at the samples, increasing from 0.

    Returns
    -------
    (m, 3) float
        Unit normals, orthogonal to their tangents, with ``[-1]`` equal to ``[0]``
        to rounding.
    """
    T = np.asarray(tangents, dtype=float)
    N = np.asarray(normals, dtype=float)
    s = np.asarray(arc_length, dtype=float)
    first = N[0] - float(N[0] @ T[-1]) * T[-1]
    first /= np.linalg.norm(first)
    total = float(_angle_about(T[-1:], N[-1:], first[None])[0])
    return _rotate_about(T, N, total * (s - s[0]) / (s[-1] - s[0]))

"""Which tetrahedral yarn meshes touch: the gap between two courses' meshed surfaces.

:func:`surface_gap` measures it node to triangle both ways;
:func:`find_touching_pairs` lists the course pairs within the designed gap
plus the faceting error. The deck writer uses the designed contacts instead
when it has them.
"""

from __future__ import annotations

import math

import numpy as np

from .._types import FloatArray
from ..params import FabricParams
from .tetmesh import TetCourseMesh, TetMesh

__all__ = ["find_touching_pairs", "surface_gap"]


def _closest_point_distance(p: FloatArray, a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    """Distance from points p to triangles (a, b, c), row by row (Ericson 5.1.5)."""
    ab, ac, ap = b - a, c - a, p - a
    d1 = np.einsum("ij,ij->i", ab, ap)
    d2 = np.einsum("ij,ij->i", ac, ap)
    bp = p - b
    d3 = np.einsum("ij,ij->i", ab, bp)
    d4 = np.einsum("ij,ij->i", ac, bp)
    cp = p - c
    d5 = np.einsum("ij,ij->i", ab, cp)
    d6 = np.einsum("ij,ij->i", ac, cp)
    va = d3 * d6 - d5 * d4
    vb = d5 * d2 - d1 * d6
    vc = d1 * d4 - d3 * d2
    denom = va + vb + vc
    denom = np.where(np.abs(denom) < 1e-300, 1e-300, denom)
    v = vb / denom
    w = vc / denom
    q = a + ab * v[:, None] + ac * w[:, None]  # interior
    # edge regions
    with np.errstate(divide="ignore", invalid="ignore"):
        m = (vc <= 0) & (d1 >= 0) & (d3 <= 0)
        t = d1 / (d1 - d3)
        q[m] = (a + ab * t[:, None])[m]
        m = (vb <= 0) & (d2 >= 0) & (d6 <= 0)
        t = d2 / (d2 - d6)
        q[m] = (a + ac * t[:, None])[m]
        m = (va <= 0) & ((d4 - d3) >= 0) & ((d5 - d6) >= 0)
        t = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        q[m] = (b + (c - b) * t[:, None])[m]
    # vertex regions
    m = (d1 <= 0) & (d2 <= 0)
    q[m] = a[m]
    m = (d3 >= 0) & (d4 <= d3)
    q[m] = b[m]
    m = (d6 >= 0) & (d5 <= d6)
    q[m] = c[m]
    return np.linalg.norm(p - q, axis=1)


def _one_way_gap(mesh: TetMesh, ca: TetCourseMesh, cb: TetCourseMesh, reach: float) -> float:
    from scipy.spatial import cKDTree

    pa = mesh.nodes[ca.surface_nodes]
    tri = cb.surface_triangles[:, :3]
    A, B, C = (mesh.nodes[tri[:, i]] for i in range(3))
    cent = (A + B + C) / 3.0
    lo, hi = cent.min(axis=0) - reach, cent.max(axis=0) + reach
    inbox = np.all((pa >= lo) & (pa <= hi), axis=1)
    pa = pa[inbox]
    if pa.size == 0:
        return math.inf
    tree = cKDTree(cent)
    edge = np.linalg.norm(B - A, axis=1).max() if len(A) else 0.0
    r = reach + edge
    lists = tree.query_ball_point(pa, r)
    ip = np.repeat(np.arange(len(pa)), [len(lst) for lst in lists])
    it = np.fromiter((t for lst in lists for t in lst), dtype=np.int64, count=ip.size)
    if ip.size == 0:
        return math.inf
    d = _closest_point_distance(pa[ip], A[it], B[it], C[it])
    return float(d.min())


def surface_gap(mesh: TetMesh, a: int | str, b: int | str, *, reach: float | None = None) -> float:
    """Smallest distance between the meshed surfaces of two courses.

    Measured from the surface nodes of each to the surface triangles of the
    other (both ways), so it is the B-rep gap plus at most the faceting error
    (chord sag ~ h^2 / 8R) and the node spacing effect. Surfaces farther
    apart than about ``reach`` (default 2 * element_size) give ``inf`` or a
    value above ``reach``.
    """
    ca, cb = mesh.course(a), mesh.course(b)
    reach = 2.0 * mesh.element_size if reach is None else float(reach)
    return min(_one_way_gap(mesh, ca, cb, reach), _one_way_gap(mesh, cb, ca, reach))


def find_touching_pairs(
    mesh: TetMesh, *, gap: float = FabricParams().contact_gap, tolerance: float | None = None
) -> list[tuple[int, int]]:
    """Pairs ``(i, j)``, ``i < j`` (course indices) of yarns whose surfaces touch.

    Two yarns touch if :func:`surface_gap` <= ``tolerance``, default
    ``gap + 0.3 * element_size``: a node of one yarn lies up to about
    ``h^2 / 4R`` off the other's faceted surface even at a perfect contact, so
    ``gap + 0.1 h`` would miss contacts whose nearest nodes fall between
    facets. Callers that know the designed contacts should pass them to the
    deck writer instead.
    """
    tol = gap + 0.3 * mesh.element_size if tolerance is None else float(tolerance)
    boxes = []
    for c in mesh.courses:
        p = mesh.nodes[c.surface_nodes]
        boxes.append((p.min(axis=0) - tol, p.max(axis=0) + tol))
    pairs = []
    n = len(mesh.courses)
    for i in range(n):
        for j in range(i + 1, n):
            (lo1, hi1), (lo2, hi2) = boxes[i], boxes[j]
            if np.any(hi1 < lo2) or np.any(hi2 < lo1):
                continue
            if surface_gap(mesh, i, j, reach=tol) <= tol:
                pairs.append((i, j))
    return pairs

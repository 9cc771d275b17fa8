"""Tessellation: closed triangle meshes of solids (the glb writer, the mesh volume check)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from OCP.Standard import Standard_Failure
from OCP.TopoDS import TopoDS_Shape

from ..._types import FloatArray, IntArray
from ...errors import CadError
from .shapes import faces

#: Angle (radians) between the normals of neighbouring mesh nodes that
#: BRepMesh allows by default. With the chordal deflections used here (a
#: small fraction of R) the chordal criterion is the finer one on a tube.
MESH_ANGLE = 0.5
#: Vertices of a triangulation closer than this fraction of its chordal
#: deflection are one vertex. The copies of a node on an edge two faces
#: share coincide exactly (BRepMesh discretizes the edge once); the smallest
#: mesh edge is above 1 % of the deflection.
WELD_FRACTION = 1e-4


@dataclass(frozen=True)
class Triangulation:
    """A closed triangle mesh of a solid, from ``BRepMesh_IncrementalMesh``.

    Attributes
    ----------
    vertices : (n, 3) float
        Node positions (model units), each shared by every triangle that meets it.
    triangles : (m, 3) int
        Vertex indices, counter-clockwise seen from outside.
    deflection : float
        The chordal (linear) deflection asked of BRepMesh.
    angle : float
        The angular deflection asked of BRepMesh (radians).
    weld_tolerance : float
        Distance below which the faces' nodes were merged.
    welded : int
        Face nodes merged into another face's copy.
    """

    vertices: FloatArray
    triangles: IntArray
    deflection: float
    angle: float
    weld_tolerance: float
    welded: int

    @property
    def volume(self) -> float:
        """Enclosed volume, sum(p0 . (p1 x p2)) / 6 over the triangles (divergence theorem)."""
        p0, p1, p2 = (self.vertices[self.triangles[:, k]] for k in range(3))
        return float(np.einsum("ij,ij->i", p0, np.cross(p1, p2)).sum()) / 6.0


def triangulate(shape: TopoDS_Shape, deflection: float, angle: float = MESH_ANGLE) -> Triangulation:
    """Tessellate a solid with ``BRepMesh_IncrementalMesh`` into one closed, oriented mesh.

    Each face's triangulation is taken in the face's orientation (reversed
    faces flipped), and the nodes the faces share along their edges are
    merged (:data:`WELD_FRACTION` of ``deflection``): a valid closed solid
    then gives a mesh in which every edge bounds exactly two triangles, once
    in each direction. The shape's triangulations are discarded before (so
    the mesh depends on the shape and the deflections alone) and after (so
    the shape does not hold a second copy of it).

    Parameters
    ----------
    shape : TopoDS_Shape
        A closed solid.
    deflection : float
        Chordal deflection: the largest distance BRepMesh lets a triangle
        stray from the surface (model units).
    angle : float
        Angular deflection in radians.

    Returns
    -------
    Triangulation
        The welded mesh.

    Raises
    ------
    CadError
        BRepMesh failed, a face has no triangulation, or the welded mesh is
        not closed and consistently oriented.
    """
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.BRepTools import BRepTools
    from OCP.TopAbs import TopAbs_REVERSED
    from OCP.TopLoc import TopLoc_Location
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    if not (np.isfinite(deflection) and deflection > 0.0):
        raise CadError(f"the chordal deflection must be positive, got {deflection!r}")
    BRepTools.Clean_s(shape)
    try:
        mesher = BRepMesh_IncrementalMesh(shape, float(deflection), False, float(angle), False)
    except Standard_Failure as exc:
        raise CadError(f"BRepMesh_IncrementalMesh raised: {exc}") from exc
    if not mesher.IsDone():
        raise CadError("BRepMesh_IncrementalMesh failed")
    nodes, tris, offset = [], [], 0
    for face in faces(shape):
        loc = TopLoc_Location()
        tri = BRep_Tool.Triangulation_s(face, loc)
        if tri is None:
            raise CadError("a face has no triangulation")
        trsf = loc.Transformation()
        xyz = np.array([tri.Node(i).Transformed(trsf).Coord() for i in range(1, tri.NbNodes() + 1)], dtype=float)
        idx = np.array([tri.Triangle(i).Get() for i in range(1, tri.NbTriangles() + 1)], dtype=np.int64) - 1
        if face.Orientation() == TopAbs_REVERSED:
            idx = idx[:, ::-1]
        nodes.append(xyz.reshape(-1, 3))
        tris.append(idx.reshape(-1, 3) + offset)
        offset += len(xyz)
    if not nodes:
        raise CadError("the shape has no faces to triangulate")
    BRepTools.Clean_s(shape)  # the arrays hold the mesh now; the shape need not keep it in memory
    points, triangles = np.concatenate(nodes), np.concatenate(tris)
    weld = WELD_FRACTION * float(deflection)
    pairs = cKDTree(points).query_pairs(weld, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points), len(points)))
    n_groups, group = connected_components(graph, directed=False)
    first = np.full(n_groups, len(points), dtype=np.int64)
    np.minimum.at(first, group, np.arange(len(points)))  # each group's first node stands for it
    keep = np.unique(first)
    vertices = points[keep]
    triangles = np.searchsorted(keep, first[group])[triangles]
    mesh = Triangulation(vertices, triangles, float(deflection), float(angle), weld, len(points) - len(keep))
    problem = closed_mesh_fault(mesh.triangles, len(mesh.vertices))
    if problem:
        raise CadError(f"the tessellation is not a closed surface: {problem}")
    return mesh


def closed_mesh_fault(triangles: IntArray, n_vertices: int) -> str:
    """Return why a triangle mesh is not closed and consistently oriented ('' when it is).

    Closed and oriented: no triangle repeats a vertex, every vertex is used,
    and every directed edge ``(a, b)`` occurs exactly once, its reverse
    ``(b, a)`` exactly once too.

    Parameters
    ----------
    triangles : (m, 3) int
        Vertex indices.
    n_vertices : int
        Number of vertices.
    """
    t = np.asarray(triangles, dtype=np.int64)
    if len(t) == 0:
        return "no triangles"
    bad = (t[:, 0] == t[:, 1]) | (t[:, 1] == t[:, 2]) | (t[:, 0] == t[:, 2])
    if bad.any():
        return f"{int(bad.sum())} degenerate triangles (a vertex repeated)"
    if t.min() < 0 or t.max() >= n_vertices:
        return "vertex indices out of range"
    unused = int(np.count_nonzero(np.bincount(t.ravel(), minlength=n_vertices) == 0))
    if unused:
        return f"{unused} vertices used by no triangle"
    a = t.ravel()
    b = t[:, [1, 2, 0]].ravel()
    key = a * n_vertices + b
    key.sort()
    repeated = int(np.count_nonzero(key[1:] == key[:-1]))
    if repeated:
        return f"{repeated} edges run the same way in two triangles (flipped or non-manifold)"
    # The directed edges are distinct: the mesh is closed and oriented iff reversing them gives the same set.
    reverse = np.sort(b * n_vertices + a)
    if not np.array_equal(key, reverse):
        return f"{int(np.count_nonzero(~np.isin(reverse, key)))} edges bound one triangle only (holes)"
    return ""


def mesh_volume(shape: TopoDS_Shape, deflection: float) -> float:
    """Volume of the closed triangulation of ``shape`` (divergence theorem).

    An estimate independent of ``BRepGProp``'s surface integration: the shape
    is tessellated by :func:`triangulate` with chordal ``deflection`` d (and
    angular deflection 0.1). Every point of the mesh lies within d of the
    surface, so the volume differs by at most the area times d: 2 d / R
    relative for a tube of radius R. An inscribed circle polygon of sag d
    loses (4/3) d / R of the section's area (a chord cuts 2/3 of its sag on
    average); BRepMesh's triangles mostly sag less than d, so about a third
    of that is typical (0.35 % for d 0.01, R 0.75).
    """
    return triangulate(shape, deflection, angle=0.1).volume

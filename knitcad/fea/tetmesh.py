"""Tetrahedral volume mesh of the yarn solids of a STEP file (gmsh).

:func:`tet_mesh_step` imports a STEP file holding one closed solid per knitted
course (``course_00`` = bottom course), meshes every solid with tetrahedra
(C3D4 or C3D10) and returns a :class:`TetMesh`: the nodes, per course the
elements, the outer surface, the element faces on that surface (for ABAQUS
``*SURFACE, TYPE=ELEMENT``), the node sets of the two planar end caps and the
minimum scaled Jacobian.

gmsh runs in a child Python process (``subprocess``, a fresh interpreter)
under a timeout, because it can hang on a bad tube; a failure, a crash
or a timeout raises :class:`~knitcad.errors.MeshError` naming the stage
(``import``, ``volumes``, ``caps``, ``mesh``, ``quality``, ``extract``).

Conventions
-----------
- Node indices everywhere in :class:`TetMesh` are **0-based indices into**
  ``TetMesh.nodes`` (not gmsh tags); the ABAQUS writer adds 1.
- Element connectivity is in **ABAQUS/CalculiX node order**. For C3D4 that is
  gmsh's order; for C3D10 gmsh's last two mid-side nodes are swapped
  (gmsh: 8 = edge 2-3, 9 = edge 1-3; ABAQUS: 9 = edge 2-4, 10 = edge 3-4,
  1-based). Every element has a positive volume (checked; flipped if needed).
- Tetrahedron faces are numbered as in ABAQUS: S1 = (1,2,3), S2 = (1,4,2),
  S3 = (2,4,3), S4 = (3,4,1) (1-based corner nodes).
- End caps: the two planar faces of each solid (OpenCascade type ``Plane``, or
  planar by sampling). ``END0`` is the cap whose centre is lexicographically
  smallest in (x, y, z) after rounding to 1e-6, i.e. the left end of a course
  running along +X; ``END1`` the other one.
- Solids are matched to courses by the STEP label: gmsh names each imported
  solid by its label path (``Shapes/<assembly>/course_00/course_00`` from
  ``cadquery.Assembly``); a path component equal to the course name, or
  starting with it followed by a non-word character (``course_00.1``),
  matches. Without usable labels, solids are taken in file order.

gmsh itself is imported only in the child (:mod:`knitcad.fea.gmsh_worker`);
this module needs numpy alone. :mod:`knitcad.fea.touching` finds the courses that touch.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MeshError, ParameterError
from ..geometry.centreline import course_name
from .courses import CourseMeshes
from .faces import TET_FACES

__all__ = ["TetCourseMesh", "TetMesh", "tet_mesh_step"]

# gmsh tet10 node i -> ABAQUS C3D10 position: swap the last two mid-side nodes.
_TET10_GMSH_TO_ABAQUS = np.array([0, 1, 2, 3, 4, 5, 6, 7, 9, 8], dtype=np.int64)


@dataclass(frozen=True, eq=False)
class TetCourseMesh:
    """The mesh of one yarn (one course).

    Attributes
    ----------
    name
        Course name, e.g. ``"course_00"``.
    index
        Position in :attr:`TetMesh.courses`.
    volume_tag
        gmsh/OCC tag of the solid the course came from.
    elements
        (m, 4) or (m, 10) int64, 0-based node indices, ABAQUS order.
    surface_triangles
        (k, 3) or (k, 6) int64, the outer surface of the yarn
        (lateral face and caps) as gmsh meshed it, 0-based node indices.
    boundary_faces
        (f, 2) int64 rows ``(local element index, face 1..4)``:
        the element faces on the yarn surface, ABAQUS face ids S1..S4.
    cap_nodes
        The node indices (0-based, sorted) of ``END0`` and ``END1``.
    cap_centres
        (2, 3) centre of each cap (of the B-rep face).
    cap_normals
        (2, 3) unit normal of each cap plane.
    cap_areas
        (2,) area of each cap face.
    min_scaled_jacobian
        Smallest gmsh ``minSJ`` over the course's elements
        (ratio of smallest to largest Jacobian determinant in an element:
        1.0 for every straight-sided C3D4, so it only detects inversion;
        for curved C3D10 it also measures distortion).
    min_sicn
        Smallest gmsh ``minSICN`` (signed inverse condition number,
        a shape measure: 1 = regular tetrahedron, <= 0 = inverted).
    """

    name: str
    index: int
    volume_tag: int
    elements: np.ndarray
    surface_triangles: np.ndarray
    boundary_faces: np.ndarray
    cap_nodes: tuple[np.ndarray, np.ndarray]
    cap_centres: np.ndarray
    cap_normals: np.ndarray
    cap_areas: np.ndarray
    min_scaled_jacobian: float
    min_sicn: float

    @property
    def n_elements(self) -> int:
        """Number of elements of the course."""
        return int(self.elements.shape[0])

    @property
    def surface_nodes(self) -> np.ndarray:
        """Sorted 0-based indices of all nodes on the yarn surface."""
        return np.unique(self.surface_triangles)

    @property
    def yarn_radius(self) -> float:
        """Radius estimated from the cap areas, sqrt(A / pi)."""
        return float(math.sqrt(float(np.mean(self.cap_areas)) / math.pi))


@dataclass(frozen=True, eq=False)
class TetMesh(CourseMeshes[TetCourseMesh]):
    """Tetrahedral mesh of all yarns; see the module docstring for conventions."""

    nodes: np.ndarray
    courses: tuple[TetCourseMesh, ...]
    order: int
    element_size: float
    min_scaled_jacobian: float
    min_sicn: float
    source: str = ""
    stats: dict = field(default_factory=dict)

    @property
    def element_type(self) -> str:
        """ABAQUS element type: ``"C3D4"`` (order 1) or ``"C3D10"`` (order 2)."""
        return "C3D4" if self.order == 1 else "C3D10"


def _match_courses(labels: list[str], course_names: list[str] | None) -> list[tuple[str, int]]:
    """(course name, volume position) sorted in course order."""
    n = len(labels)
    parts = [set(p for p in lab.split("/") if p) for lab in labels]
    if course_names is not None:
        if len(course_names) != n:
            raise MeshError(
                f"mesh (volumes): the STEP file holds {n} solids but {len(course_names)} "
                f"courses were expected ({', '.join(course_names)})"
            )
        hits = []
        for name in course_names:
            pat = re.compile(rf"^{re.escape(name)}(\W.*)?$")
            m = [k for k in range(n) if any(pat.match(p) for p in parts[k])]
            hits.append(m)
        if all(len(m) == 1 for m in hits) and len({m[0] for m in hits}) == n:
            return [(name, m[0]) for name, m in zip(course_names, hits)]
        if any(hits):
            missing = [name for name, m in zip(course_names, hits) if len(m) != 1]
            raise MeshError(
                "mesh (volumes): STEP solid labels do not match the course names "
                f"one to one (unmatched or ambiguous: {', '.join(missing)})"
            )
        return [(name, k) for k, name in enumerate(course_names)]
    pat = re.compile(r"^(course_\d+)(\W.*)?$")
    found: list[str] = []
    for k in range(n):
        names = {m.group(1) for m in (pat.match(p) for p in parts[k]) if m}
        if len(names) != 1:
            break
        found.append(names.pop())
    if len(found) == n and len(set(found)) == n:
        return sorted(((name, k) for k, name in enumerate(found)), key=lambda t: t[0])
    return [(course_name(k), k) for k in range(n)]


def _boundary_faces(tets: np.ndarray) -> np.ndarray:
    """(f, 2) rows (element, face id 1..4) of faces used by exactly one tet."""
    m = tets.shape[0]
    corners = tets[:, :4]
    faces = corners[:, TET_FACES]  # (m, 4, 3)
    keys = np.sort(faces.reshape(-1, 3), axis=1)
    _, inv, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    once = counts[inv] == 1
    idx = np.nonzero(once)[0]
    return np.stack([idx // 4, idx % 4 + 1], axis=1).astype(np.int64) if m else np.zeros((0, 2), np.int64)


def _signed_volumes(nodes: np.ndarray, tets: np.ndarray) -> np.ndarray:
    a, b, c, d = (nodes[tets[:, i]] for i in range(4))
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0


_WORKER_CODE = (
    "import json, sys\n"
    "from knitcad.fea.gmsh_worker import gmsh_worker\n"
    "gmsh_worker(sys.argv[1], sys.argv[2], json.loads(sys.argv[3]))\n"
)


def _run_worker(step_path: str, outdir: str, opts: dict, timeout: float) -> None:
    """Run :func:`~knitcad.fea.gmsh_worker.gmsh_worker` in a fresh interpreter, killed after ``timeout``.

    A plain subprocess (not ``multiprocessing``) so callers need no
    ``if __name__ == "__main__"`` guard and a hung or crashed gmsh never
    touches the caller's process.
    """
    pkg_root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ)
    env["PYTHONPATH"] = pkg_root + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env.setdefault("OMP_NUM_THREADS", str(int(opts["threads"])))
    log_path = os.path.join(outdir, "worker.log")
    with open(log_path, "w") as log:
        proc = subprocess.Popen(
            [sys.executable, "-c", _WORKER_CODE, step_path, outdir, json.dumps(opts)],
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=subprocess.STDOUT,
            env=env,
            cwd=outdir,
            start_new_session=True,
        )
        try:
            proc.wait(timeout)
            timed_out = False
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(10)
            timed_out = True
        except BaseException:  # e.g. KeyboardInterrupt: never leave gmsh running
            proc.kill()
            proc.wait(10)
            raise
    stage_file = os.path.join(outdir, "stage")
    stage = open(stage_file).read().strip() if os.path.exists(stage_file) else "start"
    if timed_out:
        raise MeshError(f"gmsh timed out after {timeout:g} s during stage '{stage}' on {step_path}")
    err_file = os.path.join(outdir, "error.json")
    if os.path.exists(err_file):
        with open(err_file) as f:
            err = json.load(f)
        tail = "; ".join(line for line in err.get("log", [])[-5:])
        raise MeshError(
            f"gmsh failed during stage '{err['stage']}' on {step_path}: {err['message']}"
            + (f" [gmsh log: {tail}]" if tail else "")
        )
    if proc.returncode != 0 or stage != "done":
        with open(log_path, errors="replace") as f:
            tail = " | ".join(f.read().strip().splitlines()[-5:])
        raise MeshError(
            f"gmsh process died (exit code {proc.returncode}) during stage '{stage}' "
            f"on {step_path}" + (f": {tail}" if tail else "")
        )


def tet_mesh_step(
    step_path: str | os.PathLike,
    *,
    element_size: float,
    order: int = 1,
    course_names: Sequence[str] | None = None,
    timeout: float = 300,
    yarn_radius: float | None = None,
    threads: int = 1,
    min_size_factor: float = 0.25,
    curvature_points: int = 0,
) -> TetMesh:
    """Tetrahedral mesh of every yarn solid in a STEP file.

    Parameters
    ----------
    step_path
        STEP file with one closed solid per course.
    element_size
        Characteristic (maximum) element length; callers use R / 2.
    order
        1 (C3D4) or 2 (C3D10, curved, high-order optimised).
    course_names
        Expected course names, bottom first; the number of solids
        must equal their number (else :class:`MeshError`). Solids are matched
        by STEP label, else by file order. Default: labels ``course_NN`` if
        every solid has one, else ``course_00``, ``course_01``... in file order.
    timeout
        Seconds the gmsh child process may take.
    yarn_radius
        If given, each cap's area must be within 5 % of pi R^2.
    threads
        gmsh threads (``General.NumThreads``).
    min_size_factor
        ``Mesh.MeshSizeMin = min_size_factor * element_size``.
    curvature_points
        ``Mesh.MeshSizeFromCurvature`` (elements per 2 pi; 0 = off).

    Raises
    ------
    MeshError
        gmsh failed, crashed or timed out (the message names the
        stage), a solid lacks its two planar caps, the solid count is wrong,
        or an element is inverted (scaled Jacobian <= 0).
    ParameterError
        Invalid arguments.
    """
    if not (isinstance(element_size, (int, float)) and math.isfinite(element_size) and element_size > 0):
        raise ParameterError(f"element_size must be a positive number, got {element_size!r}")
    if order not in (1, 2):
        raise ParameterError(f"order must be 1 or 2, got {order!r}")
    if not (timeout > 0):
        raise ParameterError(f"timeout must be positive, got {timeout!r}")
    step = Path(step_path)
    if not step.is_file():
        raise MeshError(f"mesh (import): no such STEP file: {step}")
    names = list(course_names) if course_names is not None else None
    opts = {
        "element_size": float(element_size),
        "order": int(order),
        "threads": int(threads),
        "min_size_factor": float(min_size_factor),
        "curvature_points": int(curvature_points),
    }
    outdir = tempfile.mkdtemp(prefix="knitcad-gmsh-")
    try:
        _run_worker(str(step.resolve()), outdir, opts, float(timeout))
        with open(os.path.join(outdir, "meta.json")) as f:
            meta = json.load(f)
        with np.load(os.path.join(outdir, "raw.npz")) as raw:
            raw = {k: raw[k] for k in raw.files}
    finally:
        shutil.rmtree(outdir, ignore_errors=True)
    return _assemble(raw, meta, names, opts, str(step), yarn_radius)


def _assemble(
    raw: dict[str, np.ndarray],
    meta: dict[str, Any],
    names: list[str] | None,
    opts: dict[str, Any],
    source: str,
    yarn_radius: float | None,
) -> TetMesh:
    vols = meta["volumes"]
    order = opts["order"]
    matched = _match_courses([v["label"] for v in vols], names)

    tag_all = raw["node_tags"]
    xyz_all = raw["node_coords"]
    used = np.unique(np.concatenate([raw[f"tet{k}"].ravel() for k in range(len(vols))]))
    tag_to_row = {int(t): i for i, t in enumerate(tag_all)}
    rows = np.fromiter((tag_to_row[int(t)] for t in used), dtype=np.int64, count=used.size)
    nodes = xyz_all[rows].copy()
    lut = np.full(int(max(used.max(), tag_all.max())) + 1, -1, dtype=np.int64)
    lut[used] = np.arange(used.size)

    def idx(a: np.ndarray) -> np.ndarray:
        out = lut[a]
        if np.any(out < 0):
            raise MeshError("mesh (extract): a surface or cap node is not a node of any tetrahedron")
        return out

    courses = []
    for ci, (name, k) in enumerate(matched):
        v = vols[k]
        tets = idx(raw[f"tet{k}"])
        if order == 2:
            tets = tets[:, _TET10_GMSH_TO_ABAQUS]
        vol = _signed_volumes(nodes, tets)
        neg = vol <= 0
        if np.all(neg):  # a mirrored ordering convention: flip every element
            perm = [0, 2, 1, 3] if order == 1 else [0, 2, 1, 3, 6, 5, 4, 7, 9, 8]
            tets = tets[:, perm]
        elif np.any(neg):
            raise MeshError(
                f"mesh (quality): {name} has {int(neg.sum())} inverted or flat tetrahedra (corner volume <= 0)"
            )
        q = raw[f"q{k}"]
        min_sj = float(q.min())
        min_sicn = float(raw[f"sicn{k}"].min())
        if not (min_sj > 0.0):
            bad = int(np.sum(q <= 0.0))
            raise MeshError(
                f"mesh (quality): {name} has {bad} inverted or degenerate elements "
                f"(minimum scaled Jacobian {min_sj:.3g}); try a smaller element size"
            )
        info = v["caps"]
        cap_nodes = [np.unique(idx(raw[f"cap{k}_{c}"])) for c in range(2)]
        centres = np.array([c["centre"] for c in info], dtype=float)
        normals = np.array([c["normal"] for c in info], dtype=float)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        areas = np.array([c["area"] for c in info], dtype=float)
        key: list[tuple[float, ...]] = [tuple(row) for row in np.round(centres, 6).tolist()]
        perm2 = sorted(range(2), key=lambda j: key[j])
        cap_nodes = [cap_nodes[j] for j in perm2]
        centres, normals, areas = centres[perm2], normals[perm2], areas[perm2]
        if yarn_radius is not None:
            target = math.pi * yarn_radius**2
            for a in areas:
                if abs(a - target) > 0.05 * target:
                    raise MeshError(
                        f"mesh (caps): {name} has a planar cap of area {a:.4g}, "
                        f"expected pi R^2 = {target:.4g} for R = {yarn_radius:g}"
                    )
        courses.append(
            TetCourseMesh(
                name=name,
                index=ci,
                volume_tag=int(v["tag"]),
                elements=tets,
                surface_triangles=idx(raw[f"tri{k}"]),
                boundary_faces=_boundary_faces(tets),
                cap_nodes=(cap_nodes[0], cap_nodes[1]),
                cap_centres=centres,
                cap_normals=normals,
                cap_areas=areas,
                min_scaled_jacobian=min_sj,
                min_sicn=min_sicn,
            )
        )
    return TetMesh(
        nodes=nodes,
        courses=tuple(courses),
        order=order,
        element_size=opts["element_size"],
        min_scaled_jacobian=min(c.min_scaled_jacobian for c in courses),
        min_sicn=min(c.min_sicn for c in courses),
        source=source,
        stats={"n_nodes": int(nodes.shape[0]), "n_elements": sum(c.n_elements for c in courses)},
    )

"""Tetrahedral volume mesh of the yarn solids of a STEP file (gmsh).

:func:`mesh_step` imports a STEP file holding one closed solid per knitted
course (``course_00`` = bottom course), meshes every solid with tetrahedra
(C3D4 or C3D10) and returns a :class:`VolumeMesh`: the nodes, per course the
elements, the outer surface, the element faces on that surface (for ABAQUS
``*SURFACE, TYPE=ELEMENT``), the node sets of the two planar end caps and the
minimum scaled Jacobian.

gmsh runs in a child Python process (``subprocess``, a fresh interpreter)
under a timeout, because it can hang on a bad tube; a failure, a crash
or a timeout raises :class:`~knitcad.errors.MeshError` naming the stage
(``import``, ``volumes``, ``caps``, ``mesh``, ``quality``, ``extract``).

Conventions
-----------
- Node indices everywhere in :class:`VolumeMesh` are **0-based indices into**
  ``VolumeMesh.nodes`` (not gmsh tags); the ABAQUS writer adds 1.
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

This module imports only gmsh, numpy and scipy (no CAD kernel).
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
import traceback
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._types import FloatArray
from ..errors import MeshError, ParameterError
from ..geometry.centreline import course_name
from ..params import FabricParams
from .courses import CourseMeshes

__all__ = [
    "CourseMesh",
    "VolumeMesh",
    "mesh_step",
    "find_touching_pairs",
    "surface_gap",
    "TET_FACES",
]

#: Corner nodes (0-based) of the four faces of a tetrahedron, ABAQUS S1..S4.
TET_FACES = np.array([[0, 1, 2], [0, 3, 1], [1, 3, 2], [2, 3, 0]], dtype=np.int64)

# gmsh element type ids
_GMSH_TET = {1: 4, 2: 11}
_GMSH_TRI = {1: 2, 2: 9}
# gmsh tet10 node i -> ABAQUS C3D10 position: swap the last two mid-side nodes.
_TET10_GMSH_TO_ABAQUS = np.array([0, 1, 2, 3, 4, 5, 6, 7, 9, 8], dtype=np.int64)


@dataclass(frozen=True, eq=False)
class CourseMesh:
    """The mesh of one yarn (one course).

    Attributes
    ----------
    name
        Course name, e.g. ``"course_00"``.
    index
        Position in :attr:`VolumeMesh.courses`.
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
class VolumeMesh(CourseMeshes[CourseMesh]):
    """Tetrahedral mesh of all yarns; see the module docstring for conventions."""

    nodes: np.ndarray
    courses: tuple[CourseMesh, ...]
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


# --------------------------------------------------------------------------
# child process: everything that touches gmsh
# --------------------------------------------------------------------------


def _set_stage(outdir: str, stage: str) -> None:
    with open(os.path.join(outdir, "stage"), "w") as f:
        f.write(stage)


def _is_planar(gmsh: Any, tag: int) -> bool:
    """Planarity by sampling normals and points over the face's parameter box."""
    try:
        (umin, vmin), (umax, vmax) = gmsh.model.getParametrizationBounds(2, tag)
    except Exception:
        return False
    us = np.linspace(umin, umax, 5)[1:-1]
    vs = np.linspace(vmin, vmax, 5)[1:-1]
    params = np.array([[u, v] for u in us for v in vs]).ravel()
    normals = np.asarray(gmsh.model.getNormal(tag, params)).reshape(-1, 3)
    points = np.asarray(gmsh.model.getValue(2, tag, params)).reshape(-1, 3)
    n0 = normals[0] / max(np.linalg.norm(normals[0]), 1e-300)
    if np.any(np.abs(normals @ n0) < 1.0 - 1e-9):
        return False
    size = max(float(np.ptp(points, axis=0).max()), 1e-12)
    return bool(np.all(np.abs((points - points[0]) @ n0) < 1e-7 * size))


def _gmsh_worker(step_path: str, outdir: str, opts: dict) -> None:
    """Import, mesh and dump raw arrays to ``outdir/raw.npz`` + ``meta.json``."""
    stage = "start"
    log: list[str] = []
    try:
        import gmsh

        gmsh.initialize(readConfigFiles=False, interruptible=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.option.setNumber("General.NumThreads", int(opts["threads"]))
            gmsh.logger.start()

            stage = "import"
            _set_stage(outdir, stage)
            dimtags = gmsh.model.occ.importShapes(step_path)
            gmsh.model.occ.synchronize()

            stage = "volumes"
            _set_stage(outdir, stage)
            volumes = [t for d, t in gmsh.model.getEntities(3)]
            if not volumes:
                raise RuntimeError(f"no solid in the STEP file (imported {len(dimtags)} entities)")
            labels = [gmsh.model.getEntityName(3, t) for t in volumes]

            stage = "caps"
            _set_stage(outdir, stage)
            caps: list[list[int]] = []
            cap_info: list[list[dict]] = []
            for vol in volumes:
                faces = [t for d, t in gmsh.model.getBoundary([(3, vol)], oriented=False)]
                planar = [f for f in faces if gmsh.model.getType(2, f) == "Plane"]
                if len(planar) != 2:
                    planar = [f for f in faces if _is_planar(gmsh, f)]
                info = []
                for f in planar:
                    area = gmsh.model.occ.getMass(2, f)
                    centre = gmsh.model.occ.getCenterOfMass(2, f)
                    uv = gmsh.model.getParametrization(2, f, list(centre))
                    normal = gmsh.model.getNormal(f, list(uv))
                    info.append({"tag": f, "area": area, "centre": list(centre), "normal": list(normal)})
                caps.append(planar)
                cap_info.append(info)
                if len(planar) != 2:
                    raise RuntimeError(
                        f"solid {vol} ({labels[volumes.index(vol)] or 'unnamed'}) has "
                        f"{len(planar)} planar faces, expected exactly 2 end caps "
                        f"(of {len(faces)} faces)"
                    )

            stage = "mesh"
            _set_stage(outdir, stage)
            h = float(opts["element_size"])
            gmsh.option.setNumber("Mesh.MeshSizeMax", h)
            gmsh.option.setNumber("Mesh.MeshSizeMin", h * float(opts["min_size_factor"]))
            gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
            gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 1)
            gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", int(opts["curvature_points"]))
            gmsh.option.setNumber("Mesh.ElementOrder", int(opts["order"]))
            gmsh.option.setNumber("Mesh.SecondOrderLinear", 0)
            if int(opts["order"]) == 2:
                gmsh.option.setNumber("Mesh.HighOrderOptimize", 2)
            gmsh.option.setNumber("Mesh.Optimize", 1)
            gmsh.model.mesh.generate(3)

            stage = "quality"
            _set_stage(outdir, stage)
            tet_type = _GMSH_TET[int(opts["order"])]
            tri_type = _GMSH_TRI[int(opts["order"])]
            arrays: dict[str, np.ndarray] = {}
            vol_meta = []
            for k, vol in enumerate(volumes):
                etags, enodes = gmsh.model.mesh.getElementsByType(tet_type, vol)
                etags = np.asarray(etags, dtype=np.int64)
                if etags.size == 0:
                    raise RuntimeError(f"solid {vol} got no tetrahedra")
                q = np.asarray(gmsh.model.mesh.getElementQualities(list(etags), "minSJ"))
                arrays[f"tet{k}"] = np.asarray(enodes, dtype=np.int64).reshape(etags.size, -1)
                arrays[f"q{k}"] = q
                arrays[f"sicn{k}"] = np.asarray(gmsh.model.mesh.getElementQualities(list(etags), "minSICN"))
                tris = []
                for _, s in gmsh.model.getBoundary([(3, vol)], oriented=False):
                    _, tn = gmsh.model.mesh.getElementsByType(tri_type, s)
                    tris.append(np.asarray(tn, dtype=np.int64))
                npt = 3 if int(opts["order"]) == 1 else 6
                arrays[f"tri{k}"] = np.concatenate(tris).reshape(-1, npt)
                for c, f in enumerate(caps[k]):
                    ntags, _, _ = gmsh.model.mesh.getNodes(2, f, includeBoundary=True)
                    arrays[f"cap{k}_{c}"] = np.asarray(ntags, dtype=np.int64)
                vol_meta.append({"tag": vol, "label": labels[k], "caps": cap_info[k]})

            stage = "extract"
            _set_stage(outdir, stage)
            ntags, coords, _ = gmsh.model.mesh.getNodes()
            arrays["node_tags"] = np.asarray(ntags, dtype=np.int64)
            arrays["node_coords"] = np.asarray(coords, dtype=float).reshape(-1, 3)
            np.savez(os.path.join(outdir, "raw.npz"), **arrays)  # type: ignore[arg-type]
            with open(os.path.join(outdir, "meta.json"), "w") as f:
                json.dump({"volumes": vol_meta}, f)
            _set_stage(outdir, "done")
        finally:
            try:
                log = list(gmsh.logger.get())[-20:]
            except Exception:
                pass
            gmsh.finalize()
    except BaseException as exc:  # report everything, including gmsh's own exceptions
        with open(os.path.join(outdir, "error.json"), "w") as f:
            json.dump(
                {
                    "stage": stage,
                    "message": f"{type(exc).__name__}: {exc}",
                    "traceback": traceback.format_exc()[-2000:],
                    "log": log,
                },
                f,
            )
        raise SystemExit(1) from exc


# --------------------------------------------------------------------------
# parent process
# --------------------------------------------------------------------------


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
    "from knitcad.fea.mesh import _gmsh_worker\n"
    "_gmsh_worker(sys.argv[1], sys.argv[2], json.loads(sys.argv[3]))\n"
)


def _run_worker(step_path: str, outdir: str, opts: dict, timeout: float) -> None:
    """Run :func:`_gmsh_worker` in a fresh interpreter, killed after ``timeout``.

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


def mesh_step(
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
) -> VolumeMesh:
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
) -> VolumeMesh:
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
            CourseMesh(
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
    return VolumeMesh(
        nodes=nodes,
        courses=tuple(courses),
        order=order,
        element_size=opts["element_size"],
        min_scaled_jacobian=min(c.min_scaled_jacobian for c in courses),
        min_sicn=min(c.min_sicn for c in courses),
        source=source,
        stats={"n_nodes": int(nodes.shape[0]), "n_elements": sum(c.n_elements for c in courses)},
    )


# --------------------------------------------------------------------------
# touching pairs
# --------------------------------------------------------------------------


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


def _one_way_gap(mesh: VolumeMesh, ca: CourseMesh, cb: CourseMesh, reach: float) -> float:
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


def surface_gap(mesh: VolumeMesh, a: int | str, b: int | str, *, reach: float | None = None) -> float:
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
    mesh: VolumeMesh, *, gap: float = FabricParams().contact_gap, tolerance: float | None = None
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

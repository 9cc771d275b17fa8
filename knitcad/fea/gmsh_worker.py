"""The gmsh side of the tetrahedral mesher: runs in a child Python process, started by :func:`knitcad.fea.tetmesh.tet_mesh_step`.

:func:`gmsh_worker` imports the STEP file, finds each solid's two planar end
caps, meshes every solid with tetrahedra and writes the raw arrays to
``outdir/raw.npz`` and ``meta.json``; it records the stage it is in
(``outdir/stage``) and any failure (``outdir/error.json``), so the parent can
name the stage when gmsh fails, crashes or hangs. Only this module imports gmsh.
"""

from __future__ import annotations

import json
import os
import traceback
from typing import Any

import numpy as np

__all__ = ["gmsh_worker"]

# gmsh element type ids
_GMSH_TET = {1: 4, 2: 11}
_GMSH_TRI = {1: 2, 2: 9}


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


def gmsh_worker(step_path: str, outdir: str, opts: dict) -> None:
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

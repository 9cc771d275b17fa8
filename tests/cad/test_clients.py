"""The exported files open in the downstream clients: gmsh and FreeCAD.

Each client runs in a subprocess with a timeout: gmsh can hang on a bad tube,
and FreeCAD needs its own HOME.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from knitcad.cad import YarnSolid, make_yarn_solids, write_iges, write_step
from knitcad.params import FabricParams

pytestmark = pytest.mark.slow

R = FabricParams().yarn_radius


CLIENT_TIMEOUT = 120  # seconds; the gmsh run takes a few seconds here


@pytest.fixture(scope="module")
def files(synth, tmp_path_factory: pytest.TempPathFactory) -> tuple[list[YarnSolid], Path, Path]:
    # Two stitches of 8 segments each per course: small enough to mesh fast.
    a, b = synth.crossing_courses(2 * R + 0.005, n_stitches=2, seg_per_stitch=8)
    solids = make_yarn_solids([a, b], R)
    d = tmp_path_factory.mktemp("clients")
    return solids, write_step(solids, d / "fabric.step"), write_iges(solids, d / "fabric.igs")


GMSH_SCRIPT = textwrap.dedent(
    """
    import json, sys
    import gmsh
    import numpy as np

    out = {}
    for path in sys.argv[1:]:
        gmsh.initialize()
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("m")
        gmsh.model.occ.importShapes(path)
        gmsh.model.occ.synchronize()
        vols = gmsh.model.getEntities(3)
        cad = [gmsh.model.occ.getMass(3, t) for _, t in vols]
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.6)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 16)
        gmsh.model.mesh.generate(3)
        tets = []
        mesh_vol = []
        for _, tag in vols:
            types, _, nodes = gmsh.model.mesh.getElements(3, tag)
            n_tet = 0
            v = 0.0
            for ty, nd in zip(types, nodes):
                if ty != 4:  # 4-node tetrahedron
                    continue
                nd = np.asarray(nd).reshape(-1, 4)
                n_tet += nd.shape[0]
                coords = np.array([gmsh.model.mesh.getNode(int(n))[0] for n in np.unique(nd)])
                index = {int(n): k for k, n in enumerate(np.unique(nd))}
                p = coords[np.vectorize(index.get)(nd)]
                v += float(np.abs(np.einsum("ij,ij->i", p[:, 1] - p[:, 0],
                           np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]))).sum() / 6.0)
            tets.append(n_tet)
            mesh_vol.append(v)
        out[path] = {"volumes": len(vols), "cad_volume": cad, "tets": tets, "mesh_volume": mesh_vol}
        gmsh.finalize()
    print("GMSH_JSON " + json.dumps(out))
    """
)


def test_gmsh_imports_and_meshes_step_and_iges(files: tuple[list[YarnSolid], Path, Path]) -> None:
    solids, step, iges = files
    proc = subprocess.run(
        [sys.executable, "-c", GMSH_SCRIPT, str(step), str(iges)],
        capture_output=True,
        text=True,
        timeout=CLIENT_TIMEOUT,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("GMSH_JSON ")][-1]
    result = json.loads(line[len("GMSH_JSON ") :])
    for path in (step, iges):
        r = result[str(path)]
        assert r["volumes"] == len(solids), f"{path.name}: one volume per course"
        for k, s in enumerate(solids):
            # gmsh measures the same OCC B-rep, but with GProp's default
            # fixed-order rule, coarse on faces of 1-4 spans: 0.8 % off seen
            # (knitcad integrates adaptively); the mesh below is the real check.
            assert r["cad_volume"][k] == pytest.approx(s.volume, rel=2e-2)
            assert r["tets"][k] > 1000
            # Linear tets inscribed in the curved wall with ~16 facets per
            # circle lose about 1 - sin(2pi/16)/(2pi/16) = 2.6 % of the
            # cross-section; 5 % bounds it while catching a broken mesh.
            assert r["mesh_volume"][k] == pytest.approx(s.volume, rel=0.05)
            assert r["mesh_volume"][k] < s.volume * 1.001
    # Both files hold the same solids: their meshes enclose the same volume.
    for k in range(len(solids)):
        assert result[str(step)]["mesh_volume"][k] == pytest.approx(result[str(iges)]["mesh_volume"][k], rel=1e-3)


FREECAD_SCRIPT = textwrap.dedent(
    """
    import json, os
    import numpy as np
    import Part
    out = {}
    for path in os.environ["KNITCAD_FILES"].split(os.pathsep):
        shape = Part.read(path)
        sols = shape.Solids
        errors = []
        for s in sols:
            try:
                s.check(True)
            except Exception as exc:
                errors.append(str(exc))
        mesh = []
        for s in sols:  # the divergence theorem on FreeCAD's own triangulation
            pts, tris = s.tessellate(0.02)
            P = np.array([(p.x, p.y, p.z) for p in pts])[np.array(tris)]
            mesh.append(abs(float(np.einsum("ij,ij->i", P[:, 0], np.cross(P[:, 1], P[:, 2])).sum()) / 6.0))
        out[path] = {"solids": len(sols), "valid": [s.isValid() for s in sols],
                     "volumes": [s.Volume for s in sols], "mesh_volumes": mesh, "errors": errors}
    print("FREECAD_JSON " + json.dumps(out))
    """
)


@pytest.mark.skipif(shutil.which("freecadcmd") is None, reason="freecadcmd (FreeCAD) is not on PATH")
def test_freecad_reads_step_and_iges(files: tuple[list[YarnSolid], Path, Path], tmp_path: Path) -> None:
    solids, step, iges = files
    script = tmp_path / "fc_check.py"
    script.write_text(FREECAD_SCRIPT)
    home = tmp_path / "home"
    home.mkdir()
    env = dict(os.environ, HOME=str(home), KNITCAD_FILES=os.pathsep.join([str(step), str(iges)]))
    proc = subprocess.run(
        ["freecadcmd", str(script)], capture_output=True, text=True, timeout=CLIENT_TIMEOUT, env=env, cwd=tmp_path
    )
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("FREECAD_JSON ")]
    assert lines, f"FreeCAD script did not finish:\n{proc.stdout[-2000:]}\n{proc.stderr[-2000:]}"
    result = json.loads(lines[-1][len("FREECAD_JSON ") :])
    for path in (step, iges):
        r = result[str(path)]
        assert r["solids"] == len(solids), f"{path.name}: one solid per course"
        assert all(r["valid"])
        assert r["errors"] == []
        for v, m, s in zip(r["volumes"], r["mesh_volumes"], solids, strict=True):
            # FreeCAD's Volume uses GProp's default fixed-order rule, coarse on
            # faces of 1-4 spans (see the gmsh test).
            assert v == pytest.approx(s.volume, rel=2e-2)
            # Its triangulation at sagitta 0.02 inscribes the tube: at most
            # ~(4/3)(0.02 / R) ~ 3.6 % short, never over.
            assert s.volume * 0.96 < m < s.volume * (1 + 1e-6)

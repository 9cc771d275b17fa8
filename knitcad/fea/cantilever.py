"""The element-accuracy check: a straight yarn clamped at one end, loaded at the tip.

A tube of radius R and length L (40 R) along +X, every node of the END0 cap
fixed, a tip load P in +Y applied as the consistent nodal forces of a uniform
shear traction on the END1 cap, one linear static step. The tip deflection
is the work-conjugate mean ``sum(f_i u_i) / P`` (no single node's local
effect), compared with Euler-Bernoulli ``P L^3 / (3 E I)``, I = pi R^4 / 4
(Timoshenko's shear term adds about +0.14 % at L = 40 R, nu = 0.35).

Works for both mesh families: :func:`straight_yarn` gives the centreline for
the hexahedral mesh; tetrahedral tubes come from a STEP file (meshed with
:func:`~knitcad.fea.tetmesh.tet_mesh_step`).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._types import FloatArray
from ..geometry.centreline import YarnPath
from ..io.atomic import write_text
from .calculix import CalculixError, read_frd_displacements, run_calculix
from .faces import face_table
from .hexmesh import HexMesh
from .inp import NodePrint, boundary_line, element_lines, fmt, id_lines, step_lines
from .materials import Material, material_lines
from .meshes import SolidMesh
from .section import quad4_shape, quad8_shape

__all__ = ["CantileverResult", "straight_yarn", "euler_bernoulli_deflection", "hex_cantilever_mesh", "run_cantilever"]

# A 6-point, degree-4 rule on the reference triangle (area 1/2): (a, b, weight).
_TRI6_RULE = tuple(
    (a, b, w)
    for a, b, w in (
        (0.445948490915965, 0.445948490915965, 0.1116907948390055),
        (0.445948490915965, 0.108103018168070, 0.1116907948390055),
        (0.108103018168070, 0.445948490915965, 0.1116907948390055),
        (0.091576213509771, 0.091576213509771, 0.054975871827661),
        (0.091576213509771, 0.816847572980459, 0.054975871827661),
        (0.816847572980459, 0.091576213509771, 0.054975871827661),
    )
)


@dataclass(frozen=True)
class CantileverResult:
    """One cantilever run.

    Attributes
    ----------
    deflection : float
        Work-conjugate tip deflection (mm).
    reference : float
        Euler-Bernoulli P L^3 / (3 E I) (mm).
    n_nodes, equations : int
        Mesh size and CalculiX's equation count.
    wall_time : float
        CalculiX seconds.
    """

    deflection: float
    reference: float
    n_nodes: int
    equations: int | None
    wall_time: float

    @property
    def error(self) -> float:
        """Relative error against Euler-Bernoulli (negative = too stiff)."""
        return self.deflection / self.reference - 1.0


def straight_yarn(length: float, segments: int = 8) -> YarnPath:
    """A straight centreline from the origin along +X, ``segments`` Catmull-Rom segments."""
    x = np.linspace(-length / segments, length + length / segments, segments + 3)
    cp = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)
    return YarnPath(name="course_00", course=0, control_points=cp, stitch_breaks=np.array([0, segments]))


def euler_bernoulli_deflection(load: float, length: float, radius: float, youngs_modulus: float) -> float:
    """P L^3 / (3 E I) with I = pi R^4 / 4."""
    return load * length**3 / (3.0 * youngs_modulus * math.pi * radius**4 / 4.0)


def _face_shape(n_nodes: int, a: float, b: float) -> tuple[FloatArray, FloatArray]:
    if n_nodes == 8:
        return quad8_shape(a, b)
    if n_nodes == 4:
        return quad4_shape(a, b)
    if n_nodes == 6:
        l0 = 1 - a - b
        n = np.array([l0 * (2 * l0 - 1), a * (2 * a - 1), b * (2 * b - 1), 4 * l0 * a, 4 * a * b, 4 * b * l0])
        dn = np.array(
            [
                [1 - 4 * l0, 4 * a - 1, 0, 4 * (l0 - a), 4 * b, -4 * b],
                [1 - 4 * l0, 0, 4 * b - 1, -4 * a, 4 * a, 4 * (l0 - b)],
            ]
        )
        return n, dn
    return np.array([1 - a - b, a, b]), np.array([[-1.0, 1.0, 0.0], [-1.0, 0.0, 1.0]])


def _tip_faces(mesh: SolidMesh) -> np.ndarray:
    """(f, k) node indices of the element faces on the END1 cap."""
    corners, full = face_table(mesh.element_type)
    course = mesh.courses[0]
    cap = course.cap_nodes[1]
    rows = []
    for fid in range(corners.shape[0]):
        on = np.all(np.isin(course.elements[:, corners[fid]], cap), axis=1)
        rows.append(course.elements[on][:, full[fid]])
    return np.concatenate(rows)


def _consistent_loads(nodes: FloatArray, faces: np.ndarray, traction: FloatArray) -> dict[int, FloatArray]:
    """Nodal forces {node: (3,)} of a uniform traction (3,) on faces (f, k)."""
    k = faces.shape[1]
    if k in (4, 8):
        g, w = np.polynomial.legendre.leggauss(3)
        rule = [(float(a), float(b), float(wa * wb)) for a, wa in zip(g, w) for b, wb in zip(g, w)]
    else:
        rule = list(_TRI6_RULE)
    out: dict[int, FloatArray] = {}
    x = nodes[faces]  # (f, k, 3)
    for a, b, wt in rule:
        n, dn = _face_shape(k, a, b)
        jac = np.einsum("ak,fkd->fad", dn, x)
        da = np.linalg.norm(np.cross(jac[:, 0], jac[:, 1]), axis=1) * wt  # (f,)
        contrib = n[None, :] * da[:, None]  # (f, k)
        for f_nodes, c in zip(faces, contrib):
            for nd, v in zip(f_nodes, c):
                out[int(nd)] = out.get(int(nd), np.zeros(3)) + v * traction
    return out


def run_cantilever(
    mesh: SolidMesh,
    workdir: str | os.PathLike,
    *,
    length: float,
    radius: float,
    load: float = 0.01,
    material: Material | None = None,
    timeout: float = 300.0,
    threads: int = 2,
) -> CantileverResult:
    """Clamp END0, load END1 by ``load`` in +Y, solve in CalculiX and measure the tip deflection.

    Parameters
    ----------
    mesh : HexMesh or TetMesh
        A single straight yarn along +X.
    workdir : path
        Where ``cantilever.inp`` and CalculiX's files go.
    length, radius : float
        Tube length L and radius R (mm).
    load : float
        Tip force P (N).
    material : Material, optional
        Isotropic elastic (default E = 1000 MPa, nu = 0.35).
    """
    material = material if material is not None else Material()
    wd = Path(workdir)
    wd.mkdir(parents=True, exist_ok=True)
    faces = _tip_faces(mesh)
    area = math.pi * radius**2
    forces = _consistent_loads(mesh.nodes, faces, np.array([0.0, load / area, 0.0]))
    # The discrete cap is not exactly pi R^2 (a polygon for linear elements): scale the total to exactly P.
    total = sum(f[1] for f in forces.values())
    forces = {nd: f * (load / total) for nd, f in forces.items()}
    c = mesh.courses[0]
    lines = ["*HEADING", f"knitcad cantilever: L = {length:g}, R = {radius:g}, {mesh.element_type}", "*NODE, NSET=NALL"]
    lines += [f"{i}, {fmt(x)}, {fmt(y)}, {fmt(z)}" for i, (x, y, z) in enumerate(mesh.nodes, start=1)]
    lines.append(f"*ELEMENT, TYPE={mesh.element_type}, ELSET=YARN")
    lines += element_lines(1, (c.elements + 1).tolist())
    lines.append("*NSET, NSET=CLAMP")
    lines += id_lines(c.cap_nodes[0] + 1)
    lines += [*material_lines(material), f"*SOLID SECTION, ELSET=YARN, MATERIAL={material.name}"]
    lines += step_lines(
        nlgeom=False,
        max_increments=None,
        increment=None,
        boundary=[boundary_line("CLAMP", 1, 3)],
        cloads=[f"{nd + 1}, 2, {fmt(f[1])}" for nd, f in sorted(forces.items())],
        prints=[NodePrint("CLAMP")],
        node_file="U",
    )
    inp = write_text(wd / "cantilever.inp", "\n".join(lines) + "\n")
    res = run_calculix(inp, wd, timeout=timeout, threads=threads, step_time=None)
    frd = read_frd_displacements(res.frd_path)
    if frd is None:
        raise CalculixError(f"CalculiX wrote no displacements to {res.frd_path.name} for the cantilever")
    u = dict(zip(frd.node_ids.tolist(), frd.values[:, 1]))
    work = sum(f[1] * u[nd + 1] for nd, f in forces.items())
    return CantileverResult(
        deflection=float(work / load),
        reference=euler_bernoulli_deflection(load, length, radius, material.youngs_modulus),
        n_nodes=mesh.n_nodes,
        equations=res.equations,
        wall_time=res.wall_time,
    )


def hex_cantilever_mesh(radius: float, length: float, **settings: object) -> HexMesh:
    """The hexahedral mesh of the straight tube (``settings`` go to :class:`HexSettings`)."""
    from .hexmesh import mesh_centrelines
    from .hexsettings import HexSettings

    return mesh_centrelines([straight_yarn(length)], radius, HexSettings(**settings))  # type: ignore[arg-type]

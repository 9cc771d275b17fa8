"""Shared fixtures of the FEA tests: the fabrics they mesh, the CadQuery tubes of the tetrahedral tests, CalculiX.

Built once a session: the 2 x 2 jersey and its hexahedral mesh, the periodic
acceptance cells, a two-link chain of tubes as a STEP file and its tetrahedra.
The CadQuery helpers are for the tests only: knitcad.fea never imports a CAD
kernel.
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import knitcad
from knitcad.fea.hexmesh import HexMesh, mesh_centrelines
from knitcad.params import FabricParams

R = FabricParams().yarn_radius
GAP = FabricParams().contact_gap
#: The tetrahedra's element size (R / 2, what the pipeline uses).
H = R / 2
#: The periodic acceptance cells (the paper's 4 x 4 cell is meshed by the slow CLI tests).
PERIODIC_CELLS = ("jersey:1x1", "jersey:2x2", "rib1x1:2x1", "seed:2x2")


@pytest.fixture
def ccx() -> str:
    """The CalculiX executable; the test is skipped without it (CI installs calculix-ccx)."""
    path = shutil.which("ccx")
    if path is None:
        pytest.skip("CalculiX 'ccx' is not installed (apt-get install calculix-ccx)")
    return path


@pytest.fixture(scope="session")
def jersey() -> knitcad.FabricModel:
    """The 2 x 2 jersey (free edges)."""
    return knitcad.build("jersey:2x2")


@pytest.fixture(scope="session")
def jersey_hexes(jersey) -> HexMesh:
    """Its default hexahedral mesh (C3D20R, 8 around)."""
    return mesh_centrelines(jersey.centrelines, jersey.params.yarn_radius)


@pytest.fixture(scope="session")
def jersey_cell() -> knitcad.FabricModel:
    """The 1 x 1 jersey's periodic cell."""
    return knitcad.build("jersey:1x1", periodic=True)


@pytest.fixture(scope="session")
def periodic_cells(jersey_cell) -> dict[str, knitcad.FabricModel]:
    """The periodic acceptance cells by pattern."""
    return {p: jersey_cell if p == "jersey:1x1" else knitcad.build(p, periodic=True) for p in PERIODIC_CELLS}


@pytest.fixture(params=PERIODIC_CELLS)
def periodic_pattern(request) -> str:
    """Each acceptance cell's pattern in turn (a key of ``periodic_cells``)."""
    return request.param


# --------------------------------------------------------------------------
# CadQuery tubes (tests only)
# --------------------------------------------------------------------------


def _tube(points, t0, t1, tangents=None):
    """Capped tube along a spline through ``points`` (end tangents t0, t1).

    With ``tangents`` (one per point) the path is one cubic Hermite edge per
    pair of points, like the real export's one edge per Bezier segment: a
    single long spline edge round a near-closed ring swept to a wrong volume
    and hung gmsh's surface mesher.
    """
    import cadquery as cq

    vs = [cq.Vector(*p) for p in points]
    if tangents is None:
        edges = [cq.Edge.makeSpline(vs, tangents=[cq.Vector(*t0), cq.Vector(*t1)])]
    else:
        ts = [cq.Vector(*t) for t in tangents]
        edges = [cq.Edge.makeSpline([vs[k], vs[k + 1]], tangents=[ts[k], ts[k + 1]]) for k in range(len(vs) - 1)]
    wire = cq.Wire.assembleEdges(edges)
    normal = cq.Vector(*t0).normalized()
    xdir = cq.Vector(1, 0, 0) if abs(normal.x) < 0.9 else cq.Vector(0, 1, 0)
    xdir = (xdir - normal * xdir.dot(normal)).normalized()
    prof = cq.Workplane(cq.Plane(origin=vs[0], xDir=xdir, normal=normal)).circle(R)
    solid = prof.sweep(cq.Workplane().add(wire), isFrenet=False).val()
    assert solid.isValid()
    expected = math.pi * R**2 * wire.Length()
    assert abs(solid.Volume() - expected) < 0.01 * expected, "sweep came out with a wrong volume"
    return solid


def _arch(y0, top, sign=1.0):
    """Arch (sign=+1, opening down) or U (sign=-1, opening up) in the XY plane."""
    dy = lambda d: top - sign * d  # noqa: E731
    pts = [
        (-3, dy(6), 0),
        (-3, dy(3), 0),
        (-2.1, dy(0.9), 0),
        (0, top, 0),
        (2.1, dy(0.9), 0),
        (3, dy(3), 0),
        (3, dy(6), 0),
    ]
    return pts, (0, sign, 0), (0, -sign, 0)


def chain_links(n: int):
    """(solids, ends) for a 2- or 3-link chain; ends[k] = ((p0, t0), (p1, t1))."""
    c = 2 * R + GAP  # centreline distance at a contact
    links = []
    # course_00: arch, top centreline at y = 6, legs end at y = 0
    links.append(_arch(0.0, 6.0, +1.0))
    if n == 2:
        yb = 6.0 - c
        pts = [
            (0, yb + 7.505, -3),
            (0, yb + 3.0, -3),
            (0, yb + 0.9, -2.1),
            (0, yb, 0),
            (0, yb + 0.9, 2.1),
            (0, yb + 3.0, 3),
            (0, yb + 7.505, 3),
        ]
        links.append((pts, (0, -1, 0), (0, 1, 0)))
    elif n == 3:
        yc = 6.0 - c + 3.0  # ring centre: its bottom hangs through the arch
        gap_angle = 2.0 / 3.0
        phis = np.linspace(-math.pi / 2 + gap_angle / 2, 3 * math.pi / 2 - gap_angle / 2, 13)
        pts = [(0.0, yc - 3.0 * math.cos(p), 3.0 * math.sin(p)) for p in phis]
        tan = lambda p: (0.0, 3.0 * math.sin(p), 3.0 * math.cos(p))  # noqa: E731
        links.append((pts, tan(phis[0]), tan(phis[-1]), [tan(p) for p in phis]))
        links.append(_arch(0.0, yc + 3.0 - c, -1.0))  # U hooked through the ring top
    else:
        raise ValueError(n)
    solids = [_tube(*link) for link in links]
    ends = []
    for pts, t0, t1, *_ in links:
        t0, t1 = np.array(t0, float), np.array(t1, float)
        ends.append(
            ((np.array(pts[0], float), t0 / np.linalg.norm(t0)), (np.array(pts[-1], float), t1 / np.linalg.norm(t1)))
        )
    return solids, ends


def write_step(path: Path, solids, names=None) -> Path:
    import cadquery as cq

    assy = cq.Assembly()
    for k, s in enumerate(solids):
        assy.add(s, name=names[k] if names else f"course_{k:02d}")
    assy.export(str(path), "STEP")
    return path


@pytest.fixture(scope="session")
def tube_chain() -> Callable[[int], tuple[list, list]]:
    """``tube_chain(n)``: (solids, ends) of a 2- or 3-link chain of capped tubes, touching at the designed gap."""
    return chain_links


@pytest.fixture(scope="session")
def step_file() -> Callable[..., Path]:
    """``step_file(path, solids, names=None)``: the solids as one STEP assembly, named course_00... by default."""
    return write_step


@pytest.fixture(scope="session")
def chain2(tmp_path_factory) -> tuple[Path, list]:
    """A two-link chain as a STEP file, and its path ends."""
    d = tmp_path_factory.mktemp("chain2")
    solids, ends = chain_links(2)
    return write_step(d / "chain2.step", solids), ends


@pytest.fixture(scope="session")
def mesh2(chain2):
    """Its C3D4 tetrahedra at h = R / 2."""
    from knitcad.fea.tetmesh import tet_mesh_step

    step, _ = chain2
    return tet_mesh_step(
        step, element_size=H, order=1, course_names=["course_00", "course_01"], yarn_radius=R, timeout=120
    )

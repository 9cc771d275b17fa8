"""The ABAQUS input deck (also read by CalculiX) of a yarn mesh: :func:`write_inp`.

The deck is a flat, single-part ("non-part") ABAQUS input file, which both
ABAQUS/Standard and CalculiX 2.20 read: no ``*PART``/``*ASSEMBLY``/``*INSTANCE``.
Each course is kept apart as its own element set, so it can be treated like a
part:

- ``*NODE`` (1-based ids = mesh node index + 1; ``NSET=NALL``); a periodic
  cell's reference and follower nodes after them (:mod:`knitcad.fea.periodic_bc`).
- ``*ELEMENT, TYPE=C3D4`` (or ``C3D10``, ``C3D20R``...), ``ELSET=COURSE_00``...
  one block per course, element ids consecutive across courses. 20-node
  elements are written 15 nodes on the first line (trailing comma), 5 on the next.
- ``*NSET`` ``COURSE_00_END0``/``COURSE_00_END1``: the nodes of the two planar
  end caps (END0 = lexicographically smaller cap centre for tetrahedra, the
  first section for hexahedra); then the load case's node sets (the grips).
- ``*MATERIAL, NAME=YARN`` (:mod:`knitcad.fea.materials`) and a ``*SOLID
  SECTION`` per course; a transversely isotropic material gets one
  ``*ORIENTATION`` per element slab of a hexahedral mesh (local 1 = yarn
  tangent, 2 = the rotation-minimizing normal), each with its own element
  set and ``*SOLID SECTION``.
- The contact surfaces, pairs and interaction (:mod:`knitcad.fea.contact`).
- A periodic cell's ``*EQUATION`` constraints (:mod:`knitcad.fea.periodic_bc`).
- The load case (:mod:`knitcad.fea.loadcases`): its springs and its ``*STEP``.

Settings that matter (both solvers):

- Contact stiffness ``K`` (pressure per overclosure, MPa/mm): default
  ``10 E / h`` (h = element size), e.g. 2.7e4 for E = 1000 MPa, h = 0.375;
  :func:`knitcad.fea.pipeline.mesh_fabric` passes 7.5 E / R (1e4 for the
  paper's yarn, the measured value: 1e3 to 1e5 changed the force by 2 %).
  CalculiX recommends 5..50 E (per unit length) for face-to-face penalty
  contact; stiffer converges worse, softer lets yarns interpenetrate.
- Stick slope ``lambda`` (CalculiX's 2nd ``*FRICTION`` field, force/volume):
  default ``K / 10``. ABAQUS reads the 2nd field of a one-line ``*FRICTION``
  table as a slip-rate dependence value and ignores it without
  ``DEPENDENCIES``; it uses its own elastic slip (0.5 % of element length).
  With ``friction = 0`` no ``*FRICTION`` card is written (frictionless).
- ``TYPE=SURFACE TO SURFACE`` is CalculiX's face-to-face penalty contact and
  ABAQUS/Standard's surface-to-surface discretisation; it is required for
  C3D10 in CalculiX (node-to-face with quadratic tets gives zero/negative
  corner loads). ``ADJUST=<distance>`` moves slave nodes closer than that
  onto the master at the start (both solvers); :func:`knitcad.fea.pipeline.mesh_fabric`
  sets it for C3D4 tetrahedra only (the designed gap plus the two facets'
  chordal sag, so touching yarns start in contact); quadratic faces (C3D20R,
  C3D10) keep the designed gap and get none.
- Courses other than the fixed and the pulled one are held only by contact;
  the load cases give them weak grounded springs
  (:class:`~knitcad.fea.loadcases.small.SmallStep`).

Units are consistent: mm, N, MPa (N/mm^2).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MeshError, ParameterError
from ..io.atomic import write_text
from ..loads import LoadName
from ..params import FabricParams
from .contact import ContactSettings, contact_lines, resolve_pairs
from .hexmesh import HexCourseMesh, HexMesh
from .inp import element_lines, fmt, id_lines, spring_lines
from .loadcases import DeckContext, LoadCase, SmallStep
from .materials import Material, TransverselyIsotropic, material_lines
from .meshes import SolidMesh
from .periodic_bc import PERIODIC_SPRING, PeriodicConstraints
from .tetmesh import TetCourseMesh, TetMesh
from .touching import find_touching_pairs

__all__ = ["DeckSummary", "course_label", "write_inp"]


@dataclass(frozen=True)
class DeckSummary:
    """What :func:`write_inp` wrote.

    Attributes
    ----------
    path : Path
    element_type : str
    n_nodes, n_elements : int
        Of the mesh (reference and follower nodes and springs not counted).
    contact_pairs : tuple of (int, int)
    surface_faces : dict of str to int
        Faces of each contact surface.
    fixed_sets, pulled_sets : tuple of str
        The node sets whose reactions the step prints.
    contact_stiffness, stick_slope : float
        K and lambda as written.
    load : LoadName
    grip_nodes : (int, int)
        Nodes of the fixed and the moving grip (tension tests).
    n_orientations : int
    load_case : LoadCase
        The load case written.
    periodic_nodes : dict of str to int
        A periodic cell: ``REF_X``, ``REF_Y``, ``PBC_FIX`` -> node id.
    load_report : dict
        The load case's items of report.json's ``mesh`` section.
    """

    path: Path
    element_type: str
    n_nodes: int
    n_elements: int
    contact_pairs: tuple[tuple[int, int], ...]
    surface_faces: dict = field(default_factory=dict)
    fixed_sets: tuple[str, ...] = ()
    pulled_sets: tuple[str, ...] = ()
    contact_stiffness: float = 0.0
    stick_slope: float = 0.0
    load: LoadName = LoadName.SMALL
    grip_nodes: tuple[int, int] = (0, 0)
    n_orientations: int = 0
    load_case: LoadCase | None = None
    periodic_nodes: dict = field(default_factory=dict)
    load_report: dict = field(default_factory=dict)


#: The defaults of :func:`write_inp` (frozen values, shared safely).
_MATERIAL, _CONTACT, _SMALL = Material(), ContactSettings(), SmallStep()


def course_label(name: str) -> str:
    """ABAQUS set name of a course: ``course_00`` -> ``COURSE_00``."""
    label = "".join(ch if (ch.isalnum() or ch == "_") else "_" for ch in name).upper()
    if not label or not label[0].isalpha():
        label = "C_" + label
    return label[:70]


def _short_names(mesh: SolidMesh) -> list[str]:
    """Short distinct labels of the courses for surface and orientation names: ``C00``..., else ``P00``... by index.

    A periodic cell's pieces (``course_00_p1``, ``course_00_from_above_p1``) share their digits.
    """
    names = [_short(c.name) for c in mesh.courses]
    return names if len(set(names)) == len(names) else [f"P{k:02d}" for k in range(len(names))]


def _short(name: str) -> str:
    digits = "".join(ch for ch in name if ch.isdigit())
    return "C" + digits if digits else course_label(name)


def _section_lines(
    mesh: SolidMesh, labels: Sequence[str], first_id: list[int], material: Material | TransverselyIsotropic
) -> tuple[list[str], int]:
    """``*SOLID SECTION`` cards: one per course, or one ``*ORIENTATION`` + section per element slab."""
    if not isinstance(material, TransverselyIsotropic):
        return [f"*SOLID SECTION, ELSET={lab}, MATERIAL={material.name}" for lab in labels], 0
    if not isinstance(mesh, HexMesh):
        raise ParameterError(
            "a transversely isotropic material needs the yarn frame of the hexahedral mesh (--elements hex)"
        )
    lines: list[str] = []
    count = 0
    shorts = _short_names(mesh)
    for c, first, short in zip(mesh.courses, first_id, shorts):
        for s in np.unique(c.slab):
            idx = np.flatnonzero(c.slab == s)
            t, n = c.frames[idx[0], 0], c.frames[idx[0], 1]
            name = f"OR_{short}_{int(s)}"
            lines.append(f"*ORIENTATION, NAME={name}, SYSTEM=RECTANGULAR")
            lines.append(", ".join(fmt(v) for v in (*t, *n)))
            lines.append(f"*ELSET, ELSET=E{name}")
            lines.extend(id_lines(idx + first))
            lines.append(f"*SOLID SECTION, ELSET=E{name}, MATERIAL={material.name}, ORIENTATION={name}")
            count += 1
    return lines, count


def _heading(mesh: SolidMesh) -> tuple[str, str]:
    """The default heading's source and the comment line's mesh quality."""
    if isinstance(mesh, HexMesh):
        return "centrelines", mesh.quality_note()
    quality = f"min scaled Jacobian {mesh.min_scaled_jacobian:.4g}, min SICN {mesh.min_sicn:.4g}"
    return (Path(mesh.source).name or "STEP"), quality


def write_inp(
    mesh: SolidMesh,
    path: str | os.PathLike,
    *,
    contact_pairs: str | Sequence[tuple[int | str, int | str]] = "auto",
    material: Material | TransverselyIsotropic = _MATERIAL,
    contact: ContactSettings = _CONTACT,
    load_case: LoadCase = _SMALL,
    gap: float = FabricParams().contact_gap,
    heading: str | None = None,
    centrelines: Sequence[np.ndarray] | None = None,
) -> DeckSummary:
    """Write an ABAQUS/CalculiX input deck for ``mesh`` atomically.

    Parameters
    ----------
    mesh
        Tetrahedra (:class:`~knitcad.fea.tetmesh.TetMesh`) or hexahedra
        (:class:`~knitcad.fea.hexmesh.HexMesh`, possibly a periodic cell's).
    path
        Output ``.inp`` path (written to a temp file, then ``os.replace``).
    contact_pairs
        ``"auto"`` (find touching yarns with
        :func:`~knitcad.fea.touching.find_touching_pairs` using ``gap``; tetrahedra only),
        or an explicit list of course pairs (indices or names), e.g. the designed
        contacts; ``[]`` for no contact.
    material, contact
        See :class:`~knitcad.fea.materials.Material` /
        :class:`~knitcad.fea.materials.TransverselyIsotropic`,
        :class:`~knitcad.fea.contact.ContactSettings`.
    load_case
        The step (:mod:`knitcad.fea.loadcases`); :class:`~knitcad.fea.loadcases.NoStep`
        writes the model data only (load ``none``).
    gap
        Designed surface gap, used by ``"auto"``.
    heading
        ``*HEADING`` text.
    centrelines
        Optional (k, 3) samples of each course's centreline: contact faces are
        then those within ``contact.reach`` (default 3.5 R) of the other
        yarn's centreline.

    Raises
    ------
    MeshError
        A contact surface came out empty, a grip holds no node, or the file can't be written.
    ParameterError
        A pair or course name is not in the mesh, the load needs the other
        kind of fabric (a periodic cell or not), or the material needs a frame the mesh lacks.
    """
    n_c = len(mesh.courses)
    pbc = PeriodicConstraints.of(mesh) if isinstance(mesh, HexMesh) else None
    load_case.check(periodic=pbc is not None)
    if isinstance(contact_pairs, str):
        if contact_pairs != "auto":
            raise ParameterError(f"contact_pairs must be 'auto' or a list of pairs, got {contact_pairs!r}")
        if not isinstance(mesh, TetMesh):
            raise ParameterError("contact_pairs='auto' needs a tetrahedral mesh; pass the designed pairs")
        pairs = find_touching_pairs(mesh, gap=gap)
    else:
        pairs = resolve_pairs(mesh, contact_pairs)
    if centrelines is not None and len(centrelines) != n_c:
        raise ParameterError(f"{len(centrelines)} centrelines given for {n_c} courses")
    E = material.youngs_modulus
    settings = contact.resolved(mesh, E)
    radius = float(np.mean([c.yarn_radius for c in mesh.courses]))
    labels = tuple(course_label(c.name) for c in mesh.courses)
    if len(set(labels)) != n_c:
        raise ParameterError(f"course names are not distinct as ABAQUS labels: {list(labels)}")
    plan = load_case.plan(DeckContext(mesh=mesh, labels=labels, youngs_modulus=E, radius=radius, periodic=pbc))

    et = mesh.element_type
    source, quality = _heading(mesh)
    out = [
        "*HEADING",
        heading or f"knitcad yarn model: {n_c} courses, {et}, from {source}",
        "** Units: mm, N, MPa. Flat single-part deck (ABAQUS and CalculiX 2.20).",
        f"** element size {mesh.element_size:g}, {quality}",
        "*NODE, NSET=NALL",
    ]
    out.extend(f"{i}, {fmt(x)}, {fmt(y)}, {fmt(z)}" for i, (x, y, z) in enumerate(mesh.nodes, start=1))
    if pbc is not None:
        out.extend(pbc.node_lines())

    courses: Sequence[TetCourseMesh | HexCourseMesh] = mesh.courses
    first_id = []
    eid = 1
    for c, lab in zip(courses, labels):
        first_id.append(eid)
        out.append(f"** {c.name}: {c.n_elements} elements, min scaled Jacobian {c.min_scaled_jacobian:.4g}")
        out.append(f"*ELEMENT, TYPE={et}, ELSET={lab}")
        out.extend(element_lines(eid, (c.elements + 1).tolist()))
        eid += c.n_elements
    n_elem = eid - 1

    for c, lab in zip(courses, labels):
        for k in range(2):
            out.append(f"*NSET, NSET={lab}_END{k}")
            out.extend(id_lines(c.cap_nodes[k] + 1))
    out.extend(plan.node_sets)

    out.extend(material_lines(material))
    section_lines, n_orient = _section_lines(mesh, labels, first_id, material)
    out.extend(section_lines)

    lines, surface_faces = contact_lines(
        mesh,
        pairs,
        settings,
        short_names=_short_names(mesh),
        first_id=first_id,
        centrelines=centrelines,
        exclude=plan.contact_exclude,
        exclude_any=pbc.pairs.face_nodes if pbc is not None else None,
    )
    out.extend(lines)

    if pbc is not None:
        ks = plan.follower_stiffness if plan.follower_stiffness is not None else PERIODIC_SPRING * E * radius
        lines, eid = pbc.constraint_lines(eid, ks)
        out.extend(lines)
    if plan.springs is not None:
        lines, eid = spring_lines(plan.springs[0], eid, plan.springs[1])
        out.extend(lines)
    out.extend(plan.step)

    target_path = Path(path)
    try:
        target_path.parent.mkdir(parents=True, exist_ok=True)
        write_text(target_path, "\n".join(out) + "\n")
    except OSError as exc:
        raise MeshError(f"deck: cannot write {target_path}: {exc}") from exc
    assert settings.stiffness is not None and settings.stick_slope is not None
    return DeckSummary(
        path=target_path,
        element_type=et,
        n_nodes=mesh.n_nodes,
        n_elements=n_elem,
        contact_pairs=tuple(pairs),
        surface_faces=surface_faces,
        fixed_sets=plan.fixed_sets,
        pulled_sets=plan.pulled_sets,
        contact_stiffness=float(settings.stiffness),
        stick_slope=float(settings.stick_slope),
        load=load_case.load,
        grip_nodes=plan.grip_nodes,
        n_orientations=n_orient,
        load_case=load_case,
        periodic_nodes=pbc.node_ids if pbc is not None else {},
        load_report=dict(plan.report),
    )

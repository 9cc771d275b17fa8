"""ABAQUS input deck (also read by CalculiX) for a :class:`~knitcad.fea.mesh.VolumeMesh`.

The deck is a flat, single-part ("non-part") ABAQUS input file, which both
ABAQUS/Standard and CalculiX 2.20 read: no ``*PART``/``*ASSEMBLY``/``*INSTANCE``.
Each course is kept apart as its own element set, so it can be treated like a
part:

- ``*NODE`` (1-based ids = mesh node index + 1; ``NSET=NALL``).
- ``*ELEMENT, TYPE=C3D4`` (or ``C3D10``), ``ELSET=COURSE_00``... one block per
  course, element ids consecutive across courses.
- ``*NSET`` ``COURSE_00_END0``/``COURSE_00_END1``: the nodes of the two planar
  end caps (END0 = lexicographically smaller cap centre, see ``mesh``).
- ``*MATERIAL, NAME=YARN`` with ``*ELASTIC`` and a ``*SOLID SECTION`` per course.
- For every touching pair of courses (i, j): ``*SURFACE, TYPE=ELEMENT`` named
  ``C00_NEAR_C01`` (faces S1..S4 of course 00 within ``margin`` of course 01's
  surface, end caps excluded) and its mirror ``C01_NEAR_C00``, and
  ``*CONTACT PAIR, INTERACTION=YARN_CONTACT, TYPE=SURFACE TO SURFACE`` with the
  higher course as slave (first surface) and the lower as master.
- ``*SURFACE INTERACTION, NAME=YARN_CONTACT`` with
  ``*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR`` (penalty, slope ``K``) and
  ``*FRICTION`` (``mu, lambda``).
- The load case (:class:`LoadCase`): ``small`` (:class:`StaticStep`, small
  displacements, no NLGEOM): ``COURSE_00`` end caps fixed in x, y, z; the top
  course's end caps held in x and z and moved by ``displacement`` in +Y;
  ``tension-course`` / ``tension-wale`` (:class:`TensionStep`): one
  ``*STEP, NLGEOM`` with automatic increments, every node of the fixed grip
  (``GRIP_FIX``) held, every node of the moving grip (``GRIP_MOVE``) moved by
  S times the gauge length along the load and held across it; ``strain-xx``
  / ``strain-yy`` / ``strain-xy`` (:class:`PeriodicStep`, a periodic cell's
  mesh only): two reference nodes ``REF_X``, ``REF_Y`` after the mesh nodes,
  one ``*EQUATION`` u(dependent) - u(partner) - u(reference) = 0 per node
  pair of opposite cell faces and direction, the dependent nodes in
  ``PBC_X1`` / ``PBC_Y1``, one node ``PBC_FIX`` held, springs from the
  floating courses to followers of the macroscopic field (``PBC_FOLLOW``),
  the load case's reference degrees of freedom prescribed; ``none``: the
  model data only. Total reaction forces of the fixed and moved node sets are
  printed per increment (``*NODE PRINT, TOTALS=ONLY``, RF) to the .dat file.
- Hexahedral meshes (:class:`~knitcad.fea.hexmesh.HexMesh`): 20-node
  elements are written 15 nodes on the first line (trailing comma), 5 on the
  next; a transversely isotropic material (:class:`TransverselyIsotropic`)
  gets one ``*ORIENTATION`` per element slab (local 1 = yarn tangent, 2 = the
  rotation-minimizing normal), each with its own element set and
  ``*SOLID SECTION``.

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
  onto the master at the start (both solvers); :meth:`knitcad.api.FabricModel.mesh`
  sets it for C3D4 tetrahedra only (the designed gap plus the two facets'
  chordal sag, so touching yarns start in contact); quadratic faces (C3D20R,
  C3D10) keep the designed gap and get none.
- Courses other than the fixed and the pulled one are held only by contact;
  unless ``StaticStep.stabilize`` is off, each of their end-cap nodes gets a
  grounded ``SPRING1`` in x, y and z of stiffness ``spring_stiffness``
  (default 1e-7 E h per node), which removes their rigid-body modes while the
  designed gaps are still open and carries a negligible force.

Units are consistent: mm, N, MPa (N/mm^2).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

import numpy as np

from ..errors import MeshError, ParameterError
from ..geometry.periodic import Periods
from ..io.atomic import write_text
from ..params import FabricParams
from .hexmesh import HexCourseMesh, HexMesh
from .hexquality import HEX8_FACES, HEX20_FACES
from .mesh import TET_FACES, CourseMesh, VolumeMesh, find_touching_pairs
from .periodic import PeriodicPairs

__all__ = [
    "Material",
    "TransverselyIsotropic",
    "ContactSettings",
    "LoadCase",
    "StaticStep",
    "TensionStep",
    "PeriodicStep",
    "REFERENCE_SETS",
    "DeckSummary",
    "write_inp",
    "course_label",
]

#: A mesh the deck writer takes: gmsh tetrahedra or swept hexahedra.
SolidMesh = VolumeMesh | HexMesh


class LoadCase(str, Enum):
    """What the deck's step does (``knitcad mesh --load``)."""

    SMALL = "small"
    TENSION_COURSE = "tension-course"
    TENSION_WALE = "tension-wale"
    NONE = "none"
    STRAIN_XX = "strain-xx"
    STRAIN_YY = "strain-yy"
    STRAIN_XY = "strain-xy"

    @property
    def is_tension(self) -> bool:
        """Whether it is one of the NLGEOM tension tests."""
        return self in (LoadCase.TENSION_COURSE, LoadCase.TENSION_WALE)

    @property
    def is_periodic(self) -> bool:
        """Whether it is a macroscopic strain of a periodic cell (``knitcad mesh --periodic``)."""
        return self in (LoadCase.STRAIN_XX, LoadCase.STRAIN_YY, LoadCase.STRAIN_XY)


@dataclass(frozen=True)
class Material:
    """Isotropic linear-elastic yarn material (mm, N, MPa).

    Default: a homogenised polymer (polyester / nylon) yarn, E = 1000 MPa,
    nu = 0.35. A yarn is a bundle of fibres, far softer in bending and
    transverse compression than solid polymer (E_fibre ~ 3..10 GPa); 1 GPa is a
    common isotropic stand-in for yarn-level FEA. Replace it for real studies.
    """

    name: str = "YARN"
    youngs_modulus: float = 1000.0
    poisson_ratio: float = 0.35
    density: float | None = None  # tonne/mm^3 if given (e.g. 1.38e-9 for PET)

    def __post_init__(self) -> None:
        if not (self.youngs_modulus > 0 and math.isfinite(self.youngs_modulus)):
            raise ParameterError(f"youngs_modulus must be positive, got {self.youngs_modulus!r}")
        if not (-1.0 < self.poisson_ratio < 0.5):
            raise ParameterError(f"poisson_ratio must be in (-1, 0.5), got {self.poisson_ratio!r}")


@dataclass(frozen=True)
class TransverselyIsotropic:
    """Transversely isotropic linear-elastic yarn (mm, N, MPa), axis 1 along the yarn.

    Written as ``*ELASTIC, TYPE=ENGINEERING CONSTANTS`` with E1 = ``axial_modulus``,
    E2 = E3 = ``transverse_modulus``, nu12 = nu13 = ``axial_poisson``, nu23 =
    ``transverse_poisson``, G12 = G13 = ``shear_modulus`` and G23 = E2 / (2 (1 + nu23))
    (isotropy in the cross-section), with an ``*ORIENTATION`` that follows each
    element's yarn frame. Only hexahedral meshes carry that frame.

    Defaults: a fibre bundle ten times stiffer along the yarn than across
    (E1 = 1000, E2 = 100 MPa, G12 = 50 MPa, nu12 = 0.35, nu23 = 0.4); replace
    them with measured values.
    """

    name: str = "YARN"
    axial_modulus: float = 1000.0
    transverse_modulus: float = 100.0
    shear_modulus: float = 50.0
    axial_poisson: float = 0.35
    transverse_poisson: float = 0.4
    density: float | None = None

    def __post_init__(self) -> None:
        for label in ("axial_modulus", "transverse_modulus", "shear_modulus"):
            v = getattr(self, label)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{label.replace('_', ' ')} must be a positive number, got {v!r}")
        if not (-1.0 < self.transverse_poisson < 1.0):
            raise ParameterError(f"transverse Poisson ratio must be in (-1, 1), got {self.transverse_poisson!r}")
        e1, e2, n12, n23 = self.axial_modulus, self.transverse_modulus, self.axial_poisson, self.transverse_poisson
        # Positive-definite compliance: |nu12| < sqrt(E1 / E2) and 1 - nu23 - 2 nu21 nu12 > 0.
        if not (math.isfinite(n12) and abs(n12) < math.sqrt(e1 / e2) and 1 - n23 - 2 * n12 * n12 * e2 / e1 > 0):
            raise ParameterError(
                f"axial Poisson ratio {n12!r} makes the material unstable with E1 = {e1:g}, E2 = {e2:g}, "
                f"nu23 = {n23:g}: need 1 - nu23 - 2 nu12^2 E2 / E1 > 0"
            )

    @property
    def transverse_shear_modulus(self) -> float:
        """G23 = E2 / (2 (1 + nu23))."""
        return self.transverse_modulus / (2.0 * (1.0 + self.transverse_poisson))

    @property
    def youngs_modulus(self) -> float:
        """The axial modulus (what contact and spring stiffness defaults scale with)."""
        return self.axial_modulus


@dataclass(frozen=True)
class ContactSettings:
    """Yarn-yarn contact: penalty normal behaviour and Coulomb friction.

    ``stiffness`` (MPa/mm) defaults to ``10 E / element_size``; ``stick_slope``
    (N/mm^3) to ``stiffness / 10``; ``margin`` (mm), how far from the other
    yarn an element face may lie and still be in the contact surface, to
    ``R + element_size`` (R estimated from the cap areas); ``reach`` (mm),
    when the deck writer is given the centrelines, how far a face centroid may
    lie from the other yarn's centreline instead (default 3.5 R).
    ``adjust``: write ``ADJUST=adjust`` on each ``*CONTACT PAIR`` (None: no
    adjustment).
    """

    friction: float = 0.2
    stiffness: float | None = None
    stick_slope: float | None = None
    margin: float | None = None
    reach: float | None = None
    adjust: float | None = None
    type: str = "SURFACE TO SURFACE"
    interaction_name: str = "YARN_CONTACT"

    def __post_init__(self) -> None:
        if not (self.friction >= 0 and math.isfinite(self.friction)):
            raise ParameterError(f"friction must be >= 0, got {self.friction!r}")
        for name in ("stiffness", "stick_slope", "margin", "reach"):
            v = getattr(self, name)
            if v is not None and not (v > 0 and math.isfinite(v)):
                raise ParameterError(f"{name} must be positive, got {v!r}")
        if self.adjust is not None and not (self.adjust >= 0):
            raise ParameterError(f"adjust must be >= 0, got {self.adjust!r}")
        if self.type not in ("SURFACE TO SURFACE", "NODE TO SURFACE"):
            raise ParameterError(f"contact type must be SURFACE TO SURFACE or NODE TO SURFACE, got {self.type!r}")


@dataclass(frozen=True)
class StaticStep:
    """One small-displacement static step: fix one course, pull another in +Y.

    ``fixed_course`` (default 0, the bottom course) has both end caps fixed in
    x, y, z; ``pulled_course`` (default: the top course) has its end caps
    held in x and z and displaced by ``displacement`` (mm) in +Y.
    ``increment``: (initial, period, minimum, maximum) for ``*STATIC``.
    """

    displacement: float = 0.05
    fixed_course: int | str = 0
    pulled_course: int | str | None = None
    increment: tuple[float, float, float, float] = (0.1, 1.0, 1e-5, 0.25)
    max_increments: int = 200
    stabilize: bool = True
    spring_stiffness: float | None = None
    field_output: bool = True


@dataclass(frozen=True)
class TensionStep:
    """A nonlinear (NLGEOM) tension test of the fabric between two clamps.

    ``tension-course`` pulls along X (the courses): every node with
    x < ``grip`` is fixed and every node with x > ``width`` - ``grip`` is moved
    by ``strain * width`` in +X, both grips held in Y and Z. ``tension-wale``
    pulls along Y: the bottom course's nodes below its own mid-height are
    fixed and the top course's nodes above its mid-height moved by
    ``strain * height`` in +Y, held in X and Z. Contact surfaces leave out the
    faces inside a grip.

    Attributes
    ----------
    load : LoadCase
        TENSION_COURSE or TENSION_WALE.
    strain : float
        Nominal strain S at the end of the step.
    width, height : float
        The fabric's extent: n W (wales times wale spacing) and m C (mm).
    grip : float
        Depth of the course-tension clamps (default W / 2, given by the caller).
    increment : (4,) float, optional
        ``*STATIC`` initial, period, minimum, maximum increment (default
        :meth:`default_increment`).
    max_increments : int
        ``INC=`` of the step.
    field_output : bool
        Write nodal displacements to the .frd file every increment (``*NODE FILE`` U).
    spring_stiffness : float, optional
        Grounded springs on the caps of courses held only by contact (wale
        tension of 3 or more courses); default 1e-7 E R per node.
    """

    load: LoadCase
    strain: float
    width: float
    height: float
    grip: float
    increment: tuple[float, float, float, float] | None = None
    max_increments: int = 1000
    field_output: bool = True
    spring_stiffness: float | None = None

    def __post_init__(self) -> None:
        if not self.load.is_tension:
            raise ParameterError(f"a tension step needs a tension load case, got {self.load.value!r}")
        for name in ("strain", "width", "height", "grip"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{name} must be a positive number, got {v!r}")

    def default_increment(self) -> tuple[float, float, float, float]:
        """The measured increment control: (0.05, 1, 1e-5, 0.1).

        The first increment is 0.02 of the step from S = 5 % on (about 0.1 %
        strain, before contact has engaged), and wale tension is capped at 0.05
        per increment: with 0.1 the pulled loops slide too far within one
        increment, whose contact pairing is frozen, and the force overshoots by
        about 8 %.
        """
        inc0 = 0.02 if self.strain >= 0.05 - 1e-12 else 0.05
        inc_max = 0.05 if self.load is LoadCase.TENSION_WALE else 0.1
        return (min(inc0, inc_max), 1.0, 1e-5, inc_max)

    @property
    def gauge_length(self) -> float:
        """Length the strain refers to: the width for course tension, the height for wale tension (mm)."""
        return self.width if self.load is LoadCase.TENSION_COURSE else self.height

    @property
    def across(self) -> float:
        """The fabric's extent across the load (m C for course tension, n W for wale), mm."""
        return self.height if self.load is LoadCase.TENSION_COURSE else self.width

    @property
    def axis(self) -> int:
        """0 (X) for course tension, 1 (Y) for wale tension."""
        return 0 if self.load is LoadCase.TENSION_COURSE else 1


#: Stiffness of a floating course's spring to the macroscopic field, per E R (see _follower_lines).
#: Measured on the jersey 2 x 2 cell, strain-xx to 1 %, same increments: over the first six increments
#: 1e-3 took 8 to 49 iterations each, 1e-2 2 to 19 (1e-4, with larger increments, failed at 60 and cut
#: back twice in the first four); at 1e-2 the springs carry 10 % of the macroscopic force at 1 % (they hold
#: the second course 1.6 um from its affine place against the contacts; reported as the curve's
#: balance), and the stress is 0.83 % from the 1 x 1 cell's, the same fabric without a floating course.
PERIODIC_SPRING = 1e-2

#: A free macroscopic strain beyond this many times the applied one means the yarns passed through one
#: another (a free direction has no stiffness until contacts close, and a Newton step can jump across
#: a whole loop); the run is then stopped there (measured: 0.44 S for jersey's lateral contraction,
#: 74 S after such a jump).
LOST_CONTACT_STRAIN = 10.0

#: Reference nodes of a periodic deck: the displacement of each is the
#: jump of the displacement across the cell along one period vector.
REFERENCE_SETS = ("REF_X", "REF_Y")


@dataclass(frozen=True)
class PeriodicStep:
    """A macroscopic strain applied to a periodic cell through its two reference nodes (NLGEOM).

    Every node pair on opposite faces obeys u(x + L) - u(x) = u_ref
    (``*EQUATION``), ``REF_X`` for the pairs across X (L = (px, 0, 0)),
    ``REF_Y`` across Y; u_ref is then the macroscopic displacement gradient
    times the period vector: ``REF_X`` = (H_xx, H_yx, H_zx) px, ``REF_Y`` =
    (H_xy, H_yy, H_zy) py. What each load case prescribes (all others free,
    i.e. their macroscopic stress is zero):

    - ``strain-xx``: REF_X u1 = S px, u2 = 0 (no rigid rotation about Z),
      u3 = 0, REF_Y u3 = 0 (no rigid tilt); free REF_Y u1 (shear) and u2
      (lateral contraction): uniaxial stress along X.
    - ``strain-yy``: REF_Y u2 = S py, u3 = 0, REF_X u2 = 0, u3 = 0; free
      REF_X u1 (lateral contraction) and REF_Y u1 (shear): uniaxial stress along Y.
    - ``strain-xy``: simple shear H_xy = S: REF_Y u1 = S py, every other
      reference degree of freedom 0.

    Out of the plane the cell is free (it has no period there); one node is
    fixed in x, y, z against rigid translation.

    Attributes
    ----------
    load : LoadCase
        STRAIN_XX, STRAIN_YY or STRAIN_XY.
    strain : float
        S at the end of the step.
    increment : (4,) float, optional
        ``*STATIC`` initial, period, minimum, maximum (default :meth:`default_increment`).
    max_increments : int
        ``INC=`` of the step.
    field_output : bool
        Write U to the .frd file every increment.
    spring_stiffness : float, optional
        Springs (x, y, z) from one node of every course of the repeat but the
        fixed node's, which are held only by contact while the designed gaps
        are open, to a node that follows the macroscopic field; default
        :data:`PERIODIC_SPRING` E R.
    """

    load: LoadCase
    strain: float
    increment: tuple[float, float, float, float] | None = None
    max_increments: int = 1000
    field_output: bool = True
    spring_stiffness: float | None = None

    def __post_init__(self) -> None:
        if not self.load.is_periodic:
            raise ParameterError(f"a periodic step needs strain-xx, strain-yy or strain-xy, got {self.load.value!r}")
        if not (math.isfinite(self.strain) and self.strain > 0):
            raise ParameterError(f"strain must be a positive number, got {self.strain!r}")

    def default_increment(self) -> tuple[float, float, float, float]:
        """(0.05, 1, 1e-7, 0.1): the first point at S / 20 gives the initial tangent stiffness.

        The minimum is far below any increment the step needs: CalculiX may end
        a step with a vanishing increment (1e-6 of it, the sum of the others
        falling short by rounding), which a minimum of 1e-5 refused once
        ("increment size smaller than minimum" at 0.999999 of the step).

        Measured against (0.005, 1, 1e-6, 0.1) at S = 0.01: the jersey 2 x 2
        cell converges faster with the small first increments (22 increments,
        1,308 s on one thread, where these reached 0.2 of the step in 15
        minutes), but the jersey 1 x 1 cell's lateral contraction, free and
        unresisted until its loops touch, then jumped by 0.74 in one
        increment: the yarn passed through its image (see
        :data:`LOST_CONTACT_STRAIN`). Pass ``increment`` for a cell of several courses.
        """
        return (0.05, 1.0, 1e-7, 0.1)

    def prescribed(self, periods: Periods) -> dict[tuple[str, int], float]:
        """The prescribed reference degrees of freedom: ``(set, dof 1..3) -> displacement`` (mm)."""
        S = self.strain
        if self.load is LoadCase.STRAIN_XX:
            return {("REF_X", 1): S * periods.x, ("REF_X", 2): 0.0, ("REF_X", 3): 0.0, ("REF_Y", 3): 0.0}
        if self.load is LoadCase.STRAIN_YY:
            return {("REF_Y", 2): S * periods.y, ("REF_Y", 3): 0.0, ("REF_X", 2): 0.0, ("REF_X", 3): 0.0}
        return {
            ("REF_X", 1): 0.0,
            ("REF_X", 2): 0.0,
            ("REF_X", 3): 0.0,
            ("REF_Y", 1): S * periods.y,
            ("REF_Y", 2): 0.0,
            ("REF_Y", 3): 0.0,
        }

    @property
    def stress_component(self) -> tuple[str, int, str]:
        """Which reaction gives the macroscopic stress: (node set, force axis 0..2, the period it is divided by).

        The reaction conjugate to a reference node's displacement is the sum
        of the constraint forces of its equations, which is the total force
        of the dependent nodes (``PBC_X1``, ``PBC_Y1``): CalculiX 2.20 prints
        zero for a reference node that belongs to no element. N_xx =
        F(PBC_X1)_x / py, N_yy = F(PBC_Y1)_y / px, N_xy = F(PBC_Y1)_x / px.
        """
        if self.load is LoadCase.STRAIN_XX:
            return ("PBC_X1", 0, "y")
        if self.load is LoadCase.STRAIN_YY:
            return ("PBC_Y1", 1, "x")
        return ("PBC_Y1", 0, "x")

    @property
    def free_components(self) -> tuple[tuple[str, int], ...]:
        """The (dependent set, axis) whose total force must vanish: those of the free reference degrees of freedom."""
        if self.load is LoadCase.STRAIN_XX:
            return (("PBC_Y1", 0), ("PBC_Y1", 1))
        if self.load is LoadCase.STRAIN_YY:
            return (("PBC_X1", 0), ("PBC_Y1", 0))
        return ()


@dataclass(frozen=True)
class DeckSummary:
    """What :func:`write_inp` wrote."""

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
    load: LoadCase = LoadCase.SMALL
    grip_nodes: tuple[int, int] = (0, 0)
    n_orientations: int = 0
    step: StaticStep | TensionStep | PeriodicStep | None = None
    periodic_nodes: dict = field(default_factory=dict)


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


def _fmt(x: float) -> str:
    """Format a real number with a decimal point, as every deck number is written.

    ccx 2.20 misread "5e-05" in a ``*SPRING`` data line (it took it for no value: "no material was
    assigned"); "5.e-05" and "0.00005" read fine.
    """
    x = float(x)
    if not math.isfinite(x):
        raise ParameterError(f"cannot write the non-finite number {x!r} to a deck")
    s = f"{x:.10g}"
    mant, e, exp = s.partition("e")
    if "." not in mant:
        mant += "."
    return mant + (e + exp if e else "")


def _id_lines(ids: Iterable[int], per_line: int = 16) -> list[str]:
    ids = list(ids)
    return [", ".join(str(i) for i in ids[k : k + per_line]) for k in range(0, len(ids), per_line)]


def _element_lines(first: int, conn: np.ndarray) -> list[str]:
    """Element data lines; a record of more than 15 nodes continues on a second line (16 entries a line at most)."""
    lines = []
    for eid, row in enumerate(conn, start=first):
        ids = [str(int(v)) for v in row]
        if len(ids) > 15:
            lines.append(f"{eid}, " + ", ".join(ids[:15]) + ",")
            lines.append(", ".join(ids[15:]))
        else:
            lines.append(f"{eid}, " + ", ".join(ids))
    return lines


def _face_table(element_type: str) -> tuple[np.ndarray, np.ndarray]:
    """(corner nodes of each face, all nodes of each face), 0-based, by ABAQUS face id - 1."""
    if element_type.startswith("C3D20"):
        return HEX8_FACES, HEX20_FACES
    if element_type.startswith("C3D8"):
        return HEX8_FACES, HEX8_FACES
    if element_type == "C3D10":
        all_nodes = np.array([[0, 1, 2, 4, 5, 6], [0, 3, 1, 7, 8, 4], [1, 3, 2, 8, 9, 5], [2, 3, 0, 9, 7, 6]])
        return TET_FACES, all_nodes
    return TET_FACES, TET_FACES


def _resolve(mesh: SolidMesh, key: int | str) -> int:
    if isinstance(key, str):
        return mesh.course(key).index
    if not (-len(mesh.courses) <= key < len(mesh.courses)):
        raise ParameterError(f"course index {key} out of range (mesh has {len(mesh.courses)} courses)")
    return key % len(mesh.courses)


def _contact_faces(
    mesh: SolidMesh,
    a: int,
    b: int,
    margin: float,
    target: np.ndarray | None = None,
    exclude: np.ndarray | None = None,
    exclude_any: np.ndarray | None = None,
) -> np.ndarray:
    """Boundary faces (local element, face id) of course a near course b.

    Near: the face centroid within ``margin`` of a surface node of b, or,
    with ``target`` (k, 3) samples of b's centreline, within ``margin`` of
    those. Cap faces, faces whose nodes all lie in ``exclude`` (the grips), and
    faces with any node in ``exclude_any`` (a periodic cell's face nodes), are left out.
    """
    from scipy.spatial import cKDTree

    ca, cb = mesh.courses[a], mesh.courses[b]
    corners_tab, all_tab = _face_table(mesh.element_type)
    bf = ca.boundary_faces
    corners = ca.elements[bf[:, 0][:, None], corners_tab[bf[:, 1] - 1]]
    caps = np.union1d(ca.cap_nodes[0], ca.cap_nodes[1])
    keep = ~np.all(np.isin(corners, caps), axis=1)
    cent = mesh.nodes[corners].mean(axis=1)
    tree = cKDTree(target if target is not None else mesh.nodes[cb.surface_nodes])
    d, _ = tree.query(cent, distance_upper_bound=margin)
    keep &= np.isfinite(d)
    if exclude is not None and exclude.size:
        face_nodes = ca.elements[bf[:, 0][:, None], all_tab[bf[:, 1] - 1]]
        keep &= ~np.all(np.isin(face_nodes, exclude), axis=1)
    if exclude_any is not None and exclude_any.size:
        face_nodes = ca.elements[bf[:, 0][:, None], all_tab[bf[:, 1] - 1]]
        keep &= ~np.any(np.isin(face_nodes, exclude_any), axis=1)
    return bf[keep]


def _tension_grips(mesh: SolidMesh, step: TensionStep) -> tuple[np.ndarray, np.ndarray, int | None, int | None]:
    """0-based node ids of the fixed and the moving grip, and (wale) the two courses they hold."""
    x = mesh.nodes
    if step.load is LoadCase.TENSION_COURSE:
        fixed = np.flatnonzero(x[:, 0] < step.grip)
        moving = np.flatnonzero(x[:, 0] > step.width - step.grip)
        bottom = top = None
    else:
        bottom, top = 0, len(mesh.courses) - 1
        sets = []
        for k, below in ((bottom, True), (top, False)):
            nodes = np.unique(mesh.courses[k].elements)
            y = x[nodes, 1]
            mid = 0.5 * (y.min() + y.max())
            sets.append(nodes[y < mid] if below else nodes[y > mid])
        fixed, moving = sets
    if fixed.size == 0 or moving.size == 0:
        raise MeshError(
            f"deck: the {step.load.value} grips hold no nodes (fixed {fixed.size}, moving {moving.size}); "
            "the mesh does not span the fabric"
        )
    if np.intersect1d(fixed, moving).size:
        raise MeshError(
            f"deck: the two {step.load.value} grips overlap; the fabric is too small for grips of {step.grip:g} mm"
        )
    return fixed, moving, bottom, top


def _material_lines(material: Material | TransverselyIsotropic) -> list[str]:
    lines = [f"*MATERIAL, NAME={material.name}"]
    if isinstance(material, TransverselyIsotropic):
        e1, e2, n12, n23 = (
            material.axial_modulus,
            material.transverse_modulus,
            material.axial_poisson,
            material.transverse_poisson,
        )
        g12 = material.shear_modulus
        lines += [
            "*ELASTIC, TYPE=ENGINEERING CONSTANTS",
            ", ".join(_fmt(v) for v in (e1, e2, e2, n12, n12, n23, g12, g12)),
            _fmt(material.transverse_shear_modulus),
        ]
    else:
        lines += ["*ELASTIC", f"{_fmt(material.youngs_modulus)}, {_fmt(material.poisson_ratio)}"]
    if material.density is not None:
        lines += ["*DENSITY", _fmt(material.density)]
    return lines


def _section_lines(
    mesh: SolidMesh, labels: list[str], first_id: list[int], material: Material | TransverselyIsotropic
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
            lines.append(", ".join(_fmt(v) for v in (*t, *n)))
            lines.append(f"*ELSET, ELSET=E{name}")
            lines.extend(_id_lines(idx + first))
            lines.append(f"*SOLID SECTION, ELSET=E{name}, MATERIAL={material.name}, ORIENTATION={name}")
            count += 1
    return lines, count


def _spring_lines(nodes: np.ndarray, first_id: int, stiffness: float) -> tuple[list[str], int]:
    """Grounded ``SPRING1`` elements in x, y, z on ``nodes`` (0-based); returns the lines and the next free id."""
    lines = ["** weak grounded springs on the caps of courses held only by contact"]
    eid = first_id
    for dof in (1, 2, 3):
        lines.append(f"*ELEMENT, TYPE=SPRING1, ELSET=STAB_SPRING_{dof}")
        for nd in nodes:
            lines.append(f"{eid}, {int(nd) + 1}")
            eid += 1
        lines += [f"*SPRING, ELSET=STAB_SPRING_{dof}", str(dof), _fmt(stiffness)]
    return lines, eid


def _periodic_anchor_nodes(mesh: HexMesh, cell: PeriodicPairs) -> tuple[int, np.ndarray]:
    """The node fixed against rigid translation, and the nodes of the floating courses' springs (0-based ids).

    Per course of the repeat, its first anchor is the node nearest the middle
    of its longest piece, away from every cell face: the first course's is
    the fixed node, the others' get a spring. A course that no Y face cuts
    can also turn about an axis along X without straining its X pairs, so it
    gets a second anchor, its node farthest from the first in the YZ plane.
    """
    on_face = cell.face_nodes
    on_y = cell.y_pairs.ravel()
    cut_in_y = {
        course
        for c, course in zip(mesh.courses, cell.piece_course.tolist())
        if np.isin(np.concatenate(c.cap_nodes), on_y).any()
    }
    best: dict[int, tuple[float, int]] = {}
    members: dict[int, list[np.ndarray]] = {}
    for c, course in zip(mesh.courses, cell.piece_course.tolist()):
        nodes = np.setdiff1d(np.unique(c.elements), on_face)
        if nodes.size == 0:
            continue
        members.setdefault(course, []).append(nodes)
        mid = mesh.nodes[nodes].mean(axis=0)
        pick = int(nodes[np.argmin(np.linalg.norm(mesh.nodes[nodes] - mid, axis=1))])
        if course not in best or c.length > best[course][0]:
            best[course] = (c.length, pick)
    if not best:
        raise MeshError("deck: every node of the periodic mesh lies on a cell face")
    order = sorted(best)
    anchors = [best[k][1] for k in order[1:]]
    for k in order:
        if k not in cut_in_y:
            nodes = np.concatenate(members[k])
            yz = mesh.nodes[nodes, 1:] - mesh.nodes[best[k][1], 1:]
            anchors.append(int(nodes[np.argmax(np.einsum("nd,nd->n", yz, yz))]))
    return best[order[0]][1], np.array(anchors, dtype=np.int64)


def _periodic_lines(cell: PeriodicPairs, ref_ids: dict[str, int], fix: int) -> list[str]:
    """Node sets of the reference and fixed nodes, and the ``*EQUATION`` of every pair and direction."""
    lines = [
        "** periodic boundary conditions: u(dependent) - u(partner) - u(reference) = 0 for every node pair",
        "** on opposite cell faces (REF_X across X, REF_Y across Y) and every direction",
    ]
    for name, nid in ref_ids.items():
        lines += [f"*NSET, NSET={name}", str(nid)]
    lines += ["*NSET, NSET=PBC_FIX", str(fix + 1)]
    for name, rows in (("PBC_X1", cell.x_pairs), ("PBC_Y1", cell.y_pairs)):
        if rows.size:
            lines.append(f"*NSET, NSET={name}")
            lines.extend(_id_lines(rows[:, 0] + 1))
    for name, rows in (("REF_X", cell.x_pairs), ("REF_Y", cell.y_pairs)):
        for dep, ind in rows.tolist():
            for d in (1, 2, 3):
                lines += ["*EQUATION", "3", f"{dep + 1}, {d}, 1., {ind + 1}, {d}, -1., {ref_ids[name]}, {d}, -1."]
    return lines


def _follower_lines(
    mesh: HexMesh,
    cell: PeriodicPairs,
    ref_ids: dict[str, int],
    fix: int,
    anchors: np.ndarray,
    followers: np.ndarray,
    first_id: int,
    stiffness: float,
) -> tuple[list[str], int]:
    """Springs holding each floating course's anchor node to a follower node that moves with the macroscopic field.

    The follower obeys u_f = u(fixed node) + H (x_f - x_fixed) in X and Y,
    i.e. ``*EQUATION`` u_f - u_fix - (dx / px) u_REF_X - (dy / py) u_REF_Y = 0:
    the spring resists only the course's rigid motion relative to the affine
    field, which nothing else holds while the designed gaps are open. Its
    force is printed (set ``PBC_FOLLOW``) and counted in the curve's balance.
    """
    per = cell.periods
    lines = ["** floating courses: a weak spring from one node to a follower of the macroscopic field"]
    for nid, a in zip(followers.tolist(), anchors.tolist()):
        d = mesh.nodes[a] - mesh.nodes[fix]
        terms = [(nid, 1.0), (fix + 1, -1.0)]
        terms += [(ref_ids[n], -c) for n, c in (("REF_X", d[0] / per.x), ("REF_Y", d[1] / per.y)) if abs(c) > 1e-12]
        for dof in (1, 2, 3):
            lines += ["*EQUATION", str(len(terms))]
            lines.append(", ".join(f"{node}, {dof}, {_fmt(c)}" for node, c in terms))
    lines += ["*NSET, NSET=PBC_FOLLOW", *_id_lines(followers.tolist())]
    eid = first_id
    for dof in (1, 2, 3):
        lines.append(f"*ELEMENT, TYPE=SPRING2, ELSET=FOLLOW_SPRING_{dof}")
        for nid, a in zip(followers.tolist(), anchors.tolist()):
            lines.append(f"{eid}, {int(a) + 1}, {nid}")
            eid += 1
        lines += [f"*SPRING, ELSET=FOLLOW_SPRING_{dof}", f"{dof}, {dof}", _fmt(stiffness)]
    return lines, eid


def write_inp(
    mesh: SolidMesh,
    path: str | os.PathLike,
    *,
    contact_pairs: str | Sequence[tuple[int | str, int | str]] = "auto",
    material: Material | TransverselyIsotropic = Material(),
    contact: ContactSettings = ContactSettings(),
    step: StaticStep | TensionStep | PeriodicStep | None = StaticStep(),
    gap: float = FabricParams().contact_gap,
    heading: str | None = None,
    centrelines: Sequence[np.ndarray] | None = None,
) -> DeckSummary:
    """Write an ABAQUS/CalculiX input deck for ``mesh`` atomically.

    Parameters
    ----------
    mesh
        Tetrahedra (:class:`~knitcad.fea.mesh.VolumeMesh`) or hexahedra
        (:class:`~knitcad.fea.hexmesh.HexMesh`).
    path
        Output ``.inp`` path (written to a temp file, then ``os.replace``).
    contact_pairs
        ``"auto"`` (find touching yarns with
        :func:`~knitcad.fea.mesh.find_touching_pairs` using ``gap``; tetrahedra only),
        or an explicit list of course pairs (indices or names), e.g. the designed
        contacts; ``[]`` for no contact.
    material, contact, step
        See :class:`Material` / :class:`TransverselyIsotropic`,
        :class:`ContactSettings`, :class:`StaticStep` / :class:`TensionStep`;
        ``step=None`` writes the model data only (load case ``none``).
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
        A pair or course name is not in the mesh, or the material needs a frame the mesh lacks.
    """
    n_c = len(mesh.courses)
    cell = mesh.periodic if isinstance(mesh, HexMesh) else None
    if isinstance(step, PeriodicStep) and cell is None:
        raise ParameterError(f"the {step.load.value} load case needs a periodic cell's mesh (build with --periodic)")
    if cell is not None and step is not None and not isinstance(step, PeriodicStep):
        raise ParameterError(
            "a periodic cell takes the load cases strain-xx, strain-yy, strain-xy (or none); "
            "the free-edge load cases do not combine with --periodic"
        )
    if isinstance(contact_pairs, str):
        if contact_pairs != "auto":
            raise ParameterError(f"contact_pairs must be 'auto' or a list of pairs, got {contact_pairs!r}")
        if not isinstance(mesh, VolumeMesh):
            raise ParameterError("contact_pairs='auto' needs a tetrahedral mesh; pass the designed pairs")
        pairs = find_touching_pairs(mesh, gap=gap)
    else:
        pairs = []
        for p in contact_pairs:
            i, j = (_resolve(mesh, k) for k in p)
            if i == j:
                raise ParameterError(f"a contact pair needs two different courses, got {p!r}")
            pair = (min(i, j), max(i, j))
            if pair not in pairs:
                pairs.append(pair)
    if centrelines is not None and len(centrelines) != n_c:
        raise ParameterError(f"{len(centrelines)} centrelines given for {n_c} courses")
    h = mesh.element_size
    E = material.youngs_modulus
    K = contact.stiffness if contact.stiffness is not None else 10.0 * E / h
    lam = contact.stick_slope if contact.stick_slope is not None else K / 10.0
    radius = float(np.mean([c.yarn_radius for c in mesh.courses]))
    margin = contact.margin if contact.margin is not None else radius + h
    reach = contact.reach if contact.reach is not None else 3.5 * radius

    labels = [course_label(c.name) for c in mesh.courses]
    if len(set(labels)) != n_c:
        raise ParameterError(f"course names are not distinct as ABAQUS labels: {labels}")
    et = mesh.element_type
    quality = (
        mesh.quality_note()
        if isinstance(mesh, HexMesh)
        else f"min scaled Jacobian {mesh.min_scaled_jacobian:.4g}, min SICN {mesh.min_sicn:.4g}"
    )
    source = "centrelines" if isinstance(mesh, HexMesh) else (Path(mesh.source).name or "STEP")
    out: list[str] = []
    w = out.append
    w("*HEADING")
    w(heading or f"knitcad yarn model: {n_c} courses, {et}, from {source}")
    w("** Units: mm, N, MPa. Flat single-part deck (ABAQUS and CalculiX 2.20).")
    w(f"** element size {h:g}, {quality}")
    w("*NODE, NSET=NALL")
    for i, (x, y, z) in enumerate(mesh.nodes, start=1):
        w(f"{i}, {_fmt(x)}, {_fmt(y)}, {_fmt(z)}")
    ref_ids: dict[str, int] = {}
    if cell is not None:
        # The reference nodes sit at the box corners their period vectors point to; they belong to no element.
        cb = cell.box
        corners = {"REF_X": (cb.x0 + cb.periods.x, cb.y0), "REF_Y": (cb.x0, cb.y0 + cb.periods.y)}
        for k, name in enumerate(REFERENCE_SETS):
            ref_ids[name] = mesh.n_nodes + 1 + k
            w(f"{ref_ids[name]}, {_fmt(corners[name][0])}, {_fmt(corners[name][1])}, 0.")
        assert isinstance(mesh, HexMesh)
        fix, anchors = _periodic_anchor_nodes(mesh, cell)
        # One node per floating course, moving with the macroscopic field (its spring's other end).
        followers = mesh.n_nodes + 1 + len(REFERENCE_SETS) + np.arange(anchors.size)
        for nid, a in zip(followers.tolist(), anchors.tolist()):
            w(f"{nid}, " + ", ".join(_fmt(v) for v in mesh.nodes[a]))

    courses: Sequence[CourseMesh | HexCourseMesh] = mesh.courses
    first_id = []
    eid = 1
    for c, lab in zip(courses, labels):
        first_id.append(eid)
        w(f"** {c.name}: {c.n_elements} elements, min scaled Jacobian {c.min_scaled_jacobian:.4g}")
        w(f"*ELEMENT, TYPE={et}, ELSET={lab}")
        out.extend(_element_lines(eid, c.elements + 1))
        eid += c.n_elements
    n_elem = eid - 1

    for c, lab in zip(courses, labels):
        for k in range(2):
            w(f"*NSET, NSET={lab}_END{k}")
            out.extend(_id_lines(c.cap_nodes[k] + 1))

    grips: tuple[np.ndarray, np.ndarray] | None = None
    held: set[int] = set()
    if isinstance(step, TensionStep):
        fixed, moving, bottom, top = _tension_grips(mesh, step)
        grips = (fixed, moving)
        held = set(range(n_c)) if bottom is None else {bottom, top}  # type: ignore[arg-type]
        w("*NSET, NSET=GRIP_FIX")
        out.extend(_id_lines(fixed + 1))
        w("*NSET, NSET=GRIP_MOVE")
        out.extend(_id_lines(moving + 1))

    out.extend(_material_lines(material))
    section_lines, n_orient = _section_lines(mesh, labels, first_id, material)
    out.extend(section_lines)

    surface_faces: dict[str, int] = {}
    pair_lines: list[tuple[str, str]] = []
    exclude = np.union1d(*grips) if grips is not None else None
    exclude_any = cell.face_nodes if cell is not None else None
    shorts = _short_names(mesh)
    for i, j in pairs:
        names = []
        for a, b in ((i, j), (j, i)):
            target = np.asarray(centrelines[b]) if centrelines is not None else None
            dist = reach if target is not None else margin
            faces = _contact_faces(mesh, a, b, dist, target, exclude, exclude_any)
            sname = f"{shorts[a]}_NEAR_{shorts[b]}"
            if faces.size == 0:
                raise MeshError(
                    f"deck: no face of {mesh.courses[a].name} lies within {dist:g} of "
                    f"{mesh.courses[b].name}: they do not touch (contact pair {i}, {j})"
                )
            surface_faces[sname] = int(faces.shape[0])
            w(f"*SURFACE, NAME={sname}, TYPE=ELEMENT")
            for el, fid in faces:
                w(f"{first_id[a] + int(el)}, S{int(fid)}")
            names.append(sname)
        pair_lines.append((names[1], names[0]))  # slave = higher course j, master = i

    if pairs:
        w(f"*SURFACE INTERACTION, NAME={contact.interaction_name}")
        w("*SURFACE BEHAVIOR, PRESSURE-OVERCLOSURE=LINEAR")
        w(_fmt(K))
        if contact.friction > 0:
            w("*FRICTION")
            w(f"{_fmt(contact.friction)}, {_fmt(lam)}")
        for slave, master in pair_lines:
            opt = f", ADJUST={_fmt(contact.adjust)}" if contact.adjust is not None else ""
            w(f"*CONTACT PAIR, INTERACTION={contact.interaction_name}, TYPE={contact.type}{opt}")
            w(f"{slave}, {master}")

    periodic_nodes: dict[str, int] = {}
    if cell is not None:
        assert isinstance(mesh, HexMesh)
        periodic_nodes = {**ref_ids, "PBC_FIX": fix + 1}
        out.extend(_periodic_lines(cell, ref_ids, fix))
        if anchors.size:
            ks = (
                step.spring_stiffness
                if isinstance(step, PeriodicStep) and step.spring_stiffness is not None
                else PERIODIC_SPRING * E * radius
            )
            lines, eid = _follower_lines(mesh, cell, ref_ids, fix, anchors, followers, eid, ks)
            out.extend(lines)

    fixed_sets: tuple[str, ...] = ()
    pulled_sets: tuple[str, ...] = ()
    load = LoadCase.NONE
    if isinstance(step, StaticStep):
        load = LoadCase.SMALL
        fi = _resolve(mesh, step.fixed_course)
        pi = _resolve(mesh, step.pulled_course if step.pulled_course is not None else n_c - 1)
        if fi == pi:
            raise ParameterError("the fixed and the pulled course must differ")
        fixed_sets = tuple(f"{labels[fi]}_END{k}" for k in range(2))
        pulled_sets = tuple(f"{labels[pi]}_END{k}" for k in range(2))
        free = [k for k in range(n_c) if k not in (fi, pi)]
        if free and step.stabilize:
            ks = step.spring_stiffness if step.spring_stiffness is not None else 1e-7 * E * h
            nodes = np.unique(np.concatenate([np.union1d(*mesh.courses[k].cap_nodes) for k in free]))
            lines, eid = _spring_lines(nodes, eid, ks)
            out.extend(lines)
        inc0, period, inc_min, inc_max = step.increment
        w(f"*STEP, INC={int(step.max_increments)}")
        w("*STATIC")
        w(f"{_fmt(inc0)}, {_fmt(period)}, {_fmt(inc_min)}, {_fmt(inc_max)}")
        w("*BOUNDARY")
        for s in fixed_sets:
            w(f"{s}, 1, 3")
        for s in pulled_sets:
            w(f"{s}, 1, 1")
            w(f"{s}, 3, 3")
            w(f"{s}, 2, 2, {_fmt(step.displacement)}")
        for s in fixed_sets + pulled_sets:
            w(f"*NODE PRINT, NSET={s}, TOTALS=ONLY")
            w("RF")
        if step.field_output:
            w("*NODE FILE")
            w("U, RF")
            w("*EL FILE")
            w("S")
        w("*END STEP")
    elif isinstance(step, TensionStep):
        load = step.load
        fixed_sets, pulled_sets = ("GRIP_FIX",), ("GRIP_MOVE",)
        free = [k for k in range(n_c) if k not in held]
        if free:
            ks = step.spring_stiffness if step.spring_stiffness is not None else 1e-7 * E * radius
            nodes = np.unique(np.concatenate([np.union1d(*mesh.courses[k].cap_nodes) for k in free]))
            lines, eid = _spring_lines(nodes, eid, ks)
            out.extend(lines)
        inc0, period, inc_min, inc_max = step.increment or step.default_increment()
        w(f"*STEP, NLGEOM, INC={int(step.max_increments)}")
        w("*STATIC")
        w(f"{_fmt(inc0)}, {_fmt(period)}, {_fmt(inc_min)}, {_fmt(inc_max)}")
        w("*BOUNDARY")
        w("GRIP_FIX, 1, 3")
        for d in range(3):
            if d == step.axis:
                w(f"GRIP_MOVE, {d + 1}, {d + 1}, {_fmt(step.strain * step.gauge_length)}")
            else:
                w(f"GRIP_MOVE, {d + 1}, {d + 1}")
        for s in pulled_sets + fixed_sets:
            w(f"*NODE PRINT, NSET={s}, TOTALS=ONLY")
            w("RF")
        if step.field_output:
            w("*NODE FILE")
            w("U")
        w("*END STEP")

    elif isinstance(step, PeriodicStep):
        assert cell is not None
        load = step.load
        fixed_sets, pulled_sets = ("PBC_FIX",), ("PBC_X1", "PBC_Y1")
        inc0, period, inc_min, inc_max = step.increment or step.default_increment()
        w(f"*STEP, NLGEOM, INC={int(step.max_increments)}")
        w("*STATIC")
        w(f"{_fmt(inc0)}, {_fmt(period)}, {_fmt(inc_min)}, {_fmt(inc_max)}")
        w("*BOUNDARY")
        w("PBC_FIX, 1, 3")
        for (name, dof), value in step.prescribed(cell.periods).items():
            w(f"{name}, {dof}, {dof}" + (f", {_fmt(value)}" if value else ""))
        for name in REFERENCE_SETS:
            w(f"*NODE PRINT, NSET={name}")
            w("U")
        for name in ("PBC_X1", "PBC_Y1", "PBC_FIX") + (("PBC_FOLLOW",) if anchors.size else ()):
            w(f"*NODE PRINT, NSET={name}, TOTALS=ONLY")
            w("RF")
        if step.field_output:
            w("*NODE FILE")
            w("U")
        w("*END STEP")

    text = "\n".join(out) + "\n"
    target_path = Path(path)
    try:
        target_path.parent.mkdir(parents=True, exist_ok=True)
        write_text(target_path, text)
    except OSError as exc:
        raise MeshError(f"deck: cannot write {target_path}: {exc}") from exc
    return DeckSummary(
        path=target_path,
        element_type=et,
        n_nodes=mesh.n_nodes,
        n_elements=n_elem,
        contact_pairs=tuple(pairs),
        surface_faces=surface_faces,
        fixed_sets=fixed_sets,
        pulled_sets=pulled_sets,
        contact_stiffness=float(K),
        stick_slope=float(lam),
        load=load,
        grip_nodes=(int(grips[0].size), int(grips[1].size)) if grips is not None else (0, 0),
        n_orientations=n_orient,
        step=step,
        periodic_nodes=periodic_nodes,
    )

"""``strain-xx``, ``strain-yy``, ``strain-xy``: a macroscopic strain of a periodic cell through its reference nodes."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ..._types import FloatArray
from ...errors import ParameterError
from ...geometry.periodic import Periods
from ...loads import LoadName
from ..calculix import parse_dat_displacements
from ..curve import CurveReading, ForceStrainCurve, curve_from_increments
from ..inp import NodePrint, boundary_line, step_lines
from ..meshes import SolidMesh
from ..options import MeshOptions
from ..periodic_bc import REFERENCE_SETS
from .base import DeckContext, FabricExtent, LoadCase, StepPlan

if TYPE_CHECKING:
    from ..calculix import CalculixResult

__all__ = ["LOST_CONTACT_STRAIN", "PeriodicStep", "sane_part"]

#: A free macroscopic strain beyond this many times the applied one means the yarns passed through one
#: another (a free direction has no stiffness until contacts close, and a Newton step can jump across
#: a whole loop); the run is then stopped there (measured: 0.44 S for jersey's lateral contraction,
#: 74 S after such a jump).
LOST_CONTACT_STRAIN = 10.0

#: Per load: the prescribed reference degrees of freedom, (set, dof 1..3) -> the multiple of S times the period.
_PRESCRIBED: dict[LoadName, dict[tuple[str, int], tuple[float, str]]] = {
    LoadName.STRAIN_XX: {("REF_X", 1): (1.0, "x"), ("REF_X", 2): (0.0, "x"), ("REF_X", 3): (0.0, "x"),
                         ("REF_Y", 3): (0.0, "y")},
    LoadName.STRAIN_YY: {("REF_Y", 2): (1.0, "y"), ("REF_Y", 3): (0.0, "y"), ("REF_X", 2): (0.0, "x"),
                         ("REF_X", 3): (0.0, "x")},
    LoadName.STRAIN_XY: {("REF_X", 1): (0.0, "x"), ("REF_X", 2): (0.0, "x"), ("REF_X", 3): (0.0, "x"),
                         ("REF_Y", 1): (1.0, "y"), ("REF_Y", 2): (0.0, "y"), ("REF_Y", 3): (0.0, "y")},
}  # fmt: skip
#: Per load: the dependent set and force axis of the stress, and the period it is divided by.
_STRESS = {
    LoadName.STRAIN_XX: ("PBC_X1", 0, "y"),
    LoadName.STRAIN_YY: ("PBC_Y1", 1, "x"),
    LoadName.STRAIN_XY: ("PBC_Y1", 0, "x"),
}
#: Per load: the (dependent set, axis) of the free reference degrees of freedom, whose force must vanish.
_FREE_FORCES: dict[LoadName, tuple[tuple[str, int], ...]] = {
    LoadName.STRAIN_XX: (("PBC_Y1", 0), ("PBC_Y1", 1)),
    LoadName.STRAIN_YY: (("PBC_X1", 0), ("PBC_Y1", 0)),
    LoadName.STRAIN_XY: (),
}
#: Per load: the free macroscopic strains, each (reference node, displacement axis, name, the period it is over).
_FREE_STRAINS: dict[LoadName, tuple[tuple[str, int, str, str], ...]] = {
    LoadName.STRAIN_XX: (("REF_Y", 1, "yy", "y"), ("REF_Y", 0, "xy", "y")),
    LoadName.STRAIN_YY: (("REF_X", 0, "xx", "x"), ("REF_Y", 0, "xy", "y")),
    LoadName.STRAIN_XY: (),
}


@dataclass(frozen=True)
class PeriodicStep(LoadCase):
    """A macroscopic strain applied to a periodic cell through its two reference nodes (NLGEOM).

    Every node pair on opposite faces obeys u(x + L) - u(x) = u_ref
    (``*EQUATION``, :mod:`knitcad.fea.periodic_bc`), ``REF_X`` for the pairs
    across X (L = (px, 0, 0)), ``REF_Y`` across Y; u_ref is then the
    macroscopic displacement gradient times the period vector: ``REF_X`` =
    (H_xx, H_yx, H_zx) px, ``REF_Y`` = (H_xy, H_yy, H_zy) py. What each load
    case prescribes (all others free, i.e. their macroscopic stress is zero):

    - ``strain-xx``: REF_X u1 = S px, u2 = 0 (no rigid rotation about Z),
      u3 = 0, REF_Y u3 = 0 (no rigid tilt); free REF_Y u1 (shear) and u2
      (lateral contraction): uniaxial stress along X.
    - ``strain-yy``: REF_Y u2 = S py, u3 = 0, REF_X u2 = 0, u3 = 0; free
      REF_X u1 (lateral contraction) and REF_Y u1 (shear): uniaxial stress along Y.
    - ``strain-xy``: simple shear H_xy = S: REF_Y u1 = S py, every other
      reference degree of freedom 0.

    Out of the plane the periodic cell is free (it has no period there); one node
    (``PBC_FIX``) is fixed in x, y, z against rigid translation. The
    reference nodes' displacements and the total reactions of the dependent,
    fixed and follower node sets are printed per increment.

    Attributes
    ----------
    load : LoadName
        STRAIN_XX, STRAIN_YY or STRAIN_XY (or its name).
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
        :data:`~knitcad.fea.periodic_bc.PERIODIC_SPRING` E R.
    """

    names: ClassVar[tuple[LoadName, ...]] = (LoadName.STRAIN_XX, LoadName.STRAIN_YY, LoadName.STRAIN_XY)
    kind: ClassVar[str] = "a periodic step"

    load: LoadName
    strain: float
    increment: tuple[float, float, float, float] | None = None
    max_increments: int = 1000
    field_output: bool = True
    spring_stiffness: float | None = None

    def __post_init__(self) -> None:
        self._check_name()
        if not (math.isfinite(self.strain) and self.strain > 0):
            raise ParameterError(f"strain must be a positive number, got {self.strain!r}")

    @classmethod
    def from_options(cls, load: LoadName, options: MeshOptions, fabric: FabricExtent) -> PeriodicStep:
        """To the macroscopic strain ``options.strain``."""
        return cls(load=load, strain=options.strain, increment=options.increment)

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
        :data:`LOST_CONTACT_STRAIN`). Pass ``increment`` for a periodic cell of several courses.
        """
        return (0.05, 1.0, 1e-7, 0.1)

    @property
    def component(self) -> str:
        """The strain component: ``xx``, ``yy`` or ``xy``."""
        return self.load.value.split("-")[1]

    def prescribed(self, periods: Periods) -> dict[tuple[str, int], float]:
        """The prescribed reference degrees of freedom: ``(set, dof 1..3) -> displacement`` (mm)."""
        length = {"x": periods.x, "y": periods.y}
        return {key: factor * self.strain * length[p] for key, (factor, p) in _PRESCRIBED[self.load].items()}

    @property
    def stress_component(self) -> tuple[str, int, str]:
        """Which reaction gives the macroscopic stress: (node set, force axis 0..2, the period it is divided by).

        The reaction conjugate to a reference node's displacement is the sum
        of the constraint forces of its equations, which is the total force
        of the dependent nodes (``PBC_X1``, ``PBC_Y1``): CalculiX 2.20 prints
        zero for a reference node that belongs to no element. N_xx =
        F(PBC_X1)_x / py, N_yy = F(PBC_Y1)_y / px, N_xy = F(PBC_Y1)_x / px.
        """
        return _STRESS[self.load]

    @property
    def free_components(self) -> tuple[tuple[str, int], ...]:
        """The (dependent set, axis) whose total force must vanish: those of the free reference degrees of freedom."""
        return _FREE_FORCES[self.load]

    def plan(self, deck: DeckContext) -> StepPlan:
        """The fixed node and the prescribed reference freedoms; prints of the reference nodes and dependent sets."""
        pbc = deck.periodic
        assert pbc is not None  # check() refused a free-edge mesh
        prescribed = self.prescribed(pbc.pairs.periods)
        boundary = [boundary_line("PBC_FIX", 1, 3)]
        boundary += [
            boundary_line(name, dof, dof, value if value else None) for (name, dof), value in prescribed.items()
        ]
        prints = [NodePrint(name, "U", totals=False) for name in REFERENCE_SETS]
        prints += [NodePrint(name) for name in pbc.print_sets]
        step = step_lines(
            nlgeom=True,
            max_increments=self.max_increments,
            increment=self.increment or self.default_increment(),
            boundary=boundary,
            prints=prints,
            node_file="U" if self.field_output else None,
        )
        return StepPlan(
            step=step,
            follower_stiffness=self.spring_stiffness,
            fixed_sets=("PBC_FIX",),
            pulled_sets=("PBC_X1", "PBC_Y1"),
            report={"strain": self.strain, "prescribed": {f"{k[0]}.u{k[1]}": v for k, v in prescribed.items()}},
        )

    # -- after a run ------------------------------------------------------------
    @property
    def csv_header(self) -> str:
        """The reference node's reaction and the macroscopic stress."""
        return "strain,reaction_force_N,stress_N_per_mm"

    @property
    def plot_labels(self) -> tuple[str, str, str]:
        """Macroscopic strain, the reaction, the macroscopic stress (of this load's component)."""
        c = self.component
        return (f"macroscopic strain {c} (%)", "reference-node reaction (N)", f"macroscopic stress N_{c} (N/mm)")

    def plot_title(self, title: str, element_type: str) -> str:
        """The fabric, "periodic cell", the load and the element type."""
        return f"{title}, periodic cell: {self.load.value}, {element_type}"

    def read_curve(self, result: CalculixResult, mesh: SolidMesh) -> CurveReading:
        """The macroscopic stress-strain curve, cut where a free strain shows the yarns passed through one another.

        The stress is a reference node's reaction force over the periodic cell's edge
        length across it (N/mm, per unit width of fabric), the reaction being
        the total constraint force of its equations (:attr:`stress_component`).
        ``balance`` is the largest of the fixed node's reaction and the forces
        of the free reference directions over the largest stress force (0 in
        equilibrium, as it must be). The free macroscopic strains are read
        from the reference nodes' displacements (``*NODE PRINT`` U). A free
        strain beyond :data:`LOST_CONTACT_STRAIN` times the applied one ends
        the curve before it, and :attr:`CurveReading.stopped` says why.
        """
        periodic = getattr(mesh, "periodic", None)
        if periodic is None:
            raise ParameterError(f"the {self.load.value} curve needs a periodic cell's mesh")
        curve, lost = sane_part(self.curve(result, periodic.periods), self.strain)
        if lost is None:
            return CurveReading(curve)
        return CurveReading(
            curve,
            f"the free macroscopic strain {lost[0]} reached {lost[1]:.3g} at strain {lost[2]:.4g} (more than "
            f"{LOST_CONTACT_STRAIN:g} times the applied one): the yarns passed through one another, contact was "
            "lost; curve.csv holds the increments before; try smaller increments",
        )

    def curve(self, result: CalculixResult, periods: Periods) -> ForceStrainCurve:
        """The whole curve of :meth:`read_curve` (not cut), for a periodic cell of ``periods``."""
        ref, axis, across_name = self.stress_component
        across = periods.y if across_name == "y" else periods.x
        hist = result.history
        if ref in hist:
            t, f = hist[ref]
            # What must vanish: the fixed node's reaction and the forces of the free reference directions.
            rest = [np.linalg.norm(hist[k][1], axis=1) for k in ("PBC_FIX", "PBC_FOLLOW") if k in hist]
            rest += [np.abs(hist[name][1][:, a]) for name, a in self.free_components if name in hist]
            n = min([len(t), *(len(r) for r in rest)])
            # CalculiX may close a step with a vanishing increment (1e-6 of the step) at the same printed time:
            # keep the last point of each time.
            last = np.flatnonzero(np.r_[np.diff(t[:n]) > 1e-9 * max(1.0, float(t[:n].max(initial=0.0))), True])
            t, fm = t[last], f[last, axis]
            ff = np.max([r[last] for r in rest], axis=0) if rest else np.zeros(last.size)
        else:
            t = fm = ff = np.zeros(0)
            last = np.zeros(0, dtype=np.int64)
        free: dict[str, FloatArray] = {}
        disp = parse_dat_displacements(result.dat_path.read_text(errors="replace")) if result.dat_path.is_file() else {}
        length = {"x": periods.x, "y": periods.y}
        for name, comp, label, p in _FREE_STRAINS[self.load]:
            if name in disp and last.size and (disp[name][1].shape[0] > last.max()):
                u = disp[name][1][last, comp] / length[p]
                free[label] = np.concatenate([[0.0], u])
        return curve_from_increments(t, fm, ff, self.strain, across, self.load.value, free)

    def run_lines(self, result: CalculixResult, curve: ForceStrainCurve | None) -> list[str]:
        """The macroscopic strain reached, the stress and the initial tangent stiffness."""
        if curve is None:
            return super().run_lines(result, curve)
        c = self.component
        k0 = curve.initial_stiffness
        return [
            f"  CalculiX: macroscopic strain {c} {curve.strain_reached:.4g} reached in {len(result.increments)} "
            f"increments, {result.wall_time:.1f} s; stress N_{c} {curve.force_per_width[-1]:.5g} N/mm, initial "
            f"tangent stiffness {'n/a' if k0 is None else f'{k0:.5g}'} N/mm"
        ]


def sane_part(curve: ForceStrainCurve, strain: float) -> tuple[ForceStrainCurve, tuple[str, float, float] | None]:
    """The curve up to the first point whose free strain exceeds LOST_CONTACT_STRAIN times ``strain``, and that point.

    Returns the curve itself and None when no free strain jumps; else the
    points before the jump and (free strain's name, its value, the strain there).
    """
    bad = [
        (int(np.argmax(np.abs(v) > LOST_CONTACT_STRAIN * strain)), k, v)
        for k, v in curve.free_strains.items()
        if np.any(np.abs(v) > LOST_CONTACT_STRAIN * strain)
    ]
    if not bad:
        return curve, None
    i, name, values = min(bad, key=lambda b: b[0])
    return curve.until(i), (name, float(values[i]), float(curve.strain[i]))

"""``tension-course`` and ``tension-wale``: a nonlinear (NLGEOM) tension test of the fabric between two clamps."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np

from ...errors import MeshError, ParameterError
from ...loads import LoadName
from ..curve import CurveReading, ForceStrainCurve, curve_from_increments
from ..inp import NodePrint, boundary_line, id_lines, step_lines
from ..meshes import SolidMesh
from ..options import MeshOptions
from .base import DeckContext, FabricExtent, LoadCase, StepPlan, cap_nodes

if TYPE_CHECKING:
    from ..calculix import CalculixResult

__all__ = ["TensionStep"]


@dataclass(frozen=True)
class TensionStep(LoadCase):
    """A nonlinear (NLGEOM) tension test of the fabric between two clamps.

    ``tension-course`` pulls along X (the courses): every node with
    x < ``grip`` is fixed and every node with x > ``width`` - ``grip`` is moved
    by ``strain * width`` in +X, both grips held in Y and Z. ``tension-wale``
    pulls along Y: the bottom course's nodes below its own mid-height are
    fixed and the top course's nodes above its mid-height moved by
    ``strain * height`` in +Y, held in X and Z. One ``*STEP, NLGEOM`` with
    automatic increments; every node of the fixed grip (``GRIP_FIX``) held,
    every node of the moving grip (``GRIP_MOVE``) moved along the load and
    held across it; their total reactions printed per increment. Contact
    surfaces leave out the faces inside a grip.

    Attributes
    ----------
    load : LoadName
        TENSION_COURSE or TENSION_WALE (or its name).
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

    names: ClassVar[tuple[LoadName, ...]] = (LoadName.TENSION_COURSE, LoadName.TENSION_WALE)
    kind: ClassVar[str] = "a tension step"

    load: LoadName
    strain: float
    width: float
    height: float
    grip: float
    increment: tuple[float, float, float, float] | None = None
    max_increments: int = 1000
    field_output: bool = True
    spring_stiffness: float | None = None

    def __post_init__(self) -> None:
        self._check_name()
        for name in ("strain", "width", "height", "grip"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{name} must be a positive number, got {v!r}")

    @classmethod
    def from_options(cls, load: LoadName, options: MeshOptions, fabric: FabricExtent) -> TensionStep:
        """To ``options.strain`` between clamps W / 2 deep, the fabric n W wide and m C high."""
        return cls(
            load=load,
            strain=options.strain,
            width=fabric.width,
            height=fabric.height,
            grip=fabric.params.wale_spacing / 2,
            increment=options.increment,
        )

    def default_increment(self) -> tuple[float, float, float, float]:
        """The measured increment control: (0.05, 1, 1e-5, 0.1).

        The first increment is 0.02 of the step from S = 5 % on (about 0.1 %
        strain, before contact has engaged), and wale tension is capped at 0.05
        per increment: with 0.1 the pulled loops slide too far within one
        increment, whose contact pairing is frozen, and the force overshoots by
        about 8 %.
        """
        inc0 = 0.02 if self.strain >= 0.05 - 1e-12 else 0.05
        inc_max = 0.05 if self.load is LoadName.TENSION_WALE else 0.1
        return (min(inc0, inc_max), 1.0, 1e-5, inc_max)

    @property
    def gauge_length(self) -> float:
        """Length the strain refers to: the width for course tension, the height for wale tension (mm)."""
        return self.width if self.load is LoadName.TENSION_COURSE else self.height

    @property
    def across(self) -> float:
        """The fabric's extent across the load (m C for course tension, n W for wale), mm."""
        return self.height if self.load is LoadName.TENSION_COURSE else self.width

    @property
    def axis(self) -> int:
        """0 (X) for course tension, 1 (Y) for wale tension."""
        return 0 if self.load is LoadName.TENSION_COURSE else 1

    def grips(self, mesh: SolidMesh) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
        """0-based node ids of the fixed and the moving grip, and the courses they hold.

        Raises
        ------
        MeshError
            A grip holds no node, or the two overlap.
        """
        x = mesh.nodes
        if self.load is LoadName.TENSION_COURSE:
            fixed = np.flatnonzero(x[:, 0] < self.grip)
            moving = np.flatnonzero(x[:, 0] > self.width - self.grip)
            held = tuple(range(len(mesh.courses)))
        else:
            bottom, top = 0, len(mesh.courses) - 1
            sets = []
            for k, below in ((bottom, True), (top, False)):
                nodes = np.unique(mesh.courses[k].elements)
                y = x[nodes, 1]
                mid = 0.5 * (y.min() + y.max())
                sets.append(nodes[y < mid] if below else nodes[y > mid])
            fixed, moving = sets
            held = (bottom, top)
        if fixed.size == 0 or moving.size == 0:
            raise MeshError(
                f"deck: the {self.load.value} grips hold no nodes (fixed {fixed.size}, moving {moving.size}); "
                "the mesh does not span the fabric"
            )
        if np.intersect1d(fixed, moving).size:
            raise MeshError(
                f"deck: the two {self.load.value} grips overlap; the fabric is too small for grips of {self.grip:g} mm"
            )
        return fixed, moving, held

    def plan(self, deck: DeckContext) -> StepPlan:
        """The grips' node sets, springs on the courses no grip holds, and the NLGEOM step."""
        mesh = deck.mesh
        fixed, moving, held = self.grips(mesh)
        free = [k for k in range(len(mesh.courses)) if k not in held]
        springs = None
        if free:
            ks = (
                self.spring_stiffness if self.spring_stiffness is not None else 1e-7 * deck.youngs_modulus * deck.radius
            )
            springs = (cap_nodes(mesh, free), ks)
        boundary = [boundary_line("GRIP_FIX", 1, 3)]
        for d in range(3):
            value = self.strain * self.gauge_length if d == self.axis else None
            boundary.append(boundary_line("GRIP_MOVE", d + 1, d + 1, value))
        step = step_lines(
            nlgeom=True,
            max_increments=self.max_increments,
            increment=self.increment or self.default_increment(),
            boundary=boundary,
            prints=[NodePrint("GRIP_MOVE"), NodePrint("GRIP_FIX")],
            node_file="U" if self.field_output else None,
        )
        return StepPlan(
            step=step,
            node_sets=["*NSET, NSET=GRIP_FIX", *id_lines(fixed + 1), "*NSET, NSET=GRIP_MOVE", *id_lines(moving + 1)],
            contact_exclude=np.union1d(fixed, moving),
            springs=springs,
            fixed_sets=("GRIP_FIX",),
            pulled_sets=("GRIP_MOVE",),
            grip_nodes=(int(fixed.size), int(moving.size)),
            report={"strain": self.strain, "grip_nodes": [int(fixed.size), int(moving.size)]},
        )

    def read_curve(self, result: CalculixResult, mesh: SolidMesh) -> CurveReading:
        """The grip force along the load over the nominal strain (the sets ``GRIP_MOVE`` and ``GRIP_FIX``).

        Only converged increments are used (a run stopped early gives the
        curve up to there); ``balance`` is |F_move + F_fix| along the load
        over the largest |F_move|.
        """
        return CurveReading(self.curve(result))

    def curve(self, result: CalculixResult) -> ForceStrainCurve:
        """The curve of :meth:`read_curve`: (0, 0) and one point per converged increment."""
        axis = self.axis
        hist = result.history
        if "GRIP_MOVE" in hist:
            t, f = hist["GRIP_MOVE"]
            fx = hist.get("GRIP_FIX", (t, np.zeros_like(f)))[1]
            n = min(len(t), len(fx))
            t, fm, ff = t[:n], f[:n, axis], fx[:n, axis]
        else:
            t = fm = ff = np.zeros(0)
        return curve_from_increments(t, fm, np.abs(fm + ff), self.strain, self.across, self.load.value)

    def run_lines(self, result: CalculixResult, curve: ForceStrainCurve | None) -> list[str]:
        """The strain reached, the increments, and the final grip force."""
        if curve is None:
            return super().run_lines(result, curve)
        return [
            f"  CalculiX: strain {curve.strain_reached:.4g} reached in {len(result.increments)} increments, "
            f"{result.wall_time:.1f} s; grip force {curve.force[-1]:.5g} N ({curve.force_per_width[-1]:.5g} N/mm)"
        ]

"""``small``: one small-displacement static step, one course fixed and another pulled in +Y."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from ...errors import ParameterError
from ...loads import LoadName
from ..inp import NodePrint, boundary_line, step_lines
from ..options import MeshOptions
from .base import DeckContext, FabricExtent, LoadCase, StepPlan, cap_nodes

__all__ = ["SmallStep"]


@dataclass(frozen=True)
class SmallStep(LoadCase):
    """One small-displacement static step (no NLGEOM): fix one course, pull another in +Y.

    ``fixed_course`` (default 0, the bottom course) has both end caps fixed in
    x, y, z; ``pulled_course`` (default: the top course) has its end caps
    held in x and z and displaced by ``displacement`` (mm) in +Y. Courses
    other than these two are held only by contact: unless ``stabilize`` is
    off, each of their end-cap nodes gets a grounded ``SPRING1`` in x, y and z
    of stiffness ``spring_stiffness`` (default 1e-7 E h per node, h the
    element size), which removes their rigid-body modes while the designed
    gaps are still open and carries a negligible force. The total reactions
    of both courses' end caps are printed per increment.

    Attributes
    ----------
    displacement : float
        The pull (mm).
    fixed_course, pulled_course : int or str
        By index or name (pulled: default the top course).
    increment : (4,) float
        ``*STATIC`` initial, period, minimum, maximum.
    max_increments : int
        ``INC=`` of the step.
    stabilize : bool
        Springs on the courses held only by contact.
    spring_stiffness : float, optional
        Their stiffness per node (N/mm).
    field_output : bool
        Write U, RF and S to the .frd file every increment.
    """

    names: ClassVar[tuple[LoadName, ...]] = (LoadName.SMALL,)
    kind: ClassVar[str] = "a small step"

    displacement: float = 0.05
    fixed_course: int | str = 0
    pulled_course: int | str | None = None
    increment: tuple[float, float, float, float] = (0.1, 1.0, 1e-5, 0.25)
    max_increments: int = 200
    stabilize: bool = True
    spring_stiffness: float | None = None
    field_output: bool = True
    load: LoadName = field(default=LoadName.SMALL, init=False)

    @classmethod
    def from_options(cls, load: LoadName, options: MeshOptions, fabric: FabricExtent) -> SmallStep:
        """The pull ``options.displacement``, default R / 4."""
        R = fabric.params.yarn_radius
        return cls(displacement=options.displacement if options.displacement is not None else R / 4)

    def plan(self, deck: DeckContext) -> StepPlan:
        """End caps of the fixed and the pulled course in the step; springs on the others."""
        mesh = deck.mesh
        n_c = len(mesh.courses)
        fi = mesh.course_index(self.fixed_course)
        pi = mesh.course_index(self.pulled_course if self.pulled_course is not None else n_c - 1)
        if fi == pi:
            raise ParameterError("the fixed and the pulled course must differ")
        fixed_sets = tuple(f"{deck.labels[fi]}_END{k}" for k in range(2))
        pulled_sets = tuple(f"{deck.labels[pi]}_END{k}" for k in range(2))
        free = [k for k in range(n_c) if k not in (fi, pi)]
        springs = None
        if free and self.stabilize:
            ks = (
                self.spring_stiffness
                if self.spring_stiffness is not None
                else 1e-7 * deck.youngs_modulus * mesh.element_size
            )
            springs = (cap_nodes(mesh, free), ks)
        boundary = [boundary_line(s, 1, 3) for s in fixed_sets]
        for s in pulled_sets:
            boundary += [boundary_line(s, 1, 1), boundary_line(s, 3, 3), boundary_line(s, 2, 2, self.displacement)]
        step = step_lines(
            nlgeom=False,
            max_increments=self.max_increments,
            increment=self.increment,
            boundary=boundary,
            prints=[NodePrint(s) for s in fixed_sets + pulled_sets],
            node_file="U, RF" if self.field_output else None,
            element_file="S" if self.field_output else None,
        )
        return StepPlan(step=step, springs=springs, fixed_sets=fixed_sets, pulled_sets=pulled_sets)

"""What every load case of the deck is: :class:`LoadCase`, and what it gives the writer (:class:`StepPlan`).

A load case owns everything that depends on the load: which fabric it needs
(:func:`knitcad.loads.check_load`), its node sets and springs, the lines of
its ``*STEP`` (written in the one frame, :func:`knitcad.fea.inp.step_lines`),
what report.json and the command line say of it, and how its curve is read
from CalculiX's output. The deck writer (:func:`knitcad.fea.deck.write_inp`)
and the pipeline ask it; they never branch on the load.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from ...errors import ParameterError
from ...loads import LoadName, check_load
from ..meshes import SolidMesh

if TYPE_CHECKING:
    from ...params import FabricParams
    from ..calculix import CalculixResult
    from ..curve import CurveReading, ForceStrainCurve
    from ..options import MeshOptions
    from ..periodic_bc import PeriodicConstraints

__all__ = ["DeckContext", "FabricExtent", "LoadCase", "StepPlan", "cap_nodes"]


@dataclass(frozen=True)
class FabricExtent:
    """The fabric a load case is built for: its parameters and its size in stitches (n wales, m courses)."""

    params: FabricParams
    n_wales: int
    n_courses: int

    @property
    def width(self) -> float:
        """The width n W (mm)."""
        return self.n_wales * self.params.wale_spacing

    @property
    def height(self) -> float:
        """The height m C (mm)."""
        return self.n_courses * self.params.course_spacing


@dataclass(frozen=True, eq=False)
class DeckContext:
    """What a load case sees of the deck being written.

    Attributes
    ----------
    mesh : TetMesh or HexMesh
    labels : tuple of str
        Each course's element set (``COURSE_00``...); its end caps are ``<label>_END0`` / ``_END1``.
    youngs_modulus : float
        The material's (axial) modulus, MPa: spring defaults scale with it.
    radius : float
        The mean yarn radius R (mm).
    periodic : PeriodicConstraints, optional
        A periodic cell's constraints (None: a free-edge fabric).
    """

    mesh: SolidMesh
    labels: tuple[str, ...]
    youngs_modulus: float
    radius: float
    periodic: PeriodicConstraints | None = None


@dataclass(frozen=True, eq=False)
class StepPlan:
    """What a load case adds to the deck, and what the deck summary says of it.

    Attributes
    ----------
    step : list of str
        The ``*STEP`` ... ``*END STEP`` lines (empty: the model only).
    node_sets : list of str
        ``*NSET`` lines written after the courses' end caps (e.g. the grips).
    contact_exclude : (p,) int, optional
        Nodes (0-based) of the grips: a face with all its nodes in them is no contact face.
    springs : ((s,) int, float), optional
        Grounded springs in x, y, z: their nodes (0-based) and stiffness (N/mm).
    follower_stiffness : float, optional
        A periodic cell: the floating courses' springs (None: the default of
        :data:`~knitcad.fea.periodic_bc.PERIODIC_SPRING`).
    fixed_sets, pulled_sets : tuple of str
        The node sets whose reactions the step prints: held, and moved.
    grip_nodes : (int, int)
        Nodes in the fixed and the moving grip (0, 0 without grips).
    report : dict
        The load case's items of report.json's ``mesh`` section.
    """

    step: list[str] = field(default_factory=list)
    node_sets: list[str] = field(default_factory=list)
    contact_exclude: np.ndarray | None = None
    springs: tuple[np.ndarray, float] | None = None
    follower_stiffness: float | None = None
    fixed_sets: tuple[str, ...] = ()
    pulled_sets: tuple[str, ...] = ()
    grip_nodes: tuple[int, int] = (0, 0)
    report: dict[str, Any] = field(default_factory=dict)


def cap_nodes(mesh: SolidMesh, courses: Iterable[int]) -> np.ndarray:
    """Sorted node indices (0-based) of both end caps of the given courses."""
    caps = [np.union1d(*mesh.courses[k].cap_nodes) for k in courses]
    return np.unique(np.concatenate(caps)) if caps else np.zeros(0, dtype=np.int64)


class LoadCase(ABC):
    """A load case of the deck: one subclass per kind, each a frozen dataclass with a ``load`` field.

    Subclasses set :attr:`names` (the loads they take), and implement
    :meth:`from_options` and :meth:`plan`; the rest has defaults: no curve,
    the solver's increments and reaction forces as the run's summary.
    """

    #: The loads this class takes.
    names: ClassVar[tuple[LoadName, ...]]
    #: What the class is, for messages ("a tension step").
    kind: ClassVar[str]
    #: The load (one of :attr:`names`).
    load: LoadName

    def _check_name(self) -> None:
        """Take a load given by its name, and refuse one this class does not take (for ``__post_init__``)."""
        try:
            object.__setattr__(self, "load", LoadName(self.load))
        except ValueError:
            pass
        if self.load not in self.names:
            given = self.load.value if isinstance(self.load, LoadName) else self.load
            names = [n.value for n in self.names]
            either = f"{', '.join(names[:-1])} or {names[-1]}" if len(names) > 1 else names[0]
            raise ParameterError(f"{self.kind} needs {either}, got {given!r}")

    @classmethod
    @abstractmethod
    def from_options(cls, load: LoadName, options: MeshOptions, fabric: FabricExtent) -> LoadCase:
        """The load case ``load`` of ``options`` for ``fabric`` (defaults filled in)."""

    def check(self, periodic: bool) -> None:
        """Refuse a mesh of the wrong kind (``periodic``: a periodic cell's); raises ParameterError."""
        check_load(self.load, periodic, flags=False)

    @abstractmethod
    def plan(self, deck: DeckContext) -> StepPlan:
        """The node sets, springs and step lines of this load on ``deck``.

        Raises
        ------
        MeshError
            The load cannot be applied to this mesh (e.g. a grip holds no node).
        ParameterError
            A course named by the load case is not in the mesh.
        """

    # -- after a CalculiX run -------------------------------------------------
    def read_curve(self, result: CalculixResult, mesh: SolidMesh) -> CurveReading | None:
        """The run's force-strain curve (None: this load has none)."""
        return None

    @property
    def csv_header(self) -> str:
        """The three columns of ``curve.csv`` (units in the names)."""
        return "strain,force_N,force_per_width_N_per_mm"

    @property
    def plot_labels(self) -> tuple[str, str, str]:
        """``curve.png``'s axes: the x axis, the left and the right axis."""
        return ("nominal strain (%)", "grip force (N)", "force per unit width (N/mm)")

    def plot_title(self, title: str, element_type: str) -> str:
        """``curve.png``'s title: the fabric, the load and the element type."""
        return f"{title}: {self.load.value}, {element_type}"

    def run_lines(self, result: CalculixResult, curve: ForceStrainCurve | None) -> list[str]:
        """What ``knitcad mesh`` prints of the solver run."""
        lines = [f"  CalculiX: {len(result.increments)} increments, {result.wall_time:.1f} s"]
        for k, v in result.reaction_forces.items():
            lines.append(f"  reaction force {k}: ({', '.join(f'{x:.5g}' for x in v)})")
        return lines

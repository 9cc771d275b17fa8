"""What a stretch returns: every converged state's record, the saved states, the result (and a stopped run's error)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._types import FloatArray
from ..errors import KnitcadError
from ..geometry.periodic import Periods
from ..knit.assembly import FabricCentrelines
from .cell import L1X, L2Y
from .loads import GripLoad, LoadCase, grip_load, load_case
from .material import RodMaterial
from .options import StretchOptions

__all__ = ["RodState", "StepRecord", "StretchResult", "StretchStopped"]


class StretchStopped(KnitcadError):
    """A stretch stopped before its strain: ``result`` holds the curve so far."""

    def __init__(self, message: str, result: StretchResult) -> None:
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class StepRecord:
    """One converged state of the path.

    Attributes
    ----------
    strain : float
        The nominal strain (0 at rest).
    stress : float
        N/mm per unit width (the load's component; 0 for ``free``).
    free_strains : dict of str to float
        A periodic cell: the lattice's free macroscopic strains; a fabric with edges: its
        lateral strain (``yy`` for course tension, measured at mid-width; ``xx`` for wale
        tension, measured at mid-height).
    energy : float
        E*, N mm.
    residual : float
        Largest force on a free unknown, N.
    limit : float
        The tolerance it was held to, N.
    iterations : int
        Newton iterations.
    max_compression : float
        Largest contact compression, in R.
    contacts : int
        Contact patches.
    move : float
        Largest control-point motion beyond the affine one, in R.
    halvings : int
        How often this step was halved.
    snap : bool
        Taken at the smallest step with a motion above R / 4.
    terms : dict of str to float
        The energy's terms, N mm.
    measures : dict of str to float
        A fabric with edges: ``force_N`` (the moving grip's reaction along the pull),
        ``fixed_grip_N`` (the fixed grip's), ``curl_mm`` and ``z_range_mm`` (see
        :mod:`knitcad.rod.edges`). Empty for a periodic cell.
    """

    strain: float
    stress: float
    free_strains: dict[str, float]
    energy: float
    residual: float
    limit: float
    iterations: int
    max_compression: float
    contacts: int
    move: float
    halvings: int
    snap: bool
    terms: dict[str, float]
    measures: dict[str, float] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        """For report.json."""
        out: dict[str, object] = {
            "strain": self.strain,
            "stress_N_per_mm": self.stress,
            "free_strains": dict(self.free_strains),
            "energy_N_mm": self.energy,
            "residual_N": self.residual,
            "tolerance_N": self.limit,
            "iterations": self.iterations,
            "max_compression_R": self.max_compression,
            "contacts": self.contacts,
            "max_move_R": self.move,
            "halvings": self.halvings,
            "snap": self.snap,
            "energy_terms_N_mm": dict(self.terms),
        }
        out.update(self.measures)
        return out


@dataclass(frozen=True)
class RodState:
    """A state of the fabric: its centrelines (and the lattice of a periodic cell).

    Attributes
    ----------
    strain : float
        Nominal strain.
    centrelines : FabricCentrelines
        The courses (a periodic cell: ``periods`` x = L1x, y = L2y).
    lattice : (4,) float or None
        L1x, L1y, L2x, L2y, mm; None for a fabric with edges.
    """

    strain: float
    centrelines: FabricCentrelines
    lattice: FloatArray | None

    @property
    def lattice_dict(self) -> dict[str, list[float]]:
        """P1 and P2 for the JSON files."""
        lat = self.lattice
        if lat is None:
            raise ValueError("a fabric with edges has no lattice")
        return {"p1": [float(lat[0]), float(lat[1]), 0.0], "p2": [float(lat[2]), float(lat[3]), 0.0]}


@dataclass(frozen=True)
class StretchResult:
    """What a stretch found.

    Attributes
    ----------
    options : StretchOptions
        What was asked.
    material : RodMaterial
        E, nu, R and the section's stiffnesses.
    records : tuple of StepRecord
        Every converged state from strain 0 on.
    states : tuple of RodState
        The saved states (each ``save_at`` strain reached) and the last.
    rest : RodState
        The state at strain 0 (the relaxed cell, or the built one for ``as-built``).
    built_lattice : (4,) float or None
        The built cell's lattice (None with edges).
    relaxation : tuple of StepRecord
        The straightening homotopy's states (``straight``), strain column = the homotopy parameter.
    stop_reason : str
        Why the run ended.
    completed : bool
        Whether it reached its strain (or, for ``free``, the rest state).
    seconds : dict of str to float
        Timings.
    snaps : tuple of float
        Strains where a snap was taken.
    n_unknowns : int
        Unknowns of the problem (free ones).
    samples_per_segment : int
        Contact samples per segment.
    gauge_length, width : float or None
        A fabric with edges: the length the strain refers to (n W_0 for course tension, m C_0
        for wale tension) and the width across the pull the stress is per (m C_0, n W_0), mm.
    grips : (int, int)
        Control points in the fixed and the moving grip (a fabric with edges).
    built : RodState or None
        The built state the run started from (for the viewer's first slider stop).
    loop_length : dict of str to float
        ``--loop-length``: ``asked_mm``, ``built_mm`` (the built cell's), ``natural_length_factor``
        (the yarn's natural length over the built one) and ``rest_mm`` (reached); empty otherwise.
    """

    options: StretchOptions
    material: RodMaterial
    records: tuple[StepRecord, ...]
    states: tuple[RodState, ...]
    rest: RodState
    built_lattice: FloatArray | None
    relaxation: tuple[StepRecord, ...]
    stop_reason: str
    completed: bool
    seconds: dict[str, float]
    snaps: tuple[float, ...]
    n_unknowns: int
    samples_per_segment: int
    gauge_length: float | None = None
    width: float | None = None
    grips: tuple[int, int] = (0, 0)
    built: RodState | None = None
    loop_length: dict[str, float] = field(default_factory=dict)

    @property
    def periodic(self) -> bool:
        """Whether this is a periodic cell's stretch (else a fabric with edges between grips)."""
        return self.options.periodic

    @property
    def case(self) -> LoadCase | GripLoad:
        """The load case."""
        return load_case(self.options.load) if self.periodic else grip_load(self.options.load)

    @property
    def area(self) -> float:
        """The gauge length times the width the stress is per, mm^2: E* changes by area * N d(eps).

        A periodic cell: n W_0 m C_0 = L1x L2y of the rest lattice; with edges
        :attr:`gauge_length` times :attr:`width`.
        """
        if self.rest.lattice is not None:
            return float(self.rest.lattice[L1X] * self.rest.lattice[L2Y])
        assert self.gauge_length is not None and self.width is not None
        return float(self.gauge_length * self.width)

    @property
    def strain(self) -> FloatArray:
        """(k,) nominal strains."""
        return np.array([r.strain for r in self.records])

    @property
    def stress(self) -> FloatArray:
        """(k,) N/mm."""
        return np.array([r.stress for r in self.records])

    @property
    def energy(self) -> FloatArray:
        """(k,) N mm."""
        return np.array([r.energy for r in self.records])

    def free_strain(self, name: str) -> FloatArray:
        """(k,) the free strain ``name`` (``xx``, ``yy``, ``xy``; with edges the lateral one)."""
        return np.array([r.free_strains[name] for r in self.records])

    def measure(self, name: str) -> FloatArray:
        """(k,) a measure of a fabric with edges (``force_N``, ``fixed_grip_N``, ``curl_mm``, ``z_range_mm``)."""
        return np.array([r.measures[name] for r in self.records])

    @property
    def rest_periods(self) -> Periods:
        """The rest lattice's periods (L1x, L2y)."""
        if self.rest.lattice is None:
            raise ValueError("a fabric with edges has no periods")
        return Periods(float(self.rest.lattice[L1X]), float(self.rest.lattice[L2Y]))

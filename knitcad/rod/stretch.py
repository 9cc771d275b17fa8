"""Quasi-static stretching of a periodic cell: the rest state, then equilibria from strain 0 to S.

:func:`stretch` takes the built centrelines of a periodic cell and a load
(:mod:`knitcad.rod.loads`) and returns a :class:`StretchResult`: the curve,
the saved states and the rest lattice.

* **Reference.** ``as-built``: the built centrelines are stress-free (as
  the FE mesh is); their state is strain 0. ``straight`` (default): the yarn
  is naturally straight; the cell is first relaxed with every lattice
  component free by straightening the natural curvature from the built one
  to zero in :data:`RELAX_STEPS` equal steps (a homotopy, each step from the
  last equilibrium), and that rest state is strain 0. W_0 = L1x / n and
  C_0 = L2y / m are the rest (or built) spacings.
* **Continuation.** The driven lattice component goes from its rest value
  to strain S in ``steps`` equal steps (default :data:`DEFAULT_STEPS`), each
  equilibrium started from the previous ones (secant predictor). A step is
  halved (down to 1 / 2^:data:`MAX_HALVINGS` of a step) where the
  equilibrium is not reached, where a control point would move more than
  R / 4 beyond the step's affine motion (the images move with the lattice;
  it is the motion of a yarn relative to its neighbours that could pass one
  through another), or where a crossing changes order. A step that still
  moves a control point by more than R / 4 at the smallest size while every
  check passes is a snap (the equilibrium path jumps): it is taken and
  recorded. The run stops at S, or when a step cannot be made at the
  smallest size, or when the largest contact compression exceeds
  :data:`MAX_COMPRESSION` R (beyond the contact law's validity).
* **Stress** per unit width, as the FE curves: N_xx = (1 / (m C_0)) dE*/dL1x,
  N_yy = (1 / (n W_0)) dE*/dL2y, N_xy = (1 / (n W_0)) dE*/dL2x, E* the
  equilibrium energy: by the envelope theorem the reaction dE/dL of the
  prescribed component at the equilibrium.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .._types import FloatArray, IntArray
from ..errors import KnitcadError, ParameterError
from ..geometry.centreline import YarnPath
from ..geometry.periodic import Periods
from ..geometry.spline import CatmullRom
from ..knit.assembly import NODES_PER_STITCH, FabricCentrelines
from .cell import L1X, L2X, L2Y, RodCell, image_extent, pack, rod_cell, unpack
from .crossings import CrossingOrder, crossing_order, flipped
from .energy import Evaluation, Reference, RodEnergy, reference, samples_per_segment
from .equilibrium import Equilibrium, ForceTolerance, minimize_free
from .loads import FREE, LATTICE, LoadCase, load_case
from .material import RodMaterial

#: Steps from 0 to S when none is given.
DEFAULT_STEPS = 50
#: Refinement of the control polygon for a naturally straight yarn: 64 control points a stitch.
#: Jersey 1 x 1, strain-yy, N at 20 % (docs/mechanics.md, Discretization): 16 -> 32 a stitch
#: changes it by 28 %, 32 -> 64 by 4.4 %, 64 -> 128 by 1.1 % (the target: < 2 %).
DEFAULT_REFINE = 4
#: Steps of the straightening homotopy that finds the rest state of a naturally straight yarn. Its
#: steps are not held to MAX_MOVE (the cell may move far from the built shape, 43 % along Y for
#: garter): every Newton step is capped at R / 4 and the crossings are checked after each step.
RELAX_STEPS = 10
#: Halvings of a step allowed before the run stops.
MAX_HALVINGS = 6
#: Largest control-point motion in one step beyond the step's affine motion, in R.
MAX_MOVE = 0.25
#: Largest contact compression (2 R - d) accepted, in R: Hertz's law assumes a contact patch
#: small against the radius; at 0.2 R the patch radius sqrt(R delta) is 0.45 R.
MAX_COMPRESSION = 0.2
#: Reach (beyond 2 R) for the images laid around the cell, in R: room for a step's motion.
IMAGE_MARGIN = 2.0
#: References.
REFERENCES = ("straight", "as-built")


class StretchStopped(KnitcadError):
    """A stretch stopped before its strain: ``result`` holds the curve so far."""

    def __init__(self, message: str, result: StretchResult) -> None:
        super().__init__(message)
        self.result = result


@dataclass(frozen=True)
class StretchOptions:
    """Every choice of a stretch (validated on construction).

    Attributes
    ----------
    load : str
        ``free``, ``strain-xx``, ``strain-yy`` or ``strain-xy``.
    strain : float or None
        S, the nominal strain to reach (required except for ``free``).
    steps : int
        Equal steps from 0 to S.
    reference : str
        ``straight`` or ``as-built``.
    youngs_modulus, poisson_ratio : float
        The yarn's material (MPa; as ``knitcad mesh``).
    save_at : tuple of float
        Strains whose states are kept besides the last.
    refine : int or None
        Control points per stitch over the built 16 (1 = the built polygon); None (default):
        :data:`DEFAULT_REFINE` for the straight reference (the convergence check needs it, see
        docs/mechanics.md), 1 for ``as-built`` (the built polygon itself, as the FE mesh is).
    tolerance : ForceTolerance
        The equilibrium test.
    """

    load: str = "strain-xx"
    strain: float | None = None
    steps: int = DEFAULT_STEPS
    reference: str = "straight"
    youngs_modulus: float = 1000.0
    poisson_ratio: float = 0.35
    save_at: tuple[float, ...] = ()
    refine: int | None = None
    tolerance: ForceTolerance = field(default_factory=ForceTolerance)

    def __post_init__(self) -> None:
        case = load_case(self.load)
        if self.reference not in REFERENCES:
            raise ParameterError(f"reference must be one of {', '.join(REFERENCES)}, got {self.reference!r}")
        s = self.strain
        if case.name == FREE:
            if s is not None:
                raise ParameterError("load free prescribes no strain: drop the strain")
        elif s is None:
            raise ParameterError(f"load {self.load} needs a strain S > 0")
        elif not (isinstance(s, (int, float)) and math.isfinite(s) and s > 0):
            raise ParameterError(f"strain must be a positive number, got {s!r}")
        if not (isinstance(self.steps, int) and self.steps >= 1):
            raise ParameterError(f"steps must be a positive integer, got {self.steps!r}")
        if self.refine is not None and not (isinstance(self.refine, int) and self.refine >= 1):
            raise ParameterError(f"refine must be a positive integer, got {self.refine!r}")
        for v in self.save_at:
            if not (math.isfinite(v) and 0 < v <= (s or 0.0)):
                raise ParameterError(f"save-at strain {v!r} must lie in (0, S = {s}]")
        RodMaterial(self.youngs_modulus, self.poisson_ratio)

    @property
    def case(self) -> LoadCase:
        """The load case."""
        return load_case(self.load)

    @property
    def refinement(self) -> int:
        """The refinement used: ``refine``, or its default for the reference."""
        if self.refine is not None:
            return self.refine
        return 1 if self.reference == "as-built" else DEFAULT_REFINE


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
        The lattice's free macroscopic strains.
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

    def as_dict(self) -> dict[str, object]:
        """For report.json."""
        return {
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


@dataclass(frozen=True)
class RodState:
    """A state of the cell: its centrelines and lattice.

    Attributes
    ----------
    strain : float
        Nominal strain.
    centrelines : FabricCentrelines
        The courses (``periods`` x = L1x, y = L2y).
    lattice : (4,) float
        L1x, L1y, L2x, L2y, mm.
    """

    strain: float
    centrelines: FabricCentrelines
    lattice: FloatArray

    @property
    def lattice_dict(self) -> dict[str, list[float]]:
        """P1 and P2 for the JSON files."""
        lat = self.lattice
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
    built_lattice : (4,) float
        The built cell's lattice.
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
    """

    options: StretchOptions
    material: RodMaterial
    records: tuple[StepRecord, ...]
    states: tuple[RodState, ...]
    rest: RodState
    built_lattice: FloatArray
    relaxation: tuple[StepRecord, ...]
    stop_reason: str
    completed: bool
    seconds: dict[str, float]
    snaps: tuple[float, ...]
    n_unknowns: int
    samples_per_segment: int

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
        """(k,) the free strain ``name`` (``xx``, ``yy``, ``xy``)."""
        return np.array([r.free_strains[name] for r in self.records])

    @property
    def rest_periods(self) -> Periods:
        """The rest lattice's periods (L1x, L2y)."""
        return Periods(float(self.rest.lattice[L1X]), float(self.rest.lattice[L2Y]))


# ----------------------------------------------------------------------------- geometry


def refine_polygons(polygons: Sequence[FloatArray], factor: int) -> list[FloatArray]:
    """Course polygons with ``factor`` times the control points: nodes on the built curve at parameters k / factor.

    The finer Catmull-Rom curve interpolates the built one at every old node
    and at ``factor - 1`` points between; it differs from it by O(h^4)
    between them (:func:`refinement_deviation` measures it).
    """
    if factor == 1:
        return [np.array(p, dtype=float) for p in polygons]
    out = []
    for p in polygons:
        S = p.shape[0] - 3
        period = p[S + 1] - p[1]
        u = np.arange(S * factor) / factor
        inner = CatmullRom(p).evaluate(u)
        out.append(np.concatenate([inner[-1:] - period, inner, inner[:2] + period]))
    return out


def refinement_deviation(coarse: Sequence[FloatArray], fine: Sequence[FloatArray], factor: int) -> float:
    """Largest distance between the coarse and the fine curve at matching parameters (mm)."""
    worst = 0.0
    for a, b in zip(coarse, fine):
        S = a.shape[0] - 3
        u = np.linspace(0.0, S, 40 * S + 1)
        worst = max(
            worst, float(np.linalg.norm(CatmullRom(a).evaluate(u) - CatmullRom(b).evaluate(u * factor), axis=1).max())
        )
    return worst


def _centrelines(
    fabric: FabricCentrelines, polygons: list[FloatArray], lattice: FloatArray, per_stitch: int
) -> FabricCentrelines:
    breaks = np.arange(fabric.pattern.n_cols + 1) * per_stitch
    courses = tuple(
        YarnPath(name=c.name, course=c.course, control_points=p, stitch_breaks=breaks)
        for c, p in zip(fabric.courses, polygons)
    )
    return FabricCentrelines(
        pattern=fabric.pattern,
        params=fabric.params,
        courses=courses,
        cells=fabric.cells,
        periods=Periods(float(lattice[L1X]), float(lattice[L2Y])),
    )


# ----------------------------------------------------------------------------- the path


@dataclass
class _Problem:
    """The mutable working set of one run: layout, energy, free unknowns."""

    n_courses: int
    n_segments: int
    n_cols: int
    material: RodMaterial
    ref: Reference
    n_samples: int
    free: IntArray
    cell: RodCell | None = None
    energy: RodEnergy | None = None

    def model(self, z: FloatArray) -> RodEnergy:
        reach = 2.0 * self.material.radius + IMAGE_MARGIN * self.material.radius
        ext = image_extent(z, self.n_courses, self.n_segments, reach)
        if self.cell is None or self.cell.extent != ext or self.energy is None or self.energy.ref is not self.ref:
            self.cell = rod_cell(self.n_courses, self.n_segments, ext)
            self.energy = RodEnergy(self.cell, self.material, self.ref, self.n_samples, self.n_cols)
        return self.energy


def _free_indices(n_courses: int, n_segments: int, case: LoadCase) -> IntArray:
    n = 3 * n_courses * n_segments
    keep = np.ones(n + 4, dtype=bool)
    keep[0:3] = False  # course 0's sinker node: rigid translation
    for c in LATTICE:
        if c not in case.free_components:
            keep[n + LATTICE.index(c)] = False
    return np.flatnonzero(keep)


def _affine_move(z0: FloatArray, z1: FloatArray, n_nodes: int) -> float:
    """Largest control-point motion from z0 to z1 beyond the affine map taking z0's lattice to z1's (mm)."""
    n = 3 * n_nodes
    a, b = z0[n:], z1[n:]
    L0 = np.array([[a[0], a[2]], [a[1], a[3]]])
    L1 = np.array([[b[0], b[2]], [b[1], b[3]]])
    F = L1 @ np.linalg.inv(L0)
    p0 = z0[:n].reshape(-1, 3)
    p1 = z1[:n].reshape(-1, 3)
    origin = p0[0]
    aff = p0.copy()
    aff[:, :2] = (p0[:, :2] - origin[:2]) @ F.T + p1[0, :2]
    aff[:, 2] = p0[:, 2] - origin[2] + p1[0, 2]
    return float(np.linalg.norm(p1 - aff, axis=1).max())


def _contacts(ev: Evaluation, radius: float) -> tuple[float, int]:
    """Largest compression (in R) and the number of contact patches (runs of samples, each patch once)."""
    rec = ev.contacts
    if rec.shape[0] == 0:
        return 0.0, 0
    comp = float((2.0 * radius - rec[:, 4]).max() / radius)
    # A patch: consecutive samples of one active segment (or the next) against one other yarn segment chain.
    order = np.lexsort((rec[:, 1], rec[:, 0], rec[:, 2]))
    r = rec[order]
    runs = 1
    for i in range(1, r.shape[0]):
        same = r[i, 2] == r[i - 1, 2] and r[i, 0] == r[i - 1, 0] and r[i, 1] - r[i - 1, 1] <= 1
        runs += 0 if same else 1
    # Seen from both yarns.
    return comp, max(1, round(runs / 2))


def _record(
    prob: _Problem,
    eq: Equilibrium,
    strain: float,
    case: LoadCase,
    base: FloatArray,
    move: float,
    halvings: int,
    snap: bool,
) -> StepRecord:
    """The record of a state: stress per unit width, free strains against the lattice ``base`` (rest or built)."""
    n = 3 * prob.n_courses * prob.n_segments
    g = eq.evaluation.gradient
    lat = eq.z[n:]
    if case.component == "xx":
        stress = g[n + L1X] / base[L2Y]
    elif case.component == "yy":
        stress = g[n + L2Y] / base[L1X]
    elif case.component == "xy":
        stress = g[n + L2X] / base[L1X]
    else:
        stress = 0.0
    all_strains = {
        "xx": lat[L1X] / base[L1X] - 1.0,
        "yy": lat[L2Y] / base[L2Y] - 1.0,
        "xy": (lat[L2X] - base[L2X]) / base[L2Y],
    }
    comp, patches = _contacts(eq.evaluation, prob.material.radius)
    return StepRecord(
        strain=float(strain),
        stress=float(stress),
        free_strains={k: float(all_strains[k]) for k in case.free_strains},
        energy=eq.evaluation.energy,
        residual=eq.residual,
        limit=eq.limit,
        iterations=eq.iterations,
        max_compression=comp,
        contacts=patches,
        move=move / prob.material.radius,
        halvings=halvings,
        snap=snap,
        terms=dict(eq.evaluation.terms),
    )


@dataclass
class _Path:
    """Continuation along a one-parameter family of problems ``setup(value) -> z prescribed``."""

    prob: _Problem
    tol: ForceTolerance
    radius: float
    z: FloatArray
    z_prev: FloatArray | None = None
    step_prev: float = 0.0
    order: CrossingOrder | None = None
    snaps: list[float] = field(default_factory=list)
    #: Halve a step that moves a control point more than MAX_MOVE R beyond the affine motion (the
    #: continuation); the rest state's homotopy relies on the Newton step cap and the crossing check.
    limit_move: bool = True

    def try_step(
        self, d: float, prescribe: Callable[[FloatArray], FloatArray], last: bool
    ) -> tuple[Equilibrium | None, float, str]:
        """Try one step of size ``d``: (equilibrium or None, move in mm, why not)."""
        z0 = prescribe(self.z.copy())
        if self.z_prev is not None and self.step_prev > 0:
            # Secant predictor for the free unknowns.
            free = self.prob.free
            z0[free] = self.z[free] + (self.z[free] - self.z_prev[free]) * (d / self.step_prev)
        energy = self.prob.model(z0)
        eq = minimize_free(energy, z0, self.prob.free, self.tol, trust_radius=MAX_MOVE * self.radius)
        if not eq.converged:
            return None, 0.0, f"no equilibrium: residual {eq.residual:.3g} N above {eq.limit:.3g} N ({eq.message})"
        # Images re-chosen for the state reached: the energy must not change.
        energy2 = self.prob.model(eq.z)
        if energy2 is not energy:
            ev = energy2.evaluate(eq.z)
            g = np.abs(ev.gradient[self.prob.free]).max()
            if g > eq.limit:
                eq = minimize_free(energy2, eq.z, self.prob.free, self.tol, trust_radius=MAX_MOVE * self.radius)
                if not eq.converged:
                    return None, 0.0, "no equilibrium after the images were re-chosen"
        move = _affine_move(self.z, eq.z, self.prob.n_courses * self.prob.n_segments)
        order = crossing_order(self.prob.cell, self.prob.cell.nodes(eq.z)) if self.prob.cell is not None else None
        if self.order is not None and order is not None:
            bad = flipped(self.order, order)
            if bad and _closest_on_the_way(self.prob, self.z, eq.z) < PASS_DISTANCE * self.radius:
                return None, move, f"yarns would pass through one another: {bad[0]}"
        if self.limit_move and move > MAX_MOVE * self.radius and not last:
            return None, move, f"a control point moved {move / self.radius:.3g} R (> {MAX_MOVE:g} R)"
        self.order_next = order
        return eq, move, ""

    def accept(self, eq: Equilibrium, d: float) -> None:
        self.z_prev, self.z, self.step_prev = self.z, eq.z, d
        self.order = getattr(self, "order_next", None)


#: A crossing that changed order is a yarn through another only if, on the straight way from one
#: state to the other, two centrelines come closer than this (in R): two yarns that went round each
#: other, or two crossings that traded places, keep their distance.
PASS_DISTANCE = 0.5
#: Points on that way.
PASS_SAMPLES = 20


def _closest_on_the_way(prob: _Problem, z0: FloatArray, z1: FloatArray) -> float:
    """Smallest centreline distance between any two yarns on the linear way from z0 to z1 (mm; 2 R if never closer)."""
    closest = 2.0 * prob.material.radius
    for k in range(1, PASS_SAMPLES):
        z = z0 + (k / PASS_SAMPLES) * (z1 - z0)
        rec = prob.model(z).evaluate(z, hessian=False).contacts
        if rec.shape[0]:
            closest = min(closest, float(rec[:, 4].min()))
    return closest


def _march(
    path: _Path,
    targets: Sequence[float],
    prescribe_at: Callable[[float], Callable[[FloatArray], FloatArray]],
    on_state: Callable[[Equilibrium, float, float, int, bool], None],
    nominal: float,
) -> tuple[bool, str]:
    """Advance the path through ``targets`` (increasing); return (completed, stop reason)."""
    value = 0.0
    d_try = nominal
    smallest = nominal / 2**MAX_HALVINGS
    for target in targets:
        while value < target - 1e-12 * max(1.0, target):
            # A step cut short by the target (to land on it) does not shrink the next one.
            d = min(d_try, target - value)
            cut = d < d_try
            halvings = 0
            while True:
                at_min = d <= smallest * (1 + 1e-9)
                eq, move, why = path.try_step(d, prescribe_at(value + d), last=at_min)
                if eq is not None:
                    break
                if at_min:
                    return False, f"stopped at {value:.6g}: {why} at the smallest step ({d:.3g})"
                d /= 2.0
                halvings += 1
            snap = path.limit_move and move > MAX_MOVE * path.radius
            if snap:
                path.snaps.append(value + d)
            path.accept(eq, d)
            if snap:
                path.z_prev = None  # no secant through a jump
            value += d
            on_state(eq, value, move, halvings, snap)
            d_try = min(2.0 * d, nominal) if halvings or not cut else d_try
    return True, "reached"


def _set(z: FloatArray, index: int, value: float) -> FloatArray:
    z[index] = value
    return z


def stretch(
    fabric: FabricCentrelines,
    options: StretchOptions,
    progress: Callable[[str, int, int], None] | None = None,
) -> StretchResult:
    """Stretch a periodic cell (its built centrelines) as ``options`` say.

    Raises
    ------
    ParameterError
        ``fabric`` is not periodic.
    StretchStopped
        The run stopped before its strain (or rest state); its ``result``
        holds the curve so far.
    """
    if fabric.periods is None:
        raise ParameterError("the rod model stretches a periodic cell: build it with periodic=True (--periodic)")
    t_start = time.perf_counter()
    case = options.case
    R = fabric.params.yarn_radius
    material = RodMaterial(options.youngs_modulus, options.poisson_ratio, R)
    per_stitch = NODES_PER_STITCH * options.refinement
    polys = refine_polygons(fabric.polygons, options.refinement)
    m, n_cols = len(polys), fabric.pattern.n_cols
    S = polys[0].shape[0] - 3
    K = samples_per_segment(polys, R)
    ref_full = reference(polys, options.reference, K, R)
    built_lat = np.array([fabric.periods.x, 0.0, 0.0, fabric.periods.y])
    z = pack(polys, built_lat)
    n = 3 * m * S
    tol = options.tolerance
    seconds: dict[str, float] = {}
    report = progress or (lambda stage, k, total: None)

    # --- strain 0: the rest state.
    relax_case = load_case(FREE)
    relaxation: list[StepRecord] = []
    # The homotopy starts from the built state with its natural curvature (the frame model: the
    # magnitude model's free spin of the section left its first step singular, 200 Newton
    # iterations without converging on jersey).
    curv = reference(polys, "as-built", K, R)
    prob = _Problem(m, S, n_cols, material, curv, K, _free_indices(m, S, relax_case))
    if options.reference == "straight":
        path = _Path(prob, tol, R, z, limit_move=False)
        path.order = crossing_order(
            rod_cell(m, S, image_extent(z, m, S, 4 * R)), rod_cell(m, S, image_extent(z, m, S, 4 * R)).nodes(z)
        )

        def homotopy(lam: float) -> Callable[[FloatArray], FloatArray]:
            prob.ref = curv.scaled_curvature(1.0 - lam)
            return lambda zz: zz

        def on_relax(eq: Equilibrium, lam: float, move: float, halvings: int, snap: bool) -> None:
            relaxation.append(_record(prob, eq, lam, relax_case, built_lat, move, halvings, snap))
            report("relax", min(int(round(lam * RELAX_STEPS)), RELAX_STEPS), RELAX_STEPS)

        ok, why = _march(
            path, [k / RELAX_STEPS for k in range(1, RELAX_STEPS + 1)], homotopy, on_relax, 1.0 / RELAX_STEPS
        )
        prob.ref = ref_full
        seconds["relax"] = time.perf_counter() - t_start
        if not ok:
            rest = RodState(
                0.0, _centrelines(fabric, unpack(path.z, m, S)[0], path.z[n:], per_stitch), path.z[n:].copy()
            )
            res = _result(
                options,
                material,
                (),
                (rest,),
                rest,
                built_lat,
                relaxation,
                f"rest state not reached: {why}",
                False,
                seconds,
                path.snaps,
                prob,
                K,
            )
            raise StretchStopped(f"the rest state was not reached: {why}", res)
        z = path.z
    else:
        prob.ref = ref_full
        energy = prob.model(z)
        eq0 = minimize_free(energy, z, prob.free, tol, MAX_MOVE * R)
        z = eq0.z
    rest_lat = z[n:].copy()
    rest = RodState(0.0, _centrelines(fabric, unpack(z, m, S)[0], rest_lat, per_stitch), rest_lat)

    records: list[StepRecord] = []
    states: list[RodState] = []
    prob.free = _free_indices(m, S, case)
    energy = prob.model(z)
    eq = minimize_free(energy, z, prob.free, tol, MAX_MOVE * R)
    base = built_lat if case.name == FREE else rest_lat
    records.append(_record(prob, eq, 0.0, case, base, 0.0, 0, False))
    if case.name == FREE:
        seconds["total"] = time.perf_counter() - t_start
        final = RodState(0.0, _centrelines(fabric, unpack(eq.z, m, S)[0], eq.z[n:], per_stitch), eq.z[n:].copy())
        stop = "rest state reached" if eq.converged else f"rest state not in equilibrium: residual {eq.residual:.3g} N"
        res = _result(
            options, material, records, (final,), rest, built_lat, relaxation, stop, eq.converged, seconds, [], prob, K
        )
        if not eq.converged:
            raise StretchStopped(stop, res)
        return res

    assert options.strain is not None
    S_max = float(options.strain)
    nominal = S_max / options.steps
    grid = sorted({*(k * nominal for k in range(1, options.steps + 1)), *options.save_at})
    driven = n + LATTICE.index(case.driven or "L1x")
    held_x = rest_lat[L2X]

    def prescribe_at(eps: float) -> Callable[[FloatArray], FloatArray]:
        if case.component == "xy":
            return lambda zz: _set(zz, driven, held_x + eps * rest_lat[L2Y])
        return lambda zz: _set(zz, driven, rest_lat[LATTICE.index(case.driven or "L1x")] * (1.0 + eps))

    path = _Path(prob, tol, R, eq.z)
    path.order = crossing_order(prob.cell, prob.cell.nodes(eq.z)) if prob.cell is not None else None
    saved = sorted(options.save_at)
    stopped: list[str] = []

    def on_state(eqs: Equilibrium, eps: float, move: float, halvings: int, snap: bool) -> None:
        rec = _record(prob, eqs, eps, case, rest_lat, move, halvings, snap)
        records.append(rec)
        report("stretch", min(int(eps / nominal + 1e-6), options.steps), options.steps)
        for s in saved:
            if abs(eps - s) <= 1e-9 * max(1.0, s):
                states.append(
                    RodState(eps, _centrelines(fabric, unpack(eqs.z, m, S)[0], eqs.z[n:], per_stitch), eqs.z[n:].copy())
                )
        if rec.max_compression > MAX_COMPRESSION:
            stopped.append(
                f"stopped at {eps:.6g}: contact compression {rec.max_compression:.3g} R beyond the contact law's "
                f"validity ({MAX_COMPRESSION:g} R)"
            )
            raise _Stop

    try:
        ok, why = _march(path, grid, prescribe_at, on_state, nominal)
    except _Stop:
        ok, why = False, stopped[0]
    seconds["total"] = time.perf_counter() - t_start
    seconds["stretch"] = seconds["total"] - seconds.get("relax", 0.0)
    final = RodState(
        records[-1].strain, _centrelines(fabric, unpack(path.z, m, S)[0], path.z[n:], per_stitch), path.z[n:].copy()
    )
    if not states or states[-1].strain != final.strain:
        states.append(final)
    res = _result(
        options,
        material,
        records,
        states,
        rest,
        built_lat,
        relaxation,
        why if not ok else f"reached strain {S_max:g}",
        ok,
        seconds,
        path.snaps,
        prob,
        K,
    )
    if not ok:
        raise StretchStopped(why, res)
    return res


class _Stop(Exception):
    """Internal: end the march (compression beyond validity)."""


def _result(
    options: StretchOptions,
    material: RodMaterial,
    records: Sequence[StepRecord],
    states: Sequence[RodState],
    rest: RodState,
    built_lat: FloatArray,
    relaxation: Sequence[StepRecord],
    stop: str,
    completed: bool,
    seconds: dict[str, float],
    snaps: Sequence[float],
    prob: _Problem,
    K: int,
) -> StretchResult:
    return StretchResult(
        options=options,
        material=material,
        records=tuple(records),
        states=tuple(states),
        rest=rest,
        built_lattice=built_lat,
        relaxation=tuple(relaxation),
        stop_reason=stop,
        completed=completed,
        seconds=dict(seconds),
        snaps=tuple(snaps),
        n_unknowns=int(prob.free.size),
        samples_per_segment=K,
    )


__all__ = [
    "DEFAULT_STEPS",
    "RodState",
    "StepRecord",
    "StretchOptions",
    "StretchResult",
    "StretchStopped",
    "refine_polygons",
    "replace",
    "stretch",
]


def equilibrium_at(fabric: FabricCentrelines, result: StretchResult, start: RodState, strain: float) -> StepRecord:
    """The equilibrium at ``strain`` of ``result``'s problem, started from the state ``start`` (a check of the curve).

    The same model, reference, rest lattice and tolerance as ``result``; used
    for the finite-difference check of the stress (:mod:`knitcad.rod.checks`).
    """
    o = result.options
    case = o.case
    R = fabric.params.yarn_radius
    polys = refine_polygons(fabric.polygons, o.refinement)
    m, S = len(polys), polys[0].shape[0] - 3
    ref = reference(polys, o.reference, result.samples_per_segment, R)
    prob = _Problem(
        m, S, fabric.pattern.n_cols, result.material, ref, result.samples_per_segment, _free_indices(m, S, case)
    )
    rest_lat = result.rest.lattice
    z = pack(list(start.centrelines.polygons), start.lattice)
    n = 3 * m * S
    if case.driven is not None:
        k = LATTICE.index(case.driven)
        z[n + k] = rest_lat[L2X] + strain * rest_lat[L2Y] if case.component == "xy" else rest_lat[k] * (1.0 + strain)
    eq = minimize_free(prob.model(z), z, prob.free, o.tolerance, MAX_MOVE * R)
    if not eq.converged:
        raise StretchStopped(f"no equilibrium at strain {strain:g}: residual {eq.residual:.3g} N", result)
    return _record(prob, eq, strain, case, rest_lat, 0.0, 0, False)

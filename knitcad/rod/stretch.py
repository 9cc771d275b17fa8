"""Quasi-static stretching: the rest state, then equilibria from strain 0 to S (a periodic cell, or a fabric with edges).

:func:`stretch` takes the built centrelines and the options
(:class:`~knitcad.rod.options.StretchOptions`) and returns a
:class:`~knitcad.rod.results.StretchResult`: the curve, the saved states and
the rest state. A periodic cell is stretched here; a fabric with free edges
between the grips of the FE tension tests by :mod:`knitcad.rod.edges`.

* **Reference.** ``as-built``: the built centrelines are stress-free (as
  the FE mesh is); their state is strain 0. ``straight`` (default for a
  periodic cell): the yarn is naturally straight; the cell is first relaxed
  with every lattice component free by straightening the natural curvature
  from the built one to zero in :data:`RELAX_STEPS` equal steps (a homotopy,
  each step from the last equilibrium), and that rest state is strain 0.
  W_0 = L1x / n and C_0 = L2y / m are the rest (or built) spacings. With a
  loop length (``--loop-length``) the natural length goes from the built one
  to the one whose rest state has that loop length along the same homotopy,
  then is corrected for the yarn's elastic strain at rest
  (:data:`LOOP_LENGTH_RTOL`).
* **Continuation**: :mod:`knitcad.rod.continuation`. The run stops at S, or
  when a step cannot be made at the smallest size, or when the largest
  contact compression exceeds ``MAX_COMPRESSION`` R (beyond the contact
  law's validity).
* **Stress** per unit width, as the FE curves: N_xx = (1 / (m C_0)) dE*/dL1x,
  N_yy = (1 / (n W_0)) dE*/dL2y, N_xy = (1 / (n W_0)) dE*/dL2x, E* the
  equilibrium energy: by the envelope theorem the reaction dE/dL of the
  prescribed component at the equilibrium.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np

from .._types import FloatArray, IntArray
from ..errors import ParameterError
from ..geometry.centreline import YarnPath
from ..geometry.periodic import Periods
from ..geometry.spline import CatmullRom, segment_weights
from ..knit.assembly import NODES_PER_STITCH, FabricCentrelines
from .cell import L1X, L2X, L2Y, RodCell, image_extent, pack, rod_cell, unpack
from .continuation import MAX_MOVE, ContinuationPath, StopMarch, compression_beyond, march, step_record
from .crossings import CrossingOrder, crossing_order
from .energy import _GT, _GW, Reference, RodEnergy, _windows, reference, samples_per_segment
from .equilibrium import Equilibrium, minimize_free
from .loads import FREE, LATTICE, LoadCase, load_case
from .material import RodMaterial
from .options import DEFAULT_STEPS, ForceTolerance, StretchOptions
from .results import RodState, StepRecord, StretchResult, StretchStopped

__all__ = [
    "DEFAULT_STEPS",
    "RodState",
    "StepRecord",
    "StretchOptions",
    "StretchResult",
    "StretchStopped",
    "equilibrium_at",
    "refine_polygons",
    "refinement_deviation",
    "replace",
    "stretch",
]

#: Steps of the straightening homotopy that finds the rest state of a naturally straight yarn. Its
#: steps are not held to MAX_MOVE (the cell may move far from the built shape, 43 % along Y for
#: garter): every Newton step is capped at R / 4 and the crossings are checked after each step.
RELAX_STEPS = 10
#: Reach (beyond 2 R) for the images laid around the cell, in R: room for a step's motion.
IMAGE_MARGIN = 2.0
#: ``--loop-length``: the rest state's loop length is the asked one within this (relative).
LOOP_LENGTH_RTOL = 1e-5
#: Corrections of the natural length allowed to get there.
LOOP_LENGTH_ITERATIONS = 8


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


# ----------------------------------------------------------------------------- the periodic cell


@dataclass
class _CellProblem:
    """The mutable working set of a periodic cell's run: layout, energy, free unknowns."""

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

    def move(self, z0: FloatArray, z1: FloatArray) -> float:
        return _affine_move(z0, z1, self.n_courses * self.n_segments)

    def crossings(self, z: FloatArray) -> CrossingOrder | None:
        return crossing_order(self.cell, self.cell.nodes(z)) if self.cell is not None else None

    def periods_positive(self, z: FloatArray) -> bool:
        n = 3 * self.n_courses * self.n_segments
        return bool(z[n + L1X] > 0.0 and z[n + L2Y] > 0.0)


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


def _record(
    prob: _CellProblem,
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
    return step_record(
        eq,
        prob.material.radius,
        strain=strain,
        stress=stress,
        free_strains={k: float(all_strains[k]) for k in case.free_strains},
        move=move,
        halvings=halvings,
        snap=snap,
    )


def _set(z: FloatArray, index: int, value: float) -> FloatArray:
    z[index] = value
    return z


def _loop_length(prob: _CellProblem, z: FloatArray, n_stitches: int) -> float:
    """Yarn length per stitch of the state ``z``: the cell's segment lengths (10-point Gauss) over its stitches."""
    polys, _ = unpack(z, prob.n_courses, prob.n_segments)
    total = 0.0
    for p in polys:
        d1 = np.einsum("qj,sjd->sqd", segment_weights(_GT, 1), _windows(p))
        total += float((np.linalg.norm(d1, axis=2) @ _GW).sum())
    return total / n_stitches


def stretch(
    fabric: FabricCentrelines,
    options: StretchOptions,
    progress: Callable[[str, int, int], None] | None = None,
) -> StretchResult:
    """Stretch a periodic cell, or a fabric with free edges between grips, as ``options`` say.

    Raises
    ------
    ParameterError
        The load needs the other kind of fabric (a periodic cell for ``free`` and the
        ``strain-*`` loads, free edges for the tension tests).
    StretchStopped
        The run stopped before its strain (or rest state); its ``result``
        holds the curve so far.
    """
    if not options.periodic:
        if fabric.periods is not None:
            raise ParameterError(
                f"load {options.load_name.value} pulls a fabric with free edges between grips; this is a periodic "
                "cell (build it without periodic=True)"
            )
        from .edges import stretch_edges

        return stretch_edges(fabric, options, progress)
    if fabric.periods is None:
        raise ParameterError(
            f"load {options.load_name.value} is a periodic cell's: build it with periodic=True (--periodic)"
        )
    t_start = time.perf_counter()
    case = load_case(options.load)
    R = fabric.params.yarn_radius
    material = RodMaterial(options.youngs_modulus, options.poisson_ratio, R)
    per_stitch = NODES_PER_STITCH * options.refinement
    polys = refine_polygons(fabric.polygons, options.refinement)
    m, n_cols = len(polys), fabric.pattern.n_cols
    n_stitches = m * n_cols
    S = polys[0].shape[0] - 3
    K = samples_per_segment(polys, R)
    ref_full = reference(polys, str(options.reference), K, R)
    built_lat = np.array([fabric.periods.x, 0.0, 0.0, fabric.periods.y])
    z = pack(polys, built_lat)
    n = 3 * m * S
    tol = options.tolerance
    seconds: dict[str, float] = {}
    report = progress or (lambda stage, k, total: None)
    built_state = RodState(0.0, _centrelines(fabric, polys, built_lat, per_stitch), built_lat.copy())
    loop: dict[str, float] = {}

    # --- strain 0: the rest state.
    relax_case = load_case(FREE)
    relaxation: list[StepRecord] = []
    # The homotopy starts from the built state with its natural curvature (the frame model: the
    # magnitude model's free spin of the section left its first step singular, 200 Newton
    # iterations without converging on jersey).
    curv = reference(polys, "as-built", K, R)
    prob = _CellProblem(m, S, n_cols, material, curv, K, _free_indices(m, S, relax_case))

    def stopped(why: str, zz: FloatArray) -> StretchStopped:
        rest = RodState(0.0, _centrelines(fabric, unpack(zz, m, S)[0], zz[n:], per_stitch), zz[n:].copy())
        res = _result(
            options, material, (), (rest,), rest, built_lat, relaxation, f"rest state not reached: {why}", False,
            seconds, [], prob, K, built_state,
        )  # fmt: skip
        return StretchStopped(f"the rest state was not reached: {why}", res)

    if options.reference == "straight":
        path = ContinuationPath(prob, tol, R, z, limit_move=False)
        first = rod_cell(m, S, image_extent(z, m, S, 4 * R))
        path.order = crossing_order(first, first.nodes(z))
        l_built = _loop_length(prob, z, n_stitches)
        f_target = 1.0 if options.loop_length is None else float(options.loop_length) / l_built
        if options.loop_length is not None:
            loop = {"asked_mm": float(options.loop_length), "built_mm": l_built}

        def homotopy(lam: float) -> Callable[[FloatArray], FloatArray]:
            ref = curv.scaled_curvature(1.0 - lam)
            prob.ref = ref if f_target == 1.0 else ref.scaled_length(1.0 + lam * (f_target - 1.0))
            return lambda zz: zz

        def on_relax(eq: Equilibrium, lam: float, move: float, halvings: int, snap: bool) -> None:
            relaxation.append(_record(prob, eq, lam, relax_case, built_lat, move, halvings, snap))
            report("relax", min(int(round(lam * RELAX_STEPS)), RELAX_STEPS), RELAX_STEPS)

        ok, why = march(
            path, [k / RELAX_STEPS for k in range(1, RELAX_STEPS + 1)], homotopy, on_relax, 1.0 / RELAX_STEPS
        )
        if not ok:
            seconds["relax"] = time.perf_counter() - t_start
            raise stopped(why, path.z)
        z = path.z
        if options.loop_length is not None:
            z, factor, ell = _match_loop_length(
                prob, ref_full, z, f_target, float(options.loop_length), n_stitches, tol
            )
            ref_full = ref_full.scaled_length(factor)
            loop.update({"natural_length_factor": factor, "rest_mm": ell})
            if abs(ell / float(options.loop_length) - 1.0) > LOOP_LENGTH_RTOL:
                seconds["relax"] = time.perf_counter() - t_start
                raise stopped(f"loop length {ell:.6g} mm, not the {options.loop_length:g} asked", z)
        prob.ref = ref_full
        seconds["relax"] = time.perf_counter() - t_start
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
            options, material, records, (final,), rest, built_lat, relaxation, stop, eq.converged, seconds, [], prob,
            K, built_state, loop,
        )  # fmt: skip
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

    path = ContinuationPath(prob, tol, R, eq.z)
    path.order = prob.crossings(eq.z)
    saved = sorted(options.save_at)
    stops: list[str] = []

    def on_state(eqs: Equilibrium, eps: float, move: float, halvings: int, snap: bool) -> None:
        rec = _record(prob, eqs, eps, case, rest_lat, move, halvings, snap)
        records.append(rec)
        report("stretch", min(int(eps / nominal + 1e-6), options.steps), options.steps)
        for s in saved:
            if abs(eps - s) <= 1e-9 * max(1.0, s):
                states.append(
                    RodState(eps, _centrelines(fabric, unpack(eqs.z, m, S)[0], eqs.z[n:], per_stitch), eqs.z[n:].copy())
                )
        why = compression_beyond(rec.max_compression, eps)
        if why:
            stops.append(why)
            raise StopMarch

    try:
        ok, why = march(path, grid, prescribe_at, on_state, nominal)
    except StopMarch:
        ok, why = False, stops[0]
    seconds["total"] = time.perf_counter() - t_start
    seconds["stretch"] = seconds["total"] - seconds.get("relax", 0.0)
    final = RodState(
        records[-1].strain, _centrelines(fabric, unpack(path.z, m, S)[0], path.z[n:], per_stitch), path.z[n:].copy()
    )
    if not states or states[-1].strain != final.strain:
        states.append(final)
    res = _result(
        options, material, records, states, rest, built_lat, relaxation, why if not ok else f"reached strain {S_max:g}",
        ok, seconds, path.snaps, prob, K, built_state, loop,
    )  # fmt: skip
    if not ok:
        raise StretchStopped(why, res)
    return res


def _match_loop_length(
    prob: _CellProblem,
    ref_full: Reference,
    z: FloatArray,
    factor: float,
    target: float,
    n_stitches: int,
    tol: ForceTolerance,
) -> tuple[FloatArray, float, float]:
    """The rest state whose loop length is ``target``: the natural length's factor corrected by target / reached.

    Each correction is one equilibrium of the free cell from the last (a change of the order of
    the yarn's elastic strain at rest). Returns the state, the factor and the loop length reached.
    """
    R = prob.material.radius
    ell = _loop_length(prob, z, n_stitches)
    for _ in range(LOOP_LENGTH_ITERATIONS):
        if abs(ell / target - 1.0) <= LOOP_LENGTH_RTOL:
            break
        factor *= target / ell
        prob.ref = ref_full.scaled_length(factor)
        eq = minimize_free(prob.model(z), z, prob.free, tol, MAX_MOVE * R)
        if not eq.converged:
            break
        z = eq.z
        ell = _loop_length(prob, z, n_stitches)
    return z, factor, ell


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
    prob: _CellProblem,
    K: int,
    built: RodState | None = None,
    loop: dict[str, float] | None = None,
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
        built=built,
        loop_length=dict(loop or {}),
    )


def equilibrium_at(fabric: FabricCentrelines, result: StretchResult, start: RodState, strain: float) -> StepRecord:
    """The equilibrium at ``strain`` of ``result``'s problem, started from the state ``start`` (a check of the curve).

    The same model, reference, rest state and tolerance as ``result``; used
    for the finite-difference check of the stress (:mod:`knitcad.rod.checks`).
    """
    if not result.periodic:
        from .edges import equilibrium_at_edges

        return equilibrium_at_edges(fabric, result, start, strain)
    o = result.options
    case = load_case(o.load)
    R = fabric.params.yarn_radius
    polys = refine_polygons(fabric.polygons, o.refinement)
    m, S = len(polys), polys[0].shape[0] - 3
    ref = reference(polys, str(o.reference), result.samples_per_segment, R)
    factor = result.loop_length.get("natural_length_factor")
    if factor is not None:
        ref = ref.scaled_length(factor)
    prob = _CellProblem(
        m, S, fabric.pattern.n_cols, result.material, ref, result.samples_per_segment, _free_indices(m, S, case)
    )
    rest_lat = result.rest.lattice
    assert rest_lat is not None and start.lattice is not None
    z = pack(list(start.centrelines.polygons), start.lattice)
    n = 3 * m * S
    if case.driven is not None:
        k = LATTICE.index(case.driven)
        z[n + k] = rest_lat[L2X] + strain * rest_lat[L2Y] if case.component == "xy" else rest_lat[k] * (1.0 + strain)
    eq = minimize_free(prob.model(z), z, prob.free, o.tolerance, MAX_MOVE * R)
    if not eq.converged:
        raise StretchStopped(f"no equilibrium at strain {strain:g}: residual {eq.residual:.3g} N", result)
    return _record(prob, eq, strain, case, rest_lat, 0.0, 0, False)

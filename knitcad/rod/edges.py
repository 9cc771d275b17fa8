"""The rod model of a fabric with free edges, pulled between the grips of the FE tension tests.

The unknowns are every control point of every course (the end phantoms
included: a free yarn end takes whatever tangent its equilibrium gives it);
there is no lattice and no image. The grips (:class:`~knitcad.rod.loads.GripLoad`)
are the control points the FE deck's grips hold, chosen on the built fabric:

* ``tension-course``: every course's control points with x < W / 2 (fixed)
  and x > n W - W / 2 (moved by S n W_0 in +X), both held in Y and Z;
* ``tension-wale``: the bottom course's control points below its mid-height
  (fixed) and the top course's above its mid-height (moved by S m C_0 in +Y,
  held in X and Z).

The reference is the built fabric (``as-built``): a frictionless, naturally
straight yarn with free ends has no rest state (measured on jersey 4 x 4: the
straightening homotopy finds no equilibrium past 20 % of the way with the
fabric free, 50 % with both course-tension grips clamped, the top course's
loops turning out of the fabric; docs/mechanics.md). So strain 0 is the
built fabric, W_0 = W and C_0 = C, and the gauge length is n W (course
tension) or m C (wale tension), as in the FE deck.

What each state records (:class:`~knitcad.rod.results.StepRecord`):

* ``stress``: the moving grip's reaction along the pull, F = dE*/du (the
  envelope theorem: the sum of dE/dx over its control points), over the
  width across the pull (m C_0 for course tension, n W_0 for wale tension),
  N/mm; ``force_N`` F itself and ``fixed_grip_N`` the fixed grip's (F and
  it balance to the free residuals);
* the lateral strain (``yy`` for course tension, **at mid-width**: the
  distance in Y between the mean of the bottom course's and the top course's
  control points within half a stitch of x = n W / 2, against the built one;
  ``xx`` for wale tension, **at mid-height**: the distance in X between the
  mean of the middle course's control points over its first and over its
  last stitch);
* ``curl_mm``: how far a free edge leaves its built place out of the plane:
  the mean Z of the edge's control points (course tension: the bottom and
  the top course; wale tension: the first and the last stitch column of every
  course) in the middle half of the edge, against the mean Z of the middle
  course's (column's), minus the same in the built fabric, for each edge;
  the signed larger of the two (:func:`curl`); and ``z_range_mm``, the
  control points' Z extent (the end phantoms included).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from .._types import FloatArray, IntArray
from ..errors import ParameterError
from ..geometry.centreline import YarnPath
from ..geometry.curveset import CurvePiece, CurveSet
from ..geometry.spline import CatmullRom
from ..knit.assembly import NODES_PER_STITCH, FabricCentrelines
from ..solve.proximity import xy_crossings
from .cell import RodCell
from .continuation import MAX_MOVE, ContinuationPath, StopMarch, compression_beyond, march, step_record
from .crossings import CrossingOrder
from .energy import Reference, RodEnergy, reference, samples_per_segment
from .equilibrium import Equilibrium, minimize_free
from .loads import GripLoad, grip_load
from .material import RodMaterial
from .options import StretchOptions
from .results import RodState, StepRecord, StretchResult, StretchStopped

__all__ = ["Grips", "edge_cell", "equilibrium_at_edges", "grips", "refine_edge_polygons", "stretch_edges"]


# ----------------------------------------------------------------------------- layout


def refine_edge_polygons(polygons: Sequence[FloatArray], factor: int) -> list[FloatArray]:
    """Free-ended course polygons with ``factor`` times the control points, on the built curve at parameters k / factor.

    The end phantoms keep the built curve's end tangents: P0 = P2 - 2 C'(0) / factor
    (a Catmull-Rom tangent at P1 is (P2 - P0) / 2 per parameter unit).
    """
    if factor == 1:
        return [np.array(p, dtype=float) for p in polygons]
    out = []
    for p in polygons:
        S = p.shape[0] - 3
        spline = CatmullRom(p)
        u = np.arange(S * factor + 1) / factor
        inner = spline.evaluate(u)
        t0, t1 = spline.evaluate(np.array([0.0, float(S)]), order=1)
        first = inner[1] - 2.0 * t0 / factor
        last = inner[-2] + 2.0 * t1 / factor
        out.append(np.concatenate([first[None], inner, last[None]]))
    return out


def edge_cell(n_courses: int, n_segments: int) -> RodCell:
    """The node map of ``n_courses`` free-ended courses of ``n_segments`` segments: every node an unknown.

    ``z`` is the courses' polygons ((S + 3) nodes each) one after the other; the
    matrix is the identity, each course one yarn, every segment active.
    """
    S, m = n_segments, n_courses
    n_per = S + 3
    window = (np.arange(m)[:, None, None] * n_per + np.arange(S)[None, :, None] + np.arange(4)[None, None, :]).reshape(
        -1, 4
    )
    return RodCell(
        n_courses=m,
        n_segments=S,
        extent=(0, 0),
        matrix=sp.identity(3 * m * n_per, format="csr"),
        window=window.astype(np.int64),
        yarn=np.repeat(np.arange(m), S).astype(np.int64),
        pos=np.tile(np.arange(S, dtype=float), m),
        active=np.ones(m * S, dtype=bool),
        active_segments=np.arange(m * S, dtype=np.int64),
    )


@dataclass(frozen=True)
class Grips:
    """The control points the grips hold, and the lengths the strain and the stress refer to.

    Attributes
    ----------
    load : GripLoad
        The tension test.
    fixed, moving : (k,) int
        Node indices (into the stacked polygons) of the fixed and the moving grip.
    gauge_length : float
        n W (course tension) or m C (wale tension), mm: the moving grip goes S times it.
    width : float
        The fabric's extent across the pull (m C or n W), mm: the stress is per it.
    lateral : ((k,) int, (k,) int)
        The two node sets whose mean distance along the lateral axis is the lateral size.
    edges : ((k,) int, (k,) int), middle : (k,) int
        The free edges' nodes and the middle's, for the curl.
    """

    load: GripLoad
    fixed: IntArray
    moving: IntArray
    gauge_length: float
    width: float
    lateral: tuple[IntArray, IntArray]
    edges: tuple[IntArray, IntArray]
    middle: IntArray


def grips(load: GripLoad, polygons: Sequence[FloatArray], n_cols: int, wale: float, course: float) -> Grips:
    """The grips of ``load`` and the measuring node sets, on the built (refined) polygons.

    Raises
    ------
    ParameterError
        A grip holds no control point or the two overlap (a fabric too small for them).
    """
    m = len(polygons)
    if m < 2 or n_cols < 2:
        raise ParameterError("the rod model's tension tests need a fabric of 2 columns and 2 rows at least")
    n_per = polygons[0].shape[0]
    nodes = np.concatenate(polygons)
    course_of = np.repeat(np.arange(m), n_per)
    x, y = nodes[:, 0], nodes[:, 1]
    width_x, height_y = n_cols * wale, m * course
    if load.axis == 0:
        fixed = np.flatnonzero(x < wale / 2)
        moving = np.flatnonzero(x > width_x - wale / 2)
        gauge, across = width_x, height_y
    else:
        sets = []
        for j, below in ((0, True), (m - 1, False)):
            idx = np.flatnonzero(course_of == j)
            mid = 0.5 * (y[idx].min() + y[idx].max())
            sets.append(idx[y[idx] < mid] if below else idx[y[idx] > mid])
        fixed, moving = sets
        gauge, across = height_y, width_x
    if fixed.size == 0 or moving.size == 0:
        raise ParameterError(f"the {load.name.value} grips hold no control point: the fabric is too small")
    if np.intersect1d(fixed, moving).size:
        raise ParameterError(f"the two {load.name.value} grips overlap: the fabric is too small for them")
    mid_x, mid_y = width_x / 2, height_y / 2
    middle_course = [m // 2 - 1, m // 2] if m % 2 == 0 else [m // 2]
    in_middle_course = np.isin(course_of, middle_course)
    if load.axis == 0:
        band = np.abs(x - mid_x) <= wale / 2
        lateral = (np.flatnonzero(band & (course_of == 0)), np.flatnonzero(band & (course_of == m - 1)))
        centre = np.abs(x - mid_x) <= width_x / 4
        edges = (np.flatnonzero(centre & (course_of == 0)), np.flatnonzero(centre & (course_of == m - 1)))
        middle = np.flatnonzero(centre & in_middle_course)
    else:
        lateral = (
            np.flatnonzero(in_middle_course & (x < wale)),
            np.flatnonzero(in_middle_course & (x > width_x - wale)),
        )
        centre = np.abs(y - mid_y) <= height_y / 4
        edges = (np.flatnonzero(centre & (x < wale)), np.flatnonzero(centre & (x > width_x - wale)))
        middle = np.flatnonzero(centre & (np.abs(x - mid_x) <= wale / 2))
    return Grips(load, fixed, moving, gauge, across, lateral, edges, middle)


# ----------------------------------------------------------------------------- the problem


@dataclass
class _EdgeProblem:
    """The working set of a fabric with edges: the energy of every yarn, the free unknowns."""

    n_courses: int
    n_segments: int
    material: RodMaterial
    energy: RodEnergy
    free: IntArray
    curves: CurveSet

    def model(self, z: FloatArray) -> RodEnergy:
        return self.energy

    def move(self, z0: FloatArray, z1: FloatArray) -> float:
        """Largest control-point motion beyond the least-squares in-plane affine map (and Z shift) from z0 to z1, mm."""
        p0, p1 = z0.reshape(-1, 3), z1.reshape(-1, 3)
        A = np.column_stack([p0[:, 0], p0[:, 1], np.ones(p0.shape[0])])
        coef, *_ = np.linalg.lstsq(A, p1[:, :2], rcond=None)
        fit = np.column_stack([A @ coef, p0[:, 2] + float(np.mean(p1[:, 2] - p0[:, 2]))])
        return float(np.linalg.norm(p1 - fit, axis=1).max())

    def crossings(self, z: FloatArray) -> CrossingOrder:
        return edge_crossing_order(self.curves, z.reshape(-1, 3), self.n_courses)

    def periods_positive(self, z: FloatArray) -> bool:
        return True


def _curveset(n_courses: int, n_segments: int) -> CurveSet:
    n_per = n_segments + 3
    pieces = tuple(CurvePiece(start=j * n_per, n_nodes=n_per, course=j, pos0=0.0) for j in range(n_courses))
    return CurveSet(matrix=sp.identity(3 * n_courses * n_per, format="csr"), offset=np.zeros(3 * n_courses * n_per),
                    pieces=pieces)  # fmt: skip


def edge_crossing_order(curves: CurveSet, nodes: FloatArray, n_courses: int) -> CrossingOrder:
    """The crossings in XY of every two courses whose polygons' boxes overlap, and which is in front."""
    n_per = curves.pieces[0].n_nodes
    boxes = [(nodes[j * n_per : (j + 1) * n_per, :2].min(axis=0), nodes[j * n_per : (j + 1) * n_per, :2].max(axis=0))
             for j in range(n_courses)]  # fmt: skip
    keys: list[tuple[int, int, int]] = []
    us: list[tuple[float, float]] = []
    fronts: list[bool] = []
    for a in range(n_courses):
        for b in range(a + 1, n_courses):
            if np.any(boxes[a][1] < boxes[b][0]) or np.any(boxes[b][1] < boxes[a][0]):
                continue
            for c in xy_crossings(curves, nodes, a, b):
                keys.append((a, b, 0))
                us.append((c.u_a, c.u_b))
                fronts.append(c.a_in_front)
    return CrossingOrder(keys, np.array(us, dtype=float).reshape(-1, 2), np.array(fronts, dtype=bool))


def _free(n_nodes: int, g: Grips) -> IntArray:
    keep = np.ones(3 * n_nodes, dtype=bool)
    for idx in (g.fixed, g.moving):
        for d in range(3):
            keep[3 * idx + d] = False
    return np.flatnonzero(keep)


def _centrelines(fabric: FabricCentrelines, z: FloatArray, m: int, per_stitch: int) -> FabricCentrelines:
    polys = z.reshape(m, -1, 3)
    breaks = np.arange(fabric.pattern.n_cols + 1) * per_stitch
    courses = tuple(
        YarnPath(name=c.name, course=c.course, control_points=np.array(p), stitch_breaks=breaks)
        for c, p in zip(fabric.courses, polys)
    )
    return FabricCentrelines(pattern=fabric.pattern, params=fabric.params, courses=courses, cells=fabric.cells)


def _lateral(z: FloatArray, g: Grips) -> float:
    nodes = z.reshape(-1, 3)
    axis = 1 - g.load.axis
    return float(nodes[g.lateral[1], axis].mean() - nodes[g.lateral[0], axis].mean())


def edge_lifts(z: FloatArray, g: Grips) -> FloatArray:
    """(2,) mean Z of each free edge's control points against the middle's, mm."""
    nodes = z.reshape(-1, 3)
    mid = float(nodes[g.middle, 2].mean())
    return np.array([float(nodes[e, 2].mean()) - mid for e in g.edges])


def curl(z: FloatArray, g: Grips, built: FloatArray) -> float:
    """How far a free edge left its built place in Z against the middle: the signed larger of the two, mm.

    Each edge against its own built lift (``built``, :func:`edge_lifts` of the built fabric): the
    built fabric need not be flat (jersey 8 x 8's courses step in Z as built).
    """
    d = edge_lifts(z, g) - built
    return float(d[int(np.argmax(np.abs(d)))])


def _record(
    prob: _EdgeProblem,
    g: Grips,
    eq: Equilibrium,
    strain: float,
    base: tuple[float, FloatArray],
    move: float,
    halvings: int,
    snap: bool,
) -> StepRecord:
    grad = eq.evaluation.gradient
    axis = g.load.axis
    force = float(grad[3 * g.moving + axis].sum())
    fixed = float(grad[3 * g.fixed + axis].sum())
    nodes = eq.z.reshape(-1, 3)
    lateral0, lifts0 = base
    return step_record(
        eq,
        prob.material.radius,
        strain=strain,
        stress=force / g.width,
        free_strains={g.load.lateral: _lateral(eq.z, g) / lateral0 - 1.0},
        move=move,
        halvings=halvings,
        snap=snap,
        measures={
            "force_N": force,
            "fixed_grip_N": fixed,
            "curl_mm": curl(eq.z, g, lifts0),
            "z_range_mm": float(nodes[:, 2].max() - nodes[:, 2].min()),
        },
    )


@dataclass(frozen=True)
class _Setup:
    polys: list[FloatArray]
    m: int
    S: int
    per_stitch: int
    material: RodMaterial
    ref: Reference
    K: int
    grips: Grips
    prob: _EdgeProblem
    z_built: FloatArray
    base: tuple[float, FloatArray]


def _setup(fabric: FabricCentrelines, options: StretchOptions) -> _Setup:
    if fabric.periods is not None:
        raise ParameterError("a tension test between grips needs a fabric with free edges, not a periodic cell")
    load = grip_load(options.load)
    R = fabric.params.yarn_radius
    material = RodMaterial(options.youngs_modulus, options.poisson_ratio, R)
    polys = refine_edge_polygons(fabric.polygons, options.refinement)
    m, S = len(polys), polys[0].shape[0] - 3
    K = samples_per_segment(polys, R)
    ref = reference(polys, str(options.reference), K, R)
    p = fabric.params
    g = grips(load, polys, fabric.pattern.n_cols, p.wale_spacing, p.course_spacing)
    z = np.concatenate([q.reshape(-1) for q in polys])
    cell = edge_cell(m, S)
    energy = RodEnergy(cell, material, ref, K, fabric.pattern.n_cols)
    prob = _EdgeProblem(m, S, material, energy, _free(m * (S + 3), g), _curveset(m, S))
    return _Setup(polys, m, S, NODES_PER_STITCH * options.refinement, material, ref, K, g, prob, z,
                  (_lateral(z, g), edge_lifts(z, g)))  # fmt: skip


def _prescribe(z_rest: FloatArray, g: Grips, eps: float) -> Callable[[FloatArray], FloatArray]:
    idx = 3 * g.moving + g.load.axis
    shift = eps * g.gauge_length

    def apply(zz: FloatArray) -> FloatArray:
        zz[idx] = z_rest[idx] + shift
        return zz

    return apply


def stretch_edges(
    fabric: FabricCentrelines,
    options: StretchOptions,
    progress: Callable[[str, int, int], None] | None = None,
) -> StretchResult:
    """Pull a fabric with free edges between the grips of ``options.load`` to ``options.strain``.

    Raises
    ------
    ParameterError
        The fabric is periodic, or too small for the grips.
    StretchStopped
        The run stopped before its strain; its ``result`` holds the curve so far.
    """
    t_start = time.perf_counter()
    st = _setup(fabric, options)
    g, prob, R, tol = st.grips, st.prob, st.material.radius, options.tolerance
    report = progress or (lambda stage, k, total: None)
    built = RodState(0.0, _centrelines(fabric, st.z_built, st.m, st.per_stitch), None)
    # Strain 0: the built fabric, stress-free (as-built), checked for equilibrium like every state.
    eq = minimize_free(prob.model(st.z_built), st.z_built, prob.free, tol, MAX_MOVE * R)
    z_rest = eq.z.copy()
    records = [_record(prob, g, eq, 0.0, st.base, 0.0, 0, False)]
    rest = RodState(0.0, _centrelines(fabric, z_rest, st.m, st.per_stitch), None)
    seconds: dict[str, float] = {"relax": time.perf_counter() - t_start}
    states: list[RodState] = []
    assert options.strain is not None
    S_max = float(options.strain)
    nominal = S_max / options.steps
    grid = sorted({*(k * nominal for k in range(1, options.steps + 1)), *options.save_at})
    path = ContinuationPath(prob, tol, R, z_rest)
    path.order = prob.crossings(z_rest)
    stops: list[str] = []

    def on_state(eqs: Equilibrium, eps: float, move: float, halvings: int, snap: bool) -> None:
        rec = _record(prob, g, eqs, eps, st.base, move, halvings, snap)
        records.append(rec)
        report("stretch", min(int(eps / nominal + 1e-6), options.steps), options.steps)
        for s in options.save_at:
            if abs(eps - s) <= 1e-9 * max(1.0, s):
                states.append(RodState(eps, _centrelines(fabric, eqs.z, st.m, st.per_stitch), None))
        why = compression_beyond(rec.max_compression, eps)
        if why:
            stops.append(why)
            raise StopMarch

    ok, why = (True, "") if eq.converged else (False, f"the built fabric is not in equilibrium: {eq.message}")
    if ok:
        try:
            ok, why = march(path, grid, lambda e: _prescribe(z_rest, g, e), on_state, nominal)
        except StopMarch:
            ok, why = False, stops[0]
    seconds["total"] = time.perf_counter() - t_start
    seconds["stretch"] = seconds["total"] - seconds["relax"]
    final = RodState(records[-1].strain, _centrelines(fabric, path.z, st.m, st.per_stitch), None)
    if not states or states[-1].strain != final.strain:
        states.append(final)
    res = StretchResult(
        options=options,
        material=st.material,
        records=tuple(records),
        states=tuple(states),
        rest=rest,
        built_lattice=None,
        relaxation=(),
        stop_reason=f"reached strain {S_max:g}" if ok else why,
        completed=ok,
        seconds=seconds,
        snaps=tuple(path.snaps),
        n_unknowns=int(prob.free.size),
        samples_per_segment=st.K,
        gauge_length=g.gauge_length,
        width=g.width,
        grips=(int(g.fixed.size), int(g.moving.size)),
        built=built,
    )
    if not ok:
        raise StretchStopped(why, res)
    return res


def equilibrium_at_edges(
    fabric: FabricCentrelines, result: StretchResult, start: RodState, strain: float
) -> StepRecord:
    """The equilibrium at ``strain`` of ``result``'s problem started from ``start`` (the finite-difference check)."""
    st = _setup(fabric, result.options)
    z_rest = np.concatenate([c.control_points.reshape(-1) for c in result.rest.centrelines.courses])
    z0 = np.concatenate([c.control_points.reshape(-1) for c in start.centrelines.courses])
    z0 = _prescribe(z_rest, st.grips, strain)(z0)
    eq = minimize_free(st.prob.model(z0), z0, st.prob.free, result.options.tolerance, MAX_MOVE * st.material.radius)
    if not eq.converged:
        raise StretchStopped(f"no equilibrium at strain {strain:g}: residual {eq.residual:.3g} N", result)
    return _record(st.prob, st.grips, eq, strain, st.base, 0.0, 0, False)

"""Cell optimization (paper sections 2.2-2.3): scipy quasi-Newton on each cell.

Each cell's free variables (see :mod:`knitcad.knit.unit_cells`) are
optimized against F = alpha F_distance + beta F_bending + gamma F_length, where
the distance term sees the cell's own two splines and the neighbouring cells'
pieces across every boundary -- the other half after mirroring, the left
neighbour's right half, the cells above and below and their halves -- each
represented by this cell's own splines, mirrored, flipped and translated as the
context says.
"""

from __future__ import annotations

import time
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._types import FloatArray
from ..errors import OptimizationError
from ..geometry.curveset import CurvePiece, CurveSet, LengthGroup
from ..geometry.spline import CatmullRom
from ..knit.unit_cells import ALL_CONTEXTS, Relation, UnitCellContext, UnitCellMap, UnitCellNodes, unit_cell_map
from ..parallel import executor as parallel_executor
from ..parallel import map_tasks
from ..params import DEFAULT_TOLERANCES, FabricParams, Tolerances
from .energy import (
    DEFAULT_WEIGHTS,
    STATIONARITY_TOLERANCE,
    Contact,
    EnergyTerms,
    EnergyWeights,
    contact_distances,
    energy_function,
    energy_stationarity,
    group_lengths,
    hessian_function,
)
from .minimize import MinimizeResult, NewtonOptions, minimize
from .proximity import designed_contacts, find_close_pairs

#: Largest move of a control point in one Newton step, in R.
UNIT_CELL_MAX_STEP = 1.0


@dataclass(frozen=True)
class _Transform:
    sx: float
    sz: float
    dx: float
    dy: float


def _apply(matrix: FloatArray, offset: FloatArray, t: _Transform) -> tuple[FloatArray, FloatArray]:
    """Transform the rows of an affine node map (7 nodes x 3 coordinates)."""
    m = matrix.reshape(7, 3, -1).copy()
    b = offset.reshape(7, 3).copy()
    m[:, 0] *= t.sx
    b[:, 0] = t.sx * b[:, 0] + t.dx
    b[:, 1] = b[:, 1] + t.dy
    m[:, 2] *= t.sz
    b[:, 2] *= t.sz
    return m.reshape(21, -1), b.reshape(21)


def unit_cell_curveset(cmap: UnitCellMap) -> CurveSet:
    """The cell's own splines (active) and its neighbours' replicas (passive)."""
    ctx, p = cmap.context, cmap.params
    W, C = p.wale_spacing, p.course_spacing
    f_left = -1.0 if ctx.left is Relation.DIFFERENT else 1.0
    f_above = -1.0 if ctx.above is Relation.DIFFERENT else 1.0
    f_below = -1.0 if ctx.below is Relation.DIFFERENT else 1.0
    leg_m, leg_b = cmap.matrix[:21], cmap.offset[:21]
    head_m, head_b = cmap.matrix[21:], cmap.offset[21:]
    mats: list[FloatArray] = []
    offs: list[FloatArray] = []
    pieces: list[CurvePiece] = []

    def add(which: str, t: _Transform, course: int, mirrored: int, active: bool, label: str) -> None:
        m0, b0 = (leg_m, leg_b) if which == "leg" else (head_m, head_b)
        # Heads are stored in the frame of their own course, one below the legs.
        dy = t.dy - (C if which == "head" else 0.0)
        m, b = _apply(m0, b0, _Transform(t.sx, t.sz, t.dx, dy))
        start = sum(x.shape[0] for x in mats) // 3
        mats.append(m)
        offs.append(b)
        # Yarn positions (segments) within one stitch: legs 0..4, head 4..8,
        # mirrored halves run backwards from 16 (right) or 0 (left neighbour).
        base = 0.0 if which == "leg" else 4.0
        if mirrored == 0:
            pos0, direction = base, 1
        elif mirrored == 1:  # right half
            pos0, direction = 16.0 - base, -1
        else:  # left neighbour's right half
            pos0, direction = -base, -1
        pieces.append(
            CurvePiece(
                start=start, n_nodes=7, course=course, pos0=pos0, direction=direction, active=active, label=label
            )
        )

    for which, course in (("leg", 0), ("head", -1)):
        add(which, _Transform(1, 1, 0, 0), course, 0, True, f"own {which}")
    for which, course in (("leg", 0), ("head", -1)):
        add(which, _Transform(-1, 1, W, 0), course, 1, False, f"right {which}")
        add(which, _Transform(-1, f_left, 0, 0), course, 2, False, f"left {which}")
    for shift, flip, name in ((C, f_above, "above"), (-C, f_below, "below")):
        dc = 1 if shift > 0 else -1
        for which, course in (("leg", dc), ("head", dc - 1)):
            add(which, _Transform(1, flip, 0, shift), course, 0, False, f"{name} {which}")
            add(which, _Transform(-1, flip, W, shift), course, 1, False, f"{name} right {which}")
            add(which, _Transform(-1, flip * f_left, 0, shift), course, 2, False, f"{name} left {which}")
    matrix = np.concatenate(mats)
    offset = np.concatenate(offs)
    cs = CurveSet(matrix=matrix, offset=offset, pieces=tuple(pieces))
    # Length targets: each own spline keeps its initial length.
    nodes = cs.nodes(cmap.x0)
    groups = (
        LengthGroup(piece=0, first_segment=0, n_segments=4, target=1.0, label="leg"),
        LengthGroup(piece=1, first_segment=0, n_segments=4, target=1.0, label="head"),
    )
    probe = CurveSet(matrix=matrix, offset=offset, pieces=tuple(pieces), length_groups=groups)
    lengths = group_lengths(probe, nodes)
    targeted = tuple(
        LengthGroup(piece=g.piece, first_segment=0, n_segments=4, target=float(L), label=g.label)
        for g, L in zip(groups, lengths)
    )
    return CurveSet(matrix=matrix, offset=offset, pieces=tuple(pieces), length_groups=targeted)


def unit_cell_contacts(cs: CurveSet, nodes: FloatArray) -> tuple[Contact, ...]:
    """Return the designed contacts of a cell: crossings of an active piece with another yarn.

    Parameters
    ----------
    cs : CurveSet
        The cell's curve set (:func:`unit_cell_curveset`).
    nodes : (N, 3) float
        Its control points.

    Returns
    -------
    tuple of Contact
        One per crossing in the XY projection.
    """
    pairs: list[tuple[int, int]] = []
    seen: set[tuple[int, int]] = set()
    for a, pa in enumerate(cs.pieces):
        if not pa.active:
            continue
        for b, pb in enumerate(cs.pieces):
            if b == a or pb.course == pa.course or (b, a) in seen:
                continue
            seen.add((a, b))
            pairs.append((a, b))
    return designed_contacts(cs, nodes, pairs)


@dataclass(frozen=True)
class UnitCellResult:
    """An optimized unit cell and the figures it was accepted on.

    Distances are centreline distances; ``contact_gaps`` and ``min_gap`` are
    surface gaps (distance - 2 R). ``lengths``/``target_lengths`` (2,) are the
    leg and head spline lengths. ``minimization`` is the minimizer's own
    record (the free variables reached, iterations, convergence).
    """

    context: UnitCellContext
    nodes: UnitCellNodes
    energy: EnergyTerms
    initial_energy: EnergyTerms
    minimization: MinimizeResult
    seconds: float
    contact_gaps: FloatArray
    min_gap: float
    min_curvature_radius: float
    lengths: FloatArray
    target_lengths: FloatArray

    def summary(self) -> dict[str, Any]:
        """Return the figures as a JSON-ready dict (the cell cache and ``knitcad cells --json``)."""
        return {
            "context": self.context.name,
            "index": self.context.index,
            "energy": {
                "total": self.energy.total,
                "distance": self.energy.distance,
                "bending": self.energy.bending,
                "curvature": self.energy.curvature,
                "length": self.energy.length,
            },
            "iterations": self.minimization.nit,
            "evaluations": self.minimization.nfev,
            "converged": self.minimization.converged,
            "minimization": self.minimization.summary(),
            "seconds": self.seconds,
            "min_gap": self.min_gap,
            "contact_gaps": [float(g) for g in self.contact_gaps],
            "min_curvature_radius": self.min_curvature_radius,
            "lengths": [float(v) for v in self.lengths],
            "target_lengths": [float(v) for v in self.target_lengths],
        }


def optimize_unit_cell(
    context: UnitCellContext,
    params: FabricParams,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    check: bool = True,
    stationarity_tolerance: float = STATIONARITY_TOLERANCE,
) -> UnitCellResult:
    """Optimize one cell; with ``check``, raise :class:`OptimizationError` when a requirement is not met."""
    t0 = time.perf_counter()
    cmap = unit_cell_map(context, params)
    cs = unit_cell_curveset(cmap)
    contacts = unit_cell_contacts(cs, cs.nodes(cmap.x0))
    R, D, ell = params.yarn_radius, params.contact_distance, params.course_spacing
    fun = energy_function(cs, contacts, R, D, ell, weights)
    hess = hessian_function(cs, contacts, R, D, ell, weights)
    _, _, e0 = fun(cmap.x0, True)
    res = minimize(
        fun,
        cmap.x0,
        hess,
        stationarity=energy_stationarity(R, weights, stationarity_tolerance),
        options=NewtonOptions(max_step=UNIT_CELL_MAX_STEP * R),
    )
    x = res.x
    _, _, e1 = fun(x, True)
    nodes = cs.nodes(x)
    gaps = contact_distances(cs, nodes, contacts).distance - 2 * R
    close = find_close_pairs(cs, nodes, 4 * R)
    min_gap = float(close.distance.min()) - 2 * R if close.size else float("inf")
    kmax = 0.0
    for k in (0, 1):
        spl = CatmullRom(cs.piece_nodes(nodes, k))
        u = np.linspace(0, spl.n_segments, 401)
        kmax = max(kmax, float(spl.curvature(u).max()))
    result = UnitCellResult(
        context=context,
        nodes=cmap.nodes(x),
        energy=e1,
        initial_energy=e0,
        minimization=res,
        seconds=time.perf_counter() - t0,
        contact_gaps=gaps,
        min_gap=min_gap,
        min_curvature_radius=1.0 / kmax,
        lengths=group_lengths(cs, nodes),
        target_lengths=np.array([g.target for g in cs.length_groups]),
    )
    if check:
        check_unit_cell(result, params, tolerances)
    return result


def check_unit_cell(result: UnitCellResult, params: FabricParams, tolerances: Tolerances = DEFAULT_TOLERANCES) -> None:
    """Raise :class:`OptimizationError` naming the first unmet requirement."""
    R = params.yarn_radius
    name = f"cell {result.context.name}"
    if not result.minimization.success:
        raise OptimizationError(f"{name}: the optimizer did not converge ({result.minimization.message})")
    if result.min_gap < -tolerances.interpenetration * R:
        raise OptimizationError(
            f"{name}: yarns interpenetrate by {-result.min_gap:.4g} mm "
            f"({-result.min_gap / R:.3g} R; allowed {tolerances.interpenetration:g} R): "
            f"no loop of these parameters avoids overlap -- increase wale/course spacing or reduce the yarn radius"
        )
    dev = np.abs(result.contact_gaps - params.contact_gap)
    if dev.size and dev.max() > tolerances.contact * R:
        raise OptimizationError(
            f"{name}: a contact misses its target gap {params.contact_gap:g} mm by {dev.max():.4g} mm "
            f"({dev.max() / R:.3g} R; allowed {tolerances.contact:g} R)"
        )
    if result.min_curvature_radius < tolerances.min_curvature_radius * R:
        raise OptimizationError(
            f"{name}: the yarn bends to a radius of {result.min_curvature_radius:.4g} mm, below "
            f"{tolerances.min_curvature_radius:g} R = {tolerances.min_curvature_radius * R:.4g} mm "
            f"(by {tolerances.min_curvature_radius * R - result.min_curvature_radius:.3g} mm): the tube would fold"
        )
    rel = np.abs(result.lengths / result.target_lengths - 1.0)
    if rel.max() > tolerances.length:
        raise OptimizationError(
            f"{name}: a spline's length is {rel.max():.1%} off its target (allowed {tolerances.length:.0%})"
        )


#: Seconds one cell's optimization takes, about (0.11 s measured, eight in
#: 0.9 s): eight never repay starting workers.
UNIT_CELL_SECONDS = 0.1


def _optimize_one(args: tuple[int, FabricParams, EnergyWeights, Tolerances, bool]) -> UnitCellResult:
    index, params, weights, tolerances, check = args
    return optimize_unit_cell(ALL_CONTEXTS[index], params, weights, tolerances, check)


def optimize_unit_cells(
    params: FabricParams,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    workers: int = 1,
    check: bool = True,
    executor: Executor | None = None,
) -> tuple[UnitCellResult, ...]:
    """Optimize all eight cells.

    Through ``executor`` when given (where the work pays for starting
    workers, :func:`knitcad.parallel.map_tasks`), else in ``workers``
    processes (1 = in this process).
    """
    jobs = [(k, params, weights, tolerances, check) for k in range(8)]
    if executor is not None:
        return tuple(map_tasks(executor, _optimize_one, jobs, seconds=UNIT_CELL_SECONDS * len(jobs)))
    if workers <= 1:
        return tuple(_optimize_one(j) for j in jobs)
    with parallel_executor(workers) as pool:
        return tuple(map_tasks(pool, _optimize_one, jobs))

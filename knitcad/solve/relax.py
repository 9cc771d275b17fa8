"""Fabric relaxation: the cells' energy, minimized once more on the assembled fabric.

A cell is optimized against replicas of itself as its
neighbours, which is exact where every neighbour uses the same cell (jersey,
rib, garter, seed away from the edges) but not where cells of different
contexts meet (the paper's random pattern, 2 x 2 rib), nor at the fabric's
edges. Relaxation starts from the assembled centrelines and minimizes the same
F = alpha F_distance + beta F_bending + gamma F_length over every control
point of the fabric, with the same locks (sinker and apex nodes fixed in X and
Y, necks in Y: W and C stay exact), the contacts being every crossing of two
courses in the XY projection and the length targets each half-stitch's leg and
head as assembled. It moves the junctions between unlike cells and the edges;
where the assembly is already optimal it stops at once.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
import scipy.sparse as sp

from .._types import FloatArray
from ..geometry.centreline import course_name
from ..geometry.curveset import CurvePiece, CurveSet, LengthGroup
from ..geometry.periodic import PeriodicCurveSet, with_images
from ..knit.assembly import (
    APEX,
    NECK_LEFT,
    NECK_RIGHT,
    NODES_PER_STITCH,
    SINKER,
    FabricCentrelines,
    periodic_part,
    repeat_periodic,
)
from ..params import DEFAULT_TOLERANCES, Tolerances
from .energy import (
    DEFAULT_WEIGHTS,
    Contact,
    EnergyTerms,
    EnergyWeights,
    contact_distances,
    energy_function,
    group_lengths,
)
from .minimize import MinimizeResult, minimize_energy
from .proximity import course_pairs, designed_contacts, find_close_pairs, interaction_reach


def _locked_coords(n_cols: int, n_nodes: int, periodic: bool = False) -> dict[int, str]:
    """Node index -> locked coordinates ('xy' or 'y') of one course polygon."""
    locked: dict[int, str] = {}
    for i in range(n_cols):
        base = 1 + NODES_PER_STITCH * i
        locked[base + SINKER] = "xy"
        locked[base + APEX] = "xy"
        locked[base + NECK_LEFT] = "y"
        locked[base + NECK_RIGHT] = "y"
    if not periodic:
        locked[n_nodes - 2] = "xy"  # end sinker
    return locked


#: A node coordinate as an affine expression: ([(variable, factor), ...], constant).
_Expr = tuple[list[tuple[int, float]], float]


def _course_expressions(poly: FloatArray, n_cols: int, W: float, periodic: bool, x0: list[float]) -> list[_Expr]:
    """Every coordinate of one course polygon as an affine function of the free variables.

    Appends the course's new free variables (their current values) to ``x0``
    and returns one expression per coordinate, node-major: (3 n_nodes,).
    Free edges: the phantom ends mirror their neighbours in the end sinkers'
    planes. Periodic: the nodes beyond the period are the period's own
    shifted by ``n W`` (the curve is periodic by construction), and at every
    apex the nodes either side share Y and Z, so the tangent there is along
    X: the cells are mirror-symmetric about the column's centre plane, and a
    cut of the periodic cell through an apex is then a section exactly on
    the plane ``x = const`` (:mod:`knitcad.solve.periodic_box`).
    """
    n = poly.shape[0]
    locked = _locked_coords(n_cols, n, periodic)
    expr: dict[tuple[int, int], _Expr] = {}
    linked: dict[tuple[int, int], tuple[int, int]] = {}
    if periodic:
        for i in range(n_cols):
            apex = 1 + NODES_PER_STITCH * i + APEX
            for c in (1, 2):
                linked[(apex + 1, c)] = (apex - 1, c)
    for k in range(1, n - 1 if not periodic else n - 2):
        for c, coord in enumerate("xyz"):
            if coord in locked.get(k, "") or (k, c) in linked:
                continue
            expr[(k, c)] = ([(len(x0), 1.0)], 0.0)
            x0.append(float(poly[k, c]))
    out: list[_Expr] = []
    for k in range(n):
        for c in range(3):
            if (k, c) in expr:
                out.append(expr[(k, c)])
            elif (k, c) in linked:
                out.append(expr.get(linked[(k, c)], ([], float(poly[linked[(k, c)]]))))
            elif periodic and k in (0, n - 2, n - 1):
                # Wrap-around: node 0 is node n - 3 one period back, nodes
                # n - 2 and n - 1 are nodes 1 and 2 one period on.
                src, shift = (n - 3, -n_cols * W) if k == 0 else (k - (n - 3), n_cols * W)
                terms, const = expr.get((src, c), ([], float(poly[src, c])))
                out.append((terms, const + (shift if c == 0 else 0.0)))
            elif not periodic and k in (0, n - 1):
                # Phantom ends: the neighbour node mirrored in the end sinker's plane.
                src = 2 if k == 0 else n - 3
                plane = 0.0 if k == 0 else n_cols * W
                terms, const = expr.get((src, c), ([], float(poly[src, c])))
                if c == 0:
                    out.append(([(v, -f) for v, f in terms], 2.0 * plane - const))
                else:
                    out.append((terms, const))
            else:
                out.append(([], float(poly[k, c])))
    return out


@dataclass(frozen=True)
class FabricProblem:
    """The relaxation problem of one fabric.

    ``curveset`` holds one active piece per course; for a periodic fabric
    its images follow (``periodic`` says which piece is what).
    """

    curveset: CurveSet
    x0: FloatArray
    contacts: tuple[Contact, ...]
    n_nodes: tuple[int, ...]
    periodic: PeriodicCurveSet | None = None


def fabric_problem(fabric: FabricCentrelines) -> FabricProblem:
    """Return the relaxation problem of a fabric: free variables, locks, length groups, contacts."""
    polys = fabric.polygons
    W = fabric.params.wale_spacing
    n_cols = fabric.pattern.n_cols
    periodic = fabric.periods is not None
    rows, cols, vals = [], [], []
    offset: list[float] = []
    x0: list[float] = []
    pieces = []
    start = 0
    for j, poly in enumerate(polys):
        n = poly.shape[0]
        for r, (terms, const) in enumerate(_course_expressions(poly, n_cols, W, periodic, x0), start=3 * start):
            for v, f in terms:
                rows.append(r)
                cols.append(v)
                vals.append(f)
            offset.append(const)
        pieces.append(
            CurvePiece(start=start, n_nodes=n, course=j, pos0=0.0, direction=1, active=True, label=course_name(j))
        )
        start += n
    n_free = len(x0)
    matrix = sp.csr_matrix((vals, (rows, cols)), shape=(3 * start, n_free))
    groups = []
    for j in range(len(polys)):
        for i in range(n_cols):
            for part, name in enumerate(("left leg", "left head", "right head", "right leg")):
                groups.append(
                    LengthGroup(
                        piece=j,
                        first_segment=NODES_PER_STITCH * i + 4 * part,
                        n_segments=4,
                        target=1.0,
                        label=f"course {j} stitch {i} {name}",
                    )
                )
    cs = CurveSet(matrix=matrix, offset=np.asarray(offset), pieces=tuple(pieces), length_groups=tuple(groups))
    x0a = np.asarray(x0)
    nodes = cs.nodes(x0a)
    targets = group_lengths(cs, nodes)
    targeted = tuple(
        LengthGroup(g.piece, g.first_segment, g.n_segments, float(t), g.label) for g, t in zip(groups, targets)
    )
    cs = CurveSet(matrix=matrix, offset=np.asarray(offset), pieces=tuple(pieces), length_groups=targeted)
    images = None
    pairs = course_pairs(len(polys))
    if fabric.periods is not None:
        images = with_images(cs, nodes, fabric.periods, interaction_reach(fabric.params))
        cs = images.curveset
        nodes = cs.nodes(x0a)
        pairs = images.contact_pairs()
    contacts = designed_contacts(cs, nodes, pairs)
    return FabricProblem(
        curveset=cs, x0=x0a, contacts=contacts, n_nodes=tuple(p.shape[0] for p in polys), periodic=images
    )


@dataclass(frozen=True)
class RelaxResult:
    """Outcome of :func:`relax_fabric`.

    Attributes
    ----------
    centrelines : FabricCentrelines
        The relaxed courses.
    energy, initial_energy : EnergyTerms
        F's terms after and before.
    minimization : MinimizeResult
        The minimizer's own record: iterations, evaluations, convergence
        and how it ended. A periodic fabric relaxed as its smallest repeat
        (see :func:`relax_fabric`) holds that repeat's minimization.
    seconds : float
        Time taken.
    n_free, n_contacts : int
        Free variables and designed contacts of the problem.
    """

    centrelines: FabricCentrelines
    energy: EnergyTerms
    initial_energy: EnergyTerms
    minimization: MinimizeResult
    seconds: float
    n_free: int
    n_contacts: int


#: The fabric's F is dominated by bending summed over every stitch, whose slow
#: polishing changes the shape by hundredths of a millimetre; the run ends on
#: the geometric test in :func:`relax_fabric` (or scipy's own stop).
RELAX_OPTIONS = {"ftol": 1e-9, "maxiter": 4000}


#: Relative change of F over ten iterations below which a relaxation whose
#: contacts have settled is done (see relax_fabric).
STATIONARY = 1e-4
#: The same for a periodic cell, and its further L-BFGS-B settings: by
#: default those of any fabric. The run then stops well short of the
#: minimum (jersey 1 x 1: F 12 % above it, the legs 2.4 R from it), where
#: the legs still slide slowly in X; full convergence costs 50 times more
#: for jersey and minutes for the paper's 4 x 4 (README, "Repeats of one
#: fabric"). A larger repeat of a cell is relaxed as the cell (see
#: relax_fabric), so it does not matter to the agreement between sizes.
PERIODIC_STATIONARY = STATIONARY
PERIODIC_OPTIONS: dict[str, float] = {}

#: Factor on alpha for the relaxation (see relax_fabric).
RELAX_CONTACT_STIFFENING = 4.0
#: Further runs allowed when a run stops before the contacts have settled.
RELAX_ROUNDS = 3


def _scaled(fun: Callable[..., tuple[Any, ...]], scale: float) -> Callable[[FloatArray], tuple[float, FloatArray]]:
    """``fun`` in the variables ``y = x / scale``: returns F and dF/dy."""

    def objective(y: FloatArray) -> tuple[float, FloatArray]:
        f, g = fun(scale * y)
        return f, scale * g

    return objective


def relax_fabric(
    fabric: FabricCentrelines,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    smallest_repeat: bool = True,
) -> RelaxResult:
    """Minimize the cost function over the assembled fabric's control points.

    A periodic fabric whose pattern repeats in a smaller rectangle (jersey
    2 x 2 is jersey 1 x 1 four times; the paper's 8 x 8 its 4 x 4) and
    whose start does too is relaxed as that smallest repeat, then repeated:
    cells of one fabric at any repeat size then relax to the same
    centrelines (to rounding), and the larger ones cost no more than the
    smallest. Relaxed as a whole, an optimizer path on the larger cell
    drifts from the repeated path of the smaller by rounding (1e-13 R at the
    start, 1e-3 R after 20 iterations for jersey), and where the run stops
    depends on that path (``scripts/periodic_repeats.py``). The minimum of
    the smallest repeat is a stationary point of the larger one (by
    symmetry); that it is also the larger one's minimum was checked by
    relaxing jersey 2 x 2 as a whole to full convergence (within 6e-4 R of
    1 x 1 repeated), not by a proof: a larger repeat could buckle into a
    lower state that breaks the smaller period, which this does not seek.
    ``smallest_repeat=False`` relaxes the cell as a whole.
    """
    if fabric.periodic and smallest_repeat:
        part, nx, ny = fabric.pattern.smallest_repeat()
        if (nx, ny) != (1, 1):
            small = periodic_part(fabric, part)
            back = repeat_periodic(small, nx, ny).polygons
            tol = 1e-9 * fabric.params.wale_spacing
            if all(np.abs(a - b).max() <= tol for a, b in zip(back, fabric.polygons)):
                return _repeated(_relax(small, weights, tolerances), fabric, nx, ny)
    return _relax(fabric, weights, tolerances)


def _repeated(res: RelaxResult, fabric: FabricCentrelines, nx: int, ny: int) -> RelaxResult:
    """The relaxation of the smallest repeat ``res`` as that of ``fabric``, its ``nx`` x ``ny`` repeat.

    F of a repeat is F of the cell times the copies, each interaction being
    counted once in either (``tests/solve/test_periodic_relax.py``); so are
    the free variables and the contacts (every stitch has the same).
    """
    k = nx * ny
    polygons = list(repeat_periodic(res.centrelines, nx, ny).polygons)

    def times(e: EnergyTerms) -> EnergyTerms:
        return EnergyTerms(**{f.name: k * getattr(e, f.name) for f in fields(e)})

    return replace(
        res,
        centrelines=fabric.with_polygons(polygons),
        energy=times(res.energy),
        initial_energy=times(res.initial_energy),
        n_free=k * res.n_free,
        n_contacts=k * res.n_contacts,
    )


def _relax(
    fabric: FabricCentrelines, weights: EnergyWeights = DEFAULT_WEIGHTS, tolerances: Tolerances = DEFAULT_TOLERANCES
) -> RelaxResult:
    """Minimize the cost function over the fabric's control points, as given."""
    t0 = time.perf_counter()
    # Contacts held four times stiffer than in the cells: on the whole fabric,
    # locked nodes and the edges leave some contacts fewer ways to close, and a
    # softer pull would leave them a few thousandths of R apart. The curvature
    # barrier and the length term are stiffened alike, so the stronger pull can
    # neither bend the yarn past the barrier nor stretch it.
    weights = replace(
        weights,
        alpha=RELAX_CONTACT_STIFFENING * weights.alpha,
        gamma=RELAX_CONTACT_STIFFENING * weights.gamma,
        curvature=RELAX_CONTACT_STIFFENING * weights.curvature,
    )
    prob = fabric_problem(fabric)
    p = fabric.params
    R, D, ell = p.yarn_radius, p.contact_distance, p.course_spacing
    cs = prob.curveset
    fun = energy_function(cs, prob.contacts, R, D, ell, weights)
    _, _, e0 = fun(prob.x0, True)
    last = [float("inf")]
    scale, options, stationary = 1.0, dict(RELAX_OPTIONS), STATIONARY
    if fabric.periodic:
        # The optimizer works on x / sqrt(stitches): L-BFGS-B's first step has
        # unit length in its variables, so each stitch of a repeat then moves
        # alike however many stitches the repeat holds, and the iterates of a
        # repeat of k copies of a cell are the cell's own, copied (L-BFGS-B is
        # otherwise invariant under a uniform scaling). The gradient test is
        # off for the same reason (its norm grows with the copies); F's
        # relative change and the geometric test below end the run.
        scale = float(np.sqrt(fabric.pattern.n_cols * fabric.pattern.n_rows))
        options["gtol"] = 0.0
        options.update(PERIODIC_OPTIONS)
        stationary = PERIODIC_STATIONARY
    objective = fun if scale == 1.0 else _scaled(fun, scale)

    def settled(x: FloatArray, f: float) -> str | None:
        """Return a reason when converged, else None.

        Converged once contacts and overlaps sit well inside their
        tolerances and F changes by less than ``stationary`` (relative) over
        ``check_every`` iterations: what remains is the slow polishing of
        bending, which moves the yarn by hundredths of a millimetre.
        """
        nodes = cs.nodes(x)
        dev = np.abs(contact_distances(cs, nodes, prob.contacts).distance - D).max() if prob.contacts else 0.0
        close = find_close_pairs(cs, nodes, D)
        depth = float((D - close.distance).max()) if close.size else 0.0
        stalled = last[0] - f <= stationary * max(abs(f), 1.0)
        last[0] = f
        # Depth below 2R + gap that still leaves a surface gap of half the target.
        if (
            stalled
            and dev <= 0.5 * tolerances.contact * R
            and depth <= 0.5 * p.contact_gap + 0.5 * tolerances.interpenetration * R
        ):
            return f"contacts within {dev / R:.1e} R, overlaps settled, F stationary to {stationary:g}"
        return None

    def stop(y: FloatArray, f: float) -> str | None:
        return settled(scale * y, f)

    res = minimize_energy(objective, prob.x0 / scale, stop=stop, check_every=10, **options)
    # A run can end on scipy's own test (or a line search at its precision
    # limit) before the contacts have settled; go on from where it stopped,
    # with fresh curvature memory, a few times.
    for _ in range(RELAX_ROUNDS):
        if res.stopped:
            break
        last[0] = res.fun
        if stop(res.x, res.fun):
            break
        more = minimize_energy(objective, res.x, stop=stop, check_every=10, **options)
        res = replace(
            more,
            nit=res.nit + more.nit,
            nfev=res.nfev + more.nfev,
            restarts=res.restarts + more.restarts,
        )
    res = replace(res, x=scale * res.x)
    _, _, e1 = fun(res.x, True)
    nodes = cs.nodes(res.x)
    polys, s = [], 0
    for n in prob.n_nodes:
        polys.append(nodes[s : s + n].copy())
        s += n
    return RelaxResult(
        centrelines=fabric.with_polygons(polys),
        energy=e1,
        initial_energy=e0,
        minimization=res,
        seconds=time.perf_counter() - t0,
        n_free=prob.x0.size,
        n_contacts=len(prob.contacts),
    )

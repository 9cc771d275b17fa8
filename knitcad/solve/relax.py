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
from dataclasses import dataclass, fields, replace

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
    STATIONARITY_TOLERANCE,
    Contact,
    EnergyTerms,
    EnergyWeights,
    energy_function,
    energy_stationarity,
    group_lengths,
    hessian_function,
)
from .minimize import MinimizeResult, NewtonOptions, minimize
from .proximity import course_pairs, designed_contacts, interaction_reach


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


#: Factor on alpha for the relaxation (see relax_fabric).
RELAX_CONTACT_STIFFENING = 4.0

#: Largest move of a control point in one Newton step, in R (the trust
#: region's radius at the start and at most).
RELAX_MAX_STEP = 1.0
#: Newton steps at most: a run that needs more ends unconverged, and says so.
RELAX_MAX_ITERATIONS = 2000


def relax_fabric(
    fabric: FabricCentrelines,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    smallest_repeat: bool = True,
    stationarity_tolerance: float = STATIONARITY_TOLERANCE,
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
                return _repeated(_relax(small, weights, stationarity_tolerance), fabric, nx, ny)
    return _relax(fabric, weights, stationarity_tolerance)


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
    fabric: FabricCentrelines,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
    stationarity_tolerance: float = STATIONARITY_TOLERANCE,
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
    hess = hessian_function(cs, prob.contacts, R, D, ell, weights)
    _, _, e0 = fun(prob.x0, True)
    res = minimize(
        fun,
        prob.x0,
        hess,
        stationarity=energy_stationarity(R, weights, stationarity_tolerance),
        options=NewtonOptions(max_step=RELAX_MAX_STEP * R, max_iterations=RELAX_MAX_ITERATIONS),
    )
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

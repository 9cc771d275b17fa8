#!/usr/bin/env python3
"""Do periodic cells of one fabric at different repeat sizes relax to the same centrelines?

    python scripts/periodic_repeats.py [--only jersey|paper ...] [--out FILE] [--diagnose]

Pairs: jersey 1 x 1 against 2 x 2, and the paper's 4 x 4 against 8 x 8 (the
4 x 4 repeated 2 x 2, :meth:`~knitcad.knit.pattern.Pattern.repeated`). Both
cells of a pair are built with ``knitcad.build(..., periodic=True)``; the
small cell's relaxed control polygons are tiled k x k (course ``j + b m``
of the tiling is course ``j`` translated by ``b py``, its period repeated k
times along X with shifts ``a px``: the same node layout as the big cell's
course polygon) and compared with the big cell's, node by node.

Rigid modes: the energy and the locks leave one rigid motion of a periodic
cell free, a translation of the whole fabric along Z (X and Y of sinkers and
apexes are locked, so no X or Y slide). The figures are given raw and with
the mean Z difference removed (``max_dist_R`` / ``max_dist_R_no_z``); the
Z offset found is reported.

``--whole`` relaxes the big cell as a whole instead of as its smallest
repeat (``relax_fabric(..., smallest_repeat=False)``). Before issue 22 its
figures were the optimizer's path drifting (L-BFGS-B stopped far from the
minimum, where the path had taken it); with the Newton minimizer both
cells are relaxed to stationarity and the figure is how far apart the two
minima are.

``--diagnose`` adds, per pair: F of the big cell at its relaxed state and at
the small cell's tiled (``k^2`` F_small expected), the gradient norm of the
big problem there, and the distance reached when the big cell is relaxed
starting from the tiled small cell.

Output: JSON on stdout (and to ``--out``) with the figures and timings.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace

import numpy as np
from scipy.sparse.linalg import lsqr

import knitcad
from knitcad.knit.assembly import FabricCentrelines, repeat_periodic
from knitcad.knit.pattern import resolve_pattern
from knitcad.solve.energy import energy_function
from knitcad.solve.relax import RELAX_CONTACT_STIFFENING, fabric_problem, relax_fabric

PAIRS = {"jersey": ("jersey:1x1", 2), "paper": ("paper", 2)}


def tiled_polygons(small: FabricCentrelines, k: int) -> list[np.ndarray]:
    """The small cell's control polygons tiled k x k, laid out as a (k n) x (k m) cell's: list of (16 k n + 3, 3)."""
    return list(repeat_periodic(small, k, k).polygons)


def compare(big: list[np.ndarray], tiled: list[np.ndarray], R: float) -> dict[str, object]:
    """Max node distance between two sets of course polygons, raw and with the mean Z offset removed."""
    diff = np.concatenate([b - t for b, t in zip(big, tiled)])
    dz = float(diff[:, 2].mean())
    no_z = diff - np.array([0.0, 0.0, dz])
    per_course = [float(np.linalg.norm(b - t - [0, 0, dz], axis=1).max() / R) for b, t in zip(big, tiled)]
    return {
        "max_dist_R": float(np.linalg.norm(diff, axis=1).max() / R),
        "max_dist_R_no_z": float(np.linalg.norm(no_z, axis=1).max() / R),
        "z_offset_R": dz / R,
        "mean_x_offset_R": float(diff[:, 0].mean() / R),
        "per_course_R_no_z": per_course,
    }


def problem_energy(fabric: FabricCentrelines, polys: list[np.ndarray], model: knitcad.FabricModel) -> dict[str, float]:
    """F (the relaxation's weights) and its gradient norm for ``polys`` in the problem of ``fabric``."""
    w = model.weights
    w = replace(
        w,
        alpha=RELAX_CONTACT_STIFFENING * w.alpha,
        gamma=RELAX_CONTACT_STIFFENING * w.gamma,
        curvature=RELAX_CONTACT_STIFFENING * w.curvature,
    )
    # The problem's length targets and contacts come from the assembled state.
    prob = fabric_problem(fabric)
    p = fabric.params
    fun = energy_function(prob.curveset, prob.contacts, p.yarn_radius, p.contact_distance, p.course_spacing, w)
    # Free variables from the polygons: least squares on the affine map (exact: it has full column rank).
    cs = prob.curveset
    m = cs.matrix[: 3 * sum(prob.n_nodes)]
    target = np.concatenate(polys).ravel() - cs.offset[: m.shape[0]]
    x = lsqr(m, target, atol=1e-14, btol=1e-14, iter_lim=100000)[0]
    f, g = fun(x)
    return {"F": float(f), "grad_norm": float(np.linalg.norm(g)), "fit_residual": float(np.abs(m @ x - target).max())}


def run_pair(name: str, diagnose: bool, whole: bool) -> dict[str, object]:
    spec, k = PAIRS[name]
    small_pat = resolve_pattern(spec)
    big_pat = small_pat.repeated(k, k)
    t0 = time.perf_counter()
    small = knitcad.build(small_pat, periodic=True)
    t1 = time.perf_counter()
    big = knitcad.build(big_pat, periodic=True, relax=not whole, require_valid=not whole)
    if whole:
        # The big cell relaxed as a whole (no smallest-repeat shortcut): the behaviour before it.
        big_relax = relax_fabric(big.assembled, big.weights, big.tolerances, smallest_repeat=False)
    else:
        assert big.relaxation is not None
        big_relax = big.relaxation
    t2 = time.perf_counter()
    R = small.params.yarn_radius
    assert small.relaxation is not None
    sc, bc = small.relaxation.centrelines, big_relax.centrelines
    tiled = tiled_polygons(sc, k)
    out: dict[str, object] = {
        "small": small_pat.to_string(),
        "big": big_pat.to_string(),
        "tiles": k,
        "big_relaxed_as": "whole cell" if whole else "default build (smallest repeat, repeated)",
        "relaxed": compare(list(bc.polygons), tiled, R),
        "assembled": compare(list(big.assembled.polygons), tiled_polygons(small.assembled, k), R),
        "seconds": {"small_build": t1 - t0, "big_build": t2 - t1},
        "relax_seconds": {"small": small.relaxation.seconds, "big": big_relax.seconds},
        "iterations": {"small": small.relaxation.minimization.nit, "big": big_relax.minimization.nit},
        "messages": {"small": small.relaxation.minimization.message, "big": big_relax.minimization.message},
        "converged": {"small": small.relaxation.minimization.converged, "big": big_relax.minimization.converged},
        "gradient_norm": {
            "small": small.relaxation.minimization.gradient_norm,
            "big": big_relax.minimization.gradient_norm,
        },
        "F": {"small": small.relaxation.energy.total, "big": big_relax.energy.total},
    }
    if diagnose:
        out["F_big_at_tiled_small"] = problem_energy(big.assembled, tiled, big)
        out["F_big_at_big"] = problem_energy(big.assembled, list(bc.polygons), big)
        out["F_small_at_small"] = problem_energy(small.assembled, list(sc.polygons), small)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--only", nargs="*", choices=sorted(PAIRS), default=list(PAIRS))
    ap.add_argument("--out", default=None)
    ap.add_argument("--diagnose", action="store_true")
    ap.add_argument("--whole", action="store_true", help="relax the big cell as a whole (the behaviour before)")
    args = ap.parse_args()
    result = {name: run_pair(name, args.diagnose, args.whole) for name in args.only}
    text = json.dumps(result, indent=1)
    print(text)
    if args.out:
        with open(args.out, "w") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main()

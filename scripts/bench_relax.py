#!/usr/bin/env python3
"""Relaxation benchmark: time, memory, F and stationarity of the relaxation alone, each case in a fresh process.

    python scripts/bench_relax.py [--cases paper jersey16 random32 ...] [--out FILE.json]
                                  [--save DIR] [--reference DIR]

Each case builds its fabric's assembly (cells from the cache; the first case
fills it) with ``knitcad.build(..., relax=False)`` and then times
``relax_fabric`` alone. Cases:

* free-edge fabrics: ``paper`` (the built-in 4 x 4), ``jersey16``,
  ``random16``, ``random32``, ``random64``, ``random128`` (random patterns as
  ``scripts/bench.py`` draws them, seed 1 + N);
* periodic cells: ``p-jersey1`` (``k``), ``p-paper4`` (the paper's 4 x 4),
  and relaxed as a whole, without the smallest-repeat shortcut:
  ``p-jersey2`` (``kk;kk``), ``p-paper8`` (the 4 x 4 repeated 2 x 2).

Per case: relaxation seconds, iterations and evaluations, F before and after,
the gradient's max norm at the stop (raw, dF/dx in 1/mm, and scaled, R / alpha
times it, alpha the relaxation's contact weight: see docs/minimizer.md), the
minimizer's message and verdict, whether the centrelines pass every check
(with the largest contact deviation and the smallest gap), the peak resident
memory of the process and its growth over the relaxation.

``--tolerance T`` relaxes to the stationarity tolerance T (a reference
run: 1e-13, as far as double precision goes). ``--save DIR`` writes each case's relaxed course polygons (``DIR/CASE.npz``);
``--reference DIR`` compares them with a reference run's: F's relative
difference and the largest distance between the centrelines, sampled 64
points a segment and measured to the nearest point of the reference curve
(curves, not control points, which can slide along them), in R, after
removing the mean Z offset (a Z translation of the whole fabric costs no
energy: nothing locks Z; the offset is reported).

The figures it prints are one run on whatever machine ran it: give ``uptime``
beside them.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

CASES = {
    "paper": ("paper", False, True),
    "jersey16": ("jersey:16x16", False, True),
    "random16": ("random:16", False, True),
    "random32": ("random:32", False, True),
    "random64": ("random:64", False, True),
    "random128": ("random:128", False, True),
    "p-jersey1": ("k", True, True),
    "p-paper4": ("paper", True, True),
    "p-jersey2": ("kk;kk", True, False),
    "p-paper8": ("paper*2", True, False),
}


def _pattern(spec: str):  # noqa: ANN202 (a Pattern)
    from knitcad.knit.pattern import random_pattern, resolve_pattern

    if spec.startswith("random:"):
        n = int(spec.split(":")[1])
        return random_pattern(n, n, seed=1 + n)
    if spec.endswith("*2"):
        return resolve_pattern(spec[:-2]).repeated(2, 2)
    return resolve_pattern(spec)


def _rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def child(case: str, save: str | None, tolerance: float | None = None) -> dict:
    """One case in this (fresh) process."""
    import resource

    import numpy as np

    import knitcad
    from knitcad.solve import relax as relax_mod
    from knitcad.solve.energy import energy_function
    from knitcad.solve.kernels import warm_up
    from knitcad.solve.relax import fabric_problem, relax_fabric

    warm_up()
    spec, periodic, shortcut = CASES[case]
    pat = _pattern(spec)
    model = knitcad.build(pat, periodic=periodic, relax=False, require_valid=False, force_size=True)
    fabric = model.assembled
    rss0 = _rss_mb()
    t0 = time.perf_counter()
    kwargs = {} if tolerance is None else {"stationarity_tolerance": tolerance}
    try:
        res = relax_fabric(fabric, model.weights, model.tolerances, smallest_repeat=shortcut, **kwargs)
    except TypeError:  # the code before issue 22 has no stationarity tolerance
        res = relax_fabric(fabric, model.weights, model.tolerances, smallest_repeat=shortcut)
    wall = time.perf_counter() - t0
    rss1 = _rss_mb()
    m = res.minimization
    row: dict = {
        "case": case,
        "pattern": f"{pat.n_cols} x {pat.n_rows}",
        "periodic": periodic,
        "stitches": pat.n_cols * pat.n_rows,
        "relax_seconds": res.seconds,
        "wall_seconds": wall,
        "iterations": m.nit,
        "evaluations": m.nfev,
        "F_before": res.initial_energy.total,
        "F_after": res.energy.total,
        "converged": bool(getattr(m, "converged", m.success)),
        "hessian_evaluations": getattr(m, "nhev", 0),
        "timings": getattr(m, "timings", {}),
        "message": m.message,
        "method": getattr(m, "method", "L-BFGS-B"),
        "n_free": res.n_free,
        "n_contacts": res.n_contacts,
    }
    # The gradient at the stop, in the relaxation's own problem (its stiffened weights).
    stiff = relax_mod.RELAX_CONTACT_STIFFENING
    w = replace(
        model.weights,
        alpha=stiff * model.weights.alpha,
        gamma=stiff * model.weights.gamma,
        curvature=stiff * model.weights.curvature,
    )
    p = fabric.params
    if m.x.size == res.n_free:
        prob = fabric_problem(fabric)
        fun = energy_function(prob.curveset, prob.contacts, p.yarn_radius, p.contact_distance, p.course_spacing, w)
        f, g = fun(m.x)
        row["F_check"] = float(f)
        row["grad_max"] = float(np.abs(g).max())
        row["grad_scaled"] = float(np.abs(g).max() * p.yarn_radius / w.alpha)
    if hasattr(m, "gradient_norm"):
        row["minimizer_gradient_norm"] = m.gradient_norm
        row["minimizer_tolerance"] = m.tolerance
    from knitcad.solve.centreline_checks import half_stitch_lengths, measure_centrelines

    meas = measure_centrelines(res.centrelines, model.tolerances, length_targets=half_stitch_lengths(fabric))
    row["checks_passed"] = bool(meas.passed)
    row["failures"] = list(meas.failures)[:3]
    row["max_contact_deviation_R"] = meas.max_contact_deviation / p.yarn_radius
    row["min_gap_mm"] = meas.min_gap
    row["mem_peak_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    row["mem_before_relax_mb"] = rss0
    row["mem_after_relax_mb"] = rss1
    if save:
        Path(save).mkdir(parents=True, exist_ok=True)
        polys = res.centrelines.polygons
        np.savez(Path(save) / f"{case}.npz", *polys, F=res.energy.total, R=p.yarn_radius)
    return row


def curve_distance(a, b, R: float, per_segment: int = 64) -> float:  # noqa: ANN001
    """Largest distance, in R, from samples of curves ``a`` to the curves ``b`` (lists of control polygons)."""
    import numpy as np
    from scipy.optimize import minimize_scalar

    from knitcad.geometry.spline import CatmullRom

    worst = 0.0
    for pa, pb in zip(a, b):
        sa, sb = CatmullRom(pa), CatmullRom(pb)
        u = np.linspace(0.0, sa.n_segments, sa.n_segments * per_segment + 1)
        xa = sa.evaluate(u)
        ub = np.linspace(0.0, sb.n_segments, sb.n_segments * per_segment + 1)
        xb = sb.evaluate(ub)
        # Nearest sample of b, then the exact nearest point of b's curve around it.
        from scipy.spatial import cKDTree

        _, idx = cKDTree(xb).query(xa)
        h = 1.0 / per_segment
        for k in np.argsort(-np.linalg.norm(xa - xb[idx], axis=1))[:200]:
            u0 = ub[idx[k]]
            lo, hi = max(u0 - 2 * h, 0.0), min(u0 + 2 * h, float(sb.n_segments))
            r = minimize_scalar(
                lambda v, k=k, sb=sb, xa=xa: float(np.linalg.norm(sb.evaluate(np.array([v]))[0] - xa[k])),
                bounds=(lo, hi),
                method="bounded",
                options={"xatol": 1e-12},
            )
            worst = max(worst, float(r.fun))
    return worst / R


def run_child(case: str, save: str | None, tolerance: float | None = None) -> dict:
    cmd = [sys.executable, __file__, "--child", case]
    if save:
        cmd += ["--save", save]
    if tolerance is not None:
        cmd += ["--tolerance", repr(tolerance)]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("BENCH ")]
    if proc.returncode != 0 or not lines:
        return {"case": case, "error": (proc.stderr or proc.stdout)[-600:]}
    row = json.loads(lines[-1][6:])
    row["process_seconds"] = time.perf_counter() - t0
    return row


def compare(row: dict, save: str, reference: str) -> None:
    import numpy as np

    mine, ref = Path(save) / f"{row['case']}.npz", Path(reference) / f"{row['case']}.npz"
    if not (mine.exists() and ref.exists()):
        return
    a, b = np.load(mine), np.load(ref)
    pa = [a[k] for k in a.files if k.startswith("arr_")]
    pb = [b[k] for k in b.files if k.startswith("arr_")]
    R = float(b["R"])
    row["F_reference"] = float(b["F"])
    row["F_rel_to_reference"] = float(a["F"]) / float(b["F"]) - 1.0
    # The one energy-free motion (no lock holds Z): a Z translation of the whole fabric, removed.
    dz = float(np.mean(np.concatenate([p[:, 2] - q[:, 2] for p, q in zip(pa, pb)])))
    pa = [p - np.array([0.0, 0.0, dz]) for p in pa]
    row["z_offset_to_reference_R"] = dz / R
    row["curve_distance_to_reference_R"] = max(curve_distance(pa, pb, R), curve_distance(pb, pa, R))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--cases", nargs="*", default=["paper", "jersey16", "random32", "p-jersey1", "p-paper4"])
    ap.add_argument("--out", default=None)
    ap.add_argument("--save", default=None, help="write each case's relaxed polygons to DIR/CASE.npz")
    ap.add_argument("--reference", default=None, help="compare with the polygons a --save run wrote there")
    ap.add_argument("--tolerance", type=float, default=None, help="stationarity tolerance (default: the package's)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print("BENCH " + json.dumps(child(a.child, a.save, a.tolerance)), flush=True)
        return 0
    result: dict = {"machine": {"cpus": os.cpu_count(), "load_before": os.getloadavg()}, "rows": []}
    for case in a.cases:
        row = run_child(case, a.save, a.tolerance)
        if a.save and a.reference and "error" not in row:
            compare(row, a.save, a.reference)
        result["rows"].append(row)
        print(json.dumps({k: (float(f"{v:.6g}") if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
    result["machine"]["load_after"] = os.getloadavg()
    if a.out:
        Path(a.out).write_text(json.dumps(result, indent=1))
    return 1 if any("error" in r for r in result["rows"]) else 0


if __name__ == "__main__":
    sys.exit(main())

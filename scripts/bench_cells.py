#!/usr/bin/env python3
"""Benchmark: optimize all eight cells from scratch (no cache).

Prints, per cell, iterations, energy evaluations, final energies and time, and
the median wall time of all eight over several runs. The compiled kernels
(:mod:`knitcad.solve.kernels`) are loaded -- compiled, the first time after an
install -- before the timed runs, and that time is printed on its own.

    python scripts/bench_cells.py [--runs 3] [--workers 1] [--yarn-radius R] ...
"""

from __future__ import annotations

import argparse
import statistics
import time

from knitcad.params import FabricParams
from knitcad.solve.kernels import warm_up
from knitcad.solve.unit_cells import optimize_unit_cells


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--workers", type=int, default=1, help="processes (1 = in this process)")
    ap.add_argument("--wale-spacing", type=float, default=21.2)
    ap.add_argument("--course-spacing", type=float, default=12.8)
    ap.add_argument("--yarn-radius", type=float, default=0.75)
    a = ap.parse_args()
    p = FabricParams(wale_spacing=a.wale_spacing, course_spacing=a.course_spacing, yarn_radius=a.yarn_radius)
    t0 = time.perf_counter()
    warm = warm_up()
    print(f"kernels ready in {time.perf_counter() - t0:.2f} s ({warm})")
    times = []
    results = None
    for _ in range(a.runs):
        t0 = time.perf_counter()
        results = optimize_unit_cells(p, workers=a.workers)
        times.append(time.perf_counter() - t0)
    assert results is not None
    R = p.yarn_radius
    print(
        f"{'cell':8s} {'iter':>5s} {'evals':>6s} {'F':>9s} {'F_dist':>9s} {'F_bend':>8s} {'F_len':>9s} {'gap/R min':>9s} {'rmin/R':>7s} {'s':>6s}"
    )
    for r in results:
        e = r.energy
        print(
            f"{r.context.name:8s} {r.minimization.nit:5d} {r.minimization.nfev:6d} {e.total:9.4f} {e.distance:9.2e} {e.bending:8.4f} {e.length:9.2e} "
            f"{r.min_gap / R:9.4f} {r.min_curvature_radius / R:7.2f} {r.seconds:6.2f}"
        )
    print(
        f"all eight cells: median {statistics.median(times):.2f} s over {a.runs} runs "
        f"(min {min(times):.2f}, max {max(times):.2f}); workers={a.workers}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

#!/usr/bin/env python3
"""Benchmark: the paper's 4 x 4 pattern from pattern to checked STEP and IGES.

In one process, per run: parse, optimize the eight cells from scratch (no
cache), assemble, relax, check the centrelines, build and check the solids,
the interference check, write STEP and IGES.
The compiled kernels and the CAD kernel are loaded once before the timed runs
(printed on their own, with the interpreter's start-up). Prints a per-stage
table of the median run.

    python scripts/bench_paper.py [--runs 3] [--pattern paper]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

T0 = time.perf_counter()

import knitcad  # noqa: E402  (after T0: the import is part of the start-up reported)
from knitcad.solve.kernels import warm_up  # noqa: E402


def one_run(pattern: str, out: Path) -> dict[str, float]:
    t0 = time.perf_counter()
    fabric = knitcad.build(pattern, use_cache=False)
    _ = fabric.solids
    report = fabric.interference()
    if not report.passed:
        raise SystemExit(f"interference check failed: {report.failures[:1]}")
    fabric.write_step(out / "fabric.step")
    fabric.write_iges(out / "fabric.iges")
    t = dict(fabric.timings)
    t["total"] = time.perf_counter() - t0
    return t


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--pattern", default="paper")
    a = ap.parse_args()
    t1 = time.perf_counter()
    import knitcad.cad  # noqa: F401  (OpenCascade)

    warm = warm_up()
    print(f"start-up: interpreter + imports {t1 - T0:.2f} s, OCP + kernels {time.perf_counter() - t1:.2f} s ({warm})")
    runs = []
    with tempfile.TemporaryDirectory() as d:
        for _ in range(a.runs):
            runs.append(one_run(a.pattern, Path(d)))
    totals = [r["total"] for r in runs]
    med = sorted(runs, key=lambda r: r["total"])[len(runs) // 2]
    print(f"{'stage':18s} {'s (median run)':>14s}")
    for k, v in med.items():
        if k != "total":
            print(f"{k:18s} {v:14.2f}")
    print(f"{'total':18s} {med['total']:14.2f}")
    print(
        f"pattern to checked STEP and IGES: median {statistics.median(totals):.2f} s over {a.runs} runs "
        f"(min {min(totals):.2f}, max {max(totals):.2f})"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

#!/usr/bin/env python
"""Time the CAD stage (sweep, interference, export) on n x n fabrics.

Uses synthetic wavy courses (n stitches of 16 Bezier segments each, courses
C = 12.8 apart, neighbouring courses crossing at the designed contact gap so
that booleans are really exercised) unless ``--real`` is given, which builds
plain-knit courses with ``knitcad.fabric`` from the un-optimized cells (they
still interpenetrate and have a curvature radius below R at the course ends,
so expect failures; add ``--no-curvature-check`` to time them anyway).
Prints one table row per size.

    python scripts/bench_brep.py                # 4x4 and 8x8
    python scripts/bench_brep.py --sizes 4 8 16 --workers 2
    python scripts/bench_brep.py --real --no-curvature-check --sizes 4
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from knitcad.cad import SweepError, check_interference, export_iges, export_step, sweep_fabric  # noqa: E402
from knitcad.centreline import YarnPath  # noqa: E402

W, C, R = 21.2, 12.8, 0.75
SEG_PER_STITCH = 16


def synthetic_courses(n: int) -> list[YarnPath]:
    """``n`` courses of ``n`` stitches, exercising the booleans like a knit.

    Course ``j`` lies in the plane ``z = (-1)^j (R + 0.0025)`` with
    ``y = j C + 7 sin(2 pi x / W + j pi)``: neighbouring courses cross in the
    XY projection twice per stitch, and being planar in parallel planes their
    centrelines are exactly ``2 R + 0.005`` apart there (the designed contact
    gap). The fabric is rotated 10 degrees about X so that axis-aligned boxes
    of neighbouring pieces overlap (a coordinate plane would otherwise separate
    them and no boolean would run). Minimum curvature radius ~1.6 = 2.2 R.
    """
    h = R + 0.0025
    a = math.radians(10.0)
    rot = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    paths = []
    for j in range(n):
        x = np.linspace(0.0, n * W, n * SEG_PER_STITCH + 1)
        y = j * C + 7.0 * np.sin(2 * math.pi * x / W + j * math.pi)
        z = np.full_like(x, (-1) ** j * h)
        pts = np.stack([x, y, z], axis=1) @ rot.T
        cp = np.vstack([2 * pts[0] - pts[1], pts, 2 * pts[-1] - pts[-2]])
        paths.append(YarnPath(f"course_{j:02d}", j, cp, np.arange(n + 1) * SEG_PER_STITCH))
    return paths


def real_courses(n: int) -> list[YarnPath] | None:
    """Plain-knit ``n x n`` courses from ``knitcad.fabric`` with the
    *un-optimized* cells (optimizing is a separate, slower stage); None if the
    fabric module is not available."""
    try:
        from knitcad.fabric import assemble, initial_cells
        from knitcad.params import FabricParams
        from knitcad.pattern import parse_pattern
    except ImportError:
        return None
    pattern = parse_pattern(";".join(["k" * n] * n))
    return list(assemble(pattern, initial_cells(FabricParams())).courses)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[4, 8])
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--real", action="store_true", help="use knitcad.fabric (un-optimized cells) if available")
    ap.add_argument("--no-curvature-check", action="store_true", help="skip the R_min >= R pre-check")
    ap.add_argument("--no-self-check", action="store_true", help="skip BOPAlgo self-interference per course")
    args = ap.parse_args()

    header = (
        f"{'size':>6} {'src':>5} {'segs':>6} {'sweep s':>8} {'s/course':>8} {'max|dV/V|':>10} "
        f"{'pieces':>6} {'pairs':>6} {'interf s':>8} {'(pieces':>7} {'common)':>7} {'s/pair':>7} {'min gap':>8} {'ok':>3} "
        f"{'step s':>7} {'iges s':>7} {'step MB':>7}"
    )
    print(f"workers={args.workers}  R={R}  {SEG_PER_STITCH} Bezier segments per stitch")
    print(header)
    print("-" * len(header))
    for n in args.sizes:
        paths = real_courses(n) if args.real else None
        src = "real" if paths else "synth"
        paths = paths or synthetic_courses(n)
        segs = sum(p.n_segments for p in paths)

        t0 = time.perf_counter()
        curv = not args.no_curvature_check
        try:
            solids = sweep_fabric(paths, R, check_self_interference=not args.no_self_check, check_curvature=curv)
        except SweepError as exc:
            print(f"{n:>3}x{n:<2} {src:>5} {segs:>6}  sweep failed: {exc}")
            continue
        t_sweep = time.perf_counter() - t0
        dv = max(abs(s.volume_error) for s in solids)

        rep = check_interference(paths, R, workers=args.workers, check_curvature=curv)
        per_pair = (
            sum(p.seconds for p in rep.pairs) / len(rep.pairs) if rep.pairs else float("nan")
        )

        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            step = export_step(solids, Path(d) / "f.step")
            t_step = time.perf_counter() - t0
            t0 = time.perf_counter()
            export_iges(solids, Path(d) / "f.igs")
            t_iges = time.perf_counter() - t0
            mb = step.stat().st_size / 1e6

        print(
            f"{n:>3}x{n:<2} {src:>5} {segs:>6} {t_sweep:>8.2f} {t_sweep / n:>8.2f} {dv:>10.1e} "
            f"{rep.n_pieces:>6} {rep.n_candidate_pairs:>6} {rep.total_seconds:>8.2f} {rep.sweep_seconds:>7.2f} "
            f"{rep.common_seconds:>7.2f} {per_pair:>7.2f} "
            f"{rep.min_gap:>8.3f} {'yes' if rep.passed else 'NO':>3} {t_step:>7.2f} {t_iges:>7.2f} {mb:>7.1f}",
            flush=True,
        )
        for f in rep.failures[:5]:
            print("   FAIL", f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

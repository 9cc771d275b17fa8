#!/usr/bin/env python3
"""Build the acceptance set of periodic cells and check that each tiles the plane.

    python scripts/periodic_cells.py [--out periodic-cells] [--only NAME ...] [--repeats] [--preview FILE]

Cells: jersey 1 x 1, jersey 2 x 2, 1x1 rib 2 x 1, seed 2 x 2 and the paper's
4 x 4, at the paper's parameters. Each is built with ``periodic=True`` and
gets fabric.step, fabric.iges, yarns.json, report.json and preview.png (the
cell tiled 3 x 3) in its own folder, and is checked:

* its pieces: valid closed solids whose volumes add up to each course's tube;
* face matching: every cut face has its translate on the opposite face of
  the box (largest boundary distance, in R);
* the 3 x 3 tiling: the interference check on continuous yarns running
  through every cell face, and every contact of the tiling at the designed
  gap (largest deviation, in R).

``--repeats`` also compares the paper's pattern built as an 8 x 8 periodic
cell (the 4 x 4 repeated 2 x 2) with the 4 x 4 cell tiled 2 x 2: the largest
distance from a point of the 8 x 8 cell's centrelines to the tiled 4 x 4's
(dense samples, k-d tree), in R. ``--preview FILE`` copies the paper cell's
tiled preview to FILE. A summary table is printed and saved as summary.json.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

import knitcad
from knitcad.io.atomic import write_json

CELLS = {
    "jersey_1x1": "jersey:1x1",
    "jersey_2x2": "jersey:2x2",
    "rib1x1_2x1": "rib1x1:2x1",
    "seed_2x2": "seed:2x2",
    "paper_4x4": "paper",
}


def curve_samples(model: knitcad.FabricModel, course: int, per_segment: int = 40) -> np.ndarray:
    """Dense points of one course's centreline: (k, 3)."""
    s = model.centrelines[course].spline
    return s.evaluate(np.linspace(0.0, s.n_segments, s.n_segments * per_segment + 1))


def repeats_distance(small: knitcad.FabricModel, big: knitcad.FabricModel, k: int) -> float:
    """Largest distance from the k x k repeat's centrelines to the small cell's, tiled (model units)."""
    n, m = small.pattern.shape
    per = small.yarns.periods
    worst = 0.0
    for j in range(m * k):
        ref = np.concatenate(
            [curve_samples(small, j % m) + per.vector(a, j // m) for a in range(-1, k + 1)]  # type: ignore[union-attr]
        )
        d, _ = cKDTree(ref).query(curve_samples(big, j))
        worst = max(worst, float(d.max()))
    return worst


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="periodic-cells")
    ap.add_argument("--only", nargs="*", help="cell names to run")
    ap.add_argument("--repeats", action="store_true", help="compare paper 8 x 8 with paper 4 x 4 tiled 2 x 2")
    ap.add_argument("--preview", default=None, help="copy the paper cell's tiled preview here")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    R = knitcad.FabricParams().yarn_radius
    rows, ok = [], True
    for name, spec in CELLS.items():
        if a.only and name not in a.only:
            continue
        d = out / name
        d.mkdir(exist_ok=True)
        t0 = time.perf_counter()
        model = knitcad.build(spec, periodic=True)
        t_build = time.perf_counter() - t0
        cell = model.periodic_cell
        t_cell = time.perf_counter() - t0 - t_build
        inter = model.interference()
        tiled = model._tiled
        assert tiled is not None
        model.write_step(d / "fabric.step")
        model.write_iges(d / "fabric.iges")
        model.write_yarns_json(d / "yarns.json")
        model.write_preview(d / "preview.png")
        model.write_report(d / "report.json")
        passed = inter.passed and model.measurements.passed and cell.max_face_distance <= 1e-6 * R
        ok &= passed
        rows.append(
            {
                "cell": name,
                "pattern": model.pattern.to_string(),
                "pieces": len(cell.pieces),
                "cut_faces": len(cell.faces),
                "box_y0_over_C": cell.box.y0 / model.params.course_spacing,
                "cut_contact_clearance_R": cell.choice.contact_clearance / R,
                "max_face_distance_R": cell.max_face_distance / R,
                "cell_contacts": len(model.measurements.contacts),
                "cell_max_contact_deviation_R": model.measurements.max_contact_deviation / R,
                "tiled_yarns": len(tiled.tiling.courses),
                "tiled_near_pairs": len(inter.pairs),
                "tiled_booleans": inter.booleans,
                "tiled_contacts": len(tiled.measurements.contacts),
                "tiled_max_contact_deviation_R": tiled.measurements.max_contact_deviation / R,
                "tiled_min_gap_mm": tiled.measurements.min_gap,
                "relax_s": model.timings.get("relax", 0.0),
                "cell_s": t_cell,
                "tiled_check_s": tiled.seconds,
                "passed": passed,
            }
        )
        r = rows[-1]
        print(
            f"{name:12s} {r['pattern']:22s} pieces {r['pieces']:3d}  faces {r['cut_faces']:3d}  "
            f"face match {r['max_face_distance_R']:.1e} R  tiled: {r['tiled_near_pairs']} near pairs, "
            f"{r['tiled_booleans']} booleans, {r['tiled_contacts']} contacts, max dev "
            f"{r['tiled_max_contact_deviation_R']:.4f} R, min gap {r['tiled_min_gap_mm']:.4f} mm  "
            f"{'passed' if passed else 'FAILED'}  (relax {r['relax_s']:.1f} s, cell {r['cell_s']:.1f} s, "
            f"tiling {r['tiled_check_s']:.1f} s)",
            flush=True,
        )
        if name == "paper_4x4" and a.preview:
            shutil.copyfile(d / "preview.png", a.preview)
    summary: dict[str, object] = {"cells": rows}
    if a.repeats:
        small = knitcad.build("paper", periodic=True)
        rows4 = small.pattern.to_string().split(";")
        big = knitcad.build(";".join([r * 2 for r in rows4] * 2), periodic=True)
        dist = repeats_distance(small, big, 2)
        summary["repeats"] = {
            "pattern": small.pattern.to_string(),
            "distance_R": dist / R,
            "relax_iterations": [small.relaxation.iterations, big.relaxation.iterations],  # type: ignore[union-attr]
        }
        print(f"paper 8 x 8 against 4 x 4 tiled 2 x 2: centrelines within {dist / R:.4f} R")
    write_json(out / "summary.json", summary)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

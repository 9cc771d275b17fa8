#!/usr/bin/env python3
"""Regenerate the paper's examples (its figures 3-8) as checked STEP and IGES files.

    python scripts/paper_examples.py [--out paper-examples] [--no-check]

Examples: a 4 x 4 rib (1x1), the random pattern pppk;ppkp;pkpp;kpkp at the
paper's parameters, the same with yarn radius +25 %, course spacing +25 % and
wale spacing -25 %, and a 4 x 4 plain jersey. Each gets fabric.step,
fabric.iges, yarns.json, report.json and preview.png in its own folder, and
is checked: no interference (every near pair of yarns proved apart by its
centreline distance, or by a boolean of the written faces) and every
designed contact touching (centreline gap within 0.01 R of the target).
A summary table is printed and saved as summary.json.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import knitcad
from knitcad.io.atomic import write_json

BASE = knitcad.FabricParams()
EXAMPLES = {
    "rib_4x4": ("rib1x1:4x4", BASE),
    "random_4x4": ("paper", BASE),
    "random_radius_plus25": ("paper", BASE.scaled(yarn_radius=BASE.yarn_radius * 1.25)),
    "random_course_plus25": ("paper", BASE.scaled(course_spacing=BASE.course_spacing * 1.25)),
    "random_wale_minus25": ("paper", BASE.scaled(wale_spacing=BASE.wale_spacing * 0.75)),
    "jersey_4x4": ("jersey:4x4", BASE),
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="paper-examples")
    ap.add_argument("--no-check", action="store_true", help="skip the interference check")
    ap.add_argument("--only", nargs="*", help="example names to run")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    ok = True
    for name, (pattern, params) in EXAMPLES.items():
        if a.only and name not in a.only:
            continue
        d = out / name
        d.mkdir(exist_ok=True)
        t0 = time.perf_counter()
        f = knitcad.build(pattern, params)
        f.write_step(d / "fabric.step")
        f.write_iges(d / "fabric.iges")
        f.write_yarns_json(d / "yarns.json")
        f.write_preview(d / "preview.png")
        inter = None if a.no_check else f.interference()
        f.write_report(d / "report.json")
        g = f.measurements
        R = params.yarn_radius
        gaps = [c.gap for c in g.contacts]
        row = {
            "example": name,
            "pattern": f.pattern.to_string(),
            **params.as_dict(),
            "contacts": len(gaps),
            "contact_gap_min": min(gaps),
            "contact_gap_max": max(gaps),
            "min_gap": g.min_gap,
            "min_curvature_radius_over_R": g.min_curvature_radius / R,
            "interference_passed": None if inter is None else inter.passed,
            "max_relative_common_volume": None if inter is None else inter.max_relative_common,
            "near_pairs": None if inter is None else len(inter.pairs),
            "booleans": None if inter is None else inter.booleans,
            "min_margin": None if inter is None else min((q.margin or 0.0) for q in inter.pairs),
            "volume_error_max": max(abs(s.volume_error) for s in f.solids),
            "seconds": time.perf_counter() - t0,
        }
        rows.append(row)
        ok &= g.passed and (inter is None or inter.passed)
        print(
            f"{name:24s} contacts {len(gaps):3d} gap {min(gaps):.4f}..{max(gaps):.4f} mm  "
            f"min gap {g.min_gap:.4f} mm  r_min {g.min_curvature_radius / R:.2f} R  "
            f"interference {'skipped' if inter is None else ('ok' if inter.passed else 'FAILED')}  "
            f"{row['seconds']:.1f} s",
            flush=True,
        )
    write_json(out / "summary.json", {"examples": rows})
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())

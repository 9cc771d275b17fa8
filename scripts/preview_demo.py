#!/usr/bin/env python3
"""Render the preview of a synthetic interlooped fabric (no CAD kernel needed).

Usage: python scripts/preview_demo.py OUT.png [PATTERN] [--title TEXT]

PATTERN is a ``;``-separated stitch pattern, first row = bottom course
(default: the paper's 4 x 4 test ``pppk;ppkp;pkpp;kpkp``). The yarn paths are
the stand-in geometry of :func:`knitcad.io.preview.demo_paths`, not the optimized
model.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from knitcad.io.preview import demo_paths, write_preview
from knitcad.params import FabricParams


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path, help="output PNG path")
    ap.add_argument("pattern", nargs="?", default="pppk;ppkp;pkpp;kpkp")
    ap.add_argument("--title", default=None)
    ap.add_argument("--radius", type=float, default=FabricParams().yarn_radius)
    ap.add_argument("--dpi", type=float, default=110)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    paths = demo_paths(args.pattern, params=FabricParams(yarn_radius=args.radius))
    title = args.title if args.title is not None else f"demo (synthetic loops): {args.pattern}"
    write_preview(paths, args.radius, args.pattern.split(";"), args.out, title=title, dpi=args.dpi)
    n_seg = sum(p.n_segments for p in paths)
    print(f"wrote {args.out} ({len(paths)} courses, {n_seg} Bezier segments) in {time.perf_counter() - t0:.2f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

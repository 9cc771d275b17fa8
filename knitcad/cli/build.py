"""``knitcad build``: the fabric of a pattern as STEP, IGES, yarns.json, glb, report.json and preview.png."""

from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING, Any, TextIO

from ..api.formats import DEFAULT_FORMATS, FORMAT_NAMES, parse_formats
from ..errors import KnitcadError, UsageError
from .common import (
    build_from,
    check_workers,
    executor_from,
    failed_report,
    gap_summary,
    minimization_lines,
    params_from,
    pattern_from,
    refuse_oversize,
)
from .progress import ProgressPrinter
from .staging import StagedOutput, keep_failure

if TYPE_CHECKING:
    from ..api import FabricModel
    from .options import SharedOptions

DEFAULT_OUT = "knitcad-out"


def register(sub: Any, shared: SharedOptions) -> None:
    """Add the ``build`` command to the sub-command parsers."""
    b = shared.subparser(
        sub,
        "build",
        [shared.pattern, shared.params, shared.compute, shared.general],
        help="build a fabric: STEP, IGES, yarns.json, report.json, preview.png",
        description="Build the fabric of PATTERN and write fabric.step, fabric.iges, yarns.json "
        "(and fabric.glb: see --formats), report.json and preview.png into --out. Unless --no-check, the yarn "
        "solids are shown free of overlaps: by the exact centreline distances where they prove "
        "it, by booleans on the solids' own faces where they do not (--strict-cad: everywhere). Files appear in --out only when "
        "everything succeeded; a run that fails keeps report.json alone (what failed, and "
        "what was measured until then) and exits 1; an interrupted run (Ctrl-C, SIGTERM) "
        "writes nothing.",
        epilog=shared.epilog,
    )
    b.add_argument(
        "--out",
        "-o",
        default=DEFAULT_OUT,
        metavar="DIR",
        help=f"output directory (default ./{DEFAULT_OUT}; created if missing)",
    )
    b.add_argument(
        "--formats",
        default=",".join(DEFAULT_FORMATS),
        metavar="LIST",
        help=f"comma-separated subset of {','.join(FORMAT_NAMES)} (default: {','.join(DEFAULT_FORMATS)}); glb is "
        "binary glTF for 3D viewers (one closed mesh per course, metres); html is fabric.html, a 3D page any "
        "browser opens offline (see 'knitcad view'); report.json and preview.png are always written",
    )
    b.add_argument(
        "--no-check",
        action="store_true",
        help="skip the interference check (with --formats json no solid is built at all)",
    )
    b.add_argument(
        "--periodic",
        action="store_true",
        help="build a periodic cell: PATTERN is one repeat of a fabric that tiles the plane "
        "(periods n W and m C); the solids are the pieces of yarn in the periodic cell's box, and the "
        "interference check runs on the periodic cell tiled 3 x 3",
    )
    b.add_argument(
        "--strict-cad",
        action="store_true",
        help="booleans at every near pair of yarns and BOPAlgo_ArgumentAnalyzer on every solid, "
        "instead of only where the centreline distances prove nothing (slow: about 1 s per pair)",
    )
    b.set_defaults(func=run)


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``knitcad build``; return the exit code."""
    from ..api.outputs import BuildOutputs, write_build_outputs

    quiet = getattr(args, "quiet", False)
    outputs = BuildOutputs(formats=parse_formats(args.formats), check=not args.no_check, strict_cad=args.strict_cad)
    params = params_from(args)
    pattern = pattern_from(args)
    check_workers(args)
    refuse_oversize(args, pattern, outputs.stages())
    progress = ProgressPrinter(err, quiet=quiet)
    t_start = time.perf_counter()
    with executor_from(args) as pool, StagedOutput(args.out) as staged:
        model: FabricModel | None = None
        try:
            model = build_from(args, pattern, params, progress, pool)
            done = write_build_outputs(model, staged.folder, outputs, progress=progress, started=t_start)
            written = staged.commit(list(done.files))
        except KnitcadError as exc:
            if isinstance(exc, UsageError):
                raise
            keep_failure(staged, exc, failed_report(model, pattern, params, progress.stage, exc))
            raise
    if not quiet:
        assert done.report is not None  # write_build_outputs wrote it
        print(
            f"knitcad build: pattern {pattern.to_string()} ({pattern.n_cols} x {pattern.n_rows}), "
            f"W {params.wale_spacing:g}, C {params.course_spacing:g}, R {params.yarn_radius:g}",
            file=out,
        )
        built = f"{done.n_solids} solids" if done.n_solids is not None else "no solids built"
        print(f"  unit cells: {'from cache' if model.unit_cells.from_cache else 'optimized'}; {built}", file=out)
        print("  " + gap_summary(done.report), file=out)
        for line in minimization_lines(done.report):
            print("  " + line, file=out)
        interference = done.interference
        if interference is None:
            print("  interference: not checked (--no-check)", file=out)
        else:
            print(
                f"  interference: passed{' (strict)' if interference.strict else ''}: "
                f"{len(interference.pairs)} near pairs, {interference.proved_apart} proved apart by "
                f"the centreline distance (> 2(R + {interference.surface_error:.2g})), "
                f"{interference.booleans} booleans",
                file=out,
            )
        print("  files: " + ", ".join(str(p) for p in written), file=out)
        print(f"  time: {time.perf_counter() - t_start:.1f} s", file=out)
    return 0

"""``knitcad build``: the fabric of a pattern as STEP, IGES, yarns.json, glb, report.json and preview.png."""

from __future__ import annotations

import argparse
import time
from typing import TYPE_CHECKING, Any, TextIO

from ..errors import KnitcadError, UsageError
from ..io.atomic import write_json
from ..io.formats import DEFAULT_FORMATS, FORMAT_STAGES, FORMAT_WRITERS, FORMATS
from ..sizing import Stage
from .common import (
    build_from,
    check_size,
    check_workers,
    executor_from,
    failed_report,
    gap_summary,
    minimization_lines,
    params_from,
    pattern_from,
)
from .progress import ProgressPrinter
from .staging import StagedOutput, keep_failure

if TYPE_CHECKING:
    from ..api import FabricModel
    from .parser import SharedOptions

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
        help=f"comma-separated subset of {','.join(FORMATS)} (default: {','.join(DEFAULT_FORMATS)}); glb is "
        "binary glTF for 3D viewers (one closed mesh per course, metres); report.json and preview.png are "
        "always written",
    )
    b.add_argument(
        "--no-check",
        action="store_true",
        help="skip the interference check (with --formats json no solid is built at all)",
    )
    b.add_argument(
        "--periodic",
        action="store_true",
        help="build a periodic unit cell: PATTERN is one repeat of a fabric that tiles the plane "
        "(periods n W and m C); the solids are the pieces of yarn in the cell box, and the "
        "interference check runs on the cell tiled 3 x 3",
    )
    b.add_argument(
        "--strict-cad",
        action="store_true",
        help="booleans at every near pair of yarns and BOPAlgo_ArgumentAnalyzer on every solid, "
        "instead of only where the centreline distances prove nothing (slow: about 1 s per pair)",
    )
    b.set_defaults(func=run)


def parse_formats(text: str) -> list[str]:
    """Return the formats of a ``--formats`` list, in canonical order, without duplicates."""
    items = [t.strip().lower() for t in text.split(",") if t.strip()]
    if not items:
        raise UsageError(f"--formats is empty: give at least one of {','.join(FORMATS)}")
    bad = [t for t in items if t not in FORMAT_WRITERS]
    if bad:
        raise UsageError(f"unknown format(s) {', '.join(bad)} in --formats; choose from {','.join(FORMATS)}")
    return [f for f in FORMATS if f in items]


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``knitcad build``; return the exit code."""
    quiet = getattr(args, "quiet", False)
    formats = parse_formats(args.formats)
    params = params_from(args)
    pattern = pattern_from(args)
    check_workers(args)
    stages: tuple[Stage, ...] = (Stage.RELAX, Stage.CENTRELINE_CHECKS, Stage.PREVIEW)
    if not args.no_check or any(f in FORMAT_STAGES for f in formats):
        stages += (Stage.SOLIDS,)
    stages += () if args.no_check else (Stage.INTERFERENCE,)
    stages += tuple(FORMAT_STAGES[f] for f in formats if f in FORMAT_STAGES)
    check_size(args, pattern, stages)
    progress = ProgressPrinter(err, quiet=quiet)
    t_start = time.perf_counter()
    with executor_from(args) as pool, StagedOutput(args.out) as staged:
        model: FabricModel | None = None
        try:
            model = build_from(args, pattern, params, progress, pool)
            needs_solids = not args.no_check or any(f in FORMAT_STAGES for f in formats)
            solids = model.solids if needs_solids else None  # progress 'sweep' k/n
            interference = None
            if not args.no_check:
                interference = model.interference(strict=args.strict_cad)
                interference.raise_if_failed()
            n_export = len(formats) + 1
            progress("export", 0, n_export)
            names = []
            for k, f in enumerate(formats):
                name, writer = FORMAT_WRITERS[f]
                writer(model, staged.path(name))
                names.append(name)
                progress("export", k + 1, n_export)
            model.render_preview(staged.path("preview.png"))
            names.append("preview.png")
            names.append("report.json")
            model.timings["total"] = time.perf_counter() - t_start
            report = model.report({"files": list(names)})
            write_json(staged.path("report.json"), report)
            progress("export", n_export, n_export)
            written = staged.commit(names)
        except KnitcadError as exc:
            if isinstance(exc, UsageError):
                raise
            keep_failure(staged, exc, failed_report(model, pattern, params, progress.stage, exc))
            raise
    if not quiet:
        print(
            f"knitcad build: pattern {pattern.to_string()} ({pattern.n_cols} x {pattern.n_rows}), "
            f"W {params.wale_spacing:g}, C {params.course_spacing:g}, R {params.yarn_radius:g}",
            file=out,
        )
        built = f"{len(solids)} solids" if solids is not None else "no solids built"
        print(f"  cells: {'from cache' if model.unit_cells.from_cache else 'optimized'}; {built}", file=out)
        print("  " + gap_summary(report), file=out)
        for line in minimization_lines(report):
            print("  " + line, file=out)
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

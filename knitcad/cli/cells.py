"""``knitcad cells``: the eight optimized unit cells, one row each."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any, TextIO

from ..io.atomic import dumps
from .common import check_workers, executor_from, fmt, params_from, table
from .progress import ProgressPrinter

if TYPE_CHECKING:
    from .options import SharedOptions


def register(sub: Any, shared: SharedOptions) -> None:
    """Add the ``cells`` command to the sub-command parsers."""
    ce = shared.subparser(
        sub,
        "cells",
        [shared.params, shared.compute, shared.general],
        help="optimize (or load) the eight unit cells and print their energies and gaps",
        description="Optimize the eight unit cells for the parameters (or load them from the cache) "
        "and print one row per unit cell.",
    )
    ce.add_argument("--json", action="store_true", help="print the unit cell summaries as JSON")
    ce.set_defaults(func=run)


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``knitcad cells``; return the exit code."""
    from ..api import load_or_optimize_unit_cells

    quiet = getattr(args, "quiet", False)
    params = params_from(args)
    check_workers(args)
    progress = ProgressPrinter(err, quiet=quiet)
    progress("cells", 0, 1)
    with executor_from(args) as pool:
        lib = load_or_optimize_unit_cells(params, use_cache=not args.no_cache, executor=pool)
    progress("cells", 1, 1)
    if args.json:
        doc = {"parameters": params.as_dict(), "from_cache": lib.from_cache, "seconds": lib.seconds,
               "cells": list(lib.summaries)}  # fmt: skip
        print(dumps(doc), file=out)
        return 0
    if quiet:
        return 0
    rows = []
    for s in lib.summaries:
        e = s.get("energy", {}) or {}
        lengths = s.get("lengths") or []
        targets = s.get("target_lengths") or []
        conv = s.get("converged")
        rows.append(
            (
                str(s.get("context", "?")),
                fmt(e.get("total")),
                fmt(e.get("distance")),
                fmt(e.get("bending")),
                fmt(e.get("length")),
                str(s.get("iterations", "-")),
                "-" if conv is None else ("yes" if conv else "no"),
                fmt(s.get("min_gap"), ".3g"),
                " ".join(fmt(g, ".3g") for g in (s.get("contact_gaps") or [])) or "-",
                fmt(s.get("min_curvature_radius"), ".3g"),
                "/".join(fmt(v, ".4g") for v in lengths) or "-",
                "/".join(fmt(v, ".4g") for v in targets) or "-",
            )
        )
    print(
        f"unit cells for W {params.wale_spacing:g}, C {params.course_spacing:g}, R {params.yarn_radius:g}, "
        f"gap {params.contact_gap:g} ({'from cache' if lib.from_cache else 'optimized'}, {lib.seconds:.1f} s)",
        file=out,
    )
    table(
        rows,
        (
            "context",
            "energy",
            "distance",
            "bending",
            "length",
            "iter",
            "conv",
            "min gap",
            "contact gaps",
            "min Rc",
            "leg/head",
            "target",
        ),
        out,
        right=(False, True, True, True, True, True, False, True, False, True, False, False),
    )
    return 0

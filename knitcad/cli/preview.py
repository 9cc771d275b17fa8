"""``knitcad preview``: preview.png (and, with ``--html``, the 3D page) of a pattern's centrelines, without CAD."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from ..errors import UsageError
from ..sizing import Stage
from .common import build_from, check_workers, executor_from, gap_summary, params_from, pattern_from, refuse_oversize
from .progress import ProgressPrinter

if TYPE_CHECKING:
    from .options import SharedOptions


def register(sub: Any, shared: SharedOptions) -> None:
    """Add the ``preview`` command to the sub-command parsers."""
    pv = shared.subparser(
        sub,
        "preview",
        [shared.pattern, shared.params, shared.compute, shared.general],
        help="render preview.png of the centrelines (no CAD)",
        description="Build the centrelines of PATTERN and render them as a PNG (no CAD solids).",
        epilog=shared.epilog,
    )
    pv.add_argument("--out", "-o", default="preview.png", metavar="FILE", help="output PNG (default ./preview.png)")
    pv.add_argument(
        "--html",
        default=None,
        metavar="FILE",
        help="also write the fabric's self-contained 3D page to FILE (a folder: FILE/fabric.html)",
    )
    pv.set_defaults(func=run)


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``knitcad preview``; return the exit code."""
    quiet = getattr(args, "quiet", False)
    params = params_from(args)
    pattern = pattern_from(args)
    target = _writable(Path(args.out), "preview.png")
    page = _writable(Path(args.html), "fabric.html") if args.html else None
    check_workers(args)
    refuse_oversize(args, pattern, (Stage.RELAX, Stage.CENTRELINE_CHECKS, Stage.PREVIEW))
    progress = ProgressPrinter(err, quiet=quiet)
    with executor_from(args) as pool:
        fabric = build_from(args, pattern, params, progress, pool)
        progress("preview", 0, 1)
        fabric.write_preview(target)
        if page is not None:
            fabric.write_html(page)
        progress("preview", 1, 1)
    if not quiet:
        wrote = f"{target} and {page}" if page is not None else f"{target}"
        print(f"knitcad preview: pattern {pattern.to_string()}: wrote {wrote}", file=out)
        print("  " + gap_summary({"contacts": [c.as_dict() for c in fabric.measurements.contacts]}), file=out)
    return 0


def _writable(target: Path, name: str) -> Path:
    """``target`` (or ``target/name`` for a folder), checked writable before any work starts."""
    if target.is_dir():
        target = target / name
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"cannot write {target}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"cannot write {target}: directory {parent} is not writable")
    return target

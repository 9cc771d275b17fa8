"""``knitcad check``: validate a STEP file, one valid closed solid per course (or a periodic cell's pieces) and no overlaps."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from ..errors import GeometryError, UsageError
from ..geometry.periodic import Periods
from ..io.atomic import dumps
from ..params import DEFAULT_TOLERANCES
from .common import fmt, params_from, pattern_from, short_failures, table
from .progress import ProgressPrinter

if TYPE_CHECKING:
    from .options import SharedOptions


def register(sub: Any, shared: SharedOptions) -> None:
    """Add the ``check`` command to the sub-command parsers."""
    c = shared.subparser(
        sub,
        "check",
        [shared.pattern_flag, shared.params, shared.general],
        help="check a STEP file: one valid closed solid per course, no interference",
        description="Read FILE.step and check that it holds one valid, closed solid per course of "
        "the pattern (named course_00, course_01, ... if named), then run a boolean "
        "common between every two solids whose bounding boxes overlap. Prints a table; "
        "exits 1 if anything fails. The geometry comes from the file; the radius sets the "
        "overlap depth criterion, and with --periodic the pattern and spacings give the periods.",
    )
    c.add_argument("file", metavar="FILE.step", help="the STEP file to check")
    c.add_argument(
        "--periodic",
        action="store_true",
        help="the file is a periodic cell (knitcad build --periodic): at least one piece per course, "
        "spanning the periods n W x m C; each solid is also checked against the neighbouring periodic cells' "
        "solids (the file's, translated by the periods)",
    )
    c.add_argument("--json", action="store_true", help="print the result as JSON instead of a table")
    c.set_defaults(func=run)


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``knitcad check``; return the exit code."""
    quiet = getattr(args, "quiet", False)
    pattern = pattern_from(args, default=None)
    params = params_from(args)  # the geometry comes from the file; R sets the depth criterion
    path = Path(args.file)
    if path.is_dir():
        raise UsageError(f"{path} is a directory: give the STEP file to check (e.g. {path / 'fabric.step'})")
    if not path.is_file():
        raise UsageError(f"{path}: no such file")
    try:
        with open(path, "rb") as fh:
            head = fh.read(64)
    except OSError as exc:
        raise UsageError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if not head.lstrip().startswith(b"ISO-10303-21"):
        raise UsageError(f"{path}: not a STEP file (no ISO-10303-21 header)")
    from ..cad.step_validation import StepReadError, validate_step_file

    progress = ProgressPrinter(err, quiet=quiet)
    try:
        rep = validate_step_file(
            path,
            pattern.n_rows,
            DEFAULT_TOLERANCES,
            radius=params.yarn_radius,
            progress=progress,
            periods=Periods(pattern.n_cols * params.wale_spacing, pattern.n_rows * params.course_spacing)
            if args.periodic
            else None,
        )
    except StepReadError as exc:  # the file could not be read as STEP at all
        raise UsageError(str(exc)) from None
    if args.json:
        print(dumps(rep.as_dict()), file=out)
    elif not quiet:
        cell = f", periodic cell {rep.periods.x:g} x {rep.periods.y:g} mm" if rep.periods is not None else ""
        print(
            f"{path}: {len(rep.solids)} solid(s), pattern {pattern.to_string()} has {pattern.n_rows} course(s){cell}",
            file=out,
        )
        table(
            [
                (
                    s.name,
                    "yes" if s.valid else "NO",
                    "yes" if s.closed else f"NO ({s.free_edges})",
                    fmt(s.volume, ".6g"),
                )
                for s in rep.solids
            ],
            ("solid", "valid", "closed", "volume"),
            out,
            right=(False, False, False, True),
        )
        print(file=out)
        if rep.pairs:
            table(
                [
                    (
                        p.a,
                        p.b,
                        fmt(p.common_volume, ".4g"),
                        fmt(p.relative_common_volume, ".3g"),
                        "yes" if p.passed else "NO",
                        fmt(p.seconds, ".1f"),
                    )
                    for p in rep.pairs
                ],
                ("a", "b", "common volume", "relative", "passed", "s"),
                out,
                right=(False, False, True, True, False, True),
            )
        elif not rep.pairs_skipped:
            print("no two solids have overlapping bounding boxes", file=out)
        for note in rep.notes:
            print(f"note: {note}", file=out)
        print(f"result: {'passed' if rep.passed else 'FAILED'} ({rep.seconds:.1f} s)", file=out)
    if not rep.passed:
        raise GeometryError(f"{path}: check failed: {short_failures(rep.failures, 2)}")
    return 0

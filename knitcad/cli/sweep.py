"""``knitcad sweep``: a parameter study, each case a full build, on a Dask cluster."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from ..errors import StudyError
from ..sizing import format_duration
from .common import PROG, check_workers
from .progress import ProgressPrinter

if TYPE_CHECKING:
    from ..studies.driver import SweepProgress
    from .options import SharedOptions


def register(sub: Any, shared: SharedOptions) -> None:
    """Add the ``sweep`` command to the sub-command parsers."""
    s = shared.subparser(
        sub,
        "sweep",
        [shared.compute, shared.general],
        help="run a parameter study (STUDY.toml) on a Dask cluster: one full build per case",
        description="Run every case of STUDY.toml -- a base case, the values to vary ([grid] or "
        "[[case]] tables) and the outputs each case writes -- as one task on a Dask cluster: a "
        "LocalCluster of --workers processes started and stopped here, or the running cluster at "
        "--scheduler. Each case writes its files into DIR/cases/<case-id>/ (all at once, with "
        "done.json last); cases complete there are not run again unless --rerun. The study is "
        "checked whole before anything starts (every problem listed, exit 2). At the end: "
        "DIR/results.csv (one row per case) and DIR/plots/. Exit 1 if any case failed.",
    )
    s.add_argument("study", metavar="STUDY.toml", help="the study file (TOML)")
    s.add_argument("--out", "-o", required=True, metavar="DIR", help="the study folder (created if missing)")
    s.add_argument("--rerun", action="store_true", help="run every case again, even those complete in DIR")
    s.set_defaults(func=run)


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``knitcad sweep``; return the exit code."""
    from ..studies.driver import run_study
    from ..studies.study import load_study

    quiet = getattr(args, "quiet", False)
    check_workers(args)
    try:
        study = load_study(args.study, force_size=args.force_size)
    except StudyError as exc:
        print(f"{PROG}: error: {exc.source}: {len(exc.problems)} problem(s), nothing was started:", file=err)
        for p in exc.problems:
            print(f"  {p}", file=err)
        return exc.exit_code
    printer = ProgressPrinter(err, quiet=quiet)

    def progress(p: SweepProgress) -> None:
        if p.last is not None and not p.last.ok:
            printer.message(f"failed: case {p.last.number}: {p.last.error}")
        note = [f"{p.failed} failed"] if p.failed else []
        note += [f"{p.skipped} already done"] if p.skipped else []
        note += [f"{p.running} running"] if p.running else []
        note += [f"ETA {format_duration(p.eta)}"] if p.eta is not None and p.finished < p.total else []
        printer("cases", p.finished, p.total, note=", ".join(note))

    try:
        outcome = run_study(
            study,
            out=args.out,
            scheduler=args.scheduler,
            workers=args.workers,
            rerun=args.rerun,
            use_cache=not args.no_cache,
            force_size=args.force_size,
            progress=progress,
        )
    except KeyboardInterrupt as exc:
        if getattr(args, "debug", False):
            raise
        why = f" ({exc})" if str(exc) else ""
        text = (
            f"{PROG}: error: interrupted{why}; the cases finished so far are kept in "
            f"{Path(args.out) / 'cases'}: run the study again to go on"
        )
        if quiet:
            print(text, file=err, flush=True)
        else:
            printer.message(text)  # after closing an open progress bar
        return int(getattr(exc, "exit_code", 130))
    if not quiet:
        n = len(outcome.results)
        ran, failed = outcome.ran, outcome.failed
        where = f"on {outcome.workers} worker(s)" if ran else "nothing to run"
        print(
            f"{PROG} sweep: {n} cases: {len(ran) - len(failed)} done now, {len(outcome.skipped)} already done, "
            f"{len(failed)} failed ({where}, {outcome.seconds:.1f} s)",
            file=out,
        )
        for r in failed:
            label = outcome.study.cases[[c.number for c in outcome.study.cases].index(r.number)].label
            print(f"  failed: {label} [{r.case_id}]: {r.error}", file=out)
        print(f"  cases: {outcome.out / 'cases'}", file=out)
        print("  files: " + ", ".join(str(p) for p in outcome.files), file=out)
    return 1 if outcome.failed else 0

"""Helpers every command shares: parameters and patterns from the options, tables, numbers."""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Sequence
from concurrent.futures import Executor
from typing import TYPE_CHECKING, Any, TextIO

from .. import parallel, sizing
from .._types import Progress
from ..errors import ParameterError, UsageError
from ..knit.pattern import Pattern, read_pattern_file, resolve_pattern
from ..params import FabricParams
from ..sizing import Stage

if TYPE_CHECKING:
    from ..api import FabricModel

PROG = "knitcad"
#: What every error line starts with, once: argparse's errors and knitcad's own alike.
ERROR_PREFIX = f"{PROG}: error: "
#: Longest error line printed (a longer message is cut, with "...").
MAX_ERROR_LINE = 600


def error_line(message: str) -> str:
    """Return the one stderr line of an error: ``knitcad: error: <message>``.

    Newlines in ``message`` are folded, and a prefix it already carries
    (``knitcad: error:``, ``knitcad:``, as a message passed on from another
    run of the program would) is dropped, so the program name appears once.

    Parameters
    ----------
    message : str
        What went wrong and how to fix it.

    Returns
    -------
    str
        The line, without a newline.
    """
    text = " ".join(str(message).split())
    for prefix in (ERROR_PREFIX.strip(), f"{PROG}:"):
        while text.startswith(prefix):
            text = text[len(prefix) :].lstrip()
    line = ERROR_PREFIX + text
    return line if len(line) <= MAX_ERROR_LINE else line[: MAX_ERROR_LINE - 3] + "..."


#: FabricParams field -> the option that sets it, for messages in the user's words.
PARAM_FLAGS = {
    "wale_spacing": "--wale-spacing",
    "course_spacing": "--course-spacing",
    "yarn_radius": "--yarn-radius",
    "contact_gap": "--gap",
}


def params_from(args: argparse.Namespace) -> FabricParams:
    """Return the fabric parameters the options give; errors name the options, not the fields."""
    try:
        return FabricParams(
            wale_spacing=args.wale_spacing,
            course_spacing=args.course_spacing,
            yarn_radius=args.yarn_radius,
            contact_gap=args.gap,
        )
    except ParameterError as exc:
        raise ParameterError(in_flags(str(exc))) from None


def in_flags(message: str) -> str:
    """Return ``message`` with FabricParams field names replaced by the options that set them."""
    return re.sub(r"\b(" + "|".join(PARAM_FLAGS) + r")\b", lambda m: PARAM_FLAGS[m.group(1)], message)


def pattern_from(args: argparse.Namespace, default: str | None = "paper") -> Pattern:
    """Return the pattern the options give (a literal, a preset or ``--pattern-file``)."""
    if args.pattern is not None and args.pattern_file is not None:
        raise UsageError("give a pattern or --pattern-file, not both")
    if args.pattern_file is not None:
        return read_pattern_file(args.pattern_file)
    if args.pattern is None:
        if default is None:
            raise UsageError("give the pattern the file was built from: --pattern P or --pattern-file F")
        return resolve_pattern(default)
    return resolve_pattern(args.pattern)


def check_workers(args: argparse.Namespace) -> None:
    """Reject ``--workers`` below 1, and ``--workers`` beside ``--scheduler``."""
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")
    if args.workers is not None and getattr(args, "scheduler", None):
        raise UsageError(
            "--workers starts local worker processes; with --scheduler the cluster's workers run: give one"
        )


def refuse_oversize(args: argparse.Namespace, pattern: Pattern, stages: tuple[Stage, ...]) -> None:
    """Refuse a run the size estimate says is too large, unless ``--force-size``."""
    periodic = bool(getattr(args, "periodic", False))
    est = sizing.estimate(pattern.n_cols * pattern.n_rows, stages, periodic=periodic)
    what = f"{'periodic cell' if periodic else 'pattern'} {pattern.n_cols} x {pattern.n_rows}"
    sizing.check_size(est, what=what, force=bool(getattr(args, "force_size", False)))


def executor_from(args: argparse.Namespace) -> Executor:
    """The run's executor: the Dask cluster of ``--scheduler``, or ``--workers`` processes (default all CPUs).

    Local processes start only if a stage needs them.
    """
    if getattr(args, "scheduler", None):
        from ..studies.executor import connect_executor

        return connect_executor(args.scheduler)
    return parallel.executor(args.workers)


def build_from(
    args: argparse.Namespace, pattern: Pattern, params: FabricParams, progress: Progress, pool: Executor
) -> FabricModel:
    """Run :func:`knitcad.api.build` with the options' cache setting and ``pool`` (its size checked already)."""
    from ..api import build

    return build(
        pattern,
        params,
        use_cache=not args.no_cache,
        progress=progress,
        force_size=True,
        executor=pool,
        periodic=getattr(args, "periodic", False),
    )


def fmt(x: Any, spec: str = ".4g") -> str:
    """Format a number for a table (``-`` for None)."""
    if x is None:
        return "-"
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(xf):
        return "nan"
    return format(xf, spec)


def table(
    rows: Sequence[Sequence[str]], header: Sequence[str], out: TextIO, right: Sequence[bool] | None = None
) -> None:
    """Print an aligned text table."""
    cols = list(zip(*([list(header)] + [list(r) for r in rows]))) if rows else [[h] for h in header]
    widths = [max(len(str(v)) for v in col) for col in cols]
    right = right if right is not None else [False] * len(header)

    def line(vals: Sequence[str]) -> str:
        cells = [(str(v).rjust(w) if r else str(v).ljust(w)) for v, w, r in zip(vals, widths, right)]
        return "  ".join(cells).rstrip()

    print(line(header), file=out)
    print("  ".join("-" * w for w in widths), file=out)
    for r in rows:
        print(line(r), file=out)


def gap_summary(report: dict[str, Any]) -> str:
    """Return one line on the contacts' surface gaps of a report."""
    gaps = [c["gap"] for c in report.get("contacts", []) if c.get("gap") is not None]
    if not gaps:
        return "contacts: none"
    return f"contacts: {len(gaps)}, surface gap min {min(gaps):.4g}, max {max(gaps):.4g}"


def minimization_lines(report: dict[str, Any]) -> list[str]:
    """Return the relaxation's convergence line and a warning per minimization that did not converge."""
    lines = []
    relax = (report.get("relaxation") or {}).get("minimization")
    if relax:
        verdict = "converged" if relax.get("converged") else "NOT converged"
        lines.append(
            f"relaxation: {relax.get('method')}, {relax.get('iterations')} iterations, F {relax.get('final_energy'):.6g}, "
            f"gradient {relax.get('gradient_norm'):.2g} (tolerance {relax.get('tolerance'):.2g}): {verdict}"
        )
    lines += [f"warning: {w}" for w in report.get("warnings") or []]
    return lines


def short_failures(failures: Sequence[str], n: int = 1) -> str:
    """Return the first ``n`` failures, and how many more there are."""
    text = "; ".join(failures[:n])
    if len(failures) > n:
        text += f" (and {len(failures) - n} more)"
    return text


def failed_report(
    model: FabricModel | None,
    pattern: Pattern,
    params: FabricParams,
    stage: str | None,
    error: BaseException,
    sections: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Return the report a failed run keeps: the model's, or the failure alone if there is none yet."""
    from ..io.report import failure_report, failure_section

    if model is None:
        return failure_report(pattern=pattern, params=params, stage=stage, error=error, timings={})
    return model.report({**(sections or {}), "status": "failed", "failure": failure_section(stage, error)})

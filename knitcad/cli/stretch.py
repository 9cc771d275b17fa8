"""``knitcad stretch``: the rod model of a periodic cell stretched quasi-statically (curve, states, report)."""

from __future__ import annotations

import argparse
import math
import time
from typing import TYPE_CHECKING, Any, TextIO

from ..errors import KnitcadError, ParameterError, UsageError
from ..sizing import Stage
from .common import build_from, check_workers, executor_from, failed_report, params_from, pattern_from, refuse_oversize
from .progress import ProgressPrinter
from .staging import StagedOutput, keep_failure

if TYPE_CHECKING:
    from ..api import FabricModel
    from ..rod.stretch import StretchResult
    from .options import SharedOptions

#: Load names as ``knitcad mesh`` spells them (kept here so that parsing imports no model code;
#: :mod:`knitcad.rod.loads` is the rod model's one list and the tests hold the two equal).
PERIODIC_LOADS = ("free", "strain-xx", "strain-yy", "strain-xy")
FREE_EDGE_LOADS = ("small", "tension-course", "tension-wale", "none")
REFERENCES = ("straight", "as-built")
DEFAULT_STEPS = 50


def register(sub: Any, shared: SharedOptions) -> None:
    """Add the ``stretch`` command to the sub-command parsers."""
    s = shared.subparser(
        sub,
        "stretch",
        [shared.pattern, shared.params, shared.compute, shared.general],
        help="stretch a periodic cell with the rod model: stress-strain curve, states, report",
        description="Build the periodic cell of PATTERN and stretch it with the rod model (each yarn an elastic "
        "rod, E A and E I from --youngs-modulus and the radius, frictionless Hertz contact between any two parts "
        "of any yarns), quasi-statically from strain 0 to --strain in --steps equal steps, each an equilibrium "
        "(forces below a stated tolerance). --load strain-xx / strain-yy prescribe the stretch of one period and "
        "leave the rest of the lattice free (uniaxial stress), strain-xy the shear with the normal stretches "
        "held, free relaxes every lattice component (the cell at rest). --reference straight (default): the yarn "
        "is naturally straight, the cell is first relaxed at zero stress and that rest state is strain 0; "
        "as-built: the built centrelines are stress-free (as the FE mesh of 'knitcad mesh' is). Writes "
        "curve.csv, curve.png, yarns.json (and yarns_S.json for each --save-at S), preview.png (and "
        "preview_S.png) and report.json into --out. A run that stops early keeps report.json and the curve so "
        "far and exits 1; an interrupted run writes nothing.",
        epilog=shared.epilog,
    )
    s.add_argument("--out", "-o", required=True, metavar="DIR", help="output directory (created if missing)")
    s.add_argument(
        "--periodic",
        action="store_true",
        help="required: PATTERN is one repeat of an infinite fabric (the rod model of fabrics with edges is issue 24)",
    )
    g = s.add_argument_group("load")
    g.add_argument(
        "--load",
        required=True,
        choices=PERIODIC_LOADS + FREE_EDGE_LOADS,
        metavar="LOAD",
        help="free, strain-xx, strain-yy or strain-xy",
    )
    g.add_argument(
        "--strain", type=float, default=None, metavar="S", help="nominal strain to reach, > 0 (not with --load free)"
    )
    g.add_argument(
        "--steps",
        type=int,
        default=DEFAULT_STEPS,
        metavar="N",
        help=f"equal steps from 0 to S (default {DEFAULT_STEPS})",
    )
    g.add_argument(
        "--reference",
        choices=REFERENCES,
        default="straight",
        help="the yarn's natural shape: straight (default; strain 0 is the relaxed cell) or as-built",
    )
    g.add_argument(
        "--save-at",
        default=None,
        metavar="S1,S2",
        help="strains whose states are written besides the last (yarns_S.json, preview_S.png)",
    )
    g.add_argument(
        "--refine",
        type=int,
        default=None,
        metavar="K",
        help="K times the built 16 control points per stitch (the finer polygon interpolates the built curve); "
        "default 4 (64 a stitch) with --reference straight, 1 (the built polygon) with as-built",
    )
    g.add_argument("--no-preview", action="store_true", help="write no preview images (they take a few seconds each)")
    g = s.add_argument_group("yarn material")
    g.add_argument(
        "--youngs-modulus", type=float, default=1000.0, metavar="E", help="Young's modulus, MPa (default 1000)"
    )
    g.add_argument("--poisson-ratio", type=float, default=0.35, metavar="NU", help="Poisson ratio (default 0.35)")
    s.set_defaults(func=run)


def _save_at(text: str | None) -> tuple[float, ...]:
    if not text:
        return ()
    try:
        values = tuple(float(t) for t in text.split(",") if t.strip())
    except ValueError:
        raise UsageError(f"--save-at takes strains separated by commas, e.g. 0.1,0.3; got {text!r}") from None
    return values


def _options(args: argparse.Namespace) -> dict[str, Any]:
    """The validated keyword arguments of :meth:`FabricModel.stretch`; a bad value raises UsageError (exit 2)."""
    if args.load in FREE_EDGE_LOADS:
        if args.periodic:
            raise UsageError(
                f"--load {args.load} is a free-edge load and does not combine with --periodic: a periodic cell takes "
                f"{', '.join(PERIODIC_LOADS)}"
            )
        raise UsageError(
            f"--load {args.load}: the rod model of fabrics with edges is not there yet; stretch a periodic cell "
            f"with --periodic and --load {' | '.join(PERIODIC_LOADS)}"
        )
    if not args.periodic:
        raise UsageError("knitcad stretch needs --periodic: PATTERN is one repeat of an infinite fabric")
    if args.load == "free":
        if args.strain is not None:
            raise UsageError("--load free prescribes no strain: drop --strain")
    elif args.strain is None:
        raise UsageError(f"--load {args.load} needs --strain S (a fraction, 0.5 = 50 %)")
    elif not (math.isfinite(args.strain) and args.strain > 0):
        raise UsageError(f"--strain must be a positive number, got {args.strain:g}")
    if not (math.isfinite(args.youngs_modulus) and args.youngs_modulus > 0):
        raise UsageError(f"--youngs-modulus must be a positive number (MPa), got {args.youngs_modulus:g}")
    if not (math.isfinite(args.poisson_ratio) and -1.0 < args.poisson_ratio < 0.5):
        raise UsageError(f"--poisson-ratio must lie in (-1, 0.5), got {args.poisson_ratio:g}")
    if args.steps < 1:
        raise UsageError(f"--steps must be at least 1, got {args.steps}")
    if args.refine is not None and args.refine < 1:
        raise UsageError(f"--refine must be at least 1, got {args.refine}")
    save_at = _save_at(args.save_at)
    for v in save_at:
        if not (math.isfinite(v) and 0 < v <= (args.strain or 0.0)):
            raise UsageError(f"--save-at {v:g} must lie in (0, S] with S = --strain {args.strain}")
    opts = {
        "load": args.load,
        "strain": args.strain,
        "steps": args.steps,
        "reference": args.reference,
        "youngs_modulus": args.youngs_modulus,
        "poisson_ratio": args.poisson_ratio,
        "save_at": save_at,
        "refine": args.refine,
    }
    from ..rod.stretch import StretchOptions

    try:
        StretchOptions(**opts)
    except ParameterError as exc:
        raise UsageError(str(exc)) from None
    return opts


def _summary(result: StretchResult, pattern: str) -> list[str]:
    o = result.options
    last = result.records[-1]
    comp = o.case.component
    lines = [
        f"knitcad stretch: pattern {pattern}, periodic cell, load {o.load}, reference {o.reference}, "
        f"{len(result.records)} states, {result.seconds.get('total', 0.0):.1f} s",
    ]
    if o.load == "free":
        rest = result.rest
        n, m = rest.centrelines.pattern.n_cols, rest.centrelines.pattern.n_rows
        lines.append(
            f"  rest: W {rest.lattice[0] / n:.4g} mm, C {rest.lattice[3] / m:.4g} mm, residual {last.residual:.3g} N"
        )
    else:
        free = ", ".join(f"{k} {v:.4g}" for k, v in last.free_strains.items())
        lines.append(
            f"  strain {comp} {last.strain:.4g}: stress N_{comp} {last.stress:.5g} N/mm, free strains {free or 'none'}, "
            f"residual {last.residual:.3g} N"
        )
    lines.append(f"  {result.stop_reason}")
    return lines


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``knitcad stretch``; return the exit code."""
    quiet = getattr(args, "quiet", False)
    opts = _options(args)
    params = params_from(args)
    pattern = pattern_from(args)
    check_workers(args)
    refuse_oversize(args, pattern, (Stage.RELAX, Stage.CENTRELINE_CHECKS, Stage.STRETCH))
    progress = ProgressPrinter(err, quiet=quiet)
    t_start = time.perf_counter()
    from ..rod.outputs import write_all, write_curve, write_curve_png, write_report
    from ..rod.stretch import StretchStopped

    with executor_from(args) as pool, StagedOutput(args.out) as staged:
        model: FabricModel | None = None
        try:
            model = build_from(args, pattern, params, progress, pool)
            try:
                result = model.stretch(**opts)
            except StretchStopped as exc:
                part = exc.result
                write_curve(staged.path("curve.csv"), part)
                write_curve_png(staged.path("curve.png"), part, pattern)
                rep = failed_report(model, pattern, params, "stretch", exc)
                write_report(staged.path("report.json"), part, pattern, ["curve.csv", "curve.png", "report.json"],
                             {"status": "failed", "failure": rep.get("failure"), "build": {"timings": model.timings}})  # fmt: skip
                kept = staged.commit(["curve.csv", "curve.png", "report.json"])
                exc.__notes__ = [
                    *getattr(exc, "__notes__", []),
                    f"kept in {staged.out}: {', '.join(p.name for p in kept)}",
                ]
                raise
            names = write_all(staged.folder, result, pattern, previews=not args.no_preview)
            written = staged.commit(names)
        except KnitcadError as exc:
            if isinstance(exc, (UsageError, StretchStopped)):
                raise
            keep_failure(staged, exc, failed_report(model, pattern, params, progress.stage, exc))
            raise
    if not quiet:
        for line in _summary(result, pattern.to_string()):
            print(line, file=out)
        print("  files: " + ", ".join(str(p) for p in written), file=out)
        print(f"  time: {time.perf_counter() - t_start:.1f} s", file=out)
    return 0

"""``knitcad stretch``: the rod model of a periodic cell, or of a fabric with free edges between grips, stretched quasi-statically."""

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
#: :mod:`knitcad.rod.options` is the rod model's one list and the tests hold the two equal).
PERIODIC_LOADS = ("free", "strain-xx", "strain-yy", "strain-xy")
#: The free-edge loads the rod model takes (the FE tension tests' grips).
EDGE_LOADS = ("tension-course", "tension-wale")
#: The FE deck's free-edge loads the rod model does not take.
FE_ONLY_LOADS = ("small", "none")
FREE_EDGE_LOADS = EDGE_LOADS + FE_ONLY_LOADS
REFERENCES = ("straight", "as-built")
DEFAULT_STEPS = 50


def register(sub: Any, shared: SharedOptions) -> None:
    """Add the ``stretch`` command to the sub-command parsers."""
    s = shared.subparser(
        sub,
        "stretch",
        [shared.pattern, shared.params, shared.compute, shared.general],
        help="stretch a periodic cell, or a fabric with edges between grips, with the rod model: curve, states, report",
        description="Build PATTERN (its periodic cell with --periodic) and stretch it with the rod model (each yarn an elastic "
        "rod, E A and E I from --youngs-modulus and the radius, frictionless Hertz contact between any two parts "
        "of any yarns), quasi-statically from strain 0 to --strain in --steps equal steps, each an equilibrium "
        "(forces below a stated tolerance). --load strain-xx / strain-yy prescribe the stretch of one period and "
        "leave the rest of the lattice free (uniaxial stress), strain-xy the shear with the normal stretches "
        "held, free relaxes every lattice component (the cell at rest). Without --periodic, --load tension-course / "
        "tension-wale pull the fabric with free edges between the grips of 'knitcad mesh' (course: the outer "
        "half-columns, one fixed, the other moved by S times the width in X; wale: the bottom course's nodes "
        "below its mid-height fixed, the top course's above its mid-height moved by S times the height in Y). "
        "--reference straight (the periodic cell's default): the yarn is naturally straight, the cell is first "
        "relaxed at zero stress and that rest state is strain 0; as-built (the only one with free edges): the "
        "built centrelines are stress-free (as the FE mesh of 'knitcad mesh' is). Writes curve.csv, curve.png, "
        "yarns.json (and yarns_S.json for each --save-at S), preview.png (and preview_S.png), fabric.html and "
        "report.json into --out. A run that stops early keeps report.json and the curve so "
        "far and exits 1; an interrupted run writes nothing.",
        epilog=shared.epilog,
    )
    s.add_argument("--out", "-o", required=True, metavar="DIR", help="output directory (created if missing)")
    s.add_argument(
        "--periodic",
        action="store_true",
        help="PATTERN is one repeat of an infinite fabric (required by free and the strain-* loads; without it "
        "PATTERN is a fabric with free edges, for tension-course and tension-wale)",
    )
    g = s.add_argument_group("load")
    g.add_argument(
        "--load",
        required=True,
        choices=PERIODIC_LOADS + FREE_EDGE_LOADS,
        metavar="LOAD",
        help="--periodic: free, strain-xx, strain-yy or strain-xy; free edges: tension-course or tension-wale",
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
        default=None,
        help="the yarn's natural shape: straight (a periodic cell's default; strain 0 is the relaxed cell) or "
        "as-built (the default and the only choice with free edges)",
    )
    g.add_argument(
        "--loop-length",
        type=float,
        default=None,
        metavar="L",
        help="yarn length per stitch of the rest state, mm (a periodic cell, reference straight): the built W and "
        "C are scaled by one factor towards it (Peirce's l = 2C + W + 5.94 d) and the yarn's natural length set "
        "so that the relaxed cell has loop length L",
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
    g.add_argument("--no-html", action="store_true", help="write no fabric.html (the viewer page with a strain slider)")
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
    if args.load in FE_ONLY_LOADS:
        raise UsageError(
            f"--load {args.load} is the FE deck's alone (knitcad mesh --load {args.load}); the rod model takes "
            f"{', '.join(PERIODIC_LOADS)} with --periodic and {', '.join(EDGE_LOADS)} without"
        )
    if args.load in EDGE_LOADS and args.periodic:
        raise UsageError(
            f"--load {args.load} is a free-edge load and does not combine with --periodic: a periodic cell takes "
            f"{', '.join(PERIODIC_LOADS)}"
        )
    if args.load in PERIODIC_LOADS and not args.periodic:
        raise UsageError(
            f"--load {args.load} needs --periodic (PATTERN one repeat of an infinite fabric); a fabric with free "
            f"edges takes --load {' | '.join(EDGE_LOADS)}"
        )
    if args.load == "free":
        if args.strain is not None:
            raise UsageError("--load free prescribes no strain: drop --strain")
    elif args.strain is None:
        raise UsageError(f"--load {args.load} needs --strain S (a fraction, 0.5 = 50 %)")
    elif not (math.isfinite(args.strain) and args.strain > 0):
        raise UsageError(f"--strain must be a positive number, got {args.strain:g}")
    if args.load in EDGE_LOADS and args.reference == "straight":
        raise UsageError(
            f"--reference straight with --load {args.load}: a frictionless, naturally straight yarn with free ends "
            "has no rest state (its edge loops unravel); use --reference as-built (the default with free edges) "
            "or a periodic cell"
        )
    if args.loop_length is not None:
        if not (math.isfinite(args.loop_length) and args.loop_length > 0):
            raise UsageError(f"--loop-length must be a positive number (mm per stitch), got {args.loop_length:g}")
        if not args.periodic:
            raise UsageError("--loop-length sets the rest state of a periodic cell: add --periodic")
        if args.reference == "as-built":
            raise UsageError(
                "--loop-length sets the natural yarn length the relaxed cell takes (--reference straight); with "
                "as-built the built cell is the rest state: give -W and -C instead"
            )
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
        "loop_length": args.loop_length,
    }
    from ..rod.options import StretchOptions

    try:
        StretchOptions(**opts)
    except ParameterError as exc:
        raise UsageError(str(exc)) from None
    return opts


def _summary(result: StretchResult, pattern: str) -> list[str]:
    o = result.options
    last = result.records[-1]
    comp = result.case.component
    what = "periodic cell" if result.periodic else "free edges"
    lines = [
        f"knitcad stretch: pattern {pattern}, {what}, load {o.load_name.value}, reference {o.reference}, "
        f"{len(result.records)} states, {result.seconds.get('total', 0.0):.1f} s",
    ]
    lat = result.rest.lattice
    if o.load_name.value == "free" and lat is not None:
        pat = result.rest.centrelines.pattern
        n, m = pat.n_cols, pat.n_rows
        lines.append(f"  rest: W {lat[0] / n:.4g} mm, C {lat[3] / m:.4g} mm, residual {last.residual:.3g} N")
    else:
        free = ", ".join(f"{k} {v:.4g}" for k, v in last.free_strains.items())
        label = "free strains" if result.periodic else "lateral strain"
        force = "" if result.periodic else f" (grip force {last.measures['force_N']:.5g} N)"
        lines.append(
            f"  strain {comp} {last.strain:.4g}: stress N_{comp} {last.stress:.5g} N/mm{force}, {label} "
            f"{free or 'none'}, residual {last.residual:.3g} N"
        )
    lines.append(f"  {result.stop_reason}")
    return lines


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``knitcad stretch``; return the exit code."""
    quiet = getattr(args, "quiet", False)
    opts = _options(args)
    params = params_from(args)
    if opts["loop_length"] is not None:
        # The built cell brought near the asked loop length (W and C by one factor); the relaxation
        # then sets the yarn's natural length so that the rest state has it exactly.
        from ..rod.options import loop_length_params

        try:
            params = loop_length_params(params, opts["loop_length"])
        except ParameterError as exc:
            raise UsageError(str(exc)) from None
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
            names = write_all(staged.folder, result, pattern, previews=not args.no_preview, html=not args.no_html)
            written = staged.commit(names)
        except KnitcadError as exc:
            if isinstance(exc, (UsageError, StretchStopped)):
                raise
            keep_failure(staged, exc, failed_report(model, pattern, params, progress.stage, exc))
            raise
    if not quiet:
        for line in _summary(result, pattern.label()):
            print(line, file=out)
        print("  files: " + ", ".join(str(p) for p in written), file=out)
        print(f"  time: {time.perf_counter() - t_start:.1f} s", file=out)
    return 0

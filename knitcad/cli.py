"""The ``knitcad`` command line.

Commands::

    knitcad build   [PATTERN]        fabric.step / .iges / yarns.json / report.json / preview.png
    knitcad check   FILE.step        one valid closed solid per course, no overlaps
    knitcad cells                    the eight optimized cells (energies, gaps, lengths)
    knitcad report  report.json      human-readable summary of a report
    knitcad preview [PATTERN]        preview.png of the centrelines (no CAD)
    knitcad mesh    [PATTERN]        fabric.step + fabric.inp (+ CalculiX run)

Errors are one line on stderr, ``knitcad: error: <message>``; the exit code is
2 for usage errors (bad pattern, parameters, paths) and 1 for geometry
failures (optimization, interference, CAD, meshing). ``--debug`` shows the
traceback instead.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence, TextIO

from . import __version__
from .errors import GeometryError, KnitcadError, UsageError
from .params import DEFAULT_TOLERANCES, FabricParams

PROG = "knitcad"
DEFAULT_OUT = "knitcad-out"
FORMATS = ("step", "iges", "json")
FORMAT_FILES = {"step": "fabric.step", "iges": "fabric.iges", "json": "yarns.json"}

#: API progress stage -> label shown to the user.
STAGE_LABELS = {
    "cells": "cells",
    "relax": "relax",
    "sweep": "solids",
    "sweep-pieces": "interference: pieces",
    "common": "interference: booleans",
    "export": "export",
    "solids": "solids",
    "interference": "interference",
    "mesh": "mesh",
    "calculix": "calculix",
    "preview": "preview",
}


# --------------------------------------------------------------------------
# progress
# --------------------------------------------------------------------------


class ProgressPrinter:
    """``progress(stage, k, n)`` callback writing to ``stream`` (stderr).

    On a TTY: one in-place bar per stage. Otherwise plain lines: the start and
    end of every stage, and each step of short stages (up to 8 steps, e.g.
    ``solids 2/4``); long stages print about every 10 %.
    """

    BAR = 28

    def __init__(self, stream: TextIO | None = None, *, quiet: bool = False, tty: bool | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        if tty is None:
            try:
                tty = bool(self.stream.isatty())
            except (AttributeError, ValueError):
                tty = False
        self.tty = tty
        self._open = False  # an unfinished in-place bar is on the line
        self._stage: str | None = None
        self._t0 = time.perf_counter()
        self._last_tenth = -1

    def __call__(self, stage: str, k: int, n: int) -> None:
        if self.quiet:
            return
        label = STAGE_LABELS.get(stage, stage)
        if stage != self._stage or k == 0:
            self._stage = stage
            self._t0 = time.perf_counter()
            self._last_tenth = -1
        if self.tty:
            self._bar(label, k, n)
        else:
            self._line(label, k, n)

    def message(self, text: str) -> None:
        if self.quiet:
            return
        self._close()
        print(text, file=self.stream, flush=True)

    def _close(self) -> None:
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False

    def _elapsed(self) -> str:
        return f"{time.perf_counter() - self._t0:.1f} s"

    def _bar(self, label: str, k: int, n: int) -> None:
        frac = 1.0 if n <= 0 else min(1.0, max(0.0, k / n))
        fill = int(round(frac * self.BAR))
        count = f"{k}/{n}" if n > 1 else ("done" if k >= n else "...")
        text = f"\r{label:<24} [{'#' * fill}{'.' * (self.BAR - fill)}] {count:>9} {self._elapsed():>8}"
        self.stream.write(text + "\x1b[K")
        self._open = True
        if k >= n:
            self._close()
        else:
            self.stream.flush()

    def _line(self, label: str, k: int, n: int) -> None:
        if n <= 1:
            if k == 0:
                print(f"{label} ...", file=self.stream, flush=True)
            else:
                print(f"{label} done ({self._elapsed()})", file=self.stream, flush=True)
            return
        if k == 0:
            print(f"{label} 0/{n}", file=self.stream, flush=True)
            return
        if n <= 8 or k == n:
            print(f"{label} {k}/{n}" + (f" ({self._elapsed()})" if k == n else ""), file=self.stream, flush=True)
            return
        tenth = (10 * k) // n
        if tenth > self._last_tenth:
            self._last_tenth = tenth
            print(f"{label} {k}/{n}", file=self.stream, flush=True)


# --------------------------------------------------------------------------
# staged output directory
# --------------------------------------------------------------------------


class StagedOutput:
    """Write files into ``DIR/.knitcad-tmp-XXXX`` and move them into ``DIR`` at the end.

    Entering creates ``DIR`` (and missing parents) and the temporary
    directory, so an unwritable ``DIR`` fails at once, before any heavy work,
    as :class:`UsageError`. :meth:`commit` moves the named files into place
    with :func:`os.replace`; leaving the block always removes the temporary
    directory, and without a commit also removes the directories it created
    (if still empty), so a failure leaves no new file behind.
    """

    def __init__(self, out: str | os.PathLike[str]) -> None:
        self.out = Path(out)
        self.tmp: Path | None = None
        self._created: list[Path] = []
        self.committed: list[Path] = []

    def __enter__(self) -> "StagedOutput":
        out = self.out
        if out.exists() and not out.is_dir():
            raise UsageError(f"cannot write to {out}: it exists and is not a directory")
        missing = []
        p = out.absolute()
        while not p.exists():
            missing.append(p)
            if p.parent == p:
                break
            p = p.parent
        if not p.is_dir():
            raise UsageError(f"cannot write to {out}: {p} is not a directory")
        try:
            for d in reversed(missing):
                d.mkdir()
                self._created.append(d)
            self.tmp = Path(tempfile.mkdtemp(prefix=".knitcad-tmp-", dir=out))
        except OSError as exc:
            self._remove_created()
            raise UsageError(f"cannot write to {out}: {exc.strerror or exc}") from None
        return self

    def path(self, name: str) -> Path:
        assert self.tmp is not None
        return self.tmp / name

    def commit(self, names: Sequence[str]) -> list[Path]:
        """Move ``names`` (files in the temporary directory) into ``DIR``."""
        assert self.tmp is not None
        missing = [n for n in names if not (self.tmp / n).is_file()]
        if missing:
            raise KnitcadError(f"internal: expected output file(s) not written: {', '.join(missing)}")
        out = []
        for n in names:
            dst = self.out / n
            os.replace(self.tmp / n, dst)
            out.append(dst)
        self.committed = out
        return out

    def _remove_created(self) -> None:
        for d in reversed(self._created):
            try:
                d.rmdir()
            except OSError:
                break
        self._created = []

    def __exit__(self, *exc) -> None:
        if self.tmp is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            self.tmp = None
        if not self.committed:
            self._remove_created()


# --------------------------------------------------------------------------
# argument parsing
# --------------------------------------------------------------------------


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Wraps the description to the terminal width; keeps the epilog (preset list) as written."""

    def _fill_text(self, text, width, indent):
        if text.startswith("presets:") or "\n" in text:
            return super()._fill_text(text, width, indent)
        import textwrap

        return textwrap.fill(" ".join(text.split()), width, initial_indent=indent, subsequent_indent=indent)


class _Parser(argparse.ArgumentParser):
    """argparse, but errors are one line: ``knitcad: error: ...`` (exit 2)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"{PROG}: error: {self.prog}: {message} (see '{self.prog} --help')\n")


def _common_options() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("general")
    g.add_argument("--quiet", "-q", action="store_true", default=argparse.SUPPRESS,
                   help="no progress and no summary (errors are still printed)")
    g.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                   help="show the Python traceback of an error")
    return p


def _param_options() -> argparse.ArgumentParser:
    d = FabricParams()
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("fabric parameters (model units, mm)")
    g.add_argument("--wale-spacing", "-W", type=float, default=d.wale_spacing, metavar="W",
                   help=f"wale spacing W (default {d.wale_spacing:g})")
    g.add_argument("--course-spacing", "-C", type=float, default=d.course_spacing, metavar="C",
                   help=f"course spacing C (default {d.course_spacing:g})")
    g.add_argument("--yarn-radius", "-R", type=float, default=d.yarn_radius, metavar="R",
                   help=f"yarn radius R (default {d.yarn_radius:g})")
    g.add_argument("--gap", type=float, default=d.contact_gap, metavar="G",
                   help=f"surface gap at a contact (default {d.contact_gap:g})")
    return p


def _compute_options() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("computation")
    g.add_argument("--no-cache", action="store_true",
                   help="optimize the cells again instead of using the cell cache ($KNITCAD_CACHE)")
    g.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes for the cell optimization and the interference check "
                        "(default: 1 for the cells, all CPUs for the interference check)")
    return p


def _pattern_options(positional: bool = True) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(add_help=False)
    if positional:
        p.add_argument("pattern", nargs="?", default=None, metavar="PATTERN",
                       help="a literal such as 'pppk;ppkp;pkpp;kpkp' (rows of k/p separated by ';', "
                            "bottom row first) or a preset name, optionally sized NAME:COLSxROWS "
                            "(default: paper)")
    else:
        p.add_argument("--pattern", "-p", dest="pattern", default=None, metavar="PATTERN",
                       help="the pattern the file was built from (literal or preset)")
    p.add_argument("--pattern-file", "-f", default=None, metavar="FILE",
                   help="read the pattern from FILE (one row of k/p per line, first line = bottom course)")
    return p


def _presets_epilog() -> str:
    from .pattern import PRESETS

    lines = ["presets:"] + [f"  {name:<15} {desc}" for name, desc in PRESETS.items()]
    return "\n".join(lines)


def make_parser() -> argparse.ArgumentParser:
    common = _common_options()
    params = _param_options()
    compute = _compute_options()
    fmt = _Formatter
    parser = _Parser(
        prog=PROG,
        description="Optimized yarn-level B-rep geometry of knitted fabrics for finite element analysis.",
        epilog="Run 'knitcad COMMAND --help' for the options of a command.\n"
               "Exit codes: 0 ok, 1 geometry failure, 2 usage error.",
        formatter_class=fmt,
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    parser.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the Python traceback of an error")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True

    b = sub.add_parser(
        "build", parents=[_pattern_options(), params, compute, common], formatter_class=fmt,
        help="build a fabric: STEP, IGES, yarns.json, report.json, preview.png",
        description="Build the fabric of PATTERN and write fabric.step, fabric.iges, yarns.json "
                    "(see --formats), report.json and preview.png into --out. Files appear only "
                    "when everything succeeded. Unless --no-check, the yarn solids are checked "
                    "for interference with booleans; a failure writes only report.json and exits 1.",
        epilog=_presets_epilog(),
    )
    b.add_argument("--out", "-o", default=DEFAULT_OUT, metavar="DIR",
                   help=f"output directory (default ./{DEFAULT_OUT}; created if missing)")
    b.add_argument("--formats", default=",".join(FORMATS), metavar="LIST",
                   help="comma-separated subset of step,iges,json (default: all); "
                        "report.json and preview.png are always written")
    b.add_argument("--no-check", action="store_true", help="skip the boolean interference check")
    b.set_defaults(func=cmd_build)

    c = sub.add_parser(
        "check", parents=[_pattern_options(positional=False), params, common], formatter_class=fmt,
        help="check a STEP file: one valid closed solid per course, no interference",
        description="Read FILE.step and check that it holds one valid, closed solid per course of "
                    "the pattern (named course_00, course_01, ... if named), then run a boolean "
                    "common between every two solids whose bounding boxes overlap. Prints a table; "
                    "exits 1 if anything fails. The parameter options are only validated (the "
                    "geometry comes from the file).",
    )
    c.add_argument("file", metavar="FILE.step", help="the STEP file to check")
    c.add_argument("--json", action="store_true", help="print the result as JSON instead of a table")
    c.set_defaults(func=cmd_check)

    ce = sub.add_parser(
        "cells", parents=[params, compute, common], formatter_class=fmt,
        help="optimize (or load) the eight cells and print their energies and gaps",
        description="Optimize the eight cells for the parameters (or load them from the cache) "
                    "and print one row per cell.",
    )
    ce.add_argument("--json", action="store_true", help="print the cell summaries as JSON")
    ce.set_defaults(func=cmd_cells)

    r = sub.add_parser(
        "report", parents=[common], formatter_class=fmt,
        help="print a human-readable summary of a report.json",
        description="Print a human-readable summary of a report.json written by 'knitcad build'.",
    )
    r.add_argument("report", metavar="REPORT.json", help="the report to summarize")
    r.set_defaults(func=cmd_report)

    pv = sub.add_parser(
        "preview", parents=[_pattern_options(), params, compute, common], formatter_class=fmt,
        help="render preview.png of the centrelines (no CAD)",
        description="Build the centrelines of PATTERN and render them as a PNG (no CAD solids).",
        epilog=_presets_epilog(),
    )
    pv.add_argument("--out", "-o", default="preview.png", metavar="FILE",
                    help="output PNG (default ./preview.png)")
    pv.set_defaults(func=cmd_preview)

    m = sub.add_parser(
        "mesh", parents=[_pattern_options(), params, compute, common], formatter_class=fmt,
        help="build, export fabric.step and mesh it into an ABAQUS/CalculiX deck",
        description="Build the fabric, export fabric.step into DIR, mesh it with tetrahedra and "
                    "write fabric.inp (ABAQUS/CalculiX) and report.json (with a 'mesh' key). "
                    "With --run-ccx, run CalculiX on the deck and print the reaction forces.",
        epilog=_presets_epilog(),
    )
    m.add_argument("--out", "-o", required=True, metavar="DIR", help="output directory (created if missing)")
    m.add_argument("--element-size", type=float, default=None, metavar="H",
                   help="maximum element size (default R / 2)")
    m.add_argument("--order", type=int, choices=(1, 2), default=1,
                   help="element order: 1 = C3D4, 2 = C3D10 (default 1)")
    m.add_argument("--run-ccx", action="store_true",
                   help="run CalculiX (ccx) on the deck; if it fails, the mesh, deck and CalculiX "
                        "output are kept in DIR and the exit code is 1")
    m.add_argument("--ccx-timeout", type=float, default=600.0, metavar="S",
                   help="seconds CalculiX may run (default 600)")
    m.set_defaults(func=cmd_mesh)
    return parser


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------


def _params(args) -> FabricParams:
    return FabricParams(
        wale_spacing=args.wale_spacing,
        course_spacing=args.course_spacing,
        yarn_radius=args.yarn_radius,
        contact_gap=args.gap,
    )


def _pattern(args, default: str | None = "paper"):
    from .pattern import read_pattern_file, resolve_pattern

    if args.pattern is not None and args.pattern_file is not None:
        raise UsageError("give a pattern or --pattern-file, not both")
    if args.pattern_file is not None:
        return read_pattern_file(args.pattern_file)
    if args.pattern is None:
        if default is None:
            raise UsageError("give the pattern the file was built from: --pattern P or --pattern-file F")
        return resolve_pattern(default)
    return resolve_pattern(args.pattern)


def _formats(text: str) -> list[str]:
    items = [t.strip().lower() for t in text.split(",") if t.strip()]
    bad = [t for t in items if t not in FORMATS]
    if bad:
        raise UsageError(f"unknown format(s) {', '.join(bad)} in --formats; choose from {','.join(FORMATS)}")
    return [f for f in FORMATS if f in items]  # canonical order, no duplicates


def _fmt(x, spec: str = ".4g") -> str:
    if x is None:
        return "-"
    try:
        xf = float(x)
    except (TypeError, ValueError):
        return str(x)
    if math.isnan(xf):
        return "nan"
    return format(xf, spec)


def _table(rows: Sequence[Sequence[str]], header: Sequence[str], out: TextIO, right: Sequence[bool] | None = None) -> None:
    cols = list(zip(*([list(header)] + [list(r) for r in rows]))) if rows else [[h] for h in header]
    widths = [max(len(str(v)) for v in col) for col in cols]
    right = right if right is not None else [False] * len(header)

    def line(vals):
        cells = [(str(v).rjust(w) if r else str(v).ljust(w)) for v, w, r in zip(vals, widths, right)]
        return "  ".join(cells).rstrip()

    print(line(header), file=out)
    print("  ".join("-" * w for w in widths), file=out)
    for r in rows:
        print(line(r), file=out)


def _check_workers(args) -> None:
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers must be at least 1, got {args.workers}")


def _build(args, pattern, params, progress):
    from .model import build

    return build(pattern, params, use_cache=not args.no_cache, progress=progress,
                 workers=args.workers if args.workers else 1)


def _gap_summary(report: dict) -> str:
    gaps = [c["gap"] for c in report.get("contacts", []) if c.get("gap") is not None]
    if not gaps:
        return "contacts: none"
    return f"contacts: {len(gaps)}, surface gap min {min(gaps):.4g}, max {max(gaps):.4g}"


def _short_failures(failures: Sequence[str], n: int = 1) -> str:
    text = "; ".join(failures[:n])
    if len(failures) > n:
        text += f" (and {len(failures) - n} more)"
    return text


# --------------------------------------------------------------------------
# commands
# --------------------------------------------------------------------------


def cmd_build(args, out: TextIO, err: TextIO) -> int:
    quiet = getattr(args, "quiet", False)
    formats = _formats(args.formats)
    params = _params(args)
    pattern = _pattern(args)
    _check_workers(args)
    progress = ProgressPrinter(err, quiet=quiet)
    t_start = time.perf_counter()
    with StagedOutput(args.out) as stage:
        fabric = _build(args, pattern, params, progress)
        solids = fabric.solids  # progress 'sweep' k/n
        interference = None
        if not args.no_check:
            interference = fabric.check(workers=args.workers)
            if not interference.passed:
                fabric.write_report(stage.path("report.json"))
                stage.commit(["report.json"])
                raise GeometryError(
                    f"yarn interference in {len(interference.failures)} of {len(interference.pairs)} "
                    f"stitch pairs: {_short_failures(interference.failures)}; "
                    f"no CAD files written, details in {Path(args.out) / 'report.json'}"
                )
        n_export = len(formats) + 1
        progress("export", 0, n_export)
        names = []
        for k, f in enumerate(formats):
            name = FORMAT_FILES[f]
            if f == "step":
                fabric.export_step(stage.path(name))
            elif f == "iges":
                fabric.export_iges(stage.path(name))
            else:
                fabric.write_yarns_json(stage.path(name))
            names.append(name)
            progress("export", k + 1, n_export)
        fabric.render_preview(stage.path("preview.png"))
        names.append("preview.png")
        fabric.timings["total"] = time.perf_counter() - t_start
        report = fabric.report()
        from .fabric import write_json_atomic

        write_json_atomic(stage.path("report.json"), report)
        names.append("report.json")
        progress("export", n_export, n_export)
        written = stage.commit(names)
    if not quiet:
        print(f"knitcad build: pattern {pattern.to_string()} ({pattern.n_cols} x {pattern.n_rows}), "
              f"W {params.wale_spacing:g}, C {params.course_spacing:g}, R {params.yarn_radius:g}", file=out)
        print(f"  cells: {'from cache' if fabric.library.from_cache else 'optimized'}; "
              f"{len(solids)} solids", file=out)
        print("  " + _gap_summary(report), file=out)
        if interference is None:
            print("  interference: not checked (--no-check)", file=out)
        else:
            print(f"  interference: passed ({len(interference.pairs)} stitch pairs, "
                  f"max relative common volume {interference.max_relative_common:.3g})", file=out)
        print("  files: " + ", ".join(str(p) for p in written), file=out)
        print(f"  time: {time.perf_counter() - t_start:.1f} s", file=out)
    return 0


def cmd_check(args, out: TextIO, err: TextIO) -> int:
    quiet = getattr(args, "quiet", False)
    pattern = _pattern(args, default=None)
    _params(args)  # validate the parameter options even though the file carries the geometry
    path = Path(args.file)
    if not path.is_file():
        raise UsageError(f"{path}: no such file")
    try:
        with open(path, "rb") as fh:
            head = fh.read(64)
    except OSError as exc:
        raise UsageError(f"{path}: cannot read: {exc.strerror or exc}") from None
    if not head.lstrip().startswith(b"ISO-10303-21"):
        raise UsageError(f"{path}: not a STEP file (no ISO-10303-21 header)")
    from .cad.filecheck import StepReadError, check_step_file

    progress = ProgressPrinter(err, quiet=quiet)
    try:
        rep = check_step_file(path, pattern.n_rows, DEFAULT_TOLERANCES, progress=progress)
    except StepReadError as exc:  # the file could not be read as STEP at all
        raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(rep.as_dict(), indent=1), file=out)
    elif not quiet:
        print(f"{path}: {len(rep.solids)} solid(s), pattern {pattern.to_string()} has {pattern.n_rows} course(s)",
              file=out)
        _table(
            [(s.name, "yes" if s.valid else "NO", "yes" if s.closed else f"NO ({s.free_edges})",
              _fmt(s.volume, ".6g")) for s in rep.solids],
            ("solid", "valid", "closed", "volume"), out, right=(False, False, False, True),
        )
        print(file=out)
        if rep.pairs:
            _table(
                [(p.a, p.b, _fmt(p.common_volume, ".4g"), _fmt(p.relative_common_volume, ".3g"),
                  "yes" if p.passed else "NO", _fmt(p.seconds, ".1f")) for p in rep.pairs],
                ("a", "b", "common volume", "relative", "passed", "s"), out,
                right=(False, False, True, True, False, True),
            )
        elif not rep.pairs_skipped:
            print("no two solids have overlapping bounding boxes", file=out)
        for note in rep.notes:
            print(f"note: {note}", file=out)
        print(f"result: {'passed' if rep.passed else 'FAILED'} ({rep.seconds:.1f} s)", file=out)
    if not rep.passed:
        raise GeometryError(f"{path}: check failed: {_short_failures(rep.failures, 2)}")
    return 0


def cmd_cells(args, out: TextIO, err: TextIO) -> int:
    from .model import optimized_cells

    quiet = getattr(args, "quiet", False)
    params = _params(args)
    _check_workers(args)
    progress = ProgressPrinter(err, quiet=quiet)
    progress("cells", 0, 1)
    lib = optimized_cells(params, use_cache=not args.no_cache, workers=args.workers or 1)
    progress("cells", 1, 1)
    if args.json:
        print(json.dumps({"parameters": params.as_dict(), "from_cache": lib.from_cache,
                          "seconds": lib.seconds, "cells": list(lib.summaries)}, indent=1), file=out)
        return 0
    if quiet:
        return 0
    rows = []
    for s in lib.summaries:
        e = s.get("energy", {}) or {}
        lengths = s.get("lengths") or []
        targets = s.get("target_lengths") or []
        conv = s.get("converged")
        rows.append((
            str(s.get("context", "?")),
            _fmt(e.get("total")), _fmt(e.get("distance")), _fmt(e.get("bending")), _fmt(e.get("length")),
            str(s.get("iterations", "-")),
            "-" if conv is None else ("yes" if conv else "no"),
            _fmt(s.get("min_gap"), ".3g"),
            " ".join(_fmt(g, ".3g") for g in (s.get("contact_gaps") or [])) or "-",
            _fmt(s.get("min_curvature_radius"), ".3g"),
            "/".join(_fmt(v, ".4g") for v in lengths) or "-",
            "/".join(_fmt(v, ".4g") for v in targets) or "-",
        ))
    print(f"cells for W {params.wale_spacing:g}, C {params.course_spacing:g}, R {params.yarn_radius:g}, "
          f"gap {params.contact_gap:g} ({'from cache' if lib.from_cache else 'optimized'}, {lib.seconds:.1f} s)",
          file=out)
    _table(rows, ("context", "energy", "distance", "bending", "length", "iter", "conv", "min gap",
                  "contact gaps", "min Rc", "leg/head", "target"),
           out, right=(False, True, True, True, True, True, False, True, False, True, False, False))
    return 0


def _load_report(path: str) -> dict:
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UsageError(f"{p}: no such file") from None
    except OSError as exc:
        raise UsageError(f"{p}: cannot read: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UsageError(f"{p}: not a JSON report ({exc})") from None
    if not isinstance(data, dict) or "pattern" not in data or "courses" not in data:
        raise UsageError(f"{p}: not a knitcad report (no 'pattern' or 'courses')")
    return data


def cmd_report(args, out: TextIO, err: TextIO) -> int:
    rep = _load_report(args.report)
    w = lambda s="": print(s, file=out)  # noqa: E731
    size = rep.get("pattern_size") or {}
    w(f"pattern: {rep.get('pattern')}" + (f" ({size.get('columns')} x {size.get('rows')})" if size else ""))
    w(f"knitcad {rep.get('knitcad_version', '?')}, cadquery {rep.get('cadquery_version', '?')}, "
      f"OpenCascade {rep.get('opencascade_version', '?')}, python {rep.get('python', '?')}")
    params = rep.get("parameters") or {}
    w("parameters: " + ", ".join(f"{k} {_fmt(v)}" for k, v in params.items()))
    w()
    rows = []
    for c in rep.get("courses", []):
        per = c.get("loop_length_per_stitch") or []
        vol, exp = c.get("solid_volume"), c.get("expected_volume")
        dev = (vol / exp - 1.0) if (vol is not None and exp) else None
        rows.append((str(c.get("name")), _fmt(c.get("length"), ".5g"),
                     _fmt(sum(per) / len(per) if per else None, ".5g"),
                     _fmt(vol, ".6g"), _fmt(dev, "+.2e")))
    _table(rows, ("course", "length", "loop/stitch", "solid volume", "vs pi R^2 L"), out,
           right=(False, True, True, True, True))
    w()
    w(_gap_summary(rep))
    gc = rep.get("geometry_checks") or {}
    if gc:
        w(f"geometry checks: {'passed' if gc.get('passed') else 'FAILED'}; min gap {_fmt(gc.get('min_gap'))} "
          f"at {gc.get('min_gap_at')}, min radius of curvature {_fmt(gc.get('min_curvature_radius'))}, "
          f"max length deviation {_fmt(gc.get('max_length_deviation'))}")
        for f in gc.get("failures") or []:
            w(f"  - {f}")
    ll = rep.get("loop_length") or {}
    if ll:
        m = ll.get("munden") or {}
        w(f"loop length per stitch: model {_fmt(ll.get('model_mean_per_stitch'), '.5g')}, "
          f"Peirce {_fmt(ll.get('peirce'), '.5g')}")
        w(f"Munden constants: Kc {_fmt(m.get('Kc'))}, Kw {_fmt(m.get('Kw'))}, Ks {_fmt(m.get('Ks'))}, "
          f"Kc/Kw {_fmt(m.get('Kc_over_Kw'))}")
    inter = rep.get("interference")
    if inter is None:
        w("interference: not checked")
    else:
        pairs = inter.get("pairs") or []
        rel = [p.get("relative_common_volume") for p in pairs if p.get("relative_common_volume") is not None]
        w(f"interference: {'passed' if inter.get('passed') else 'FAILED'} ({inter.get('pieces')} pieces, "
          f"{len(pairs)} pairs, max relative common volume {_fmt(max(rel) if rel else 0.0, '.3g')})")
        for f in inter.get("failures") or []:
            w(f"  - {f}")
    mesh = rep.get("mesh")
    if mesh:
        w(f"mesh: {mesh.get('element_type')}, {mesh.get('n_nodes')} nodes, {mesh.get('n_elements')} elements, "
          f"element size {_fmt(mesh.get('element_size'))}, min scaled Jacobian "
          f"{_fmt(mesh.get('min_scaled_jacobian'))}, min SICN {_fmt(mesh.get('min_sicn'))}")
    ccx = rep.get("calculix")
    if ccx:
        for k, v in (ccx.get("reaction_forces") or {}).items():
            w(f"calculix reaction {k}: " + ", ".join(_fmt(x) for x in v))
    t = rep.get("timings_seconds") or {}
    if t:
        w("timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in t.items() if isinstance(v, (int, float))))
    return 0


def cmd_preview(args, out: TextIO, err: TextIO) -> int:
    quiet = getattr(args, "quiet", False)
    params = _params(args)
    pattern = _pattern(args)
    target = Path(args.out)
    if target.is_dir():
        target = target / "preview.png"
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise UsageError(f"cannot write {target}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UsageError(f"cannot write {target}: directory {parent} is not writable")
    _check_workers(args)
    progress = ProgressPrinter(err, quiet=quiet)
    fabric = _build(args, pattern, params, progress)
    progress("preview", 0, 1)
    fabric.render_preview(target)
    progress("preview", 1, 1)
    if not quiet:
        print(f"knitcad preview: pattern {pattern.to_string()}: wrote {target}", file=out)
        print("  " + _gap_summary({"contacts": [c.as_dict() for c in fabric.geometry.contacts]}), file=out)
    return 0


def _mesh_summary(vm, deck) -> dict:
    return {
        "element_type": vm.element_type,
        "order": vm.order,
        "element_size": vm.element_size,
        "n_nodes": vm.n_nodes,
        "n_elements": vm.n_elements,
        "min_scaled_jacobian": vm.min_scaled_jacobian,
        "min_sicn": vm.min_sicn,
        "courses": [{"name": c.name, "elements": c.n_elements, "min_scaled_jacobian": c.min_scaled_jacobian,
                     "min_sicn": c.min_sicn} for c in vm.courses],
        "contact_pairs": [list(p) for p in deck.contact_pairs],
        "inp": "fabric.inp",
    }


def cmd_mesh(args, out: TextIO, err: TextIO) -> int:
    quiet = getattr(args, "quiet", False)
    params = _params(args)
    pattern = _pattern(args)
    if args.element_size is not None and not (math.isfinite(args.element_size) and args.element_size > 0):
        raise UsageError(f"--element-size must be a positive number, got {args.element_size:g}")
    if not (math.isfinite(args.ccx_timeout) and args.ccx_timeout > 0):
        raise UsageError(f"--ccx-timeout must be a positive number, got {args.ccx_timeout:g}")
    if args.run_ccx and shutil.which("ccx") is None:
        raise UsageError("--run-ccx: the CalculiX executable 'ccx' is not on PATH")
    _check_workers(args)
    progress = ProgressPrinter(err, quiet=quiet)
    t_start = time.perf_counter()
    with StagedOutput(args.out) as stage:
        fabric = _build(args, pattern, params, progress)
        fabric.solids
        progress("export", 0, 1)
        fabric.export_step(stage.path("fabric.step"))
        progress("export", 1, 1)
        progress("mesh", 0, 1)
        vm, deck = fabric.mesh(stage.tmp, element_size=args.element_size, order=args.order,
                               step_path=stage.path("fabric.step"))
        progress("mesh", 1, 1)
        names = ["fabric.step", "fabric.inp"]
        mesh_info = _mesh_summary(vm, deck)
        ccx_info = None
        ccx_error = None
        if args.run_ccx:
            from .fea.calculix import CalculixError, run_calculix

            progress("calculix", 0, 1)
            try:
                res = run_calculix(stage.path("fabric.inp"), stage.tmp, timeout=args.ccx_timeout)
            except CalculixError as exc:
                ccx_error = exc
                ccx_info = {"passed": False, "error": str(exc)}
            else:
                progress("calculix", 1, 1)
                fabric.timings["calculix"] = res.wall_time
                ccx_info = {"passed": True, "wall_time": res.wall_time, "final_time": res.final_time,
                            "increments": len(res.increments),
                            "reaction_forces": {k: [float(x) for x in v] for k, v in res.reaction_forces.items()}}
            names += [p.name for p in sorted(stage.tmp.iterdir())
                      if p.is_file() and p.name.startswith("fabric.") and p.suffix in (".dat", ".frd", ".sta", ".cvg")]
        fabric.timings["total"] = time.perf_counter() - t_start
        report = fabric.report()
        report["mesh"] = mesh_info
        if ccx_info is not None:
            report["calculix"] = ccx_info
        from .fabric import write_json_atomic

        write_json_atomic(stage.path("report.json"), report)
        names.append("report.json")
        written = stage.commit(names)
    if ccx_error is not None:
        # The mesh and deck are complete and kept (with CalculiX's own files) so
        # the run can be inspected or repeated; the failure is still exit 1.
        first = str(ccx_error).strip().splitlines()[0] if str(ccx_error).strip() else "CalculiX failed"
        raise type(ccx_error)(f"{first.rstrip(':')}; mesh, deck and CalculiX output kept in {args.out} "
                              f"(details in report.json 'calculix')")
    if not quiet:
        print(f"knitcad mesh: pattern {pattern.to_string()}, {vm.element_type}, element size {vm.element_size:g}",
              file=out)
        print(f"  {vm.n_nodes} nodes, {vm.n_elements} elements, min scaled Jacobian "
              f"{vm.min_scaled_jacobian:.4g}, min SICN {vm.min_sicn:.4g}", file=out)
        for c in vm.courses:
            print(f"    {c.name}: {c.n_elements} elements, min scaled Jacobian {c.min_scaled_jacobian:.4g}", file=out)
        print(f"  contact pairs: {', '.join(f'{a}-{b}' for a, b in deck.contact_pairs) or 'none'}", file=out)
        if ccx_info is not None:
            for k, v in ccx_info["reaction_forces"].items():
                print(f"  reaction force {k}: ({', '.join(f'{x:.5g}' for x in v)})", file=out)
        print("  files: " + ", ".join(str(p) for p in written), file=out)
    return 0


# --------------------------------------------------------------------------
# entry point
# --------------------------------------------------------------------------


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code (0 ok, 1 geometry, 2 usage)."""
    out, err = sys.stdout, sys.stderr
    parser = make_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, argparse errors
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 2)
    debug = getattr(args, "debug", False)
    try:
        return int(args.func(args, out, err))
    except KnitcadError as exc:
        if debug:
            raise
        _error(err, str(exc))
        return exc.exit_code
    except OSError as exc:
        if debug:
            raise
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        _error(err, f"cannot write output: {where}{exc.strerror or exc}")
        return 2
    except KeyboardInterrupt:
        if debug:
            raise
        _error(err, "interrupted")
        return 130
    except Exception as exc:  # noqa: BLE001 - no traceback for users; --debug shows it
        if debug:
            raise
        _error(err, f"internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback)")
        return 1


def _error(err: TextIO, message: str) -> None:
    """One line on stderr (newlines in the message are folded)."""
    line = " ".join(str(message).split())
    if len(line) > 600:
        line = line[:597] + "..."
    try:
        err.flush()
    except (AttributeError, ValueError):
        pass
    print(f"{PROG}: error: {line}", file=err, flush=True)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""The ``knitcad`` command line: a thin layer on :mod:`knitcad.api`.

May import: every other knitcad package. Commands::

    knitcad build   [PATTERN]        fabric.step / .iges / yarns.json (/ .glb / .html) / report.json / preview.png
    knitcad check   FILE.step        one valid closed solid per course, no overlaps
    knitcad cells                    the eight optimized unit cells (energies, gaps, lengths)
    knitcad report  report.json      human-readable summary of a report
    knitcad preview [PATTERN]        preview.png of the centrelines (no CAD); --html: the 3D page too
    knitcad view    DIR              open DIR's fabric.html (written from yarns.json if missing)
    knitcad mesh    [PATTERN]        fabric.step + fabric.inp (+ CalculiX run)
    knitcad sweep   STUDY.toml       a parameter study on a Dask cluster: results.csv, plots/

Errors are one line on stderr, ``knitcad: error: <message>``; the exit code is
2 for usage errors (bad pattern, parameters, paths) and 1 for failed results
(optimization, interference, CAD, meshing, solver). ``--debug`` shows the
traceback instead. ``knitcad --help`` and ``--version`` import nothing heavy.
"""

from __future__ import annotations

import sys
from typing import TextIO

from ..errors import KnitcadError
from .common import error_line
from .parser import make_parser
from .signals import Interrupted, signals_as_interrupts

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    """Run the command line and return the exit code (0 ok, 1 failed result, 2 usage error).

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code.
    """
    out, err = sys.stdout, sys.stderr
    parser = make_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, argparse errors
        code = exc.code
        return code if isinstance(code, int) else (0 if code is None else 2)
    debug = getattr(args, "debug", False)
    try:
        with signals_as_interrupts():
            return int(args.func(args, out, err))
    except KnitcadError as exc:
        if debug:
            raise
        _error(err, "; ".join([str(exc).rstrip(":; "), *getattr(exc, "__notes__", [])]))
        return exc.exit_code
    except OSError as exc:
        if debug:
            raise
        where = f"{exc.filename}: " if getattr(exc, "filename", None) else ""
        _error(err, f"cannot write output: {where}{exc.strerror or exc}")
        return 2
    except KeyboardInterrupt as exc:
        if debug:
            raise
        if isinstance(exc, Interrupted):
            _error(err, f"interrupted ({exc}); nothing was written")
            return exc.exit_code
        _error(err, "interrupted; nothing was written")
        return 130
    except Exception as exc:  # noqa: BLE001 - no traceback for users; --debug shows it
        if debug:
            raise
        _error(err, f"internal error: {type(exc).__name__}: {exc} (run with --debug for the traceback)")
        return 1


def _error(err: TextIO, message: str) -> None:
    """One line on stderr: :func:`~knitcad.cli.common.error_line`, as argparse's errors print it."""
    try:
        err.flush()
    except (AttributeError, ValueError):
        pass
    print(error_line(message), file=err, flush=True)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

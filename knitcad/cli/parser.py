"""The argument parser: the shared option groups (:mod:`.options`), one sub-command per command module."""

from __future__ import annotations

import argparse
from types import MappingProxyType

from .._version import __version__
from . import build, cells, check, mesh, preview, report, stretch, sweep, view
from .common import PROG
from .options import (
    Formatter,
    Parser,
    SharedOptions,
    compute_options,
    general_options,
    param_options,
    pattern_options,
    presets_epilog,
)

__all__ = ["Formatter", "Parser", "SharedOptions", "make_parser"]


def make_parser() -> Parser:
    """Return the ``knitcad`` parser with every command.

    Returns
    -------
    Parser
        Parses ``argv``; ``args.func(args, out, err)`` runs the command.
    """
    shared = SharedOptions(
        general=general_options(),
        params=param_options(),
        compute=compute_options(),
        pattern=pattern_options(positional=True),
        pattern_flag=pattern_options(positional=False),
        epilog=presets_epilog(),
    )
    parser = Parser(
        prog=PROG,
        description="Optimized yarn-level B-rep geometry of knitted fabrics for finite element analysis.",
        epilog="Run 'knitcad COMMAND --help' for the options of a command.\n"
        "Exit codes: 0 ok, 1 geometry failure, 2 usage error.",
        formatter_class=Formatter,
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    parser.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show the Python traceback of an error"
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    for command in (build, check, cells, report, preview, mesh, stretch, sweep, view):
        command.register(sub, shared)
    parser.commands = MappingProxyType(sub.choices)
    return parser

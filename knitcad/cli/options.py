"""The command line's shared pieces: the one-line-error parser, the help formatter, the option groups."""

from __future__ import annotations

import argparse
import textwrap
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, NoReturn

from ..knit.pattern import PRESETS
from ..params import FabricParams
from .common import error_line


class Formatter(argparse.RawDescriptionHelpFormatter):
    """Wrap the description to the terminal width; keep the epilog (preset list) as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith("presets:") or "\n" in text:
            return super()._fill_text(text, width, indent)
        return textwrap.fill(" ".join(text.split()), width, initial_indent=indent, subsequent_indent=indent)


class Parser(argparse.ArgumentParser):
    """argparse, but errors are one line: ``knitcad: error: ...`` (exit 2).

    The line is the one :func:`knitcad.cli.error_line` makes for knitcad's own
    errors, so both kinds carry the program name once; the command is named
    in the hint (``see 'knitcad build --help'``).
    """

    #: The sub-command parsers by name (set on the top-level parser).
    commands: Mapping[str, argparse.ArgumentParser] = MappingProxyType({})

    def error(self, message: str) -> NoReturn:
        """Exit 2 with one line on stderr."""
        self.exit(2, error_line(f"{message} (see '{self.prog} --help')") + "\n")

    def parse_args(  # type: ignore[override]
        self, args: Sequence[str] | None = None, namespace: argparse.Namespace | None = None
    ) -> argparse.Namespace:
        """Parse ``args``; an unknown option is reported by the command it was given to."""
        ns, extras = self.parse_known_args(args, namespace)
        if extras:
            where = self.commands.get(getattr(ns, "command", None) or "", self)
            where.error(f"unrecognized arguments: {' '.join(extras)}")
        return ns


@dataclass(frozen=True)
class SharedOptions:
    """Option groups the commands take as argparse parents.

    Attributes
    ----------
    general : argparse.ArgumentParser
        ``--quiet``, ``--debug``.
    params : argparse.ArgumentParser
        ``--wale-spacing``, ``--course-spacing``, ``--yarn-radius``, ``--gap``.
    compute : argparse.ArgumentParser
        ``--no-cache``, ``--workers``, ``--scheduler``, ``--force-size``.
    pattern : argparse.ArgumentParser
        Positional ``PATTERN`` and ``--pattern-file``.
    pattern_flag : argparse.ArgumentParser
        ``--pattern`` and ``--pattern-file`` (for commands whose positional is a file).
    epilog : str
        The list of presets.
    """

    general: argparse.ArgumentParser
    params: argparse.ArgumentParser
    compute: argparse.ArgumentParser
    pattern: argparse.ArgumentParser
    pattern_flag: argparse.ArgumentParser
    epilog: str

    def subparser(self, sub: Any, name: str, parents: list[argparse.ArgumentParser], **kwargs: Any) -> Parser:
        """Add command ``name`` with these option groups (and the shared formatter)."""
        parser: Parser = sub.add_parser(name, parents=parents, formatter_class=Formatter, **kwargs)
        return parser


def general_options() -> argparse.ArgumentParser:
    """The ``general`` group: ``--quiet``, ``--debug``."""
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("general")
    g.add_argument(
        "--quiet",
        "-q",
        action="store_true",
        default=argparse.SUPPRESS,
        help="no progress and no summary (errors are still printed)",
    )
    g.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show the Python traceback of an error"
    )
    return p


def param_options() -> argparse.ArgumentParser:
    """The fabric parameters: ``--wale-spacing``, ``--course-spacing``, ``--yarn-radius``, ``--gap``."""
    d = FabricParams()
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("fabric parameters (model units, mm)")
    g.add_argument(
        "--wale-spacing",
        "-W",
        type=float,
        default=d.wale_spacing,
        metavar="W",
        help=f"wale spacing W (default {d.wale_spacing:g})",
    )
    g.add_argument(
        "--course-spacing",
        "-C",
        type=float,
        default=d.course_spacing,
        metavar="C",
        help=f"course spacing C (default {d.course_spacing:g})",
    )
    g.add_argument(
        "--yarn-radius",
        "-R",
        type=float,
        default=d.yarn_radius,
        metavar="R",
        help=f"yarn radius R (default {d.yarn_radius:g})",
    )
    g.add_argument(
        "--gap",
        type=float,
        default=d.contact_gap,
        metavar="G",
        help=f"surface gap at a contact (default {d.contact_gap:g})",
    )
    return p


def compute_options() -> argparse.ArgumentParser:
    """The ``computation`` group: ``--no-cache``, ``--workers``, ``--scheduler``, ``--force-size``."""
    p = argparse.ArgumentParser(add_help=False)
    g = p.add_argument_group("computation")
    g.add_argument(
        "--no-cache",
        action="store_true",
        help="optimize the unit cells again instead of using the unit-cell cache ($KNITCAD_CACHE)",
    )
    g.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes the run may use (default: all CPUs); stages too small to repay "
        "starting workers (a few seconds each) run in the main process",
    )
    g.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the tasks on the Dask cluster whose scheduler is at ADDRESS (tcp://host:port; "
        "pip install 'knitcad[cluster]') instead of local worker processes",
    )
    g.add_argument(
        "--force-size",
        action="store_true",
        help="run even when the estimated time (over 2 h) or memory (over 80 %% of what is "
        "available) says the fabric is too large",
    )
    return p


def pattern_options(positional: bool) -> argparse.ArgumentParser:
    """``PATTERN`` (positional, or ``--pattern`` when the positional is a file) and ``--pattern-file``."""
    p = argparse.ArgumentParser(add_help=False)
    if positional:
        p.add_argument(
            "pattern",
            nargs="?",
            default=None,
            metavar="PATTERN",
            help="a literal such as 'pppk;ppkp;pkpp;kpkp' (rows of k/p separated by ';', "
            "bottom row first) or a preset name, optionally sized NAME:COLSxROWS "
            "(default: paper)",
        )
    else:
        p.add_argument(
            "--pattern",
            "-p",
            dest="pattern",
            default=None,
            metavar="PATTERN",
            help="the pattern the file was built from (literal or preset)",
        )
    p.add_argument(
        "--pattern-file",
        "-f",
        default=None,
        metavar="FILE",
        help="read the pattern from FILE (one row of k/p per line, first line = bottom course)",
    )
    return p


def presets_epilog() -> str:
    """The list of presets, for the commands' epilog."""
    lines = ["presets:"] + [f"  {name:<15} {desc}" for name, desc in PRESETS.items()]
    return "\n".join(lines)

"""``knitcad view DIR``: open a built fabric's ``fabric.html`` in the browser (writing it from yarns.json if missing)."""

from __future__ import annotations

import argparse
import webbrowser
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from ..errors import UsageError

if TYPE_CHECKING:
    from .options import SharedOptions

#: The page ``knitcad view`` opens and the file it writes it from.
PAGE, YARNS = "fabric.html", "yarns.json"


def register(sub: Any, shared: SharedOptions) -> None:
    """Add the ``view`` command to the sub-command parsers."""
    v = shared.subparser(
        sub,
        "view",
        [shared.general],
        help="open a built fabric's fabric.html, the 3D page, in the browser",
        description="Open DIR/fabric.html, the fabric's self-contained 3D page, in the default browser. "
        "When DIR has yarns.json but no fabric.html (a build without --formats html), the page is "
        "written from yarns.json first.",
    )
    v.add_argument("dir", metavar="DIR", help="a folder written by knitcad build (or a fabric.html / yarns.json in it)")
    v.add_argument("--no-open", action="store_true", help="print the page's path instead of opening a browser")
    v.set_defaults(func=run)


def page_for(target: Path) -> tuple[Path, bool]:
    """The page to open for ``target`` and whether it must be written from yarns.json first.

    Raises
    ------
    UsageError
        ``target`` is neither a folder, a ``.html`` file nor a ``yarns.json``,
        or the folder has neither file.
    """
    if target.is_file():
        if target.suffix.lower() in (".html", ".htm"):
            return target, False
        if target.suffix.lower() == ".json":
            return target.with_name(PAGE), not target.with_name(PAGE).is_file()
        raise UsageError(f"{target} is not a folder, a fabric.html or a yarns.json")
    if not target.is_dir():
        raise UsageError(f"{target}: no such folder")
    page = target / PAGE
    if page.is_file():
        return page, False
    if (target / YARNS).is_file():
        return page, True
    raise UsageError(
        f"{target} has no {PAGE} and no {YARNS}: build the fabric first "
        f"('knitcad build PATTERN --out {target}'), or give the folder that has them"
    )


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``knitcad view``; return the exit code."""
    from ..io.viewer import write_html
    from ..io.yarns_read import read_yarns_json

    page, missing = page_for(Path(args.dir))
    if missing:
        yarns = read_yarns_json(page.with_name(YARNS))
        write_html(page, yarns.centrelines, box=yarns.box)
        if not getattr(args, "quiet", False):
            print(f"knitcad view: wrote {page} from {YARNS}", file=err)
    if args.no_open:
        print(page.resolve(), file=out)
        return 0
    if not webbrowser.open(page.resolve().as_uri()):
        raise UsageError(f"no browser to open {page.resolve()}: open it by hand, or use --no-open")
    if not getattr(args, "quiet", False):
        print(f"knitcad view: opened {page.resolve()}", file=out)
    return 0

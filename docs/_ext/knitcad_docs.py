"""Local Sphinx helpers of the knitcad docs.

``cli_parser()``: ``knitcad.cli.parser.make_parser()`` for sphinx-argparse, its
texts escaped for reStructuredText (``*EQUATION`` is a keyword of the deck, not
the start of an emphasis); the options, defaults and words are the parser's own.

Docstrings: knitcad's write ``|x|`` for an absolute value or a norm, which
reStructuredText reads as a substitution; :func:`escape_bars` escapes those bars
(outside inline literals and literal blocks) as autodoc reads each docstring.

``knitcad-toctree``: Sphinx's toctree with one more option, ``:optional:``,
naming entries that join the toctree only once their page exists (pages that
work in progress elsewhere writes); every other entry must exist, as usual.

``knitcad-public-api``: a table of the names ``import knitcad`` exports, each
linked to the page of the module that defines it. The list is read from
``knitcad.__all__`` at build time, so a renamed or moved name needs no edit here.
"""

from __future__ import annotations

import argparse
import re
from typing import Any

from docutils import nodes
from docutils.parsers.rst import directives
from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.directives.other import TocTree
from sphinx.util.docutils import SphinxDirective

_RST_INLINE = re.compile(r"([*`|])")


def _escape(text: str | None) -> str | None:
    return None if text is None else _RST_INLINE.sub(r"\\\1", text)


def cli_parser() -> argparse.ArgumentParser:
    """Return the ``knitcad`` parser with its descriptions, epilogs and help texts escaped for RST."""
    from knitcad.cli.parser import make_parser

    def escape(parser: argparse.ArgumentParser) -> None:
        parser.description = _escape(parser.description)
        parser.epilog = _escape(parser.epilog)
        for action in parser._actions:
            action.help = _escape(action.help)
            if isinstance(action, argparse._SubParsersAction):
                for sub in action.choices.values():
                    escape(sub)

    parser = make_parser()
    escape(parser)
    return parser


_INLINE_LITERAL = re.compile(r"(``.+?``)")


def escape_bars(app: Sphinx, what: str, name: str, obj: Any, options: Any, lines: list[str]) -> None:
    """Escape ``|`` in docstring prose (autodoc-process-docstring), in place."""
    literal_indent: int | None = None  # indentation of the paragraph that opened a literal block
    for k, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if literal_indent is not None:
            if not line.strip() or indent > literal_indent:
                continue
            literal_indent = None
        if line.rstrip().endswith("::"):
            literal_indent = indent
        if line.lstrip().startswith((">>>", "...")):
            continue  # a doctest block
        parts = _INLINE_LITERAL.split(line)
        lines[k] = "".join(part if part.startswith("``") else part.replace("|", "\\|") for part in parts)


def public_names() -> list[str]:
    """Return ``module.name`` for every public name of ``knitcad``, in ``__all__`` order."""
    import knitcad

    out = []
    for name in knitcad.__all__:
        if name.startswith("__"):
            continue
        obj = getattr(knitcad, name)
        out.append(f"{getattr(obj, '__module__', 'knitcad')}.{name}")
    return out


class PublicApi(SphinxDirective):
    """Render ``knitcad.__all__`` as an autosummary table on a MyST page (no stub pages: the module pages hold them)."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        """Return the table's nodes."""
        # The directive sits on a MyST page, whose nested content is parsed as MyST; autosummary
        # writes its table cells in reStructuredText, so the table is made inside eval-rst.
        lines = ["```{eval-rst}", ".. autosummary::", ""] + [f"   {name}" for name in public_names()] + ["```"]
        node = nodes.container()
        self.state.nested_parse(StringList(lines, source="knitcad.__all__"), self.content_offset, node)
        return node.children


class OptionalTocTree(TocTree):
    """A toctree whose ``:optional:`` entries are left out while their page does not exist."""

    option_spec = {**TocTree.option_spec, "optional": directives.unchanged}

    def run(self) -> list[nodes.Node]:
        """Drop the optional entries whose page is missing, then build the toctree."""
        optional = set(self.options.pop("optional", "").split())
        missing = {name for name in optional if name not in self.env.found_docs}
        kept = [(line, self.content.info(k)) for k, line in enumerate(self.content) if line.strip() not in missing]
        content = StringList()
        for line, (source, offset) in kept:
            content.append(line, source, offset)
        self.content = content
        return super().run()


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the directives and the docstring hook."""
    app.add_directive("knitcad-public-api", PublicApi)
    app.add_directive("knitcad-toctree", OptionalTocTree)
    app.connect("autodoc-process-docstring", escape_bars)
    return {"parallel_read_safe": True, "parallel_write_safe": True}

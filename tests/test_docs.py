"""The README's links and the docs pages' links and figures resolve in the repository.

Read as the repository host renders Markdown: a relative link names a file of
the repository (relative to the page), and its ``#anchor`` a heading of that
file, slugged as GitHub and MyST slug headings (lowercase, spaces to hyphens,
punctuation dropped, ``-1``, ``-2`` for repeats). Sphinx checks the same for
the built site (``-W``); this test needs no docs build and runs with the suite.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
README = ROOT / "README.md"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "_build" not in p.parts and "generated" not in p.parts)

_FENCE = re.compile(r"^\s*(```|~~~)")
_INLINE_CODE = re.compile(r"`+[^`]*`+")
_LINK = re.compile(r"(!?)\[((?:[^\[\]]|\[[^\]]*\])*)\]\(([^()\s]+)(?:\s+\"[^\"]*\")?\)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
_SLUG_DROP = re.compile(r"[^\w\u4e00-\u9fff\- ]")


@dataclass(frozen=True)
class Link:
    """One Markdown link of a page."""

    page: Path
    line: int
    image: bool
    target: str

    def __str__(self) -> str:
        return f"{self.page.name}:{self.line}: {self.target}"


def prose_lines(path: Path) -> list[tuple[int, str]]:
    """(line number, text) of the lines outside fenced code blocks."""
    out, fenced = [], False
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if _FENCE.match(line):
            fenced = not fenced
            continue
        if not fenced:
            out.append((number, line))
    return out


def links(path: Path) -> list[Link]:
    """Every Markdown link and image of a page, outside code."""
    found = []
    for number, line in prose_lines(path):
        for bang, _, target in _LINK.findall(_INLINE_CODE.sub("", line)):
            found.append(Link(path, number, bool(bang), target))
    return found


def slug(title: str) -> str:
    """A heading's anchor as GitHub (and MyST's default) makes it."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", title)  # a link keeps its text
    text = text.replace("`", "").replace("*", "")
    return _SLUG_DROP.sub("", text.lower().replace(" ", "-"))


def anchors(path: Path) -> set[str]:
    """The anchors of a Markdown file's headings, repeats numbered."""
    seen: dict[str, int] = {}
    out = set()
    for _, line in prose_lines(path):
        match = _HEADING.match(line)
        if not match:
            continue
        base = slug(match.group(2))
        n = seen.get(base, 0)
        seen[base] = n + 1
        out.add(base if n == 0 else f"{base}-{n}")
    return out


def is_external(target: str) -> bool:
    return re.match(r"^[a-z][a-z0-9+.-]*:", target) is not None


def problem(link: Link, root: Path = ROOT) -> str | None:
    """What is wrong with a relative link (resolved inside ``root``), or None when it resolves."""
    if is_external(link.target):
        return None
    path_part, _, anchor = link.target.partition("#")
    target = (link.page.parent / path_part).resolve() if path_part else link.page
    if root.resolve() not in target.parents and target != root.resolve():
        return f"{link}: outside the repository"
    if not target.exists():
        return f"{link}: no such file"
    if anchor:
        if target.suffix != ".md":
            return f"{link}: an anchor into a file that is not a Markdown page"
        if anchor not in anchors(target):
            return f"{link}: no heading with the anchor #{anchor} in {target.name}"
    return None


def test_slugs_are_githubs() -> None:
    assert slug("The paper's examples") == "the-papers-examples"
    assert slug("3D viewers: `fabric.glb`") == "3d-viewers-fabricglb"
    assert slug("What `import knitcad` exports") == "what-import-knitcad-exports"
    assert slug("Parameter studies: `knitcad sweep`") == "parameter-studies-knitcad-sweep"


def test_the_checker_finds_broken_links(tmp_path: Path) -> None:
    (tmp_path / "other.md").write_text("# Other page\n\n## A section\n\n## A section\n", encoding="utf-8")
    (tmp_path / "fig.png").write_bytes(b"")
    page = tmp_path / "page.md"
    page.write_text(
        "# Page\n\n[ok](other.md#a-section-1) [gone](missing.md) [bad anchor](other.md#nowhere) "
        "[self](#page) ![img](fig.png) ![no img](nofig.png) [up](../x.md) [web](https://example.org/a.md)\n\n"
        "`[in code](code.md)`\n\n```sh\n[in a fence](fence.md)\n```\n",
        encoding="utf-8",
    )
    found = links(page)
    assert [k.target for k in found] == [
        "other.md#a-section-1",
        "missing.md",
        "other.md#nowhere",
        "#page",
        "fig.png",
        "nofig.png",
        "../x.md",
        "https://example.org/a.md",
    ]
    assert [k.image for k in found] == [False, False, False, False, True, True, False, False]
    verdicts = [problem(k, root=tmp_path) for k in found]
    assert verdicts[0] is None and verdicts[3] is None and verdicts[4] is None and verdicts[7] is None
    assert verdicts[1] is not None and verdicts[1].endswith("no such file")
    assert verdicts[2] is not None and "no heading with the anchor #nowhere" in verdicts[2]
    assert verdicts[5] is not None and verdicts[5].endswith("no such file")
    assert verdicts[6] is not None and verdicts[6].endswith("outside the repository")
    assert anchors(tmp_path / "other.md") == {"other-page", "a-section", "a-section-1"}


def test_readme_links_resolve() -> None:
    found = links(README)
    relative = [k for k in found if not is_external(k.target)]
    assert len(relative) >= 10, "the README links into the docs pages"
    problems = [p for p in map(problem, found) if p]
    assert not problems, "\n".join(problems)


def test_readme_shows_the_paper_preview() -> None:
    images = [k.target for k in links(README) if k.image]
    assert "docs/figures/examples/random_4x4.png" in images


@pytest.mark.parametrize("page", PAGES, ids=[str(p.relative_to(DOCS)) for p in PAGES])
def test_docs_page_links_and_figures_resolve(page: Path) -> None:
    problems = [p for p in map(problem, links(page)) if p]
    assert not problems, "\n".join(problems)


def test_every_figure_is_shown_by_a_page() -> None:
    shown = {(k.page.parent / k.target).resolve() for page in [README, *PAGES] for k in links(page) if k.image}
    figures = {p.resolve() for p in (DOCS / "figures").rglob("*.png")}
    assert figures, "docs/figures holds the figures"
    unused = sorted(str(p.relative_to(ROOT)) for p in figures - shown)
    assert not unused, "figures no page shows (show them or remove them): " + ", ".join(unused)


def test_docs_pages_show_only_figures_of_docs_figures() -> None:
    outside = [
        str(k)
        for page in [README, *PAGES]
        for k in links(page)
        if k.image
        and not is_external(k.target)
        and DOCS / "figures" not in (k.page.parent / k.target).resolve().parents
    ]
    assert not outside, "figures belong in docs/figures: " + ", ".join(outside)

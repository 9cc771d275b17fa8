"""Stitch patterns: parsing, pattern files and named presets.

Pure Python; no CAD kernel, no numpy.

Conventions (``docs/geometry.md``):

- ``rows[0]`` is the bottom course (knitted first); ``rows[j][i]`` is stitch
  column ``i`` (0-based, left to right as seen from the technical face, +Z)
  of course ``j``. Accessors take ``(i, j)`` = (column, row).
- A pattern string lists rows separated by ``;``, bottom row first, ``k``/``K``
  = knit, ``p``/``P`` = purl: ``"pppk;ppkp;pkpp;kpkp"`` is the paper's test.

Error messages number rows and columns from 1, row 1 being the bottom course
(the 0-based indices used by the API are ``row - 1`` and ``column - 1``).
"""

from __future__ import annotations

import hashlib
import operator
import os
import random
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from types import MappingProxyType

from ..errors import PatternError
from ..input_files import MAX_PATTERN_FILE_BYTES, InputFileError, read_input

__all__ = [
    "MAX_PRESET_SIZE",
    "PRESETS",
    "Pattern",
    "PresetSpec",
    "Stitch",
    "parse_pattern",
    "preset",
    "random_pattern",
    "read_pattern_file",
    "resolve_pattern",
]

#: Largest number of columns or rows a preset size may ask for: a bound of the
#: parser only, far beyond what the size estimate (:mod:`knitcad.sizing`) lets run.
MAX_PRESET_SIZE = 2048
#: Size of a preset given without ``:NxM``.
DEFAULT_PRESET_SIZE = (4, 4)

#: Longest literal a pattern's :meth:`~Pattern.label` spells out; longer ones get their size and a hash.
MAX_LABEL_LITERAL = 24

_STITCH_HINT = "use k for knit, p for purl"


class Stitch(Enum):
    """One stitch: knit or purl (as seen from the technical face, +Z)."""

    KNIT = "k"
    PURL = "p"

    @property
    def sign(self) -> int:
        """+1 for knit, -1 for purl: a knit cell is the Z-mirror of a purl cell."""
        return 1 if self is Stitch.KNIT else -1

    @property
    def symbol(self) -> str:
        """Chart symbol, ``'K'`` or ``'P'``."""
        return self.value.upper()

    @classmethod
    def from_char(cls, char: str) -> Stitch:
        """``'k'``/``'K'`` -> KNIT, ``'p'``/``'P'`` -> PURL; PatternError otherwise."""
        try:
            return _CHAR_TO_STITCH[char]
        except (KeyError, TypeError):
            raise PatternError(f"unknown stitch {char!r} ({_STITCH_HINT})") from None


_CHAR_TO_STITCH = {"k": Stitch.KNIT, "K": Stitch.KNIT, "p": Stitch.PURL, "P": Stitch.PURL}


@dataclass(frozen=True)
class PresetSpec:
    """The preset a pattern was made from: its canonical name and size.

    Attributes
    ----------
    name : str
        A key of :data:`PRESETS` (aliases resolved: ``stockinette`` -> ``jersey``).
    columns, rows : int
        Its size, wales by courses.
    """

    name: str
    columns: int
    rows: int

    def __str__(self) -> str:
        return f"{self.name} {self.columns} x {self.rows}"


@dataclass(frozen=True, repr=False)
class Pattern:
    """A rectangular grid of stitches.

    ``rows[j][i]`` is the stitch in column ``i`` of course ``j``; ``rows[0]``
    is the bottom course. Any sequence of sequences of :class:`Stitch` is
    accepted and stored as tuples. Equal patterns compare and hash equal,
    whatever ``preset`` says.

    Attributes
    ----------
    rows : tuple of tuple of Stitch
        The stitches, bottom course first.
    preset : PresetSpec or None
        The preset it was made from (:func:`preset`), None for a literal or a
        pattern file. Names it for people (:meth:`label`); no computation reads it.
    """

    rows: tuple[tuple[Stitch, ...], ...]
    preset: PresetSpec | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        try:
            rows = tuple(tuple(row) for row in self.rows)
        except TypeError:
            raise PatternError("a Pattern needs a sequence of rows of Stitch values") from None
        if not rows:
            raise PatternError("a pattern needs at least one row")
        width = len(rows[0])
        for j, row in enumerate(rows):
            if not row:
                raise PatternError(f"row {j + 1} (from the bottom) is empty")
            if len(row) != width:
                raise PatternError(
                    f"row {j + 1} has {len(row)} stitches but row 1 has {width}: "
                    "every row needs the same number of stitches"
                )
            for i, s in enumerate(row):
                if not isinstance(s, Stitch):
                    raise PatternError(f"row {j + 1}, column {i + 1}: {s!r} is not a Stitch")
        if self.preset is not None:
            if not isinstance(self.preset, PresetSpec):
                raise PatternError(f"a Pattern's preset must be a PresetSpec, got {type(self.preset).__name__}")
            if (self.preset.columns, self.preset.rows) != (width, len(rows)):
                raise PatternError(
                    f"preset {self.preset} does not match the {width} x {len(rows)} stitches of the pattern"
                )
        object.__setattr__(self, "rows", rows)

    # -- size ---------------------------------------------------------------
    @property
    def n_rows(self) -> int:
        """Number of courses (rows)."""
        return len(self.rows)

    @property
    def n_cols(self) -> int:
        """Number of wales (stitch columns)."""
        return len(self.rows[0])

    @property
    def shape(self) -> tuple[int, int]:
        """``(n_cols, n_rows)``, in the same order as the ``(i, j)`` indices."""
        return (self.n_cols, self.n_rows)

    # -- access -------------------------------------------------------------
    def contains(self, i: int, j: int) -> bool:
        """True if column ``i``, row ``j`` is inside the pattern (no wrap-around)."""
        i, j = operator.index(i), operator.index(j)
        return 0 <= i < self.n_cols and 0 <= j < self.n_rows

    def stitch(self, i: int, j: int) -> Stitch:
        """Stitch at column ``i``, row ``j``; IndexError outside (negative too)."""
        if not self.contains(i, j):
            raise IndexError(
                f"stitch (i={i}, j={j}) is outside the {self.n_cols} x {self.n_rows} "
                f"pattern (0 <= i < {self.n_cols}, 0 <= j < {self.n_rows})"
            )
        return self.rows[j][i]

    def get(self, i: int, j: int) -> Stitch | None:
        """Stitch at column ``i``, row ``j``, or None outside the pattern."""
        return self.rows[j][i] if self.contains(i, j) else None

    def below(self, i: int, j: int) -> Stitch | None:
        """The stitch under ``(i, j)`` (row ``j - 1``), None on the bottom course.

        ``(i, j)`` itself must be inside the pattern (IndexError otherwise).
        """
        self.stitch(i, j)
        return self.get(i, j - 1)

    def above(self, i: int, j: int) -> Stitch | None:
        """The stitch over ``(i, j)`` (row ``j + 1``), None on the top course."""
        self.stitch(i, j)
        return self.get(i, j + 1)

    def left(self, i: int, j: int) -> Stitch | None:
        """The stitch left of ``(i, j)`` (column ``i - 1``), None in column 0."""
        self.stitch(i, j)
        return self.get(i - 1, j)

    def right(self, i: int, j: int) -> Stitch | None:
        """The stitch right of ``(i, j)`` (column ``i + 1``), None in the last column."""
        self.stitch(i, j)
        return self.get(i + 1, j)

    def stitches(self) -> Iterator[tuple[int, int, Stitch]]:
        """``(i, j, stitch)`` for every stitch, bottom row first, left to right."""
        for j, row in enumerate(self.rows):
            for i, s in enumerate(row):
                yield i, j, s

    def repeated(self, nx: int, ny: int) -> Pattern:
        """Return the pattern tiled ``nx`` times along the courses and ``ny`` times up the wales.

        ``"pk;kp".repeated(2, 1)`` is ``"pkpk;kpkp"``: the same fabric as a
        larger repeat (a periodic cell of either relaxes to the same shape).
        The result names no preset.
        """
        if nx < 1 or ny < 1:
            raise PatternError(f"a pattern repeats a positive number of times, got {nx} x {ny}")
        return Pattern(tuple(row * nx for row in self.rows) * ny)

    def smallest_repeat(self) -> tuple[Pattern, int, int]:
        """Return the smallest rectangular repeat of the pattern and how often it repeats.

        ``(p, nx, ny)`` with ``p.repeated(nx, ny) == self`` and ``p`` as small
        as possible (its columns and rows are the pattern's first ones):
        ``"kk;kk"`` gives ``("k", 2, 2)``. A pattern that repeats in no
        smaller rectangle gives itself, ``(self, 1, 1)``.
        """
        n, m = self.n_cols, self.n_rows
        nc = next(c for c in range(1, n + 1) if n % c == 0 and all(row == row[:c] * (n // c) for row in self.rows))
        mr = next(r for r in range(1, m + 1) if m % r == 0 and self.rows == self.rows[:r] * (m // r))
        if (nc, mr) == (n, m):
            return self, 1, 1
        return Pattern(tuple(row[:nc] for row in self.rows[:mr])), n // nc, m // mr

    # -- text ---------------------------------------------------------------
    def to_string(self) -> str:
        """Canonical literal: lowercase, ``;`` between rows, bottom row first."""
        return ";".join("".join(s.value for s in row) for row in self.rows)

    def digest(self) -> str:
        """Return a short hash of the stitches (8 hex digits of the SHA-1 of :meth:`to_string`)."""
        return hashlib.sha1(self.to_string().encode("ascii")).hexdigest()[:8]

    def label(self) -> str:
        """Return a name a person reads: ``jersey 16 x 16``, ``kpkp;pkpk`` or ``40 x 30 pattern 3f2a9c1d``.

        The preset and its size when the pattern came from one; else the
        literal when it has at most :data:`MAX_LABEL_LITERAL` characters;
        else the size and :meth:`digest`.
        """
        if self.preset is not None:
            return str(self.preset)
        text = self.to_string()
        if len(text) <= MAX_LABEL_LITERAL:
            return text
        return f"{self.n_cols} x {self.n_rows} pattern {self.digest()}"

    def to_chart(self) -> str:
        """Return the knitting chart: one line of ``K``/``P`` per row, top row first.

        No trailing newline; the last line is the bottom course.
        """
        return "\n".join("".join(s.symbol for s in row) for row in reversed(self.rows))

    def __str__(self) -> str:
        return self.to_string()

    def __repr__(self) -> str:
        return f"Pattern({self.to_string()!r})"


# -- literals ----------------------------------------------------------------


def _parse_row(text: str, where: str, echo: bool = True) -> tuple[Stitch, ...]:
    """One row of k/p (already stripped). ``where`` prefixes error messages, e.g. ``"row 2"`` or ``"fabric.txt:7"``.

    ``echo``: name the offending character in the message (a literal the user
    typed); a file's content is never echoed (it may not be a pattern at all).
    """
    out = []
    for col, char in enumerate(text, start=1):
        stitch = _CHAR_TO_STITCH.get(char)
        if stitch is None:
            if char.isspace():
                detail = "spaces are not allowed inside a row"
            elif char == ";":
                detail = "';' is not allowed here"
            else:
                detail = _STITCH_HINT
            what = f"unknown stitch {char!r}" if echo else "not a stitch"
            raise PatternError(f"{where}, column {col}: {what} ({detail})")
        out.append(stitch)
    return tuple(out)


def _check_width(rows: Sequence[tuple[Stitch, ...]], labels: Sequence[str], first: str) -> None:
    width = len(rows[0])
    for row, label in zip(rows, labels):
        if len(row) != width:
            raise PatternError(
                f"{label} has {len(row)} stitches but {first} has {width}: every row needs the same number of stitches"
            )


def parse_pattern(text: str) -> Pattern:
    """Parse a literal such as ``"pppk;ppkp;pkpp;kpkp"`` (bottom row first).

    Rows are separated by ``;``; ``k``/``p`` in either case; whitespace around
    rows (and the whole text) is ignored, whitespace inside a row is an error.
    One trailing ``;`` is allowed (``"kp;pk;"`` == ``"kp;pk"``); any other
    empty row (``"kp;;pk"``, a leading ``;``) is an error.
    """
    if not isinstance(text, str):
        raise PatternError(f"a pattern must be a string, got {type(text).__name__}")
    body = text.strip()
    if body.endswith(";"):
        body = body[:-1]
    if not body.strip():
        raise PatternError(
            "pattern is empty: give rows of k (knit) and p (purl) separated by ';', bottom row first, e.g. 'kpkp;pkpk'"
        )
    parts = [p.strip() for p in body.split(";")]
    rows = []
    for j, part in enumerate(parts):
        if not part:
            raise PatternError(
                f"row {j + 1} of {len(parts)} (counting from 1 at the bottom course, "
                f"index j={j}) is empty: remove the extra ';' or give its stitches"
            )
        rows.append(_parse_row(part, f"row {j + 1}"))
    _check_width(rows, [f"row {j + 1}" for j in range(len(rows))], "row 1")
    return Pattern(tuple(rows))


def read_pattern_file(path: str | os.PathLike[str]) -> Pattern:
    """Read a pattern file: one row of k/p per line, first line = bottom course.

    ``#`` starts a comment (whole line or trailing); blank and comment-only
    lines are ignored; whitespace around a row is ignored. Errors name the
    file and the 1-based line and column, never the file's content (it may
    not be a pattern file at all). Only a regular file of at most
    :data:`~knitcad.input_files.MAX_PATTERN_FILE_BYTES` is read; anything
    else (missing, a directory, FIFO or device, too large, not UTF-8) raises
    PatternError naming the path and what it is.
    """
    name = os.fspath(path)
    try:
        data = read_input(name, "pattern file", MAX_PATTERN_FILE_BYTES)
    except InputFileError as exc:
        raise PatternError(str(exc)) from None
    try:
        lines = data.decode("utf-8-sig").splitlines()
    except UnicodeDecodeError as exc:
        raise PatternError(
            f"pattern file {name} is not UTF-8 text (byte {exc.start + 1} is not): give a text file of k/p rows"
        ) from None
    rows: list[tuple[Stitch, ...]] = []
    linenos: list[int] = []
    for lineno, line in enumerate(lines, start=1):
        content = line.split("#", 1)[0].strip()
        if not content:
            continue
        where = f"{name}:{lineno}"
        if ";" in content:
            raise PatternError(
                f"{where}: ';' found: a pattern file holds one row per line (first line = bottom course), without ';'"
            )
        rows.append(_parse_row(content, where, echo=False))
        linenos.append(lineno)
    if not rows:
        raise PatternError(
            f"{name}: no rows found: write one row of k/p per line, first line = bottom course ('#' starts a comment)"
        )
    labels = [f"{name}:{n}: row {r}" for r, n in enumerate(linenos, start=1)]
    _check_width(rows, labels, f"the first row (line {linenos[0]})")
    return Pattern(tuple(rows))


# -- presets -----------------------------------------------------------------

_K, _P = Stitch.KNIT, Stitch.PURL
_Rule = Callable[[int, int], Stitch]

# name -> (description, rule(i, j) -> Stitch)
_PRESET_RULES: dict[str, tuple[str, _Rule]] = {
    "jersey": ("plain jersey (stockinette): every stitch knit", lambda i, j: _K),
    "reverse-jersey": ("reverse jersey: every stitch purl", lambda i, j: _P),
    "garter": (
        "garter: whole rows alternate knit, purl, starting with knit at the bottom",
        lambda i, j: _K if j % 2 == 0 else _P,
    ),
    "rib1x1": ("1x1 rib: columns k, p, k, p, ...", lambda i, j: _K if i % 2 == 0 else _P),
    "rib2x2": ("2x2 rib: columns k, k, p, p, ...", lambda i, j: _K if i % 4 < 2 else _P),
    "seed": (
        "seed (moss): checkerboard, knit where i + j is even",
        lambda i, j: _K if (i + j) % 2 == 0 else _P,
    ),
}
_PAPER = "pppk;ppkp;pkpp;kpkp"
_PAPER_DESCRIPTION = f"the paper's fixed 4x4 test pattern {_PAPER} (no other size)"

#: Preset name -> one-line description (for ``--help``).
PRESETS: Mapping[str, str] = MappingProxyType(
    {**{name: desc for name, (desc, _) in _PRESET_RULES.items()}, "paper": _PAPER_DESCRIPTION}
)

#: Alternative spellings. ``_`` is also accepted for ``-`` in every name.
PRESET_ALIASES: Mapping[str, str] = MappingProxyType({"stockinette": "jersey", "moss": "seed"})

_SIZE_RE = re.compile(r"^([+-]?\d+)\s*[xX]\s*([+-]?\d+)$")
_PRESET_SPEC_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*(\s*:.*)?$", re.DOTALL)
_LITERAL_RE = re.compile(r"^[kKpP;\s]+$")


def _known_presets() -> str:
    return ", ".join(PRESETS)


def _canonical_name(name: str) -> str:
    key = name.strip().lower().replace("_", "-")
    return PRESET_ALIASES.get(key, key)


def _parse_size(text: str, name: str) -> tuple[int, int]:
    m = _SIZE_RE.match(text.strip())
    if m is None:
        raise PatternError(
            f"preset {name!r}: size {text.strip()!r} is not COLSxROWS; write e.g. "
            f"'{name}:8x6' for 8 columns (wales) by 6 rows (courses)"
        )
    cols, rows = int(m.group(1)), int(m.group(2))
    for what, n in (("columns", cols), ("rows", rows)):
        if n < 1:
            raise PatternError(f"preset {name!r}: {what} must be at least 1, got {n}")
        if n > MAX_PRESET_SIZE:
            raise PatternError(f"preset {name!r}: {what} must be at most {MAX_PRESET_SIZE}, got {n}")
    return cols, rows


def preset(spec: str) -> Pattern:
    """A named pattern, ``"name"`` or ``"name:COLSxROWS"``.

    ``"jersey:8x6"`` is 8 columns (wales) by 6 rows (courses); without a size
    the pattern is 4x4. Names are case-insensitive, ``_`` may replace ``-``,
    and ``stockinette``/``moss`` are aliases of ``jersey``/``seed``. ``paper``
    is fixed: it accepts no size but ``4x4``. See :data:`PRESETS`.
    """
    if not isinstance(spec, str):
        raise PatternError(f"a preset spec must be a string, got {type(spec).__name__}")
    raw_name, sep, size_text = spec.partition(":")
    name = _canonical_name(raw_name)
    if name != "paper" and name not in _PRESET_RULES:
        raise PatternError(
            f"unknown preset {raw_name.strip()!r}; known: {_known_presets()} "
            "(or give a literal pattern of k/p rows separated by ';', bottom row first)"
        )
    if sep:
        cols, rows = _parse_size(size_text, name)
    else:
        cols, rows = DEFAULT_PRESET_SIZE
    if name == "paper":
        if (cols, rows) != (4, 4):
            raise PatternError(
                f"preset 'paper' is the paper's fixed 4x4 pattern ({_PAPER}); "
                f"drop the size {size_text.strip()!r} or use 'paper:4x4'"
            )
        return Pattern(parse_pattern(_PAPER).rows, PresetSpec("paper", 4, 4))
    rule = _PRESET_RULES[name][1]
    return Pattern(tuple(tuple(rule(i, j) for i in range(cols)) for j in range(rows)), PresetSpec(name, cols, rows))


def resolve_pattern(spec: str) -> Pattern:
    """A preset spec or a literal pattern, whichever ``spec`` is.

    Rule, in order:

    1. text made only of ``k``, ``p`` (either case), ``;`` and whitespace is a
       literal (``"kpkp"``, ``"pppk"``; no preset name is spelt with k/p only);
    2. a word (a letter, then letters, digits, ``-``, ``_``), optionally
       followed by ``:size``, is a preset (``"jersey"``, ``"rib1x1:8x4"``); an
       unknown word gives the unknown-preset error listing the presets
       (``"jersy:4x4"``, ``"kpkx"``);
    3. anything else is parsed as a literal, so its error says which row and
       column is wrong (``"kp;px"``).
    """
    if not isinstance(spec, str):
        raise PatternError(f"a pattern must be a string, got {type(spec).__name__}")
    text = spec.strip()
    if _LITERAL_RE.match(text):
        return parse_pattern(text)
    if _PRESET_SPEC_RE.match(text):
        return preset(text)
    return parse_pattern(text)


def random_pattern(cols: int, rows: int, seed: int = 0) -> Pattern:
    """A reproducible random knit/purl pattern (the benchmarks' "random" fabrics).

    Parameters
    ----------
    cols, rows : int
        Size in columns (wales) and rows (courses), each at least 1.
    seed : int
        Seed of :class:`random.Random`; stitches are drawn row by row, bottom
        row first, left to right.

    Returns
    -------
    Pattern
        The pattern.
    """
    if cols < 1 or rows < 1:
        raise PatternError(f"a random pattern needs at least 1 column and 1 row, got {cols} x {rows}")
    rng = random.Random(seed)
    text = ";".join("".join(rng.choice("kp") for _ in range(cols)) for _ in range(rows))
    return parse_pattern(text)

"""Stitch patterns: literals, pattern files, presets, neighbour queries."""

from __future__ import annotations

import pytest

from knitcad.errors import PatternError, UsageError
from knitcad.knit.pattern import (
    MAX_PRESET_SIZE,
    PRESETS,
    Pattern,
    PresetSpec,
    Stitch,
    parse_pattern,
    preset,
    read_pattern_file,
    resolve_pattern,
)

K, P = Stitch.KNIT, Stitch.PURL
PAPER = "pppk;ppkp;pkpp;kpkp"


# -- Stitch ------------------------------------------------------------------


def test_stitch_sign_and_symbol():
    assert (K.value, K.sign, K.symbol) == ("k", 1, "K")
    assert (P.value, P.sign, P.symbol) == ("p", -1, "P")
    assert K.sign == -P.sign  # knit cell = Z-mirror of purl cell


@pytest.mark.parametrize("char, stitch", [("k", K), ("K", K), ("p", P), ("P", P)])
def test_stitch_from_char(char, stitch):
    assert Stitch.from_char(char) is stitch


def test_stitch_from_char_rejects():
    with pytest.raises(PatternError, match=r"unknown stitch 'x'.*k for knit, p for purl"):
        Stitch.from_char("x")


# -- literals ----------------------------------------------------------------


@pytest.mark.parametrize(
    "text, rows, canonical",
    [
        (PAPER, [[P, P, P, K], [P, P, K, P], [P, K, P, P], [K, P, K, P]], PAPER),
        ("k", [[K]], "k"),
        ("P", [[P]], "p"),
        ("KpKp", [[K, P, K, P]], "kpkp"),
        ("kp;pk", [[K, P], [P, K]], "kp;pk"),
        ("  kp ; pk  ", [[K, P], [P, K]], "kp;pk"),  # whitespace around rows
        ("kp;\n pk\n", [[K, P], [P, K]], "kp;pk"),  # newlines are whitespace
        ("kp;pk;", [[K, P], [P, K]], "kp;pk"),  # one trailing ';' allowed
        ("kp;pk ; ", [[K, P], [P, K]], "kp;pk"),
        ("k;p;k", [[K], [P], [K]], "k;p;k"),
    ],
)
def test_parse_valid(text, rows, canonical):
    pat = parse_pattern(text)
    assert pat.rows == tuple(tuple(r) for r in rows)
    assert pat.to_string() == canonical
    assert str(pat) == canonical
    assert parse_pattern(pat.to_string()) == pat  # round trip


def test_paper_pattern_orientation():
    pat = parse_pattern(PAPER)
    assert pat.shape == (4, 4) and pat.n_cols == 4 and pat.n_rows == 4
    # row 0 is the bottom course "pppk": its rightmost stitch is knit
    assert pat.stitch(3, 0) is K and pat.stitch(0, 0) is P
    # top course "kpkp"
    assert [pat.stitch(i, 3) for i in range(4)] == [K, P, K, P]
    assert pat.to_chart() == "KPKP\nPKPP\nPPKP\nPPPK"  # top row first


def test_non_square_shape_order():
    pat = parse_pattern("kkk;ppp")
    assert pat.shape == (3, 2)  # (n_cols, n_rows), like (i, j)
    assert pat.to_chart().splitlines() == ["PPP", "KKK"]


@pytest.mark.parametrize(
    "text, fragments",
    [
        ("", ["pattern is empty", "separated by ';'"]),
        ("   ", ["pattern is empty"]),
        (";", ["pattern is empty"]),
        ("kp;;pk", ["row 2 of 3", "index j=1", "is empty", "remove the extra ';'"]),
        (";kp", ["row 1 of 2", "index j=0", "is empty"]),
        ("kp;pk;;", ["row 3 of 3", "is empty"]),
        ("kp;pkx", ["row 2, column 3: unknown stitch 'x' (use k for knit, p for purl)"]),
        ("xp", ["row 1, column 1: unknown stitch 'x'"]),
        ("kk;k1", ["row 2, column 2: unknown stitch '1'"]),
        ("k p", ["row 1, column 2", "spaces are not allowed inside a row"]),
        ("kp;pk;kpk", ["row 3 has 3 stitches but row 1 has 2", "same number of stitches"]),
        ("kpk;pk", ["row 2 has 2 stitches but row 1 has 3"]),
    ],
)
def test_parse_errors(text, fragments):
    with pytest.raises(PatternError) as info:
        parse_pattern(text)
    for fragment in fragments:
        assert fragment in str(info.value)


def test_pattern_error_is_usage_error():
    with pytest.raises(UsageError):
        parse_pattern("")
    with pytest.raises(ValueError):
        parse_pattern("")


def test_parse_rejects_non_string():
    with pytest.raises(PatternError, match="must be a string"):
        parse_pattern(None)  # type: ignore[arg-type]


# -- Pattern construction and access -------------------------------------------


def test_pattern_accepts_lists_and_is_frozen_and_hashable():
    pat = Pattern([[K, P], [P, K]])  # type: ignore[arg-type]
    assert pat.rows == ((K, P), (P, K))
    assert pat == parse_pattern("kp;pk") and hash(pat) == hash(parse_pattern("kp;pk"))
    assert repr(pat) == "Pattern('kp;pk')"
    with pytest.raises(AttributeError):
        pat.rows = ()  # type: ignore[misc]


@pytest.mark.parametrize(
    "rows, fragment",
    [
        ((), "at least one row"),
        (((),), "row 1 (from the bottom) is empty"),
        (((K, P), (K,)), "row 2 has 1 stitches but row 1 has 2"),
        (((K, "p"),), "row 1, column 2: 'p' is not a Stitch"),
        (None, "sequence of rows"),
    ],
)
def test_pattern_validation(rows, fragment):
    with pytest.raises(PatternError) as info:
        Pattern(rows)  # type: ignore[arg-type]
    assert fragment in str(info.value)


def test_stitch_and_get_bounds():
    pat = parse_pattern("kpp;ppk")
    assert pat.stitch(0, 0) is K and pat.stitch(2, 1) is K and pat.stitch(1, 1) is P
    for i, j in [(3, 0), (0, 2), (-1, 0), (0, -1)]:
        with pytest.raises(IndexError, match="outside the 3 x 2 pattern"):
            pat.stitch(i, j)
        assert pat.get(i, j) is None
        assert not pat.contains(i, j)
    assert pat.get(2, 1) is K


def test_neighbours_interior():
    # bottom "kpk", middle "ppp", top "kkp"
    pat = parse_pattern("kpk;ppp;kkp")
    assert pat.below(1, 1) is P  # (1, 0)
    assert pat.above(1, 1) is K  # (1, 2)
    assert pat.left(2, 2) is K  # (1, 2)
    assert pat.right(1, 0) is K  # (2, 0)


@pytest.mark.parametrize(
    "query, i, j",
    [
        ("below", 0, 0),
        ("below", 2, 0),
        ("above", 0, 2),
        ("above", 1, 2),
        ("left", 0, 0),
        ("left", 0, 2),
        ("right", 2, 0),
        ("right", 2, 1),
    ],
)
def test_neighbours_at_edges_are_none(query, i, j):
    pat = parse_pattern("kpk;ppp;kkp")
    assert getattr(pat, query)(i, j) is None


@pytest.mark.parametrize("query", ["below", "above", "left", "right"])
def test_neighbours_of_outside_cell_raise(query):
    pat = parse_pattern("kp;pk")
    with pytest.raises(IndexError):
        getattr(pat, query)(2, 0)


def test_cells_order_and_content():
    pat = parse_pattern("kp;pp")
    assert list(pat.stitches()) == [(0, 0, K), (1, 0, P), (0, 1, P), (1, 1, P)]
    for i, j, s in parse_pattern(PAPER).stitches():
        assert parse_pattern(PAPER).stitch(i, j) is s


# -- pattern files -------------------------------------------------------------


def test_read_file_comments_and_blanks(tmp_path):
    f = tmp_path / "fabric.txt"
    f.write_text(
        "# the paper's 4x4 test; first line = bottom course\n"
        "\n"
        "pppk   # bottom\n"
        "  PPKP\n"
        "\t\n"
        "pkpp#no space before comment\n"
        "# interleaved comment\n"
        "kpkp\n"
        "\n",
        encoding="utf-8",
    )
    assert read_pattern_file(f) == parse_pattern(PAPER)
    assert read_pattern_file(str(f)) == parse_pattern(PAPER)


def test_read_file_crlf_and_bom(tmp_path):
    f = tmp_path / "win.txt"
    f.write_bytes("\ufeffkp\r\npk\r\n".encode("utf-8"))
    assert read_pattern_file(f) == parse_pattern("kp;pk")


@pytest.mark.parametrize(
    "content, fragments",
    [
        ("kp\n# c\nkx\n", [":3, column 2: not a stitch", "k for knit, p for purl"]),  # the file is not echoed
        ("\n\nkpk\npk\n", [":4: row 2 has 2 stitches", "first row (line 3) has 3"]),
        ("kp\nk p\n", [":2, column 2", "spaces are not allowed"]),
        ("kp;pk\n", [":1:", "';' found", "one row per line"]),
        ("# only comments\n\n   \n", ["no rows found", "one row of k/p per line"]),
        ("", ["no rows found"]),
    ],
)
def test_read_file_errors(tmp_path, content, fragments):
    f = tmp_path / "bad.knit"
    f.write_text(content, encoding="utf-8")
    with pytest.raises(PatternError) as info:
        read_pattern_file(f)
    msg = str(info.value)
    assert str(f) in msg  # names the file
    for fragment in fragments:
        assert fragment in msg


def test_read_file_missing(tmp_path):
    missing = tmp_path / "nope.txt"
    with pytest.raises(PatternError, match="pattern file .*: no such file") as info:
        read_pattern_file(missing)
    assert str(missing) in str(info.value)


def test_read_file_directory_and_binary(tmp_path):
    with pytest.raises(PatternError, match="is a directory, not a regular file"):
        read_pattern_file(tmp_path)
    b = tmp_path / "binary.bin"
    b.write_bytes(b"\xff\xfe\x00\x80kp")
    with pytest.raises(PatternError, match="is not UTF-8 text") as info:
        read_pattern_file(b)
    assert str(b) in str(info.value)


# -- presets -------------------------------------------------------------------


@pytest.mark.parametrize(
    "spec, literal",
    [
        ("jersey:3x2", "kkk;kkk"),
        ("reverse-jersey:3x2", "ppp;ppp"),
        ("reverse_jersey:3x2", "ppp;ppp"),
        ("garter:2x4", "kk;pp;kk;pp"),
        ("rib1x1:5x2", "kpkpk;kpkpk"),
        ("rib2x2:6x2", "kkppkk;kkppkk"),
        ("seed:3x3", "kpk;pkp;kpk"),
        ("seed:4x2", "kpkp;pkpk"),
        ("moss:2x2", "kp;pk"),
        ("stockinette:1x1", "k"),
        ("paper", PAPER),
        ("paper:4x4", PAPER),
        ("JERSEY:2X1", "kk"),
        (" garter : 1x3 ", "k;p;k"),
    ],
)
def test_preset_rows(spec, literal):
    assert preset(spec) == parse_pattern(literal)
    assert resolve_pattern(spec) == parse_pattern(literal)


def test_preset_size_is_columns_by_rows():
    pat = preset("jersey:8x6")
    assert (pat.n_cols, pat.n_rows) == (8, 6)


@pytest.mark.parametrize("name", [n for n in PRESETS if n != "paper"])
def test_preset_default_size(name):
    assert preset(name).shape == (4, 4)
    assert preset(name) == preset(f"{name}:4x4")


def test_preset_seed_rule():
    pat = preset("seed:7x5")
    for i, j, s in pat.stitches():
        assert s is (K if (i + j) % 2 == 0 else P)


def test_presets_mapping_describes_all():
    assert set(PRESETS) == {"jersey", "reverse-jersey", "garter", "rib1x1", "rib2x2", "seed", "paper"}
    assert all(isinstance(d, str) and d for d in PRESETS.values())
    with pytest.raises(TypeError):
        PRESETS["x"] = "y"  # type: ignore[index]


@pytest.mark.parametrize(
    "spec, preset_spec",
    [
        ("jersey:16x16", PresetSpec("jersey", 16, 16)),
        ("Stockinette:8X6", PresetSpec("jersey", 8, 6)),
        ("moss", PresetSpec("seed", 4, 4)),
        ("reverse_jersey:3x2", PresetSpec("reverse-jersey", 3, 2)),
        ("paper", PresetSpec("paper", 4, 4)),
    ],
)
def test_preset_is_kept_on_the_pattern(spec, preset_spec):
    pattern = resolve_pattern(spec)
    assert pattern.preset == preset_spec
    assert pattern.label() == f"{preset_spec.name} {preset_spec.columns} x {preset_spec.rows}"
    # The preset names the pattern; it does not change what the pattern is.
    bare = parse_pattern(pattern.to_string())
    assert bare.preset is None and bare == pattern and hash(bare) == hash(pattern)


def test_label_of_literals():
    assert resolve_pattern(PAPER).label() == PAPER  # 19 characters: spelt out
    long = parse_pattern(";".join(["k" * 16] * 16))  # what jersey:16x16 is, given as a literal
    assert long.label() == f"16 x 16 pattern {long.digest()}"
    assert len(long.digest()) == 8 and long.digest() != parse_pattern(";".join(["k" * 16] * 15 + ["p" * 16])).digest()


def test_label_boundary_is_24_characters():
    rows24 = ";".join(["kpkp"] * 5)  # 5 x 4 + 4 separators = 24 characters
    rows29 = ";".join(["kpkp"] * 6)
    assert len(rows24) == 24 and parse_pattern(rows24).label() == rows24
    assert len(rows29) == 29 and parse_pattern(rows29).label() == "4 x 6 pattern " + parse_pattern(rows29).digest()


def test_preset_spec_must_match_the_stitches():
    with pytest.raises(PatternError, match="does not match the 2 x 1"):
        Pattern(((K, K),), PresetSpec("jersey", 3, 3))


def test_preset_max_size_accepted():
    assert preset(f"jersey:{MAX_PRESET_SIZE}x1").n_cols == MAX_PRESET_SIZE


@pytest.mark.parametrize(
    "spec, fragments",
    [
        ("jersey:0x4", ["columns must be at least 1, got 0"]),
        ("jersey:4x0", ["rows must be at least 1, got 0"]),
        ("jersey:-2x4", ["columns must be at least 1, got -2"]),
        (f"jersey:4x{MAX_PRESET_SIZE + 1}", [f"rows must be at most {MAX_PRESET_SIZE}, got {MAX_PRESET_SIZE + 1}"]),
        ("jersey:100000x4", [f"columns must be at most {MAX_PRESET_SIZE}"]),
        ("jersey:8", ["size '8' is not COLSxROWS", "jersey:8x6"]),
        ("jersey:", ["size '' is not COLSxROWS"]),
        ("jersey:axb", ["not COLSxROWS"]),
        ("jersey:4x4x4", ["not COLSxROWS"]),
        ("jersey:2.5x4", ["not COLSxROWS"]),
        ("paper:8x8", ["fixed 4x4", "paper:4x4"]),
        ("paper:4x8", ["fixed 4x4"]),
        ("jersy:4x4", ["unknown preset 'jersy'", "known: jersey, reverse-jersey"]),
        ("ribbing", ["unknown preset 'ribbing'", "seed", "paper"]),
    ],
)
def test_preset_errors(spec, fragments):
    for fn in (preset, resolve_pattern):
        with pytest.raises(PatternError) as info:
            fn(spec)
        for fragment in fragments:
            assert fragment in str(info.value)


def test_unknown_preset_lists_every_preset():
    with pytest.raises(PatternError) as info:
        preset("nothing")
    for name in PRESETS:
        assert name in str(info.value)


# -- resolve_pattern -----------------------------------------------------------


@pytest.mark.parametrize(
    "spec, literal",
    [
        ("kpkp", "kpkp"),  # a k/p word is a literal, not a preset
        ("pppk", "pppk"),
        ("KPKP", "kpkp"),
        (PAPER, PAPER),
        (" kp ; pk ", "kp;pk"),
        ("kp;pk;", "kp;pk"),
        ("jersey:2x2", "kk;kk"),
        ("rib1x1", "kpkp;kpkp;kpkp;kpkp"),
        ("paper", PAPER),
    ],
)
def test_resolve_valid(spec, literal):
    assert resolve_pattern(spec) == parse_pattern(literal)


@pytest.mark.parametrize(
    "spec, fragments",
    [
        ("jersy:4x4", ["unknown preset 'jersy'", "known:"]),
        ("kpkx", ["unknown preset 'kpkx'", "known:", "literal pattern"]),
        ("kp;px", ["row 2, column 2: unknown stitch 'x'"]),  # literal-shaped
        ("kp;pkp", ["row 2 has 3 stitches but row 1 has 2"]),
        ("kp;;pk", ["row 2 of 3", "is empty"]),
        ("k p", ["spaces are not allowed"]),
        ("", ["pattern is empty"]),
        ("1x1", ["row 1, column 1: unknown stitch '1'"]),
    ],
)
def test_resolve_errors(spec, fragments):
    with pytest.raises(PatternError) as info:
        resolve_pattern(spec)
    for fragment in fragments:
        assert fragment in str(info.value)


@pytest.mark.parametrize(
    ("text", "part", "nx", "ny"),
    [
        ("kk;kk", "k", 2, 2),
        ("kpkp;pkpk", "kp;pk", 2, 1),
        ("kp;kp;kp", "kp", 1, 3),
        ("pppk;ppkp;pkpp;kpkp", "pppk;ppkp;pkpp;kpkp", 1, 1),
        ("kkp;kpp", "kkp;kpp", 1, 1),
    ],
)
def test_smallest_repeat_repeats_back(text: str, part: str, nx: int, ny: int) -> None:
    pat = parse_pattern(text)
    small, kx, ky = pat.smallest_repeat()
    assert (small.to_string(), kx, ky) == (part, nx, ny)
    assert small.repeated(kx, ky) == pat


def test_repeated_tiles_rows_and_columns() -> None:
    assert parse_pattern("pk;kp").repeated(2, 1).to_string() == "pkpk;kpkp"
    assert preset("paper").repeated(2, 2).n_cols == 8
    with pytest.raises(PatternError):
        parse_pattern("k").repeated(0, 1)

"""Property-based input tests (hypothesis): any input ends in a documented error or a result.

Random strings as patterns, random floats (NaN, infinities, subnormals, huge)
as parameters, random bytes as pattern files and as STEP files for ``check``:
each ends in the documented error class (exit 2 for usage) or a valid result;
never another exception, never a traceback without ``--debug``, never a file
in ``--out``.
"""

from __future__ import annotations

import contextlib
import io
import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from knitcad.cli import main
from knitcad.errors import ParameterError, PatternError
from knitcad.knit.pattern import Pattern, read_pattern_file, resolve_pattern
from knitcad.params import FabricParams

SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

floats = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True, width=64) | st.sampled_from(
    [0.0, -0.0, 5e-324, 1e308, -1e308, math.nan, math.inf, -math.inf, 0.75, 12.8, 21.2]
)
pattern_text = st.text(
    alphabet=st.sampled_from(list("kKpP;: \t\n#x1234567890jersyribgadmpl_-")), max_size=40
) | st.text(max_size=30)


class WouldBuild(BaseException):
    """Raised by the stand-in build: the input was accepted and the heavy work would start."""


def _run(argv: list[str]) -> tuple[int | None, str, str]:
    """``main(argv)`` with the build replaced by a stand-in; (code or None if it would build, out, err)."""
    so, se = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
        try:
            code = main(argv)
        except WouldBuild:
            code = None
    return code, so.getvalue(), se.getvalue()


@pytest.fixture(autouse=True)
def _no_heavy_work(monkeypatch):
    def stand_in(*args, **kwargs):
        raise WouldBuild

    monkeypatch.setattr("knitcad.api.build", stand_in)
    monkeypatch.setattr("knitcad.api.load_or_optimize_unit_cells", stand_in)


def _usage_error_only(code: int | None, out: str, err: str) -> None:
    if code is None:
        return  # accepted: the build would start
    assert code == 2, (code, err)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("knitcad: error:"), err
    assert "Traceback" not in err and out == ""


@SETTINGS
@given(text=pattern_text)
def test_any_string_is_a_pattern_or_a_pattern_error(text: str) -> None:
    try:
        pat = resolve_pattern(text)
    except PatternError:
        return
    assert isinstance(pat, Pattern) and pat.n_rows >= 1 and pat.n_cols >= 1
    assert resolve_pattern(pat.to_string()) == pat


@SETTINGS
@given(text=pattern_text)
def test_any_pattern_on_the_command_line_leaves_no_file(text: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        code, o, e = _run(
            ["build", "--", text, "--out", str(out)] if text.startswith("-") else ["build", text, "--out", str(out)]
        )
        _usage_error_only(code, o, e)
        assert not (out.exists() and any(out.iterdir()))


@SETTINGS
@given(w=floats, c=floats, r=floats, g=floats)
def test_any_numbers_are_parameters_or_a_parameter_error(w: float, c: float, r: float, g: float) -> None:
    try:
        p = FabricParams(wale_spacing=w, course_spacing=c, yarn_radius=r, contact_gap=g)
    except ParameterError:
        return
    assert all(math.isfinite(v) for v in p.as_dict().values())
    assert 2 * p.yarn_radius < p.course_spacing and p.wale_spacing > 8 * p.yarn_radius
    assert 0 <= p.contact_gap <= 0.1 * p.yarn_radius


@SETTINGS
@given(w=floats, r=floats, g=floats)
def test_any_numbers_on_the_command_line_end_in_one_line(w: float, r: float, g: float) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "out"
        argv = [
            "build",
            "jersey:2x2",
            "--out",
            str(out),
            f"--wale-spacing={w!r}",
            f"--yarn-radius={r!r}",
            f"--gap={g!r}",
        ]
        code, o, e = _run(argv)
        _usage_error_only(code, o, e)
        assert not (out.exists() and any(out.iterdir()))


@SETTINGS
@given(data=st.binary(max_size=400) | st.text(max_size=200).map(lambda s: s.encode("utf-8", "surrogatepass")))
def test_any_bytes_are_a_pattern_file_or_a_pattern_error(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "p.txt"
        f.write_bytes(data)
        try:
            pat = read_pattern_file(f)
        except PatternError:
            pass
        else:
            assert isinstance(pat, Pattern)
        code, o, e = _run(["build", "--pattern-file", str(f), "--out", str(Path(tmp) / "out")])
        _usage_error_only(code, o, e)
        assert not (Path(tmp) / "out").exists()


step_bytes = (
    st.binary(max_size=300)
    | st.binary(max_size=300).map(lambda b: b"ISO-10303-21;\nHEADER;\n" + b)
    | (
        st.text(alphabet=st.sampled_from(list("#=();,'.ABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789 \n")), max_size=300).map(
            lambda s: ("ISO-10303-21;\nHEADER;\nENDSEC;\nDATA;\n" + s + "\nENDSEC;\nEND-ISO-10303-21;\n").encode()
        )
    )
)


@settings(max_examples=60, deadline=None)
@given(data=step_bytes)
def test_any_bytes_as_a_step_file_end_in_a_documented_error(data: bytes) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "f.step"
        f.write_bytes(data)
        code, o, e = _run(["check", str(f), "--pattern", "k", "--quiet"])
        assert code in (1, 2), (code, e)
        lines = [ln for ln in e.splitlines() if ln.startswith("knitcad: error:")]
        assert len(lines) == 1 and "Traceback" not in e, e
        assert sorted(p.name for p in Path(tmp).iterdir()) == ["f.step"]

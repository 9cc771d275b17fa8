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
from knitcad.params import (
    MAX_COURSE_OVER_R,
    MAX_WALE_OVER_R,
    MAX_YARN_RADIUS,
    MIN_YARN_RADIUS,
    FabricParams,
)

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
    _within_bounds(p)


def _within_bounds(p: FabricParams) -> None:
    """Every documented bound: what the unit cells were run at."""
    R = p.yarn_radius
    assert all(math.isfinite(v) for v in p.as_dict().values())
    assert MIN_YARN_RADIUS <= R <= MAX_YARN_RADIUS
    assert 2 * R < p.course_spacing <= MAX_COURSE_OVER_R * R
    assert 8 * R < p.wale_spacing <= MAX_WALE_OVER_R * R
    assert 0 <= p.contact_gap <= 0.1 * R


#: Any magnitude a float holds, 1e-308 to 1e308, either sign: log-uniform, so every decade is tried.
magnitudes = st.builds(
    lambda sign, exponent: sign * 10.0**exponent,
    st.sampled_from([1.0, 1.0, 1.0, -1.0]),
    st.floats(min_value=-308.0, max_value=308.0),
)
#: Near the accepted region: the paper's values scaled by any factor of 1e-4 to 1e4 (accepted or just refused).
scaled = st.builds(lambda v, e: v * 10.0**e, st.sampled_from([0.75, 12.8, 21.2, 0.005]), st.floats(-4.0, 4.0))


@SETTINGS
@given(w=magnitudes | scaled, c=magnitudes | scaled, r=magnitudes | scaled, g=magnitudes | scaled | st.just(0.0))
def test_parameters_across_the_whole_float_range_are_bounded_or_refused(w, c, r, g) -> None:
    """W, C, R, gap from 1e-308 to 1e308: a ParameterError, or values inside every bound."""
    try:
        p = FabricParams(wale_spacing=w, course_spacing=c, yarn_radius=r, contact_gap=g)
    except ParameterError:
        return
    _within_bounds(p)


@pytest.fixture(scope="module")
def cell_energy():
    """The initial energy of unit cell 0 for given parameters, from the compiled kernel."""
    from knitcad.knit.unit_cells import ALL_CONTEXTS
    from knitcad.solve.energy import DEFAULT_WEIGHTS, energy_function
    from knitcad.solve.unit_cells import unit_cell_contacts, unit_cell_curveset, unit_cell_map

    def energy(params: FabricParams) -> float:
        cmap = unit_cell_map(ALL_CONTEXTS[0], params)
        cs = unit_cell_curveset(cmap)
        contacts = unit_cell_contacts(cs, cs.nodes(cmap.x0))
        fun = energy_function(
            cs, contacts, params.yarn_radius, params.contact_distance, params.course_spacing, DEFAULT_WEIGHTS
        )
        f, grad = fun(cmap.x0)
        assert math.isfinite(f) and all(math.isfinite(x) for x in grad.tolist())
        return f

    energy(FabricParams())  # compile once
    return energy


#: Parameter sets around the accepted region: R over six decades, W, C, gap in and just out of their bounds.
around_bounds = st.builds(
    lambda r, w, c, g: (r * w, r * c, r, r * g),
    st.floats(-3.5, 3.5).map(lambda e: 10.0**e),
    st.floats(7.5, 220.0),
    st.floats(1.9, 44.0),
    st.floats(0.0, 0.11),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(wcrg=around_bounds)
def test_any_accepted_parameters_reach_the_kernel_as_finite_numbers(cell_energy, wcrg) -> None:
    """What the bounds let through, the compiled energy evaluates to a finite value and gradient."""
    w, c, r, g = wcrg
    try:
        p = FabricParams(wale_spacing=w, course_spacing=c, yarn_radius=r, contact_gap=g)
    except ParameterError:
        return
    _within_bounds(p)
    cell_energy(p)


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


@pytest.fixture(scope="module")
def a_report() -> dict:
    """A real report.json (a 2 x 2 fabric's centrelines: no CAD)."""
    import knitcad

    return knitcad.build("kp;pk").report()


json_leaves = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**30), max_value=10**30)
    | st.integers(min_value=10**200, max_value=10**300)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20)
)
json_values = st.recursive(
    json_leaves,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=5), inner, max_size=3),
    max_leaves=8,
)


def _paths(data, prefix=()):
    """Every path to a value in nested dicts and lists."""
    yield prefix
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for k, v in enumerate(data[:3]):
            yield from _paths(v, (*prefix, k))


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_any_edited_report_is_a_report_or_not_a_knitcad_report(a_report, data) -> None:
    """A report with any value anywhere replaced (NaN, Infinity, huge integers, wrong types): exit 0 or 2, one line."""
    import copy
    import json

    rep = copy.deepcopy(a_report)
    paths = list(_paths(rep))[1:]
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        value = data.draw(json_values)
        try:  # an earlier edit may have replaced part of the path
            target = rep
            for k in path[:-1]:
                target = target[k]
            target[path[-1]] = value
        except (IndexError, KeyError, TypeError):
            continue
    text = json.dumps(rep, allow_nan=True)
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / "report.json"
        f.write_text(text)
        code, out, err = _run(["report", str(f)])
    assert code in (0, 2), err
    if code == 2:
        _usage_error_only(code, out, err)
        assert "not a knitcad report" in err or "format version" in err
    else:
        assert err == "" and "pattern:" in out
        assert " nan" not in out and " inf" not in out

"""The ``knitcad`` command line (knitcad.cli.main), driven in-process.

One full default ``build`` runs once per session (session fixture ``built``);
the cell cache lives in a session temporary directory (``KNITCAD_CACHE``), so
the other commands that need cells (``cells``, ``preview``) reuse it. The
bad-input tests need no optimization and run in well under a second each.
"""

from __future__ import annotations

import io
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from knitcad.cli import main
from knitcad.cli.progress import ProgressPrinter
from knitcad.cli.staging import StagedOutput
from knitcad.errors import PatternError, UsageError

# --------------------------------------------------------------------------
# the full build (one per session)
# --------------------------------------------------------------------------


def test_build_default_writes_all_files(built):
    assert built.code == 0, built.stderr
    names = sorted(p.name for p in built.out.iterdir())
    assert names == sorted(["fabric.step", "fabric.iges", "yarns.json", "report.json", "preview.png"]), names
    for n in names:
        assert (built.out / n).stat().st_size > 0, n
    # progress went to stderr, plain lines (not a TTY), summary to stdout
    for stage in ("cells", "relax", "solids", "interference", "export"):
        assert stage in built.stderr, stage
    assert "\r" not in built.stderr
    assert "interference: passed" in built.stdout
    assert "surface gap min" in built.stdout
    assert "fabric.step" in built.stdout


def test_build_report_contents(built):
    rep = json.loads((built.out / "report.json").read_text())
    for key in (
        "knitcad_version",
        "cadquery_version",
        "opencascade_version",
        "parameters",
        "pattern",
        "courses",
        "contacts",
        "interference",
        "loop_length",
        "timings_seconds",
    ):
        assert key in rep, key
    assert rep["pattern"] == "pppk;ppkp;pkpp;kpkp"
    # The files written, in the order written; glb only when asked for.
    assert rep["files"] == ["fabric.step", "fabric.iges", "yarns.json", "preview.png", "report.json"]
    assert "glb" not in rep
    assert rep["parameters"]["wale_spacing"] == 21.2
    assert rep["parameters"]["course_spacing"] == 12.8
    assert rep["parameters"]["yarn_radius"] == 0.75
    R, gap = 0.75, rep["parameters"]["contact_gap"]
    assert len(rep["courses"]) == 4
    for c in rep["courses"]:
        assert len(c["loop_length_per_stitch"]) == 4
        assert sum(c["loop_length_per_stitch"]) == pytest.approx(c["length"], rel=1e-12)
        # Each solid holds pi R^2 L to the solid checks' 0.2 %.
        assert c["solid_volume"] == pytest.approx(math.pi * R**2 * c["length"], rel=2e-3)
    # 4 contacts per stitch and pair of courses, each at the designed gap.
    assert len(rep["contacts"]) == 4 * 4 * 3
    for c in rep["contacts"]:
        assert len(c["location"]) == 3
        assert abs(c["gap"] - gap) <= 0.01 * R, c
    assert rep["geometry_checks"]["min_gap"] >= -1e-3 * R
    inter = rep["interference"]
    assert inter["passed"] is True and inter["pairs"] and inter["strict"] is False
    tol = rep["cad"]["tube_surface_tolerance"]
    assert tol == pytest.approx(4e-4 * R, rel=1e-12)
    assert 0 < rep["cad"]["max_surface_error"] <= tol
    assert inter["surface_tolerance"] == rep["cad"]["max_surface_error"]
    assert inter["clearance"] == pytest.approx(2 * (R + inter["surface_tolerance"]), rel=1e-12)
    # Every designed contact is a near pair, each proved apart by its distance:
    # the designed gap (0.005, less the 0.01 R allowed) exceeds 2 tol = 6e-4.
    assert len(inter["pairs"]) >= len(rep["contacts"]) and inter["booleans"] == 0
    for p in inter["pairs"]:
        assert p["passed"] is True and p["proof"] == "centreline"
        assert p["common_volume"] is None and p["depth"] is None
        assert p["margin"] == pytest.approx(p["centreline_gap"] - 2 * inter["surface_tolerance"], abs=1e-12)
        assert p["margin"] > 0
    assert min(p["centreline_gap"] for p in inter["pairs"]) >= gap - 0.01 * R
    assert [c["proof"] for c in inter["courses"]] == ["thickness"] * 4 and all(
        c["margin"] > 0 for c in inter["courses"]
    )
    ll = rep["loop_length"]
    # Peirce's l = 2C + W + 5.94 d at the defaults, by hand: 25.6 + 21.2 + 8.91.
    assert ll["peirce"] == pytest.approx(55.71, abs=1e-9)
    mean = np.mean([v for c in rep["courses"] for v in c["loop_length_per_stitch"]])
    assert ll["model_mean_per_stitch"] == pytest.approx(mean, rel=1e-12)
    assert ll["munden"]["Kc"] == pytest.approx(mean / 12.8, rel=1e-12)
    t = rep["timings_seconds"]
    for k in ("cells", "relax", "solids", "interference", "export_step", "export_iges", "preview", "total"):
        assert k in t, k


def test_build_report_versions(built):
    rep = json.loads((built.out / "report.json").read_text())
    assert rep["cadquery_version"] and rep["opencascade_version"]


def test_build_step_reads_back(built):
    from knitcad.cad import read_step

    entries = read_step(built.out / "fabric.step")
    assert [n for n, _ in entries] == ["course_00", "course_01", "course_02", "course_03"]


def test_build_leaves_no_temporary_files(built):
    assert not [p for p in built.out.iterdir() if p.name.startswith(".")]


# --------------------------------------------------------------------------
# commands on the build's outputs
# --------------------------------------------------------------------------


def test_check_built_step_passes(built, capsys):
    code = main(["check", str(built.out / "fabric.step"), "--pattern", "paper"])
    out, err = capsys.readouterr()
    assert code == 0, err
    for j in range(4):
        assert f"course_{j:02d}" in out
    assert "common volume" in out
    assert "result: passed" in out
    assert "knitcad: error" not in err


def test_check_wrong_solid_count_fails(built, capsys, error_line):
    code = main(["check", str(built.out / "fabric.step"), "--pattern", "kp;pk;kp", "--quiet"])
    out, err = capsys.readouterr()
    assert code == 1
    line = error_line(err)
    assert "4 solids" in line and "3 courses" in line


def test_cells_prints_eight_rows(built, capsys):
    code = main(["cells"])
    out, err = capsys.readouterr()
    assert code == 0, err
    lines = out.splitlines()
    sep = next(k for k, ln in enumerate(lines) if set(ln.replace(" ", "")) == {"-"})
    rows = [ln for ln in lines[sep + 1 :] if ln.strip()]
    assert len(rows) == 8, out
    assert "from cache" in out


def test_cells_json(built, capsys):
    assert main(["cells", "--json", "--quiet"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["from_cache"] is True
    assert len(data["cells"]) == 8
    for s in data["cells"]:
        assert {
            "context",
            "energy",
            "iterations",
            "converged",
            "min_gap",
            "contact_gaps",
            "min_curvature_radius",
            "lengths",
        } <= set(s)


def test_report_summary(built, capsys):
    code = main(["report", str(built.out / "report.json")])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "pattern: pppk;ppkp;pkpp;kpkp" in out
    assert "Munden constants" in out and "Kc" in out
    assert "interference: passed" in out
    assert "course_03" in out
    assert "timings" in out


def test_preview_only_centrelines(built, tmp_path, capsys):
    target = tmp_path / "p.png"
    code = main(["preview", "--out", str(target), "--quiet"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert target.stat().st_size > 0
    assert out == "" and err == ""
    assert [p.name for p in tmp_path.iterdir()] == ["p.png"]


# --------------------------------------------------------------------------
# bad input: fast, no optimization, nothing written
# --------------------------------------------------------------------------


BAD_BUILDS = {
    "unknown-preset": (["jersy"], 2, "unknown preset"),
    "bad-character": (["kpx;pkp"], 2, "unknown stitch"),
    "ragged-rows": (["kp;kpk"], 2, "same number of stitches"),
    "negative-radius": (["--yarn-radius", "-0.5"], 2, "--yarn-radius must be positive"),
    "impossible-radius": (["--yarn-radius", "7"], 2, "too large for --course-spacing"),
    "unknown-format": (
        ["--formats", "step,stl"],
        2,
        "unknown format(s) stl in --formats; choose from step,iges,json,glb,html",
    ),
    "zero-workers": (["--workers", "0"], 2, "--workers"),
}


@pytest.mark.parametrize("case", list(BAD_BUILDS))
def test_build_bad_input(case, tmp_path, capsys, error_line):
    extra, code, text = BAD_BUILDS[case]
    out = tmp_path / "out"
    assert main(["build", *extra, "--out", str(out)]) == code
    o, e = capsys.readouterr()
    assert text in error_line(e)
    assert o == ""
    assert not out.exists()


def test_build_pattern_and_pattern_file(tmp_path, capsys, error_line):
    pf = tmp_path / "p.txt"
    pf.write_text("kp\npk\n")
    out = tmp_path / "out"
    assert main(["build", "kp;pk", "--pattern-file", str(pf), "--out", str(out)]) == 2
    assert "not both" in error_line(capsys.readouterr().err)
    assert not out.exists()


def test_build_bad_pattern_file(tmp_path, capsys, error_line):
    pf = tmp_path / "p.txt"
    pf.write_text("kp\npkk\n")
    out = tmp_path / "out"
    assert main(["build", "--pattern-file", str(pf), "--out", str(out)]) == 2
    line = error_line(capsys.readouterr().err)
    assert "p.txt:2" in line
    assert not out.exists()


@pytest.mark.parametrize("where", ["file", "under-file"])
def test_build_unwritable_out(where, tmp_path, capsys, error_line, files_under, monkeypatch):
    f = tmp_path / "afile"
    f.write_text("x")
    out = f if where == "file" else f / "out"

    def no_build(*args, **kwargs):
        raise AssertionError("the output directory must be checked before any heavy work")

    monkeypatch.setattr("knitcad.api.build", no_build)
    assert main(["build", "--out", str(out)]) == 2
    error_line(capsys.readouterr().err)
    assert f.read_text() == "x"
    assert files_under(tmp_path) == [f]


def test_build_argparse_error_is_one_line(tmp_path, capsys, error_line):
    assert main(["build", "--yarn-radius", "abc", "--out", str(tmp_path / "o")]) == 2
    error_line(capsys.readouterr().err)


@pytest.mark.parametrize(
    "argv, line",
    [
        (["--bogus"], "knitcad: error: the following arguments are required: COMMAND (see 'knitcad --help')"),
        (["build", "--bogus"], "knitcad: error: unrecognized arguments: --bogus (see 'knitcad build --help')"),
        (["cells", "-x", "1"], "knitcad: error: unrecognized arguments: -x 1 (see 'knitcad cells --help')"),
        (
            ["build", "--gap", "wide"],
            "knitcad: error: argument --gap: invalid float value: 'wide' (see 'knitcad build --help')",
        ),
    ],
    ids=["no-command", "unknown-option", "unknown-option-cells", "bad-value"],
)
def test_argparse_errors_carry_one_prefix(argv, line, tmp_path, capsys, error_line):
    """argparse's errors: ``knitcad: error: `` once, the command named in the hint."""
    assert main([*argv]) == 2
    assert error_line(capsys.readouterr().err) == line


def test_knitcad_errors_carry_one_prefix(tmp_path, capsys, error_line):
    """knitcad's own errors (a PatternError here) print the same one prefix."""
    assert main(["build", "kpkx;kk", "--out", str(tmp_path / "o")]) == 2
    line = error_line(capsys.readouterr().err)
    assert line.startswith("knitcad: error: row 1, column 4: unknown stitch 'x'"), line
    assert line.count("knitcad") == 1, line


def test_error_line_drops_a_prefix_the_message_carries():
    from knitcad.cli.common import error_line

    assert error_line("knitcad: error: knitcad: no\n such file") == "knitcad: error: no such file"
    assert len(error_line("x" * 1000)) == 600


def test_check_missing_file(tmp_path, capsys, error_line):
    assert main(["check", str(tmp_path / "nope.step"), "--pattern", "paper"]) == 2
    assert "no such file" in error_line(capsys.readouterr().err)


def test_check_not_a_step_file(tmp_path, capsys, error_line):
    p = tmp_path / "text.step"
    p.write_text("this is not STEP\n")
    assert main(["check", str(p), "--pattern", "paper"]) == 2
    assert "not a STEP file" in error_line(capsys.readouterr().err)


def test_check_needs_pattern(tmp_path, capsys, error_line):
    p = tmp_path / "x.step"
    p.write_text("ISO-10303-21;\n")
    assert main(["check", str(p)]) == 2
    assert "--pattern" in error_line(capsys.readouterr().err)


def test_check_truncated_step(tmp_path, capsys, error_line):
    p = tmp_path / "trunc.step"
    p.write_text("ISO-10303-21;\nHEADER;\n")
    code = main(["check", str(p), "--pattern", "paper", "--quiet"])
    assert code == 2
    error_line(capsys.readouterr().err)


def test_report_not_json(tmp_path, capsys, error_line):
    p = tmp_path / "r.json"
    p.write_text("{nope")
    assert main(["report", str(p)]) == 2
    error_line(capsys.readouterr().err)


def test_preview_bad_out_dir(tmp_path, capsys, error_line, files_under):
    assert main(["preview", "--out", str(tmp_path / "missing" / "p.png")]) == 2
    error_line(capsys.readouterr().err)
    assert files_under(tmp_path) == []


@pytest.mark.parametrize(
    "bad",
    [
        ["--element-size", "-1"],
        ["--element-size", "0"],
        ["--element-size", "nan"],
        ["--around", "6"],
        ["--around", "10"],
        ["--strain", "0"],
        ["--strain", "-0.01"],
        ["--strain", "nan"],
        ["--friction", "-0.1"],
        ["--friction", "nan"],
        ["--youngs-modulus", "0"],
        ["--poisson-ratio", "0.5"],
        ["--axial-modulus", "-5"],
        ["--element-type", "C3D10"],
        ["--elements", "tet", "--element-type", "C3D8I"],
        ["--run-ccx", "--load", "none"],
        ["--order", "2"],
    ],
)
def test_mesh_bad_options(bad, tmp_path, capsys, error_line):
    out = tmp_path / "m"
    assert main(["mesh", "--out", str(out), *bad]) == 2
    line = error_line(capsys.readouterr().err)
    assert bad[0] in line or "element type" in line, line
    assert not out.exists()


def test_mesh_run_ccx_with_load_none_says_why(tmp_path, capsys, error_line):
    assert main(["mesh", "jersey:2x2", "--out", str(tmp_path / "m"), "--run-ccx", "--load", "none"]) == 2
    assert "nothing to solve" in error_line(capsys.readouterr().err)


def test_debug_reraises(tmp_path):
    with pytest.raises(PatternError):
        main(["build", "jersy", "--debug", "--out", str(tmp_path / "o")])
    with pytest.raises(PatternError):
        main(["--debug", "build", "jersy", "--out", str(tmp_path / "o")])
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------
# build plumbing with a stand-in fabric (no geometry): failure and subsets
# --------------------------------------------------------------------------


class _FakeInterference:
    def __init__(self, passed: bool):
        self.passed = passed
        self.failures = (
            ()
            if passed
            else (
                "course_00/stitch_01 x course_01/stitch_01: common volume 0.5",
                "course_01/stitch_02 x course_02/stitch_02: common volume 0.4",
            )
        )
        self.pairs = (1, 2, 3)
        self.max_relative_common = 0.0 if passed else 0.01
        self.strict = False
        self.proved_apart = 3
        self.surface_error = 3e-4
        self.booleans = 0

    def raise_if_failed(self):
        from knitcad.errors import InterferenceError

        if not self.passed:
            raise InterferenceError(f"yarn interference: {self.failures[0]} (and {len(self.failures) - 1} more)")


class _FakeFabric:
    def __init__(self, passed: bool):
        from types import SimpleNamespace

        self.library = SimpleNamespace(from_cache=True)
        self.swept = False
        self.timings = {}
        self._passed = passed
        self.checked = False

    @property
    def solids(self):
        self.swept = True
        return [1, 2]

    def interference(self, *, strict=False, **kw):
        self.checked = True
        self.strict = strict
        return _FakeInterference(self._passed)

    def _touch(self, path):
        Path(path).write_text("x")
        return Path(path)

    export_step = export_iges = write_yarns_json = render_preview = _touch

    def report(self, sections=None):
        return {"pattern": "kp", "courses": [], "contacts": [{"gap": 0.005}], "interference": {"passed": self._passed}}

    def write_report(self, path, sections=None):
        Path(path).write_text(json.dumps(self.report()))
        return Path(path)


@pytest.fixture
def fake_build(monkeypatch):
    made = []

    def install(passed: bool):
        def fake(pattern, params=None, **kw):
            f = _FakeFabric(passed)
            made.append(f)
            return f

        monkeypatch.setattr("knitcad.api.build", fake)
        return made

    return install


def test_build_interference_failure_writes_only_report(fake_build, tmp_path, capsys, error_line):
    fake_build(False)
    out = tmp_path / "out"
    assert main(["build", "--out", str(out)]) == 1
    o, e = capsys.readouterr()
    line = error_line("\n".join(ln for ln in e.splitlines() if ln.startswith("knitcad:")))
    assert "yarn interference: course_00/stitch_01" in line and "report.json" in line and "and 1 more" in line
    assert sorted(p.name for p in out.iterdir()) == ["report.json"]
    assert json.loads((out / "report.json").read_text())["interference"]["passed"] is False


def test_build_glb_format(tmp_path, capsys):
    """``--formats glb``: fabric.glb, one closed mesh per course, named in report.json."""
    trimesh = pytest.importorskip("trimesh")
    out = tmp_path / "out"
    assert main(["build", "jersey:2x2", "--formats", "glb", "--no-check", "--out", str(out)]) == 0
    o, e = capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == ["fabric.glb", "preview.png", "report.json"]
    assert "export: glb meshes" in e and "fabric.glb" in o
    rep = json.loads((out / "report.json").read_text())
    assert rep["files"] == ["fabric.glb", "preview.png", "report.json"]
    assert rep["glb"]["file"] == "fabric.glb" and rep["glb"]["meshes"] == 2 and rep["glb"]["units"] == "m"
    scene = trimesh.load(out / "fabric.glb", file_type="glb", process=False)
    assert sorted(scene.geometry) == ["course_00", "course_01"]
    assert all(m.is_watertight for m in scene.geometry.values())
    assert rep["glb"]["triangles"] == sum(len(m.faces) for m in scene.geometry.values())
    # `knitcad report` reads it (the schema's optional keys) and names the glb.
    assert main(["report", str(out / "report.json")]) == 0
    o, _ = capsys.readouterr()
    assert f"glb: fabric.glb, 2 meshes, {rep['glb']['triangles']} triangles, in m (x 0.001)" in o
    assert "files: fabric.glb, preview.png, report.json" in o


def test_build_formats_subset_and_no_check(fake_build, tmp_path, capsys):
    made = fake_build(True)
    out = tmp_path / "out"
    assert main(["build", "--out", str(out), "--formats", "json", "--no-check"]) == 0
    o, e = capsys.readouterr()
    assert sorted(p.name for p in out.iterdir()) == ["preview.png", "report.json", "yarns.json"]
    # Neither a check nor a CAD file: no solid is built at all.
    assert not made[0].checked and not made[0].swept
    assert "not checked (--no-check)" in o and "no solids built" in o


def test_build_strict_cad_reaches_the_check(fake_build, tmp_path, capsys):
    made = fake_build(True)
    assert main(["build", "--out", str(tmp_path / "a")]) == 0
    assert main(["build", "--out", str(tmp_path / "b"), "--strict-cad"]) == 0
    assert [m.strict for m in made] == [False, True]


def test_build_quiet_prints_nothing(fake_build, tmp_path, capsys):
    fake_build(True)
    assert main(["build", "--out", str(tmp_path / "o"), "--quiet"]) == 0
    assert capsys.readouterr() == ("", "")


# --------------------------------------------------------------------------
# help, module entry point, helpers
# --------------------------------------------------------------------------


def test_help_lists_commands(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for cmd in ("build", "check", "cells", "report", "preview", "mesh"):
        assert cmd in out


@pytest.mark.parametrize("cmd", ["build", "check", "cells", "report", "preview", "mesh"])
def test_subcommand_help(cmd, capsys):
    assert main([cmd, "--help"]) == 0
    assert "usage: knitcad " + cmd in capsys.readouterr().out


def test_no_command_is_usage_error(capsys, error_line):
    assert main([]) == 2
    error_line(capsys.readouterr().err)


def test_python_dash_m(tmp_path, error_line):
    env = dict(os.environ, KNITCAD_CACHE=str(tmp_path))
    r = subprocess.run(
        [sys.executable, "-m", "knitcad", "--help"], capture_output=True, text=True, env=env, timeout=120
    )
    assert r.returncode == 0 and "build" in r.stdout
    r = subprocess.run(
        [sys.executable, "-m", "knitcad", "build", "jersy", "--out", str(tmp_path / "o")],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert r.returncode == 2
    error_line(r.stderr)


def test_progress_plain_lines():
    s = io.StringIO()
    p = ProgressPrinter(s, tty=False)
    p("cells", 0, 1)
    p("cells", 1, 1)
    for k in range(5):
        p("sweep", k, 4)
    for k in range(101):
        p("booleans", k, 100)
    lines = s.getvalue().splitlines()
    assert lines[0] == "cells ..."
    assert lines[1].startswith("cells done")
    assert "solids 2/4" in lines
    assert lines[-1].startswith("interference: booleans 100/100")
    assert sum(ln.startswith("interference: booleans") for ln in lines) <= 12
    assert "\r" not in s.getvalue()


def test_progress_tty_bar_and_quiet():
    s = io.StringIO()
    p = ProgressPrinter(s, tty=True)
    for k in range(5):
        p("sweep", k, 4)
    text = s.getvalue()
    assert text.count("\r") == 5 and text.endswith("\n") and text.count("\n") == 1
    q = io.StringIO()
    pq = ProgressPrinter(q, quiet=True, tty=True)
    pq("sweep", 0, 4)
    pq.message("x")
    assert q.getvalue() == ""


def test_staged_output_failure_leaves_nothing(tmp_path, files_under):
    out = tmp_path / "a" / "b"
    with pytest.raises(RuntimeError):
        with StagedOutput(out) as st:
            st.path("f.txt").write_text("x")
            raise RuntimeError("boom")
    assert files_under(tmp_path) == []


def test_staged_output_commit(tmp_path):
    out = tmp_path / "o"
    out.mkdir()
    (out / "keep.txt").write_text("old")
    with StagedOutput(out) as st:
        st.path("f.txt").write_text("new")
        st.commit(["f.txt"])
    assert sorted(p.name for p in out.iterdir()) == ["f.txt", "keep.txt"]
    with pytest.raises(UsageError):
        with StagedOutput(out / "keep.txt"):
            pass


# --------------------------------------------------------------------------
# mesh (a second build; the CalculiX run is cut short on purpose)
# --------------------------------------------------------------------------


@pytest.mark.slow
def test_mesh_writes_deck_and_quality(built, tmp_path, capsys, error_line):
    import shutil

    out = tmp_path / "m"
    have_ccx = shutil.which("ccx") is not None
    # The full 4-course contact problem takes CalculiX many minutes; a 3 s
    # timeout exercises the failure path instead: exit 1, one error line, and
    # the complete mesh and deck kept for a rerun.
    extra = ["--run-ccx", "--ccx-timeout", "3"] if have_ccx else []
    code = main(["mesh", "--out", str(out), "--quiet", *extra])
    o, e = capsys.readouterr()
    names = {p.name for p in out.iterdir()}
    # A failed run keeps the report, the deck (which holds the mesh), mesh.vtu and the
    # solver's output; a finished one everything. Hexahedra need no fabric.step.
    assert {"fabric.inp", "report.json", "mesh.vtu"} <= names
    assert "fabric.step" not in names
    assert not [n for n in names if n.startswith(".")]
    rep = json.loads((out / "report.json").read_text())
    mesh = rep["mesh"]
    assert mesh["element_type"] == "C3D20R" and mesh["n_elements"] > 0
    assert 0.5 < mesh["min_scaled_jacobian"] <= 1.0 and 1.0 <= mesh["max_aspect_ratio"] < 10
    assert len(mesh["courses"]) == 4 and all(c["max_aspect_ratio"] >= 1 for c in mesh["courses"])
    assert "*ELEMENT, TYPE=C3D20R" in (out / "fabric.inp").read_text()
    if have_ccx:
        assert code == 1
        assert "CalculiX timed out" in error_line(e)
        assert rep["calculix"]["passed"] is False
    else:
        assert code == 0 and e == ""

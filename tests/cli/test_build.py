"""``knitcad build``: the full default build (session fixture ``built``), bad input, and the output plumbing with a stand-in fabric."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from knitcad.cli import main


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


# commands on the build's outputs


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

        self.unit_cells = SimpleNamespace(from_cache=True)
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

    write_step = write_iges = write_yarns_json = write_preview = _touch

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


# help, module entry point, helpers

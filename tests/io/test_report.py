"""report.json: its format, its figures, and reading it back."""

from __future__ import annotations

import json

import numpy as np
import pytest

import knitcad
from knitcad.errors import UsageError
from knitcad.io.atomic import strict
from knitcad.io.report import REPORT_FORMAT, REPORT_FORMAT_VERSION, read_report, software_versions


@pytest.fixture(scope="module")
def model() -> knitcad.FabricModel:
    return knitcad.build("kp;pk")


def test_report_format_and_figures(model) -> None:
    rep = model.report()
    assert rep["format"] == REPORT_FORMAT and rep["format_version"] == REPORT_FORMAT_VERSION
    assert rep["pattern"] == "kp;pk" and rep["pattern_size"] == {"columns": 2, "rows": 2}
    assert rep["knitcad_version"] == knitcad.__version__
    assert [c["name"] for c in rep["courses"]] == ["course_00", "course_01"]
    for c, y in zip(rep["courses"], model.centrelines):
        assert c["solid_volume"] is None  # no solids were built
        np.testing.assert_allclose(sum(c["loop_length_per_stitch"]), y.length, rtol=1e-12)
    assert len(rep["contacts"]) == 8
    assert "interference" not in rep
    json.dumps(rep)  # JSON-ready


def test_versions_come_from_package_metadata() -> None:
    v = software_versions()
    assert v["knitcad_version"] == knitcad.__version__
    assert v["cadquery_version"] and v["opencascade_version"]


def test_read_report_round_trip_and_errors(model, tmp_path) -> None:
    path = model.write_report(tmp_path / "report.json")
    assert read_report(path)["pattern"] == "kp;pk"
    with pytest.raises(UsageError, match="no such file"):
        read_report(tmp_path / "missing.json")
    (tmp_path / "x.json").write_text("{nope")
    with pytest.raises(UsageError, match="not a knitcad report: not JSON"):
        read_report(tmp_path / "x.json")
    (tmp_path / "y.json").write_text("[1, 2]")
    with pytest.raises(UsageError, match="not a knitcad report"):
        read_report(tmp_path / "y.json")


def test_munden_and_peirce_against_hand_numbers() -> None:
    """A fabric of straight courses with 30 mm of yarn per stitch, worked out by hand."""
    from knitcad.geometry.centreline import YarnPath
    from knitcad.io.report import build_report
    from knitcad.knit.pattern import parse_pattern
    from knitcad.params import FabricParams
    from knitcad.solve.centreline_checks import CentrelineReport

    x = np.linspace(-10.0, 70.0, 9)  # 7 segments of 10 mm between x = 0 and 60
    pts = np.stack([x, 0 * x, 0 * x], axis=1)
    course = YarnPath("course_00", 0, pts, np.array([0, 3, 6]))
    params = FabricParams()  # W 21.2, C 12.8, d 1.5
    geometry = CentrelineReport((), float("inf"), "", float("inf"), -1, 0.0, 0.0, 0.005, 0.75, True, ())
    rep = build_report(pattern=parse_pattern("kk"), params=params, centrelines=[course], measurements=geometry,
                       unit_cells_from_cache=True, unit_cell_summaries=[], relaxation=None, timings={})  # fmt: skip
    ll = rep["loop_length"]
    assert rep["courses"][0]["loop_length_per_stitch"] == pytest.approx([30.0, 30.0], abs=1e-12)
    assert ll["model_mean_per_stitch"] == pytest.approx(30.0, abs=1e-12)
    assert ll["peirce"] == pytest.approx(55.71, abs=1e-12)  # 2 x 12.8 + 21.2 + 5.94 x 1.5
    m = ll["munden"]
    assert m["Kc"] == pytest.approx(2.34375, abs=1e-12)  # 30 / 12.8
    assert m["Kw"] == pytest.approx(1.4150943396, abs=1e-9)  # 30 / 21.2
    assert m["Ks"] == pytest.approx(3.3166273585, abs=1e-9)  # 900 / 271.36
    assert m["Kc_over_Kw"] == pytest.approx(1.65625, abs=1e-12)  # 21.2 / 12.8
    # JSON written from it is strict: the infinite gap becomes null.
    text = json.dumps(strict(rep), allow_nan=False)
    assert json.loads(text)["geometry_checks"]["min_gap"] is None


@pytest.mark.parametrize(
    "extra, words",
    [
        ({"files": ["fabric.step", 3]}, "files[1] must be a string"),
        ({"glb": {"file": "fabric.glb"}}, "glb.units is missing"),
    ],
)
def test_files_and_glb_are_checked_when_present(model, tmp_path, extra, words) -> None:
    """``files`` and ``glb`` are optional keys of version 2, typed like the rest when a report has them."""
    path = tmp_path / "report.json"
    path.write_text(json.dumps({**model.report(), **extra}))
    with pytest.raises(UsageError, match=words.replace("[", r"\[").replace("]", r"\]")):
        read_report(path)
    path.write_text(json.dumps(model.report({"files": ["yarns.json", "report.json"]})))
    assert read_report(path)["files"] == ["yarns.json", "report.json"]


def test_every_minimization_is_stated(model) -> None:
    """Format 3: the eight cells and the relaxation, each with its method, final F, gradient against tolerance."""
    rep = model.report()
    recs = rep["minimizations"]
    assert [r["stage"] for r in recs][-1] == "relaxation"
    assert len(recs) == 9  # cells optimized in this build or read from a format-3 cache entry
    for r in recs:
        assert r["method"] == "newton" and r["converged"]
        assert r["gradient_norm"] <= r["tolerance"]
        assert np.isfinite(r["final_energy"])
    relax = rep["relaxation"]["minimization"]
    assert relax["final_energy"] == pytest.approx(rep["relaxation"]["energy_after"], rel=1e-12)
    assert "warnings" not in rep


def test_a_run_that_did_not_converge_says_so(model) -> None:
    """A minimization that stopped short is a warning in the report (the geometry's checks decide the rest)."""
    from dataclasses import replace

    from knitcad.io.report import minimization_records, minimization_warnings

    r = model.relaxation
    stopped = replace(r, minimization=replace(r.minimization, converged=False, gradient_norm=1e-3, message="stopped"))
    recs = minimization_records([], stopped)
    assert recs[0]["converged"] is False
    (w,) = minimization_warnings(recs)
    assert w.startswith("relaxation: the minimizer did not converge") and "1e-09" in w


def test_reports_of_format_2_still_read(model, tmp_path) -> None:
    """A format-2 report (no minimization records, the relaxation block of before) reads as before."""
    rep = model.report()
    rep["format_version"] = 2
    for key in ("minimizations", "warnings"):
        rep.pop(key, None)
    rep["relaxation"].pop("minimization")
    path = tmp_path / "v2.json"
    path.write_text(json.dumps(rep))
    assert read_report(path)["format_version"] == 2
    rep["format_version"] = REPORT_FORMAT_VERSION + 1
    path.write_text(json.dumps(rep))
    with pytest.raises(UsageError, match="not one this knitcad reads"):
        read_report(path)

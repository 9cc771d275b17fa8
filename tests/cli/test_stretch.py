"""``knitcad stretch``: its files, bad options (one line, exit 2, nothing written), a stopped run, SIGTERM."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from knitcad.cli import main
from knitcad.rod import continuation as rod_continuation


def _run(args, capsys):
    code = main(args)
    cap = capsys.readouterr()
    return code, cap.out, cap.err


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    """One small stretch: jersey cell, as-built, strain-xx to 0.2 % in 4 steps, a state saved at 0.1 %."""
    out = tmp_path_factory.mktemp("stretch") / "out"
    code = main(
        ["stretch", "k", "--periodic", "--load", "strain-xx", "--strain", "0.002", "--steps", "4",
         "--reference", "as-built", "--save-at", "0.001", "--out", str(out), "--quiet"]
    )  # fmt: skip
    return code, out


def test_files_and_columns(run_dir) -> None:
    code, out = run_dir
    assert code == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        [
            "curve.csv",
            "curve.png",
            "yarns.json",
            "yarns_0.001.json",
            "preview.png",
            "preview_0.001.png",
            "fabric.html",
            "report.json",
        ]
    )
    rows = list(csv.reader((out / "curve.csv").open()))
    assert rows[0] == [
        "strain", "stress_N_per_mm", "strain_yy", "strain_xy", "energy_N_mm", "residual_N", "max_compression_R", "contacts"
    ]  # fmt: skip
    strain = [float(r[0]) for r in rows[1:]]
    stress = [float(r[1]) for r in rows[1:]]
    assert strain[0] == 0.0 and strain[-1] == pytest.approx(0.002)
    assert all(b > a for a, b in zip(stress, stress[1:]))
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "ok" and rep["reference"] == "as-built" and rep["load"] == "strain-xx"
    assert all(s["residual_N"] <= s["tolerance_N"] for s in rep["curve"])
    assert rep["model"]["material"]["EI_N_mm2"] == pytest.approx(1000 * 3.141592653589793 * 0.75**4 / 4)
    doc = json.loads((out / "yarns_0.001.json").read_text())
    assert doc["format"] == "knitcad-yarns" and doc["rod"]["strain"] == pytest.approx(0.001)
    assert doc["periodic"]["lattice"]["p1"][0] == pytest.approx(21.2 * 1.001)


def test_free_reports_the_rest_state(tmp_path, capsys) -> None:
    """--load free with the built shape as reference: the built cell is at rest; Munden's constants in the report."""
    out = tmp_path / "free"
    code, _, _ = _run(["stretch", "k", "--periodic", "--load", "free", "--reference", "as-built", "--no-preview",
                       "--out", str(out), "--quiet"], capsys)  # fmt: skip
    assert code == 0
    rest = json.loads((out / "report.json").read_text())["rest"]
    assert rest["wale_spacing_mm"] == pytest.approx(21.2, rel=1e-9)
    assert rest["munden"]["k_s"] == pytest.approx(rest["munden"]["k_c"] * rest["munden"]["k_w"])
    assert rest["loop_length_mm"] == pytest.approx(62.683, rel=1e-3)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--load", "strain-xx", "--strain", "0"], "--strain must be a positive number"),
        (["--load", "strain-xx", "--strain", "-0.1"], "--strain must be a positive number"),
        (["--load", "strain-xx", "--strain", "nan"], "--strain must be a positive number"),
        (["--load", "strain-xx"], "needs --strain"),
        (["--load", "free", "--strain", "0.1"], "drop --strain"),
        (["--load", "strain-xx", "--strain", "0.1", "--youngs-modulus", "0"], "--youngs-modulus"),
        (["--load", "strain-xx", "--strain", "0.1", "--youngs-modulus", "-5"], "--youngs-modulus"),
        (["--load", "tension-course", "--strain", "0.1"], "does not combine with --periodic"),
        (["--load", "strain-xx", "--strain", "0.1", "--save-at", "0.2"], "--save-at"),
        (["--load", "strain-xx", "--strain", "0.1", "--steps", "0"], "--steps"),
        (["--load", "free", "--loop-length", "0"], "--loop-length must be a positive number"),
        (["--load", "free", "--loop-length", "60", "--reference", "as-built"], "--loop-length sets"),
        (["--load", "free", "--loop-length", "5"], "too short for a yarn"),
    ],
)
def test_bad_options_one_line_exit_2_nothing_written(args, words, tmp_path, capsys, error_line) -> None:
    out = tmp_path / "never"
    code, _, err = _run(["stretch", "k", "--periodic", *args, "--out", str(out)], capsys)
    assert code == 2
    assert words in error_line(err)
    assert not out.exists()


def test_periodic_is_required(tmp_path, capsys, error_line) -> None:
    out = tmp_path / "never"
    code, _, err = _run(["stretch", "k", "--load", "strain-xx", "--strain", "0.1", "--out", str(out)], capsys)
    assert code == 2 and "--periodic" in error_line(err)
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--load", "tension-course", "--strain", "0.1", "--reference", "straight"], "has no rest state"),
        (["--load", "small", "--strain", "0.1"], "the FE deck's alone"),
        (["--load", "none"], "the FE deck's alone"),
        (["--load", "tension-wale"], "needs --strain"),
        (["--load", "tension-wale", "--strain", "0.1", "--loop-length", "60"], "add --periodic"),
    ],
)
def test_bad_free_edge_options(args, words, tmp_path, capsys, error_line) -> None:
    out = tmp_path / "never"
    code, _, err = _run(["stretch", "jersey:4x4", *args, "--out", str(out)], capsys)
    assert code == 2
    assert words in error_line(err)
    assert not out.exists()


def test_free_edge_files_and_columns(tmp_path, capsys) -> None:
    """jersey 3 x 3 with free edges, tension-course to 1 % in 2 steps: the curve's columns, the grips, fabric.html."""
    out = tmp_path / "edges"
    code, text, _ = _run(["stretch", "jersey:3x3", "--load", "tension-course", "--strain", "0.01", "--steps", "2",
                          "--no-preview", "--out", str(out)], capsys)  # fmt: skip
    assert code == 0 and "free edges" in text
    assert sorted(p.name for p in out.iterdir()) == [
        "curve.csv",
        "curve.png",
        "fabric.html",
        "report.json",
        "yarns.json",
    ]
    rows = list(csv.reader((out / "curve.csv").open()))
    assert rows[0] == [
        "strain", "stress_N_per_mm", "force_N", "strain_yy", "fixed_grip_N", "curl_mm", "z_range_mm",
        "energy_N_mm", "residual_N", "max_compression_R", "contacts",
    ]  # fmt: skip
    force = [float(r[2]) for r in rows[1:]]
    stress = [float(r[1]) for r in rows[1:]]
    assert force[0] == pytest.approx(0.0, abs=1e-6) and 0 < force[1] < force[2]
    # The stress is the grip force over the fabric's height, 3 C = 38.4 mm.
    assert stress[2] == pytest.approx(force[2] / 38.4, rel=1e-7)  # curve.csv keeps 8 digits
    rep = json.loads((out / "report.json").read_text())
    assert rep["fabric"] == "free edges" and rep["reference"] == "as-built" and rep["load"] == "tension-course"
    assert rep["rest"]["gauge_length_mm"] == pytest.approx(3 * 21.2) and rep["rest"]["width_mm"] == pytest.approx(38.4)
    assert all(s["residual_N"] <= s["tolerance_N"] for s in rep["curve"])
    doc = json.loads((out / "yarns.json").read_text())
    assert doc["rod"]["strain"] == pytest.approx(0.01) and "lattice" not in (doc.get("periodic") or {})
    assert "<html" in (out / "fabric.html").read_text()[:2000].lower()


def test_a_stopped_run_keeps_its_curve(tmp_path, capsys, monkeypatch, error_line) -> None:
    """A run stopped by the compression limit (set to nothing here) keeps report.json and the curve so far; exit 1."""
    monkeypatch.setattr(rod_continuation, "MAX_COMPRESSION", 0.0)
    out = tmp_path / "stopped"
    code, _, err = _run(["stretch", "k", "--periodic", "--load", "strain-yy", "--strain", "0.006", "--steps", "6",
                         "--reference", "as-built", "--out", str(out), "--quiet"], capsys)  # fmt: skip
    assert code == 1
    line = error_line(err)
    assert "contact compression" in line and "kept in" in line
    assert sorted(p.name for p in out.iterdir()) == ["curve.csv", "curve.png", "report.json"]
    rows = list(csv.reader((out / "curve.csv").open()))[1:]
    assert len(rows) >= 5 and float(rows[-1][0]) < 0.006  # the loops met at 0.4 %: stopped there
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "failed" and rep["completed"] is False
    assert "contact compression" in rep["stop_reason"]


@pytest.mark.parametrize(
    "fabric",
    [["k", "--periodic", "--load", "strain-xx"], ["jersey:3x3", "--load", "tension-course"]],
    ids=["periodic", "free-edges"],
)
def test_sigterm_writes_nothing(fabric, tmp_path) -> None:
    """SIGTERM during the stretch: exit 143, and --out (new) is not left behind."""
    out = tmp_path / "term"
    env = {**os.environ}
    proc = subprocess.Popen(
        [sys.executable, "-m", "knitcad", "stretch", *fabric, "--strain", "0.5", "--out", str(out)],
        stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    assert proc.stderr is not None
    t0 = time.monotonic()
    for line in proc.stderr:
        if line.startswith("relax") or line.startswith("stretch") or time.monotonic() - t0 > 120:
            break
    proc.send_signal(signal.SIGTERM)
    code = proc.wait(timeout=120)
    assert code == 128 + signal.SIGTERM
    assert not out.exists() or not any(out.iterdir())


def test_the_size_estimate_covers_it(tmp_path, capsys, error_line) -> None:
    """A 20 x 20 cell (400 stitches at the stretch's 60 s a stitch) is refused before any work, in one line."""
    out = tmp_path / "never"
    code, _, err = _run(["stretch", "jersey:20x20", "--periodic", "--load", "strain-xx", "--strain", "0.1",
                         "--out", str(out)], capsys)  # fmt: skip
    assert code == 2
    assert "is estimated to take" in error_line(err) and "--force-size" in err
    assert not out.exists()


def test_the_size_estimate_covers_free_edges(tmp_path, capsys, error_line) -> None:
    """A 40 x 40 fabric with free edges (1600 stitches) is refused before any work, in one line."""
    out = tmp_path / "never"
    code, _, err = _run(["stretch", "jersey:40x40", "--load", "tension-course", "--strain", "0.1",
                         "--out", str(out)], capsys)  # fmt: skip
    assert code == 2
    assert "is estimated to take" in error_line(err) and "--force-size" in err
    assert not out.exists()

"""``knitcad sweep`` on a two-worker LocalCluster: results, resume, a killed worker."""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import signal
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import knitcad
from knitcad.cli import main
from knitcad.studies.driver import run_study
from knitcad.studies.folders import CASES, DONE, OWNER, TMP_PREFIX

pytestmark = pytest.mark.slow

#: Two patterns x two yarn radii, yarns.json only, no interference check (fast).
FOUR_CASES = """\
[grid]
pattern = ["jersey:2x2", "seed:2x2"]
yarn-radius = [0.6, 0.9]

[outputs]
formats = ["json"]
check = false
preview = false
"""

#: Columns that must equal a single build of the case (measured the same way, in another process).
MEASURED = [
    "loop_length",
    "peirce_loop_length",
    "munden_kc",
    "munden_kw",
    "munden_ks",
    "min_gap",
    "max_contact_deviation",
    "min_curvature_radius",
]


def _run(*argv: str) -> tuple[int, str, str]:
    so, se = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
        code = main(list(argv))
    return code, so.getvalue(), se.getvalue()


def _case_folders(out: Path) -> list[Path]:
    return sorted(p for p in (out / CASES).iterdir())


def _assert_complete(out: Path, n: int) -> None:
    """``n`` published case folders, each holding exactly the files its marker lists, and nothing half-written."""
    folders = _case_folders(out)
    assert not [p.name for p in folders if p.name.startswith(TMP_PREFIX)]
    assert len(folders) == n
    for f in folders:
        marker = json.loads((f / DONE).read_text())
        assert marker["status"] == "ok" and marker["case_id"] == f.name
        assert sorted(p.name for p in f.iterdir()) == sorted([*marker["files"], DONE])
        assert {"report.json", "yarns.json"} <= set(marker["files"])
        assert json.loads((f / "report.json").read_text())["status"] == "ok"


def test_four_cases_match_single_builds_and_resume(tmp_path: Path) -> None:
    study = tmp_path / "study.toml"
    study.write_text(FOUR_CASES)
    out = tmp_path / "out"
    code, stdout, stderr = _run("sweep", str(study), "--out", str(out), "--workers", "2")
    assert code == 0, stderr
    assert "4 cases: 4 done now, 0 already done, 0 failed (on 2 worker(s)" in stdout
    assert "cases 4/4" in stderr  # plain progress lines: stderr is not a terminal here
    _assert_complete(out, 4)

    table = pd.read_csv(out / "results.csv")
    assert len(table) == 4 and list(table["status"]) == ["ok"] * 4
    assert list(table["pattern"]) == ["jersey:2x2", "jersey:2x2", "seed:2x2", "seed:2x2"]
    np.testing.assert_allclose(table["yarn_radius"], [0.6, 0.9, 0.6, 0.9], rtol=0, atol=0)
    assert table["case_id"].nunique() == 4
    assert (table["bytes_yarns_json"] > 1000).all()
    assert (table["seconds_total"] > 0).all()
    for _, row in table.iterrows():
        fabric = knitcad.build(row["pattern"], knitcad.FabricParams(yarn_radius=row["yarn_radius"]))
        rep = fabric.report()
        single = {
            "loop_length": rep["loop_length"]["model_mean_per_stitch"],
            "peirce_loop_length": rep["loop_length"]["peirce"],
            "munden_kc": rep["loop_length"]["munden"]["Kc"],
            "munden_kw": rep["loop_length"]["munden"]["Kw"],
            "munden_ks": rep["loop_length"]["munden"]["Ks"],
            "min_gap": rep["geometry_checks"]["min_gap"],
            "max_contact_deviation": rep["geometry_checks"]["max_contact_deviation"],
            "min_curvature_radius": rep["geometry_checks"]["min_curvature_radius"],
        }
        # Same code on the same inputs in another process; CSV keeps 17 significant digits.
        np.testing.assert_allclose([row[c] for c in MEASURED], [single[c] for c in MEASURED], rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(
            row["peirce_ratio"], single["loop_length"] / single["peirce_loop_length"], rtol=1e-12
        )
        case_dir = out / CASES / row["case_id"]
        written = json.loads((case_dir / "yarns.json").read_text())
        assert len(written["courses"]) == fabric.pattern.n_rows
    assert sorted(p.name for p in (out / "plots").iterdir()) == ["pattern.png", "yarn_radius.png"]

    # Resume: nothing is run again, nothing in the case folders changes.
    stamps = {p: (p / DONE).stat().st_mtime_ns for p in _case_folders(out)}
    code, stdout, _ = _run("sweep", str(study), "--out", str(out), "--workers", "2")
    assert code == 0
    assert "4 cases: 0 done now, 4 already done, 0 failed (nothing to run" in stdout
    assert {p: (p / DONE).stat().st_mtime_ns for p in _case_folders(out)} == stamps
    again = pd.read_csv(out / "results.csv")
    pd.testing.assert_frame_equal(again, table)


def _kill_first_worker(cases_dir: Path, killed: list[int], stop: threading.Event) -> None:
    """Wait for a case to start writing, then SIGKILL the worker process writing it."""
    while not stop.is_set():
        for owner in cases_dir.glob(f"{TMP_PREFIX}*/{OWNER}"):
            try:
                pid = int(json.loads(owner.read_text())["pid"])
            except (OSError, ValueError, KeyError):
                continue
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
            return
        time.sleep(0.01)


def test_a_killed_worker_loses_no_case(tmp_path: Path, dask_client) -> None:
    study = {
        "grid": {"pattern": ["jersey:2x2", "seed:2x2"], "wale-spacing": [19.0, 23.0]},
        "outputs": {"formats": ["json"], "check": False, "preview": True},
    }
    out = tmp_path / "out"
    (out / CASES).mkdir(parents=True)
    killed: list[int] = []
    stop = threading.Event()
    killer = threading.Thread(target=_kill_first_worker, args=(out / CASES, killed, stop), daemon=True)
    killer.start()
    try:
        outcome = run_study(study, dask_client, out=out)
    finally:
        stop.set()
        killer.join(5)
    assert len(killed) == 1, "no worker was killed: no case folder was seen being written"
    assert [r.status for r in outcome.results] == ["ok"] * 4
    assert len(outcome.ran) == 4 and not outcome.failed
    _assert_complete(out, 4)
    table = pd.read_csv(out / "results.csv")
    assert list(table["status"]) == ["ok"] * 4
    assert f":{killed[0]}" not in " ".join(table["worker"]), "a case is credited to the killed worker"
    dask_client.wait_for_workers(2, timeout=120)  # the nanny restarted it


def test_rerun_runs_every_case_again(tmp_path: Path, dask_client) -> None:
    study = tmp_path / "study.toml"
    study.write_text(FOUR_CASES.replace('"seed:2x2"', '"garter:2x2"'))
    out = tmp_path / "out"
    first = knitcad.sweep(study, dask_client, out=out)  # the Python API: the table
    assert isinstance(first, pd.DataFrame) and list(first["status"]) == ["ok"] * 4
    runs = {json.loads((p / DONE).read_text())["run"] for p in _case_folders(out)}
    assert len(runs) == 1
    second = run_study(study, dask_client, out=out, rerun=True)
    assert len(second.ran) == 4 and not second.skipped
    again = {json.loads((p / DONE).read_text())["run"] for p in _case_folders(out)}
    assert len(again) == 1 and again != runs
    _assert_complete(out, 4)
    pd.testing.assert_frame_equal(
        first[["case_id", *MEASURED]], second.table[["case_id", *MEASURED]], check_exact=False, rtol=1e-12
    )


def test_a_failed_case_is_recorded_and_the_study_goes_on(tmp_path: Path, dask_client) -> None:
    """W = 6.1 passes the parameter checks (> 4d = 6) but no loop avoids overlap: that case fails, alone."""
    study = tmp_path / "study.toml"
    study.write_text(
        'pattern = "jersey:2x2"\n[[case]]\nyarn-radius = 0.6\n[[case]]\nwale-spacing = 6.1\n'
        '[outputs]\nformats = ["json"]\ncheck = false\npreview = false\n'
    )
    out = tmp_path / "out"
    address = dask_client.scheduler.address
    code, stdout, stderr = _run("sweep", str(study), "--out", str(out), "--scheduler", address)
    assert code == 1, stderr
    assert "2 cases: 1 done now, 0 already done, 1 failed" in stdout
    assert "failed: case 2 (wale-spacing=6.1) [" in stdout and "]: cells: cell " in stdout
    assert "no loop of these parameters avoids overlap" in stdout
    assert "failed: case 2: cells: " in stderr
    table = pd.read_csv(out / "results.csv")
    assert list(table["status"]) == ["ok", "failed"]
    assert table["failed_stage"].iloc[1] == "cells" and "no loop of these parameters" in table["error"].iloc[1]
    bad = out / CASES / table["case_id"].iloc[1]
    assert sorted(p.name for p in bad.iterdir()) == ["failed.json", "report.json"]
    rep = json.loads((bad / "report.json").read_text())
    assert rep["status"] == "failed" and rep["failure"]["kind"] == "OptimizationError"
    assert json.loads((out / CASES / table["case_id"].iloc[0] / DONE).read_text())["status"] == "ok"

    # The next run tries the failed case again, and only it.
    outcome = run_study(study, dask_client, out=out)
    assert [r.ran for r in outcome.results] == [False, True]
    assert [r.status for r in outcome.results] == ["ok", "failed"]
    assert not [p for p in (out / CASES).iterdir() if p.name.startswith(TMP_PREFIX)]


@pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX (ccx) is not installed")
def test_cases_mesh_and_run_calculix(tmp_path: Path, dask_client) -> None:
    """Two meshed cases through CalculiX: the FEA columns and the stiffness panel of the plot."""
    # One course of two stitches pulled along the course: the smallest tension test.
    study = {
        "pattern": "jersey:2x1",
        "grid": {"yarn-radius": [0.6, 0.75]},
        "outputs": {
            "formats": ["json"],
            "check": False,
            "preview": False,
            "mesh": {"load": "tension-course", "strain": 0.005},
            "run-ccx": True,
        },
    }
    out = tmp_path / "out"
    outcome = run_study(study, dask_client, out=out)
    assert [r.status for r in outcome.results] == ["ok", "ok"], [r.error for r in outcome.results]
    table = outcome.table
    for _, row in table.iterrows():
        files = set(json.loads((out / CASES / row["case_id"] / DONE).read_text())["files"])
        assert {"fabric.inp", "fabric.dat", "curve.csv", "report.json", "yarns.json"} <= files
        rep = json.loads((out / CASES / row["case_id"] / "report.json").read_text())
        curve = rep["calculix"]["curve"]
        # The table's columns are the case's own curve (exactly: the same numbers).
        np.testing.assert_allclose(row["fea_final_force"], curve["force_N"][-1], rtol=1e-12)
        np.testing.assert_allclose(row["fea_final_strain"], 0.005, rtol=1e-9)  # the step completed
        assert row["fea_final_force"] > 0
        assert row["fea_initial_stiffness"] > 0 and np.isfinite(row["fea_initial_stiffness"])
        assert row["fea_elements"] > 0 and row["seconds_calculix"] > 0
    import matplotlib.image

    width = matplotlib.image.imread(out / "plots" / "yarn_radius.png").shape[1]
    assert width == 2 * 704  # two panels (loop length, stiffness) of 6.4 in at 110 dpi


def test_cases_stretch_with_the_rod_model(tmp_path: Path, dask_client) -> None:
    """Two jersey cells (R 0.6 and 0.75) stretched along X to 10 %: the stretch columns are the cases' own curves."""
    study = {
        "pattern": "k",
        "grid": {"yarn-radius": [0.6, 0.75]},
        "outputs": {
            "formats": ["json"],
            "check": False,
            "preview": False,
            "stretch": {"periodic": True, "load": "strain-xx", "strain": 0.1, "steps": 5, "reference": "as-built"},
        },
    }
    out = tmp_path / "out"
    outcome = run_study(study, dask_client, out=out)
    assert [r.status for r in outcome.results] == ["ok", "ok"], [r.error for r in outcome.results]
    table = outcome.table
    for _, row in table.iterrows():
        files = set(json.loads((out / CASES / row["case_id"] / DONE).read_text())["files"])
        assert {"stretch_curve.csv", "stretch_report.json", "stretch_yarns.json", "report.json"} <= files
        rep = json.loads((out / CASES / row["case_id"] / "stretch_report.json").read_text())
        assert rep["load"] == "strain-xx" and rep["completed"]
        curve = rep["curve"]
        # The columns are the case's curve: N at 10 % the last state's, the modulus the first step's secant.
        np.testing.assert_allclose(row["stretch_stress_10"], curve[-1]["stress_N_per_mm"], rtol=1e-12)
        np.testing.assert_allclose(
            row["stretch_initial_modulus"], curve[1]["stress_N_per_mm"] / curve[1]["strain"], rtol=1e-12
        )
        np.testing.assert_allclose(row["stretch_lateral_ratio_10"], -curve[-1]["free_strains"]["yy"] / 0.1, rtol=1e-9)
        assert row["stretch_strain_reached"] == pytest.approx(0.1)
        assert pd.isna(row["stretch_stress_30"]) and row["stretch_stop_reason"] == "reached strain 0.1"
        assert row["stretch_stress_10"] > 0 and row["stretch_lateral_ratio_10"] > 0
    # A thicker yarn (E I ~ R^4) bends less: a stiffer cell at the start.
    modulus = dict(zip(table["yarn_radius"], table["stretch_initial_modulus"]))
    assert modulus[0.75] > modulus[0.6]
    import matplotlib.image

    width = matplotlib.image.imread(out / "plots" / "yarn_radius.png").shape[1]
    assert width == 3 * 704  # loop length, initial modulus, lateral-strain ratio (no stress at 30 %: not reached)

"""Interrupted, killed, failed and concurrent runs; strict JSON; files other programs can read."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from knitcad.cli import main
from knitcad.cli.staging import OWNER_FILE, TMP_PREFIX, StagedOutput
from knitcad.io.cache import load_unit_cells
from knitcad.params import FabricParams
from knitcad.solve.energy import DEFAULT_WEIGHTS

PATTERN = "kpk;pkp;kpk"


def _knitcad(*args: str, env: dict[str, str] | None = None) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "knitcad", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, **(env or {})},
    )


def _snapshot(path: Path) -> dict[str, bytes]:
    return {str(p.relative_to(path)): (p.read_bytes() if p.is_file() else b"<dir>") for p in path.rglob("*")}


# The progress line each stage starts with (stderr is not a terminal: plain lines).
STAGE_LINES = {
    "cells": "cells ...",
    "relax": "relax ...",
    "solids": "solids 0/",
    "interference": "interference: centrelines ...",
    "export": "export 0/",
}


@pytest.mark.slow
@pytest.mark.parametrize(
    ("stage", "out_exists"),
    [(stage, False) for stage in STAGE_LINES] + [("export", True)],
    ids=[f"{stage}-new-out" for stage in STAGE_LINES] + ["export-existing-out"],
)
def test_sigterm_in_each_stage_leaves_nothing(stage, out_exists, tmp_path) -> None:
    out = tmp_path / "out"
    if out_exists:
        out.mkdir()
        (out / "keep.txt").write_text("mine")
        (out / "report.json").write_text('{"old": true}')
    before = _snapshot(out) if out_exists else None
    extra = ["--no-cache"] if stage == "cells" else []
    proc = _knitcad("build", PATTERN, "--out", str(out), "--workers", "1", *extra)
    assert proc.stderr is not None
    seen = []
    for line in proc.stderr:
        seen.append(line)
        if line.startswith(STAGE_LINES[stage]):
            proc.send_signal(signal.SIGTERM)
            break
    else:
        pytest.fail(f"stage {stage} never started: {''.join(seen)}")
    rest = proc.stderr.read()
    code = proc.wait(timeout=300)
    assert code == 128 + signal.SIGTERM, rest
    assert "interrupted" in rest and "Traceback" not in rest
    if out_exists:
        assert _snapshot(out) == before
    else:
        assert not out.exists()


def test_sighup_is_handled_like_sigterm(tmp_path) -> None:
    out = tmp_path / "out"
    proc = _knitcad("build", PATTERN, "--out", str(out), "--no-cache")
    assert proc.stderr is not None
    for line in proc.stderr:
        if line.startswith("cells"):
            proc.send_signal(signal.SIGHUP)
            break
    assert proc.wait(timeout=300) == 128 + signal.SIGHUP
    assert not out.exists()


def test_a_killed_run_is_cleaned_up_by_the_next(tmp_path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    import socket

    host = socket.gethostname()
    for name, owner in {
        "dead": {"pid": dead.pid, "start": None, "host": host},
        "alive": {"pid": os.getpid(), "start": None, "host": host},
        "elsewhere": {"pid": dead.pid, "start": None, "host": "another-host"},
    }.items():
        d = out / f"{TMP_PREFIX}{name}"
        d.mkdir()
        (d / OWNER_FILE).write_text(json.dumps(owner))
        (d / "fabric.step").write_text("half written")
    (out / f"{TMP_PREFIX}no-owner").mkdir()
    with StagedOutput(out):
        pass
    left = sorted(p.name for p in out.iterdir())
    assert left == [f"{TMP_PREFIX}{n}" for n in ("alive", "elsewhere", "no-owner")]


def test_a_pid_reused_by_another_process_is_not_the_owner(tmp_path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    d = out / f"{TMP_PREFIX}reused"
    d.mkdir()
    import socket

    (d / OWNER_FILE).write_text(json.dumps({"pid": os.getpid(), "start": "1", "host": socket.gethostname()}))
    with StagedOutput(out):
        pass
    assert not d.exists()


@pytest.mark.slow
def test_two_processes_share_one_cell_cache(tmp_path, monkeypatch) -> None:
    env = {"KNITCAD_CACHE": str(tmp_path / "cache")}
    widths = ("19.5", "20.5")
    procs = [_knitcad("cells", "--wale-spacing", w, "--json", "--quiet", env=env) for w in widths]
    outs = [p.communicate(timeout=600) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], outs
    for (stdout, _), w in zip(outs, widths):
        assert json.loads(stdout)["parameters"]["wale_spacing"] == float(w)
    files = sorted(p.name for p in (tmp_path / "cache").iterdir())
    assert len(files) == 2 and all(f.startswith("cells-") and f.endswith(".json") for f in files), files
    monkeypatch.setenv("KNITCAD_CACHE", env["KNITCAD_CACHE"])
    for w in widths:
        assert load_unit_cells(FabricParams(wale_spacing=float(w)), DEFAULT_WEIGHTS) is not None


def _no_constants(text: str) -> object:
    def refuse(name: str) -> object:
        raise ValueError(f"non-standard JSON constant {name}")

    return json.loads(text, parse_constant=refuse)


def test_a_one_course_report_is_strict_json(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert main(["build", "kpk", "--out", str(out), "--formats", "json", "--no-check", "--quiet"]) == 0
    rep = _no_constants((out / "report.json").read_text())
    assert rep["geometry_checks"]["min_gap"] is None  # one course: no two pieces of yarn come near
    _no_constants((out / "yarns.json").read_text())
    assert main(["cells", "--json", "--quiet"]) == 0
    _no_constants(capsys.readouterr().out)


def test_report_refuses_other_files_in_one_line(built, tmp_path, capsys, error_line) -> None:
    assert main(["report", str(built.out / "yarns.json")]) == 2
    line = error_line(capsys.readouterr().err)
    assert "not a knitcad report" in line and "knitcad-yarns" in line
    rep = json.loads((built.out / "report.json").read_text())
    rep["courses"][1]["length"] = "long"
    bad = tmp_path / "typed.json"
    bad.write_text(json.dumps(rep))
    assert main(["report", str(bad)]) == 2
    o, e = capsys.readouterr()
    assert o == ""  # nothing half printed
    assert "courses[1].length must be a number" in error_line(e)
    rep = json.loads((built.out / "report.json").read_text())
    rep["format_version"] = 99
    bad.write_text(json.dumps(rep))
    assert main(["report", str(bad)]) == 2
    assert "format version 99" in error_line(capsys.readouterr().err)


def test_check_names_a_directory(tmp_path, capsys, error_line) -> None:
    assert main(["check", str(tmp_path), "--pattern", "paper"]) == 2
    assert "is a directory" in error_line(capsys.readouterr().err)


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--gap", "0.5"], "--gap 0.5 is not a contact"),
        (["--yarn-radius", "inf"], "--yarn-radius must be finite"),
        (["--wale-spacing", "4"], "--wale-spacing 4 is too small for --yarn-radius"),
        (["--formats", ""], "--formats is empty"),
        (["--formats", " , "], "--formats is empty"),
    ],
)
def test_messages_name_the_flag_typed(args, words, tmp_path, capsys, error_line) -> None:
    out = tmp_path / "out"
    assert main(["build", *args, "--out", str(out)]) == 2
    assert words in error_line(capsys.readouterr().err)
    assert not out.exists()


def test_too_large_a_pattern_is_refused_before_any_work(tmp_path, capsys, error_line) -> None:
    out = tmp_path / "out"
    assert main(["build", "jersey:400x400", "--out", str(out)]) == 2
    line = error_line(capsys.readouterr().err)
    assert "160,000 stitches" in line and "estimated" in line and "--force-size" in line
    assert not out.exists()
    pf = tmp_path / "big.txt"
    pf.write_text("\n".join(["k" * 500] * 500))
    assert main(["build", "--pattern-file", str(pf), "--out", str(out)]) == 2
    assert "250,000 stitches" in error_line(capsys.readouterr().err)


def test_a_periodic_cell_is_sized_by_its_dearer_stages(tmp_path, capsys, error_line) -> None:
    """A 100 x 100 repeat: about 14 min as a free fabric, about 2.2 h and 40 GB as a cell (pieces, tiled check)."""
    from knitcad.sizing import MAX_SECONDS, Stage, estimate

    stages = (Stage.RELAX, Stage.CENTRELINE_CHECKS, Stage.PREVIEW, Stage.SOLIDS, Stage.INTERFERENCE, Stage.STEP)
    assert estimate(10_000, stages).seconds < MAX_SECONDS < estimate(10_000, stages, periodic=True).seconds
    out = tmp_path / "out"
    assert main(["build", "jersey:100x100", "--periodic", "--out", str(out)]) == 2
    line = error_line(capsys.readouterr().err)
    assert "periodic cell 100 x 100" in line and "--force-size" in line
    assert not out.exists()


def test_check_fails_a_step_file_whose_solids_overlap(synth, tmp_path, capsys, error_line) -> None:
    from knitcad.cad import make_yarn_solids, write_step

    R = FabricParams().yarn_radius
    a, b = synth.crossing_courses(2 * R - 0.002 * R)
    step = write_step(make_yarn_solids([a, b], R), tmp_path / "bad.step")
    assert main(["check", str(step), "--pattern", "k;k", "--quiet"]) == 1
    line = error_line(capsys.readouterr().err)
    assert "course_00 x course_01: common volume" in line and "deep" in line

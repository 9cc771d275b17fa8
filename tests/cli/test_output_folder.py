"""One output folder, one run, one consistent set: the lock, stale files, where a failure goes, an empty --out."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from knitcad.cli import main
from knitcad.cli.staging import FAILED_FOLDER, StagedOutput, earlier_run
from knitcad.errors import UsageError
from knitcad.io.folder_lock import FolderLock, FolderLockedError, lock_holder

FAST = ["--formats", "json", "--no-check", "--quiet"]


def _names(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _report(folder: Path) -> dict:
    return json.loads((folder / "report.json").read_text())


def _fake_earlier_set(out: Path, files: list[str]) -> None:
    """An earlier run's report (a real one, its ``files`` edited) and the files it lists."""
    rep = _report(out)
    rep["files"] = files
    (out / "report.json").write_text(json.dumps(rep))
    for name in files:
        path = out / name
        if name != "report.json" and name == path.name and not (path.exists() or path.is_symlink()):
            path.write_text("earlier")


def test_fewer_formats_over_an_earlier_set_remove_its_stale_files(tmp_path) -> None:
    """Before: ``build 'kp;pk'`` then ``build jersey:2x2 --formats json`` left kp;pk's fabric.step and .iges."""
    out = tmp_path / "D"
    assert main(["build", "kp;pk", "--out", str(out), *FAST]) == 0
    _fake_earlier_set(out, ["fabric.step", "fabric.iges", "yarns.json", "preview.png", "report.json"])
    (out / "notes.txt").write_text("mine")  # not the earlier run's: stays
    assert main(["build", "jersey:2x2", "--out", str(out), *FAST]) == 0
    assert _names(out) == ["notes.txt", "preview.png", "report.json", "yarns.json"]
    assert _report(out)["pattern"] == "kk;kk" and _report(out)["files"] == ["yarns.json", "preview.png", "report.json"]


def test_only_plain_names_an_earlier_report_lists_are_removed(tmp_path) -> None:
    """A planted report.json cannot make a run remove anything outside the folder, a directory or a symlink's target."""
    out = tmp_path / "D"
    assert main(["build", "kp;pk", "--out", str(out), *FAST]) == 0
    victim = tmp_path / "victim.txt"
    victim.write_text("outside")
    (out / "sub").mkdir()
    (out / "sub" / "x.txt").write_text("in a sub-folder")
    (out / "link.txt").symlink_to(victim)
    (out / ".hidden").write_text("hidden")
    _fake_earlier_set(
        out, ["../victim.txt", str(victim), "sub", "sub/x.txt", "link.txt", ".hidden", "..", "report.json"]
    )
    assert main(["build", "kp;pk", "--out", str(out), *FAST]) == 0
    assert victim.read_text() == "outside"
    assert (out / "sub" / "x.txt").exists() and (out / "link.txt").is_symlink() and (out / ".hidden").exists()


def test_a_failed_run_over_an_earlier_good_set_leaves_it_intact(tmp_path, capsys) -> None:
    """Before: ``build 'kp;pk' -W 6.1`` over a good folder left its failed report.json (W 6.1) beside the
    earlier yarns.json, fabric.step, ... (W 21.2)."""
    out = tmp_path / "D"
    assert main(["build", "kp;pk", "--out", str(out), *FAST]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert main(["build", "kp;pk", "-W", "6.1", "--out", str(out), *FAST]) == 1
    err = capsys.readouterr().err
    failed = out / FAILED_FOLDER
    assert f"kept in {failed}: report.json" in err and "left as they were" in err
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name != FAILED_FOLDER} == before
    rep = _report(failed)
    assert rep["status"] == "failed" and rep["parameters"]["wale_spacing"] == 6.1 and rep["files"] == ["report.json"]
    # A second failure replaces the first; a success then removes the failure.
    assert main(["build", "kp;pk", "-W", "6.2", "--out", str(out), *FAST]) == 1
    assert _report(failed)["parameters"]["wale_spacing"] == 6.2 and _names(failed) == ["report.json"]
    assert main(["build", "kp;pk", "--out", str(out), *FAST]) == 0
    assert not failed.exists() and _report(out)["status"] == "ok"


def test_a_failed_run_into_a_new_folder_keeps_its_report_there(tmp_path, capsys) -> None:
    out = tmp_path / "D"
    assert main(["build", "kp;pk", "-W", "6.1", "--out", str(out), *FAST]) == 1
    assert f"kept in {out}: report.json" in capsys.readouterr().err
    assert _names(out) == ["report.json"] and _report(out)["status"] == "failed"
    # Over an earlier failure (no good set): the new failure takes its place.
    assert main(["build", "kp;pk", "-W", "6.2", "--out", str(out), *FAST]) == 1
    assert _names(out) == ["report.json"] and _report(out)["parameters"]["wale_spacing"] == 6.2


def test_an_empty_out_is_a_usage_error(tmp_path, monkeypatch, capsys, error_line) -> None:
    """Before: ``--out ''`` wrote the files into the working directory."""
    monkeypatch.chdir(tmp_path)
    for argv in (["build", "kp;pk", "--out", "", *FAST], ["build", "kp;pk", "--out", "  ", *FAST]):
        assert main(argv) == 2
        assert "--out is empty" in error_line(capsys.readouterr().err)
    assert main(["preview", "kp;pk", "--out", "", "--quiet"]) == 2
    assert "--out is empty" in error_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(UsageError, match="--out is empty"):
        StagedOutput("")


def test_the_lock_names_its_holder_and_leaves_no_file(tmp_path) -> None:
    out = tmp_path / "D"
    out.mkdir()
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time; from knitcad.io.folder_lock import FolderLock\n"
            "with FolderLock(sys.argv[1]):\n    print('locked', flush=True); time.sleep(60)",
            str(out),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        assert lock_holder(out) == holder.pid
        with pytest.raises(FolderLockedError, match=f"pid {holder.pid}") as caught:
            with FolderLock(out):
                pass
        assert caught.value.pid == holder.pid
    finally:
        holder.kill()
        holder.wait()
    with FolderLock(out):  # released by the kernel when its holder died (SIGKILL)
        pass
    assert list(out.iterdir()) == []


def test_two_builds_into_one_out_the_second_is_refused(tmp_path) -> None:
    """Before: both exited 0, leaving jersey's fabric.step beside kp;pk's report and yarns.json."""
    out = tmp_path / "D"
    env = dict(os.environ)
    first = subprocess.Popen(
        [sys.executable, "-m", "knitcad", "build", "jersey:2x2", "--formats", "json,step", "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert first.stderr is not None
    for line in first.stderr:  # it holds the lock before its first stage
        if line.startswith("cells"):
            break
    second = subprocess.run(
        [sys.executable, "-m", "knitcad", "build", "kp;pk", "--formats", "json", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    first.stderr.read()
    assert first.wait(timeout=600) == 0
    assert second.returncode == 2
    assert f"another knitcad run (pid {first.pid}) is writing into it" in second.stderr
    assert _report(out)["pattern"] == "kk;kk"
    assert _names(out) == ["fabric.step", "preview.png", "report.json", "yarns.json"]


def test_earlier_run_reads_only_knitcad_reports(tmp_path) -> None:
    (tmp_path / "report.json").write_text('{"files": ["x"]}')
    assert earlier_run(tmp_path) is None
    assert earlier_run(tmp_path / "missing") is None

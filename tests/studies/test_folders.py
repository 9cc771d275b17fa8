"""Case folders: published whole by one rename, the marker last; which copy stays; the study lock."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from knitcad.errors import UsageError
from knitcad.studies.folders import (
    DONE,
    FAILED,
    MARKER_FORMAT,
    OWNER,
    TMP_PREFIX,
    CaseFolder,
    completed,
    remove_temporary,
    study_lock,
)


def _marker(status: str, run: str) -> dict:
    return {"format": MARKER_FORMAT, "case_id": "abc", "status": status, "run": run}


def _publish(cases: Path, status: str, run: str, content: str, keep) -> dict:
    with CaseFolder(cases, "abc") as folder:
        assert folder.folder.name.startswith(TMP_PREFIX + "abc-") and (folder.folder / OWNER).is_file()
        folder.path("yarns.json").write_text(content)
        assert folder.files() == {"yarns.json": len(content)}  # the owner file is not the case's
        kept = folder.publish(DONE if status == "ok" else FAILED, _marker(status, run), keep)
    return kept


def test_a_case_appears_whole_or_not_at_all(tmp_path: Path) -> None:
    cases = tmp_path / "cases"
    with pytest.raises(RuntimeError, match="boom"), CaseFolder(cases, "abc") as folder:
        folder.path("yarns.json").write_text("half")
        raise RuntimeError("boom")
    assert list(cases.iterdir()) == []  # the temporary folder is gone, nothing was published
    _publish(cases, "ok", "run1", "{}", lambda existing: True)
    assert sorted(p.name for p in (cases / "abc").iterdir()) == [DONE, "yarns.json"]
    assert completed(cases, "abc")["run"] == "run1"
    assert completed(cases, "other") is None


def test_which_copy_of_a_case_stays(tmp_path: Path) -> None:
    cases = tmp_path / "cases"
    _publish(cases, "failed", "run1", "first", lambda existing: True)
    assert completed(cases, "abc") is None  # a failed case is not complete
    # A new attempt replaces a failed record, whatever keep_existing says about complete ones.
    kept = _publish(cases, "ok", "run2", "second", lambda existing: existing["status"] == "ok")
    assert kept["run"] == "run2" and (cases / "abc" / "yarns.json").read_text() == "second"
    assert not (cases / "abc" / FAILED).exists()
    # A second copy of the same run's task: the first stays.
    kept = _publish(cases, "ok", "run2", "third", lambda existing: existing["status"] == "ok")
    assert kept["run"] == "run2" and (cases / "abc" / "yarns.json").read_text() == "second"
    # --rerun: an earlier run's case is replaced.
    kept = _publish(cases, "ok", "run3", "fourth", lambda existing: existing["run"] == "run3")
    assert json.loads((cases / "abc" / DONE).read_text())["run"] == "run3"
    assert (cases / "abc" / "yarns.json").read_text() == "fourth"
    assert sorted(p.name for p in cases.iterdir()) == ["abc"]  # nothing left aside


def test_leftovers_of_dead_workers_are_removed(tmp_path: Path) -> None:
    cases = tmp_path / "cases"
    (cases / f"{TMP_PREFIX}abc-x1").mkdir(parents=True)
    (cases / f"{TMP_PREFIX}abc-x1" / "yarns.json").write_text("half")
    (cases / "def").mkdir()
    removed = remove_temporary(cases)
    assert [p.name for p in removed] == [f"{TMP_PREFIX}abc-x1"]
    assert [p.name for p in cases.iterdir()] == ["def"]


def test_one_study_at_a_time_per_folder(tmp_path: Path) -> None:
    with study_lock(tmp_path):
        with pytest.raises(UsageError, match="another knitcad run .* is writing into it"), study_lock(tmp_path):
            pass
    with study_lock(tmp_path):  # released
        pass

"""A study is sized and accepted whole before anything is written; its folder appears only once the cluster answers."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from knitcad.cli import main
from knitcad.errors import UsageError
from knitcad.sizing import MAX_STUDY_CASES, SizeError
from knitcad.studies.driver import run_study
from knitcad.studies.study import count_cases, load_study


def _grid(n: int, m: int) -> str:
    ws = ", ".join(f"{21.2 + i * 0.001:.3f}" for i in range(n))
    cs = ", ".join(f"{12.8 + i * 0.001:.3f}" for i in range(m))
    return f'pattern = "kp;pk"\n[grid]\nwale-spacing = [{ws}]\ncourse-spacing = [{cs}]\n'


def error_line(err: str) -> str:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("knitcad: error: "), err
    return lines[0]


def test_a_huge_grid_is_refused_before_a_case_is_built(tmp_path, capsys) -> None:
    """Before: a 1000 x 1000 grid was still being checked after 120 s at 1.46 GB, and left an empty cases/."""
    study = tmp_path / "grid.toml"
    study.write_text(_grid(1000, 1000))
    out = tmp_path / "O"
    t0 = time.perf_counter()
    assert main(["sweep", str(study), "--out", str(out)]) == 2
    assert time.perf_counter() - t0 < 30  # counted, not built (a few seconds on a loaded machine)
    line = error_line(capsys.readouterr().err)
    assert f"1,000,000 cases, more than the {MAX_STUDY_CASES:,}" in line and "--force-size" in line
    assert not out.exists()


def test_cases_are_counted_from_the_table() -> None:
    assert count_cases({"grid": {"pattern": ["a", "b"], "yarn-radius": [1, 2, 3], "nonsense": [1] * 9}}) == 6
    assert count_cases({"case": [{}, {}, {}]}) == 3
    assert count_cases({"pattern": "kp"}) == 1


def test_a_study_estimated_past_its_time_limit_is_refused_before_writing(tmp_path) -> None:
    """3,000 cases of a 32 x 32 fabric with its checks: weeks on two workers."""
    rs = ", ".join(f"{0.6 + i * 0.0001:.4f}" for i in range(3000))
    data = {"pattern": "jersey:32x32", "grid": {"yarn-radius": [float(x) for x in rs.split(", ")]}}
    study = load_study(data)
    assert len(study.cases) == 3000 and study.seconds > 48 * 3600
    out = tmp_path / "O"
    with pytest.raises(SizeError, match=r"3,000 cases are estimated to take .* on 2 workers .* --force-size"):
        run_study(study, out=out, workers=2)
    assert not out.exists()


def test_an_unreachable_scheduler_writes_nothing(tmp_path, capsys, monkeypatch) -> None:
    """Before: exit 2 after 20 s with a clear message, but ``O/.sweep.lock`` and an empty ``O/cases/`` stayed."""
    pytest.importorskip("distributed")
    from knitcad.studies import executor

    monkeypatch.setattr(executor, "CONNECT_TIMEOUT", 2.0)  # nothing listens on port 1: the wait is all there is
    study = tmp_path / "ok.toml"
    study.write_text('pattern = "kp;pk"\n[outputs]\nformats = ["json"]\ncheck = false\n')
    out = tmp_path / "O"
    assert main(["sweep", str(study), "--out", str(out), "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "cannot reach a Dask scheduler" in error_line(capsys.readouterr().err)
    assert not out.exists()
    out.mkdir()  # an existing folder is left as it was: no lock file, no cases/
    assert main(["sweep", str(study), "--out", str(out), "--scheduler", "tcp://127.0.0.1:1"]) == 2
    capsys.readouterr()
    assert list(out.iterdir()) == []


def test_an_empty_or_unwritable_study_folder_is_refused(tmp_path) -> None:
    study = load_study({"pattern": "kp;pk"})
    with pytest.raises(UsageError, match="--out is empty"):
        run_study(study, out="")
    (tmp_path / "file").write_text("x")
    with pytest.raises(UsageError, match="is not a writable directory"):
        run_study(study, out=tmp_path / "file" / "O")
    assert sorted(p.name for p in Path(tmp_path).iterdir()) == ["file"]

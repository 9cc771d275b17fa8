"""Output staging (knitcad.cli.staging): a failed run leaves nothing, a commit publishes the files."""

from __future__ import annotations

import pytest

from knitcad.cli.staging import StagedOutput
from knitcad.errors import UsageError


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


# mesh (a second build; the CalculiX run is cut short on purpose)

"""Validating a STEP file: counts, names, validity and overlaps between whole solids."""

from __future__ import annotations

import pytest

from knitcad.cad import StepReadError, make_yarn_solids, validate_step_file, write_step
from knitcad.params import FabricParams

R = FabricParams().yarn_radius


def _step(synth, tmp_path, distance: float, name: str = "f.step"):
    a, b = synth.crossing_courses(distance)
    return write_step(make_yarn_solids([a, b], R), tmp_path / name)


def test_touching_solids_pass(synth, tmp_path) -> None:
    rep = validate_step_file(_step(synth, tmp_path, 2 * R + 0.005), 2)
    assert rep.passed, rep.failures
    assert [s.name for s in rep.solids] == ["course_00", "course_01"]
    assert all(s.valid and s.closed and s.volume > 0 for s in rep.solids)
    assert len(rep.pairs) == 1 and rep.pairs[0].common_volume == 0.0
    assert rep.as_dict()["pairs"][0]["a"] == "course_00"


def test_overlapping_solids_fail_with_the_common_volume(synth, tmp_path) -> None:
    rep = validate_step_file(_step(synth, tmp_path, 2 * R - 0.1), 2)
    assert not rep.passed
    (pair,) = rep.pairs
    assert not pair.passed and pair.common_volume > 0
    assert len(rep.failures) == 1
    assert "course_00 x course_01: common volume" in rep.failures[0] and "smaller solid" in rep.failures[0]


def test_wrong_course_count_skips_the_booleans(synth, tmp_path) -> None:
    rep = validate_step_file(_step(synth, tmp_path, 2 * R + 0.005), 3)
    assert not rep.passed and rep.pairs_skipped and rep.pairs == ()
    assert "2 solids but the pattern has 3 courses" in rep.failures[0]


def test_unreadable_files_raise(tmp_path) -> None:
    bad = tmp_path / "bad.step"
    bad.write_text("not a step file")
    with pytest.raises(StepReadError, match="not a STEP file"):
        validate_step_file(bad, 1)
    with pytest.raises(StepReadError, match="no such file"):
        validate_step_file(tmp_path / "missing.step", 1)

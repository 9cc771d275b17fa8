"""The force-strain curve: built from converged increments, cut at a point, written for report.json."""

from __future__ import annotations

import numpy as np
import pytest

from knitcad.fea.curve import curve_from_increments


def test_a_curve_starts_unloaded_and_scales_by_the_width():
    c = curve_from_increments(
        np.array([0.5, 1.0]), np.array([1.0, 3.0]), np.array([0.0, 0.3]), 0.02, 10.0, "tension-course"
    )
    np.testing.assert_allclose(c.strain, [0.0, 0.01, 0.02])
    np.testing.assert_allclose(c.force, [0.0, 1.0, 3.0])
    np.testing.assert_allclose(c.force_per_width, [0.0, 0.1, 0.3])
    np.testing.assert_allclose(c.balance, [0.0, 0.1])
    assert c.initial_stiffness == 10.0 and c.rising()
    d = c.as_dict()
    assert d["load"] == "tension-course" and d["max_grip_imbalance"] == pytest.approx(0.1) and "free_strains" not in d


def test_until_keeps_the_points_before():
    c = curve_from_increments(np.array([0.5, 1.0]), np.array([1.0, 3.0]), np.zeros(2), 0.02, 10.0, "strain-xx",
                              {"yy": np.array([0.0, -0.001, -0.3])})  # fmt: skip
    cut = c.until(2)
    np.testing.assert_array_equal(cut.strain, c.strain[:2])
    assert cut.balance.size == 1 and cut.free_strains["yy"].size == 2 and cut.strain_reached == 0.01

"""Running CalculiX and reading what it writes: .dat totals, .frd displacements, failures with their output."""

from __future__ import annotations

import numpy as np
import pytest

from knitcad.fea.calculix import CalculixError, parse_dat_totals, read_frd_displacements, run_calculix
from knitcad.fea.deck import write_inp
from knitcad.fea.loadcases import SmallStep


def test_parse_dat_totals():
    text = (
        "\n total force (fx,fy,fz) for set FIX and time  0.5000000E+00\n\n"
        "       -1.0E+00  2.5E-01 -3.0E-03\n"
        "\n total force (fx,fy,fz) for set FIX and time  0.1000000E+01\n\n"
        "       -2.0E+00  5.0E-01 -6.0E-03\n"
    )
    hist = parse_dat_totals(text)
    t, f = hist["FIX"]
    assert list(t) == [0.5, 1.0] and np.allclose(f[-1], [-2.0, 0.5, -0.006])


def test_frd_reader(tmp_path):
    frd = tmp_path / "j.frd"
    frd.write_text(
        "    1C\n"
        "  100CL  101 0.500000000           2                     0    1           1\n"
        " -4  DISP        4    1\n"
        " -5  D1          1    2    1    0\n"
        " -1         1 1.00000E-01 2.00000E-02-3.00000E-03\n"
        " -1         2 4.00000E-01 5.00000E-01 6.00000E-01\n"
        " -3\n"
        "  100CL  102 1.000000000           2                     0    1           1\n"
        " -4  DISP        4    1\n"
        " -1         1-1.00000E+00 2.00000E+00 3.00000E+00\n"
        " -1         2 4.000",  # cut off by a kill: the last complete block wins
    )
    d = read_frd_displacements(frd)
    assert d is not None and d.time == 0.5
    np.testing.assert_array_equal(d.node_ids, [1, 2])
    np.testing.assert_allclose(d.values, [[0.1, 0.02, -0.003], [0.4, 0.5, 0.6]])
    assert read_frd_displacements(tmp_path / "missing.frd") is None


def test_calculix_error_carries_output(ccx, mesh2, tmp_path):
    deck = tmp_path / "broken.inp"
    write_inp(mesh2, deck, contact_pairs=[], load_case=SmallStep())
    text = deck.read_text().replace("*BOUNDARY\n", "*BOUNDARY\nNO_SUCH_SET, 1, 3\n", 1)
    deck.write_text(text)
    with pytest.raises(CalculixError, match=r"(?s)CalculiX failed on broken.inp.*ERROR"):
        run_calculix(deck, timeout=60)


def test_calculix_missing_executable(tmp_path):
    deck = tmp_path / "x.inp"
    deck.write_text("*HEADING\n")
    with pytest.raises(CalculixError, match="not found"):
        run_calculix(deck, ccx="no-such-ccx-binary")


def test_calculix_step_not_completed(ccx, mesh2, tmp_path):
    """Too few increments allowed: ccx stops early; that is an error, not a result."""
    deck = tmp_path / "short.inp"
    write_inp(
        mesh2, deck, contact_pairs=[(0, 1)], load_case=SmallStep(increment=(0.1, 2.0, 1e-5, 0.1), max_increments=3)
    )
    with pytest.raises(CalculixError, match=r"(?s)CalculiX (failed|did not complete)"):
        run_calculix(deck, timeout=120)

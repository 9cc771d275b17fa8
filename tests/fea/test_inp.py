"""The lines of a deck: number format, id lists, element records, springs, the one *STEP frame."""

from __future__ import annotations

import math

import pytest

from knitcad.errors import ParameterError
from knitcad.fea.inp import NodePrint, boundary_line, element_lines, fmt, id_lines, spring_lines, step_lines


@pytest.mark.parametrize(
    ("x", "text"),
    [(0.0, "0."), (1, "1."), (-2.5, "-2.5"), (5e-05, "5.e-05"), (1e-7, "1.e-07"), (0.1 + 0.2, "0.3"), (1234567.0, "1234567.")],
)  # fmt: skip
def test_every_number_has_a_decimal_point(x, text):
    """ccx 2.20 misreads "5e-05" in a *SPRING line; "5.e-05" reads."""
    assert fmt(x) == text
    assert float(fmt(x)) == pytest.approx(x, rel=1e-10)


def test_non_finite_numbers_are_refused():
    with pytest.raises(ParameterError, match="non-finite"):
        fmt(math.nan)


def test_ids_sixteen_a_line_and_long_records_continued():
    assert id_lines(range(1, 18)) == [", ".join(str(i) for i in range(1, 17)), "17"]
    assert element_lines(7, [[1, 2, 3, 4]]) == ["7, 1, 2, 3, 4"]
    twenty = element_lines(1, [list(range(1, 21))])
    assert twenty == ["1, " + ", ".join(map(str, range(1, 16))) + ",", "16, 17, 18, 19, 20"]


def test_springs_in_each_direction():
    lines, nxt = spring_lines([0, 4], 11, 5e-5)
    assert nxt == 17
    assert lines[1:5] == [
        "*ELEMENT, TYPE=SPRING1, ELSET=STAB_SPRING_1",
        "11, 1",
        "12, 5",
        "*SPRING, ELSET=STAB_SPRING_1",
    ]
    assert lines[5:7] == ["1", "5.e-05"] and lines[-4:] == ["16, 5", "*SPRING, ELSET=STAB_SPRING_3", "3", "5.e-05"]


def test_the_step_frame():
    lines = step_lines(
        nlgeom=True,
        max_increments=50,
        increment=(0.1, 1.0, 1e-5, 0.2),
        boundary=[boundary_line("FIX", 1, 3), boundary_line("MOVE", 2, 2, 0.25)],
        prints=[NodePrint("REF", "U", totals=False), NodePrint("MOVE")],
        node_file="U",
    )
    assert lines == [
        "*STEP, NLGEOM, INC=50", "*STATIC", "0.1, 1., 1.e-05, 0.2", "*BOUNDARY", "FIX, 1, 3", "MOVE, 2, 2, 0.25",
        "*NODE PRINT, NSET=REF", "U", "*NODE PRINT, NSET=MOVE, TOTALS=ONLY", "RF", "*NODE FILE", "U", "*END STEP",
    ]  # fmt: skip
    plain = step_lines(
        nlgeom=False, max_increments=None, increment=None, boundary=[], prints=[], node_file=None,
        element_file="S", cloads=["3, 2, 0.5"],
    )  # fmt: skip
    assert plain == ["*STEP", "*STATIC", "*BOUNDARY", "*CLOAD", "3, 2, 0.5", "*EL FILE", "S", "*END STEP"]

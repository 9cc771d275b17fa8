"""Test cases several test modules share: the paper's parameters varied as the paper varies them."""

from __future__ import annotations

from knitcad.knit.assembly import FabricCentrelines, UnitCellSet, assemble
from knitcad.knit.pattern import Pattern, resolve_pattern
from knitcad.params import FabricParams

#: The paper's parameters (W 21.2, C 12.8, R 0.75).
BASE = FabricParams()
#: The paper's figures 5-7: yarn radius +25 %, course spacing +25 %, wale spacing -25 %.
PARAM_SETS = {
    "default": BASE,
    "R+25%": BASE.scaled(yarn_radius=BASE.yarn_radius * 1.25),
    "C+25%": BASE.scaled(course_spacing=BASE.course_spacing * 1.25),
    "W-25%": BASE.scaled(wale_spacing=BASE.wale_spacing * 0.75),
}


def assemble_spec(spec: str, cells: UnitCellSet) -> tuple[Pattern, FabricCentrelines]:
    """The pattern of ``spec`` (a literal or preset) and its fabric assembled from ``cells``."""
    pat = resolve_pattern(spec)
    return pat, assemble(pat, cells)

"""The settings of the hexahedral mesh: element type, elements around, spacing along the yarn (no numpy)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError
from .element_types import HEX_ELEMENT_TYPES, check_around

__all__ = ["HexSettings"]


@dataclass(frozen=True)
class HexSettings:
    """How a yarn is extruded into hexahedra (:func:`knitcad.fea.extrude.extrude_yarn`).

    Attributes
    ----------
    element_type : str
        One of :data:`HEX_ELEMENT_TYPES` (default C3D20R: see the README's mesh section).
    around : int
        Element edges on the circle (multiple of 4, >= 8; default 8).
    element_size : float, optional
        Target station spacing along the yarn in mm (default 2R for 20-node
        elements, R for 8-node ones).
    layers : int, optional
        Rings of the O-grid (default chosen by :func:`~knitcad.fea.section.section_layout`: 1 up to 16 around).
    max_sag : float, optional
        Bound on the deviation of an outer element edge from the true arc along
        the yarn, mm. Default: the section's own deviation from the circle
        (:meth:`section_sag`), so the surface is no coarser along the yarn than
        around it; ``math.inf`` gives uniform spacing.
    grading : float
        Largest change of the spacing per unit arc length.
    samples : int
        Dense samples per Bezier segment for arc length, curvature and frame.
    """

    element_type: str = "C3D20R"
    around: int = 8
    element_size: float | None = None
    layers: int | None = None
    max_sag: float | None = None
    grading: float = 0.25
    samples: int = 64

    def __post_init__(self) -> None:
        if self.element_type not in HEX_ELEMENT_TYPES:
            raise ParameterError(
                f"element type must be one of {', '.join(HEX_ELEMENT_TYPES)} for hexahedra, got {self.element_type!r}"
            )
        check_around(self.around)
        for name in ("element_size", "max_sag"):
            v = getattr(self, name)
            if v is not None and not (v > 0 and (math.isfinite(v) or name == "max_sag")):
                raise ParameterError(f"{name} must be a positive number, got {v!r}")
        if not (math.isfinite(self.grading) and self.grading > 0):
            raise ParameterError(f"grading must be positive, got {self.grading!r}")

    @property
    def order(self) -> int:
        """1 for 8-node elements, 2 for 20-node ones."""
        return 2 if HEX_ELEMENT_TYPES[self.element_type] == 20 else 1

    def section_sag(self, radius: float) -> float:
        """Largest distance (mm) of the discrete section boundary from the circle of radius ``radius``.

        Linear edges: the chord sag R (1 - cos(pi / N)); quadratic edges
        through the arc midpoint: h^4 k^3 / 512 with h = 2 pi R / N, k = 1 / R.
        """
        n = self.around
        if self.order == 1:
            return float(radius) * (1.0 - math.cos(math.pi / n))
        return float(radius) * (2.0 * math.pi / n) ** 4 / 512.0

    def sag_bound(self, radius: float) -> float:
        """The along-yarn deviation bound in use (mm): ``max_sag`` or :meth:`section_sag`."""
        return self.max_sag if self.max_sag is not None else self.section_sag(radius)

    def spacing(self, radius: float) -> float:
        """The target station spacing for yarn radius ``radius``."""
        if self.element_size is not None:
            return float(self.element_size)
        return (2.0 if self.order == 2 else 1.0) * float(radius)

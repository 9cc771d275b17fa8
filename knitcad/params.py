"""Fabric parameters and the tolerances the model is held to.

Pure Python: imports nothing heavier than the standard library.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields

from .errors import ParameterError

#: Peirce's plain-knit loop length coefficient, l = 2C + W + PEIRCE_K * d.
PEIRCE_K = 5.94
#: Smallest loop length per yarn diameter of any knit loop (jamming):
#: Chamberlain 16.67, Hepworth & Leaf 16.75.
JAMMING_L_OVER_D = 16.7
#: Peirce's jammed plain knit has wale spacing W = 4 d: the head of a loop must
#: hold the two legs of the loop above side by side plus its own two flanks.
JAMMED_W_OVER_D = 4.0


@dataclass(frozen=True)
class FabricParams:
    """Stitch dimensions in model units (millimetres in STEP/IGES).

    Defaults are the paper's: W = 21.2, C = 12.8, R = 0.75.

    Attributes
    ----------
    wale_spacing : float
        Distance W between neighbouring stitch columns (along X).
    course_spacing : float
        Distance C between neighbouring courses (along Y).
    yarn_radius : float
        Radius R of the yarn's circular cross-section.
    contact_gap : float
        Target surface gap where two yarns touch: the centreline distance at a
        contact is ``2 R + contact_gap``. The default 0.005 mm (0.7 % of the
        default radius) is far below any FEA element size, yet positive, so
        two touching B-rep tubes share no volume and a boolean common between
        them is empty rather than a numerically fragile tangency. The FEA deck
        closes it at the start (``ADJUST``, see :mod:`knitcad.fea.contact`).

    Raises
    ------
    ParameterError
        A value is not a finite number, not positive, or the three lengths
        admit no knit loop (2R >= C, W <= 4d, gap > 0.1 R).
    """

    wale_spacing: float = 21.2
    course_spacing: float = 12.8
    yarn_radius: float = 0.75
    contact_gap: float = 0.005

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            # numbers.Real admits numpy scalars; bool is an int but never a length.
            if isinstance(value, bool) or not isinstance(value, numbers.Real):
                raise ParameterError(f"{f.name} must be a number, got {value!r}")
            if not math.isfinite(value):
                raise ParameterError(f"{f.name} must be finite, got {value!r}")
            object.__setattr__(self, f.name, float(value))
        for name in ("wale_spacing", "course_spacing", "yarn_radius"):
            if getattr(self, name) <= 0.0:
                raise ParameterError(f"{name} must be positive, got {getattr(self, name):g}")
        if self.contact_gap < 0.0:
            raise ParameterError(f"contact_gap must be zero or positive, got {self.contact_gap:g}")
        d = self.diameter
        if self.contact_gap > 0.1 * self.yarn_radius:
            raise ParameterError(
                f"contact_gap {self.contact_gap:g} is not a contact: it must be at most "
                f"0.1 * yarn_radius = {0.1 * self.yarn_radius:g}"
            )
        if d >= self.course_spacing:
            raise ParameterError(
                f"yarn_radius {self.yarn_radius:g} is too large for course_spacing "
                f"{self.course_spacing:g}: the yarn diameter 2R = {d:g} must be smaller "
                f"than the course spacing (consecutive courses could not pass)"
            )
        if self.wale_spacing <= JAMMED_W_OVER_D * d:
            raise ParameterError(
                f"wale_spacing {self.wale_spacing:g} is too small for yarn_radius "
                f"{self.yarn_radius:g}: it must exceed {JAMMED_W_OVER_D:g} yarn diameters "
                f"= {JAMMED_W_OVER_D * d:g} (Peirce's jammed plain knit, W = 4d)"
            )

    @property
    def diameter(self) -> float:
        """Yarn diameter d = 2R."""
        return 2.0 * self.yarn_radius

    @property
    def contact_distance(self) -> float:
        """Centreline distance at a designed contact, 2R + gap."""
        return 2.0 * self.yarn_radius + self.contact_gap

    @property
    def peirce_loop_length(self) -> float:
        """Peirce's plain-knit loop length l = 2C + W + 5.94 d."""
        return 2.0 * self.course_spacing + self.wale_spacing + PEIRCE_K * self.diameter

    def scaled(self, **changes: float) -> FabricParams:
        """Return a copy with some fields replaced (validated again).

        Parameters
        ----------
        **changes : float
            New values by field name, e.g. ``yarn_radius=0.9``.

        Returns
        -------
        FabricParams
            The new parameters.
        """
        values = self.as_dict()
        unknown = sorted(set(changes) - set(values))
        if unknown:
            raise ParameterError(f"unknown fabric parameter {unknown[0]!r}; known: {', '.join(values)}")
        values.update(changes)
        return FabricParams(**values)

    def as_dict(self) -> dict[str, float]:
        """Return the fields as a plain dict (the ``parameters`` of every JSON file)."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass(frozen=True)
class Tolerances:
    """Acceptance tolerances, each relative to the quantity named.

    Attributes
    ----------
    interpenetration : float
        Allowed centreline distance below 2R, as a fraction of R (1e-3 R).
    contact : float
        Allowed deviation of a designed contact's centreline distance from
        2R + gap, as a fraction of R (0.01 R).
    min_curvature_radius : float
        Smallest allowed radius of curvature of a centreline, in units of R.
        Above 1 R the swept tube cannot fold onto itself; 1.2 R leaves margin
        for the sweep's own approximation.
    length : float
        Allowed relative deviation of each spline's length from its target.
    solid_volume, solid_area : float
        Relative deviation of a swept solid's volume from pi R^2 L and of its
        area from 2 pi R L + 2 pi R^2.
    common_volume : float
        Largest boolean common volume between two yarn pieces, relative to
        the smaller piece's volume.
    overlap_depth : float
        Largest depth of a boolean common between two yarn pieces (its extent
        along the contact normal), as a fraction of R (1e-3 R, the clearance
        the centrelines are held to). The volume alone says too little: an
        overlap 1e-3 R deep has a relative common volume near 1e-8.
    roundtrip_volume : float
        Relative volume change allowed when a solid is written and read back.
    tube_surface : float
        Largest deviation of the written tube surface (cubic NURBS) from the
        exact tube (the circle swept with the rotation-minimizing frame), as a
        fraction of R. 4e-4 R is 0.4 of the overlap depth the check allows
        (``overlap_depth``), so a deviation alone can never fail it, and 6 %
        of the default contact gap per surface (3e-4 mm of 0.005 mm); the
        solid's volume then matches pi R^2 L to about 6e-5. The interference
        certificate keeps it in its clearance 2 (R + tol). Each tenfold
        tightening costs about 1.8 times the spans, and so the file size
        (jersey 16 x 16: 21 MB of STEP at 4e-4 R, 25 MB at 1e-4 R).
    tessellation : float
        Chordal deflection of the triangle meshes written as glb, as a
        fraction of R: the distance BRepMesh lets a triangle stray from the
        solid's surface. A mesh's volume is then within 2 d / R (10 %) of the
        solid's: the paper's 4 x 4 at 0.05 R is 130 000 triangles, 2.7 %
        short; at 0.02 R 293 000 triangles and 2.5 times the time, 1.0 % short.
    """

    interpenetration: float = 1e-3
    contact: float = 1e-2
    min_curvature_radius: float = 1.2
    length: float = 0.05
    solid_volume: float = 2e-3
    solid_area: float = 2e-3
    common_volume: float = 1e-6
    overlap_depth: float = 1e-3
    roundtrip_volume: float = 1e-6
    tube_surface: float = 4e-4
    tessellation: float = 0.05


DEFAULT_TOLERANCES = Tolerances()

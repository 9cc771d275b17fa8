"""The yarn as an elastic rod: E, nu -> the section's stiffnesses and the contact modulus.

Pure Python. The yarn is the isotropic material of ``knitcad mesh``
(``--youngs-modulus``, ``--poisson-ratio``), its section a circle of radius R.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError

#: The defaults of ``knitcad mesh`` (:class:`knitcad.fea.materials.Material`), MPa and dimensionless.
DEFAULT_YOUNGS_MODULUS = 1000.0
DEFAULT_POISSON_RATIO = 0.35


@dataclass(frozen=True)
class RodMaterial:
    """The yarn's material and section.

    Attributes
    ----------
    youngs_modulus : float
        E, MPa (N/mm^2), > 0.
    poisson_ratio : float
        nu, in (-1, 0.5).
    radius : float
        R, mm.
    """

    youngs_modulus: float = DEFAULT_YOUNGS_MODULUS
    poisson_ratio: float = DEFAULT_POISSON_RATIO
    radius: float = 0.75

    def __post_init__(self) -> None:
        E, nu, R = self.youngs_modulus, self.poisson_ratio, self.radius
        if not (isinstance(E, (int, float)) and math.isfinite(E) and E > 0):
            raise ParameterError(f"youngs_modulus must be a positive number (MPa), got {E!r}")
        if not (isinstance(nu, (int, float)) and math.isfinite(nu) and -1.0 < nu < 0.5):
            raise ParameterError(f"poisson_ratio must be in (-1, 0.5), got {nu!r}")
        if not (isinstance(R, (int, float)) and math.isfinite(R) and R > 0):
            raise ParameterError(f"radius must be a positive number (mm), got {R!r}")

    @property
    def area(self) -> float:
        """A = pi R^2, mm^2."""
        return math.pi * self.radius**2

    @property
    def stretching(self) -> float:
        """E A, N."""
        return self.youngs_modulus * self.area

    @property
    def bending(self) -> float:
        """E I = E pi R^4 / 4, N mm^2."""
        return self.youngs_modulus * math.pi * self.radius**4 / 4.0

    @property
    def torsion(self) -> float:
        """G J = E I / (1 + nu), N mm^2: reported, not modelled (see :mod:`knitcad.rod.energy`)."""
        return self.bending / (1.0 + self.poisson_ratio)

    @property
    def contact_modulus(self) -> float:
        """E* = E / (2 (1 - nu^2)), MPa: Hertz's modulus of two bodies of this material."""
        return self.youngs_modulus / (2.0 * (1.0 - self.poisson_ratio**2))

    def as_dict(self) -> dict[str, float]:
        """The material and the derived stiffnesses, for report.json."""
        return {
            "youngs_modulus_MPa": self.youngs_modulus,
            "poisson_ratio": self.poisson_ratio,
            "radius_mm": self.radius,
            "EA_N": self.stretching,
            "EI_N_mm2": self.bending,
            "GJ_N_mm2_not_modelled": self.torsion,
            "contact_modulus_MPa": self.contact_modulus,
        }

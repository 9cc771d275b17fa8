"""The yarn's material: isotropic or transversely isotropic linear elasticity (mm, N, MPa), and its deck cards.

No numpy: :class:`~knitcad.fea.options.MeshOptions` holds one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import ParameterError
from .inp import fmt

__all__ = ["Material", "TransverselyIsotropic", "YarnMaterial", "material_lines"]


@dataclass(frozen=True)
class Material:
    """Isotropic linear-elastic yarn material (mm, N, MPa).

    Default: a homogenised polymer (polyester / nylon) yarn, E = 1000 MPa,
    nu = 0.35. A yarn is a bundle of fibres, far softer in bending and
    transverse compression than solid polymer (E_fibre ~ 3..10 GPa); 1 GPa is a
    common isotropic stand-in for yarn-level FEA. Replace it for real studies.
    """

    name: str = "YARN"
    youngs_modulus: float = 1000.0
    poisson_ratio: float = 0.35
    density: float | None = None  # tonne/mm^3 if given (e.g. 1.38e-9 for PET)

    def __post_init__(self) -> None:
        if not (self.youngs_modulus > 0 and math.isfinite(self.youngs_modulus)):
            raise ParameterError(f"youngs_modulus must be positive, got {self.youngs_modulus!r}")
        if not (-1.0 < self.poisson_ratio < 0.5):
            raise ParameterError(f"poisson_ratio must be in (-1, 0.5), got {self.poisson_ratio!r}")


@dataclass(frozen=True)
class TransverselyIsotropic:
    """Transversely isotropic linear-elastic yarn (mm, N, MPa), axis 1 along the yarn.

    Written as ``*ELASTIC, TYPE=ENGINEERING CONSTANTS`` with E1 = ``axial_modulus``,
    E2 = E3 = ``transverse_modulus``, nu12 = nu13 = ``axial_poisson``, nu23 =
    ``transverse_poisson``, G12 = G13 = ``shear_modulus`` and G23 = E2 / (2 (1 + nu23))
    (isotropy in the cross-section), with an ``*ORIENTATION`` that follows each
    element's yarn frame. Only hexahedral meshes carry that frame.

    Defaults: a fibre bundle ten times stiffer along the yarn than across
    (E1 = 1000, E2 = 100 MPa, G12 = 50 MPa, nu12 = 0.35, nu23 = 0.4); replace
    them with measured values.
    """

    name: str = "YARN"
    axial_modulus: float = 1000.0
    transverse_modulus: float = 100.0
    shear_modulus: float = 50.0
    axial_poisson: float = 0.35
    transverse_poisson: float = 0.4
    density: float | None = None

    def __post_init__(self) -> None:
        for label in ("axial_modulus", "transverse_modulus", "shear_modulus"):
            v = getattr(self, label)
            if not (math.isfinite(v) and v > 0):
                raise ParameterError(f"{label.replace('_', ' ')} must be a positive number, got {v!r}")
        if not (-1.0 < self.transverse_poisson < 1.0):
            raise ParameterError(f"transverse Poisson ratio must be in (-1, 1), got {self.transverse_poisson!r}")
        e1, e2, n12, n23 = self.axial_modulus, self.transverse_modulus, self.axial_poisson, self.transverse_poisson
        # Positive-definite compliance: |nu12| < sqrt(E1 / E2) and 1 - nu23 - 2 nu21 nu12 > 0.
        if not (math.isfinite(n12) and abs(n12) < math.sqrt(e1 / e2) and 1 - n23 - 2 * n12 * n12 * e2 / e1 > 0):
            raise ParameterError(
                f"axial Poisson ratio {n12!r} makes the material unstable with E1 = {e1:g}, E2 = {e2:g}, "
                f"nu23 = {n23:g}: need 1 - nu23 - 2 nu12^2 E2 / E1 > 0"
            )

    @property
    def transverse_shear_modulus(self) -> float:
        """G23 = E2 / (2 (1 + nu23))."""
        return self.transverse_modulus / (2.0 * (1.0 + self.transverse_poisson))

    @property
    def youngs_modulus(self) -> float:
        """The axial modulus (what contact and spring stiffness defaults scale with)."""
        return self.axial_modulus


#: Either yarn material.
YarnMaterial = Material | TransverselyIsotropic


def material_lines(material: Material | TransverselyIsotropic) -> list[str]:
    """``*MATERIAL`` with its ``*ELASTIC`` (and ``*DENSITY``) cards."""
    lines = [f"*MATERIAL, NAME={material.name}"]
    if isinstance(material, TransverselyIsotropic):
        e1, e2, n12, n23 = (
            material.axial_modulus,
            material.transverse_modulus,
            material.axial_poisson,
            material.transverse_poisson,
        )
        g12 = material.shear_modulus
        lines += [
            "*ELASTIC, TYPE=ENGINEERING CONSTANTS",
            ", ".join(fmt(v) for v in (e1, e2, e2, n12, n12, n23, g12, g12)),
            fmt(material.transverse_shear_modulus),
        ]
    else:
        lines += ["*ELASTIC", f"{fmt(material.youngs_modulus)}, {fmt(material.poisson_ratio)}"]
    if material.density is not None:
        lines += ["*DENSITY", fmt(material.density)]
    return lines

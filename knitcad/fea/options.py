"""Every choice of the mesh stage in one value: :class:`MeshOptions` (light: no numpy, gmsh or meshio).

The command line (``knitcad mesh``), the API (:meth:`knitcad.api.FabricModel.mesh`)
and studies (``[outputs.mesh]``) build the same :class:`MeshOptions`; a bad
value raises :class:`~knitcad.errors.ParameterError` on construction (exit 2
from the CLI).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from numbers import Integral

from ..errors import ParameterError
from ..loads import FE_LOADS, LoadName
from .element_types import HEX_ELEMENT_TYPES, TET_ELEMENT_TYPES, check_around
from .hexsettings import HexSettings
from .materials import Material, TransverselyIsotropic

__all__ = ["ELEMENT_FAMILIES", "MeshOptions"]

#: The mesh families: swept hexahedra, gmsh tetrahedra.
ELEMENT_FAMILIES = ("hex", "tet")


def _positive(name: str, value: object) -> None:
    if value is not None and not (
        isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
    ):
        raise ParameterError(f"{name} must be a positive number, got {value!r}")


@dataclass(frozen=True)
class MeshOptions:
    """Every choice of the mesh stage (defaults are the measured ones, see the README's mesh section).

    Attributes
    ----------
    elements : str
        ``"hex"`` (swept hexahedra, default) or ``"tet"`` (gmsh tetrahedra of the STEP solids).
    element_type : str, optional
        ABAQUS type within the family: C3D20R (default), C3D20, C3D8I, C3D8, C3D8R;
        C3D4 or C3D10 for tets (default from ``order``).
    order : int
        Tetrahedra only: 1 = C3D4, 2 = C3D10.
    around : int
        Hexahedra: element edges on the circle (multiple of 4, >= 8; default 8).
    element_size : float, optional
        Hexahedra: station spacing (default 2R for C3D20/C3D20R, R for 8-node);
        tetrahedra: maximum size (default R / 2). mm.
    load : LoadName, optional
        ``small``, ``tension-course``, ``tension-wale`` or ``none``; a periodic
        cell: ``strain-xx``, ``strain-yy``, ``strain-xy`` (or ``none``). None
        (default): ``small``, or ``strain-xx`` for a periodic cell
        (:func:`knitcad.loads.default_load`). A string is taken as its name.
    strain : float
        Tension tests and periodic cells: nominal (macroscopic) strain at the end of the step (default 0.01).
    friction : float
        Coulomb coefficient (default 0.2; 0 = frictionless).
    material : Material or TransverselyIsotropic
        Yarn material (default isotropic E = 1000 MPa, nu = 0.35; None is taken as the default).
    contact_stiffness : float, optional
        Penalty slope, MPa/mm (default 7.5 E / R: 1e4 for the paper's yarn).
    displacement : float, optional
        ``small``: pull of the top course (default R / 4), mm.
    increment : (4,) float, optional
        Tension tests and periodic cells: ``*STATIC`` initial, period, minimum,
        maximum (default: the load case's own,
        :meth:`~knitcad.fea.loadcases.tension.TensionStep.default_increment`).
    run_ccx : bool
        Run CalculiX on the deck.
    ccx_timeout : float
        Seconds CalculiX may run (the curve up to there is kept).
    threads : int
        CalculiX threads.
    step_path : path, optional
        Tetrahedra: an existing STEP file of these solids (default: the
        model writes ``fabric.step`` into the output folder).
    """

    elements: str = "hex"
    element_type: str | None = None
    order: int = 1
    around: int = 8
    element_size: float | None = None
    load: LoadName | None = None
    strain: float = 0.01
    friction: float = 0.2
    material: Material | TransverselyIsotropic = field(default_factory=Material)
    contact_stiffness: float | None = None
    displacement: float | None = None
    increment: tuple[float, float, float, float] | None = None
    run_ccx: bool = False
    ccx_timeout: float = 600.0
    threads: int = 2
    step_path: str | os.PathLike[str] | None = None

    def __post_init__(self) -> None:
        if self.elements not in ELEMENT_FAMILIES:
            raise ParameterError(f"elements must be 'hex' or 'tet', got {self.elements!r}")
        if self.load is not None and not isinstance(self.load, LoadName):
            try:
                object.__setattr__(self, "load", LoadName(self.load))
            except ValueError:
                pass
        if self.load is not None and self.load not in FE_LOADS:
            given = self.load.value if isinstance(self.load, LoadName) else self.load
            raise ParameterError(f"load must be one of {', '.join(n.value for n in FE_LOADS)}, got {given!r}")
        if self.order not in (1, 2) or isinstance(self.order, bool):
            raise ParameterError(f"order must be 1 or 2, got {self.order!r}")
        et = self.element_type.upper() if self.element_type else None
        if self.elements == "hex":
            if self.order != 1:
                raise ParameterError(
                    "--order applies to tetrahedra (--elements tet); hexahedra take --element-type "
                    "(C3D20R is quadratic)"
                )
            if et is not None and et not in HEX_ELEMENT_TYPES:
                raise ParameterError(
                    f"element type {self.element_type} is not a hexahedron; use one of {', '.join(HEX_ELEMENT_TYPES)} "
                    "or --elements tet"
                )
        else:
            if et is not None and et not in TET_ELEMENT_TYPES:
                raise ParameterError(
                    f"element type {self.element_type} is not a tetrahedron; use C3D4 or C3D10 or --elements hex"
                )
            if et is not None and self.order != 1 and TET_ELEMENT_TYPES[et] != self.order:
                raise ParameterError(f"element type {et} contradicts order {self.order}")
        object.__setattr__(self, "element_type", et)
        check_around(self.around)
        _positive("element size", self.element_size)
        _positive("strain", self.strain)
        _positive("contact stiffness", self.contact_stiffness)
        _positive("displacement", self.displacement)
        _positive("CalculiX timeout", self.ccx_timeout)
        if not self.strain < 1.0:
            raise ParameterError(f"strain is a fraction (0.05 = 5 %), must be below 1, got {self.strain!r}")
        if not (isinstance(self.friction, (int, float)) and math.isfinite(self.friction) and self.friction >= 0):
            raise ParameterError(f"friction must be a number >= 0, got {self.friction!r}")
        if self.material is None:
            object.__setattr__(self, "material", Material())
        if not isinstance(self.material, (Material, TransverselyIsotropic)):
            raise ParameterError(f"material must be a Material or TransverselyIsotropic, got {self.material!r}")
        if self.increment is not None:
            inc = tuple(self.increment)
            if len(inc) != 4 or not all(
                isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0 for v in inc
            ):
                raise ParameterError(
                    f"increment must be 4 positive numbers (initial, period, minimum, maximum), got {self.increment!r}"
                )
            object.__setattr__(self, "increment", tuple(float(v) for v in inc))
        if isinstance(self.threads, bool) or not isinstance(self.threads, Integral) or self.threads < 1:
            raise ParameterError(f"threads must be a positive integer, got {self.threads!r}")
        if self.load is not None and self.load.periodic and self.elements != "hex":
            raise ParameterError("a periodic cell is meshed with hexahedra only (--elements hex)")
        if self.run_ccx and self.load is LoadName.NONE:
            raise ParameterError("--run-ccx with --load none: the deck has no step, so there is nothing to solve")
        if isinstance(self.material, TransverselyIsotropic) and self.elements != "hex":
            raise ParameterError("a transversely isotropic material needs --elements hex (the yarn frame)")

    @property
    def resolved_element_type(self) -> str:
        """The ABAQUS element type written."""
        if self.element_type:
            return self.element_type
        if self.elements == "hex":
            return "C3D20R"
        return "C3D10" if self.order == 2 else "C3D4"

    def hex_settings(self) -> HexSettings:
        """The hexahedral mesh's settings."""
        return HexSettings(element_type=self.resolved_element_type, around=self.around, element_size=self.element_size)

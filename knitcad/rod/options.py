"""Every choice of a stretch in one value: :class:`StretchOptions` (light: the standard library and :mod:`knitcad.loads`).

The command line (``knitcad stretch``), the API (:meth:`knitcad.api.FabricModel.stretch`)
and studies (``[outputs.stretch]``) build the same :class:`StretchOptions`; a
bad value raises :class:`~knitcad.errors.ParameterError` on construction (exit 2
from the CLI), naming the option.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Integral, Real

from ..errors import ParameterError
from ..loads import LoadName
from ..params import FabricParams
from .material import RodMaterial

__all__ = [
    "DEFAULT_REFINE",
    "DEFAULT_STEPS",
    "EDGE_LOADS",
    "PERIODIC_LOADS",
    "REFERENCES",
    "ROD_LOADS",
    "ForceTolerance",
    "StretchOptions",
    "loop_length_params",
]

#: The loads of a periodic cell (``--periodic``), as ``knitcad mesh`` names them, and ``free`` (at rest).
PERIODIC_LOADS: tuple[LoadName, ...] = (LoadName.FREE, LoadName.STRAIN_XX, LoadName.STRAIN_YY, LoadName.STRAIN_XY)
#: The loads of a fabric with free edges: the tension tests of ``knitcad mesh`` (its grips).
EDGE_LOADS: tuple[LoadName, ...] = (LoadName.TENSION_COURSE, LoadName.TENSION_WALE)
#: Every load the rod model takes (``small`` and ``none`` are the FE deck's alone).
ROD_LOADS: tuple[LoadName, ...] = PERIODIC_LOADS + EDGE_LOADS
#: The yarn's natural shape.
REFERENCES = ("straight", "as-built")
#: Steps from 0 to S when none is given.
DEFAULT_STEPS = 50
#: Refinement of the control polygon for a naturally straight yarn: 64 control points a stitch.
#: Jersey 1 x 1, strain-yy, N at 20 % (docs/mechanics.md, Discretization): 16 -> 32 a stitch
#: changes it by 28 %, 32 -> 64 by 4.4 %, 64 -> 128 by 1.1 % (the target: < 2 %).
DEFAULT_REFINE = 4


@dataclass(frozen=True)
class ForceTolerance:
    """When an equilibrium is reached.

    Attributes
    ----------
    relative : float
        Largest free force over the state's typical force.
    absolute : float
        Floor, N (a state with no force at all, the as-built cell at rest).
    max_iterations : int
        Newton iterations allowed.
    """

    relative: float = 1e-7
    absolute: float = 1e-9
    max_iterations: int = 200

    def limit(self, typical: float) -> float:
        """The largest force accepted, N, for a state whose typical force is ``typical``."""
        return self.relative * typical + self.absolute


def _number(value: object) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(float(value))


@dataclass(frozen=True)
class StretchOptions:
    """Every choice of a stretch (validated on construction; the fields are ``knitcad stretch``'s long options).

    Attributes
    ----------
    load : LoadName
        A periodic cell: ``free``, ``strain-xx``, ``strain-yy``, ``strain-xy``; a fabric with free
        edges: ``tension-course``, ``tension-wale`` (a string is taken as its name).
    strain : float or None
        S, the nominal strain to reach (required except for ``free``), > 0.
    steps : int
        Equal steps from 0 to S.
    reference : str or None
        The yarn's natural shape, ``straight`` or ``as-built``; None (default): ``straight`` for a
        periodic cell, ``as-built`` for a fabric with free edges (the only one it takes: a
        frictionless, naturally straight yarn with free ends has no rest state, its edge loops
        unravel; docs/mechanics.md). Resolved on construction.
    youngs_modulus, poisson_ratio : float
        The yarn's material (MPa; as ``knitcad mesh``).
    save_at : tuple of float
        Strains whose states are kept besides the last, in (0, S].
    refine : int or None
        Control points per stitch over the built 16 (1 = the built polygon); None (default):
        :data:`DEFAULT_REFINE` for the straight reference (the convergence check needs it, see
        docs/mechanics.md), 1 for ``as-built`` (the built polygon itself, as the FE mesh is).
    loop_length : float or None
        Yarn length per stitch of the rest state, mm (``--loop-length``): the yarn's natural
        length is set so that the relaxed periodic cell has it (straight reference only). None:
        the built cell's yarn length.
    tolerance : ForceTolerance
        The equilibrium test.
    """

    load: LoadName | str = LoadName.STRAIN_XX
    strain: float | None = None
    steps: int = DEFAULT_STEPS
    reference: str | None = None
    youngs_modulus: float = 1000.0
    poisson_ratio: float = 0.35
    save_at: tuple[float, ...] = ()
    refine: int | None = None
    loop_length: float | None = None
    tolerance: ForceTolerance = field(default_factory=ForceTolerance)

    def __post_init__(self) -> None:
        try:
            load = LoadName(self.load)
        except ValueError:
            load = None
        if load is None or load not in ROD_LOADS:
            extra = ""
            if load is not None:
                extra = f" ({load.value!r} is the FE deck's alone: knitcad mesh --load {load.value})"
            raise ParameterError(
                f"load must be one of {', '.join(n.value for n in ROD_LOADS)}, got {self.load!r}{extra}"
            )
        object.__setattr__(self, "load", load)
        edges = load in EDGE_LOADS
        reference = self.reference
        if reference is None:
            reference = "as-built" if edges else "straight"
        if reference not in REFERENCES:
            raise ParameterError(f"reference must be one of {', '.join(REFERENCES)}, got {self.reference!r}")
        if edges and reference == "straight":
            raise ParameterError(
                f"reference straight with load {load.value}: a fabric with free edges has no rest state with a "
                "naturally straight, frictionless yarn (its edge loops unravel); use reference as-built (the "
                "built fabric stress-free, as the FE deck) or a periodic cell"
            )
        object.__setattr__(self, "reference", reference)
        s = self.strain
        if load is LoadName.FREE:
            if s is not None:
                raise ParameterError("load free prescribes no strain: drop the strain")
        elif s is None:
            raise ParameterError(f"load {load.value} needs a strain S > 0")
        elif not (_number(s) and s > 0):
            raise ParameterError(f"strain must be a positive number, got {s!r}")
        if isinstance(self.steps, bool) or not isinstance(self.steps, Integral) or self.steps < 1:
            raise ParameterError(f"steps must be a positive integer, got {self.steps!r}")
        if self.refine is not None and (
            isinstance(self.refine, bool) or not isinstance(self.refine, Integral) or self.refine < 1
        ):
            raise ParameterError(f"refine must be a positive integer, got {self.refine!r}")
        save_at = tuple(self.save_at)
        for v in save_at:
            if not (_number(v) and 0 < v <= (s or 0.0)):
                raise ParameterError(f"save-at strain {v!r} must lie in (0, S = {s}]")
        object.__setattr__(self, "save_at", tuple(float(v) for v in save_at))
        L = self.loop_length
        if L is not None:
            if not (_number(L) and L > 0):
                raise ParameterError(f"loop length must be a positive number (mm per stitch), got {L!r}")
            if edges:
                raise ParameterError(
                    "loop length sets the rest state of a periodic cell; a fabric with free edges keeps its built "
                    "yarn (give -W and -C)"
                )
            if reference != "straight":
                raise ParameterError(
                    "loop length sets the natural yarn length the relaxed cell takes (reference straight); with "
                    "reference as-built the built cell is the rest state: give -W and -C instead"
                )
        RodMaterial(self.youngs_modulus, self.poisson_ratio)

    @property
    def load_name(self) -> LoadName:
        """The load, as a :class:`~knitcad.loads.LoadName`."""
        return LoadName(self.load)

    @property
    def periodic(self) -> bool:
        """Whether the load needs a periodic cell."""
        return self.load_name.periodic

    @property
    def refinement(self) -> int:
        """The refinement used: ``refine``, or its default for the reference."""
        if self.refine is not None:
            return int(self.refine)
        return 1 if self.reference == "as-built" else DEFAULT_REFINE


#: Peirce's loop length l = 2 C + W + PEIRCE_D d, d = 2 R (his plain-knit geometry).
PEIRCE_D = 5.94


def loop_length_params(params: FabricParams, loop_length: float) -> FabricParams:
    """The built cell for a loop length: W and C scaled by one factor f so that Peirce's 2 f C + f W + 5.94 d = L.

    The start of ``--loop-length``: the relaxation then sets the natural yarn length so that the rest
    state's loop length is ``loop_length`` exactly (:func:`knitcad.rod.stretch.stretch`); the scale only
    brings the built cell near it. ``W`` and ``C`` of ``params`` give the aspect ratio.

    Raises
    ------
    ParameterError
        A loop length too short for the yarn (f <= 0) or a scaled cell the geometry refuses.
    """
    if not (_number(loop_length) and loop_length > 0):
        raise ParameterError(f"loop length must be a positive number (mm per stitch), got {loop_length!r}")
    d = 2.0 * params.yarn_radius
    f = (loop_length - PEIRCE_D * d) / (2.0 * params.course_spacing + params.wale_spacing)
    if not f > 0:
        raise ParameterError(
            f"loop length {loop_length:g} mm is too short for a yarn of radius {params.yarn_radius:g} mm "
            f"(Peirce's l = 2C + W + 5.94 d needs more than {PEIRCE_D * d:.4g} mm)"
        )
    from dataclasses import replace

    try:
        return replace(params, wale_spacing=f * params.wale_spacing, course_spacing=f * params.course_spacing)
    except ParameterError as exc:
        raise ParameterError(f"loop length {loop_length:g} mm: the scaled cell is refused: {exc}") from exc

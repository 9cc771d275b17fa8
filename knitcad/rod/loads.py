"""What each load of the rod model prescribes: the lattice of a periodic cell, or the grips of a fabric with edges.

The names and the periodic/free-edge rule are :mod:`knitcad.loads`' (one
list for the FE deck and the rod model); this module says what a load does
to the rod's unknowns. The lattice is P1 = (L1x, L1y, 0), P2 = (L2x, L2y, 0);
L1y is always 0 (it removes the rigid rotation about Z, as ``REF_X u2 = 0``
does in the FE deck). The grips are those of the FE tension tests
(:class:`knitcad.fea.loadcases.tension.TensionStep`).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError
from ..loads import LoadName
from .options import EDGE_LOADS, PERIODIC_LOADS, ROD_LOADS

__all__ = ["EDGE_LOADS", "FREE", "LATTICE", "PERIODIC_LOADS", "GripLoad", "LoadCase", "grip_load", "load_case"]

#: Lattice components, in the order of the unknown vector's tail.
LATTICE = ("L1x", "L1y", "L2x", "L2y")

#: The periodic cell at rest.
FREE = LoadName.FREE


@dataclass(frozen=True)
class LoadCase:
    """What a load prescribes on the lattice of a periodic cell.

    Attributes
    ----------
    name : LoadName
        ``free``, ``strain-xx``, ``strain-yy`` or ``strain-xy``.
    driven : str or None
        The lattice component the strain drives (None for ``free``).
    held : tuple of str
        Components held at their rest value besides L1y (strain-xy: the normal stretches).
    component : str
        The stress and strain component (``xx``, ``yy``, ``xy``; ``free``: ``-``).
    free_strains : tuple of str
        The macroscopic strains left free, as the curve's columns name them.
    """

    name: LoadName
    driven: str | None
    held: tuple[str, ...]
    component: str
    free_strains: tuple[str, ...]

    @property
    def free_components(self) -> tuple[str, ...]:
        """The lattice components the minimizer moves."""
        fixed = {"L1y", *self.held, *((self.driven,) if self.driven else ())}
        return tuple(c for c in LATTICE if c not in fixed)


@dataclass(frozen=True)
class GripLoad:
    """A tension test of a fabric with free edges between the FE deck's two grips.

    ``tension-course`` pulls along X: the control points of the outer half-columns
    (x < W / 2 and x > n W - W / 2 in the built fabric) are the grips, one fixed, the
    other moved by S n W_0 in +X, both held in Y and Z. ``tension-wale`` pulls along Y:
    the bottom course's control points below its mid-height are fixed, the top course's
    above its mid-height moved by S m C_0 in +Y and held in X and Z.

    Attributes
    ----------
    name : LoadName
        ``tension-course`` or ``tension-wale``.
    axis : int
        0 (X) or 1 (Y): the direction of the pull.
    component : str
        ``xx`` or ``yy``: the stress's component.
    lateral : str
        ``yy`` or ``xx``: the lateral strain the curve reports.
    """

    name: LoadName
    axis: int
    component: str
    lateral: str

    @property
    def free_strains(self) -> tuple[str, ...]:
        """The lateral strain, as the curve's column names it (``strain_yy`` for course tension)."""
        return (self.lateral,)


_CASES = {
    LoadName.FREE: LoadCase(LoadName.FREE, None, (), "-", ("xx", "yy", "xy")),
    LoadName.STRAIN_XX: LoadCase(LoadName.STRAIN_XX, "L1x", (), "xx", ("yy", "xy")),
    LoadName.STRAIN_YY: LoadCase(LoadName.STRAIN_YY, "L2y", (), "yy", ("xx", "xy")),
    LoadName.STRAIN_XY: LoadCase(LoadName.STRAIN_XY, "L2x", ("L1x", "L2y"), "xy", ()),
}
_GRIPS = {
    LoadName.TENSION_COURSE: GripLoad(LoadName.TENSION_COURSE, 0, "xx", "yy"),
    LoadName.TENSION_WALE: GripLoad(LoadName.TENSION_WALE, 1, "yy", "xx"),
}


def _name(name: LoadName | str) -> LoadName:
    try:
        load = LoadName(name)
    except ValueError:
        raise ParameterError(f"load must be one of {', '.join(n.value for n in ROD_LOADS)}, got {name!r}") from None
    if load not in ROD_LOADS:
        raise ParameterError(f"load must be one of {', '.join(n.value for n in ROD_LOADS)}, got {name!r}")
    return load


def load_case(name: LoadName | str) -> LoadCase:
    """Return the periodic cell's load case called ``name``.

    Raises
    ------
    ParameterError
        A free-edge load (which needs a fabric with edges: :func:`grip_load`) or an unknown name.
    """
    load = _name(name)
    if load in EDGE_LOADS:
        raise ParameterError(
            f"load {load.value!r} is a free-edge load; the periodic cell takes {', '.join(n.value for n in PERIODIC_LOADS)}"
        )
    return _CASES[load]


def grip_load(name: LoadName | str) -> GripLoad:
    """Return the free-edge tension test called ``name``.

    Raises
    ------
    ParameterError
        A periodic cell's load or an unknown name.
    """
    load = _name(name)
    if load not in EDGE_LOADS:
        raise ParameterError(
            f"load {load.value!r} is a periodic cell's load; a fabric with free edges takes "
            f"{', '.join(n.value for n in EDGE_LOADS)}"
        )
    return _GRIPS[load]

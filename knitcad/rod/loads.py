"""The periodic cell's load cases, by the names ``knitcad mesh`` uses, in one place.

The names are :class:`knitcad.loads.LoadName`'s (the one list of load names,
shared with ``knitcad mesh``); this module is the only one of the rod package
that names them. Each load says which lattice components it prescribes and
which are free. The lattice is P1 = (L1x, L1y, 0), P2 = (L2x, L2y, 0); L1y
is always 0 (it removes the rigid rotation about Z, as ``REF_X u2 = 0`` does
in the FE deck).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ParameterError
from ..loads import LoadName

#: Lattice components, in the order of the unknown vector's tail.
LATTICE = ("L1x", "L1y", "L2x", "L2y")

#: The periodic load cases (``knitcad mesh --periodic``), and ``free``.
STRAIN_XX, STRAIN_YY, STRAIN_XY, FREE = (
    LoadName.STRAIN_XX.value,
    LoadName.STRAIN_YY.value,
    LoadName.STRAIN_XY.value,
    LoadName.FREE.value,
)
PERIODIC_LOADS = (FREE, STRAIN_XX, STRAIN_YY, STRAIN_XY)
#: Free-edge loads of ``knitcad mesh``: not for a periodic cell (issue 24 takes them to the rod model).
FREE_EDGE_LOADS = tuple(n.value for n in LoadName if not n.periodic)


@dataclass(frozen=True)
class LoadCase:
    """What a load prescribes on the lattice.

    Attributes
    ----------
    name : str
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

    name: str
    driven: str | None
    held: tuple[str, ...]
    component: str
    free_strains: tuple[str, ...]

    @property
    def free_components(self) -> tuple[str, ...]:
        """The lattice components the minimizer moves."""
        fixed = {"L1y", *self.held, *((self.driven,) if self.driven else ())}
        return tuple(c for c in LATTICE if c not in fixed)


_CASES = {
    FREE: LoadCase(FREE, None, (), "-", ("xx", "yy", "xy")),
    STRAIN_XX: LoadCase(STRAIN_XX, "L1x", (), "xx", ("yy", "xy")),
    STRAIN_YY: LoadCase(STRAIN_YY, "L2y", (), "yy", ("xx", "xy")),
    STRAIN_XY: LoadCase(STRAIN_XY, "L2x", ("L1x", "L2y"), "xy", ()),
}


def load_case(name: str) -> LoadCase:
    """Return the load case called ``name``.

    Raises
    ------
    ParameterError
        A free-edge load (which needs a fabric with edges, issue 24) or an unknown name.
    """
    if name in _CASES:
        return _CASES[name]
    if name in FREE_EDGE_LOADS:
        raise ParameterError(f"load {name!r} is a free-edge load; the periodic cell takes {', '.join(PERIODIC_LOADS)}")
    raise ParameterError(f"load must be one of {', '.join(PERIODIC_LOADS)}, got {name!r}")

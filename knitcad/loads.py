"""The load cases by name, and which fabric each one needs: a free-edge fabric or a periodic cell.

One rule, used by every stage that takes a load (the CLI at parse time, the
API, the FE deck writer, the rod model): :func:`check_load`. The names are a
contract (``knitcad mesh --load``); what a load case writes and reads is the
FE load-case classes' business (:mod:`knitcad.fea.loadcases`).

Light on purpose (no numpy): the CLI imports it to build its parser.
"""

from __future__ import annotations

from collections.abc import Iterable
from enum import Enum

from .errors import ParameterError

__all__ = ["FE_LOADS", "LoadName", "check_load", "default_load"]


class LoadName(str, Enum):
    """A load case's name (``knitcad mesh --load``).

    ``small``: a small static pull of the top course; ``tension-course`` /
    ``tension-wale``: an NLGEOM tension test between two clamps; ``none``:
    the model only; ``strain-xx`` / ``strain-yy`` / ``strain-xy``: a
    macroscopic strain of a periodic cell; ``free``: a periodic cell's rest
    state under no load (the rod model's; no FE deck takes it).
    """

    SMALL = "small"
    TENSION_COURSE = "tension-course"
    TENSION_WALE = "tension-wale"
    NONE = "none"
    STRAIN_XX = "strain-xx"
    STRAIN_YY = "strain-yy"
    STRAIN_XY = "strain-xy"
    FREE = "free"

    @property
    def periodic(self) -> bool:
        """Whether it needs a periodic cell (``--periodic``)."""
        return self in (LoadName.STRAIN_XX, LoadName.STRAIN_YY, LoadName.STRAIN_XY, LoadName.FREE)

    @property
    def free_edge(self) -> bool:
        """Whether it needs a fabric with free edges (not a periodic cell)."""
        return self in (LoadName.SMALL, LoadName.TENSION_COURSE, LoadName.TENSION_WALE)

    @property
    def fe(self) -> bool:
        """Whether the finite element deck takes it (``knitcad mesh --load``)."""
        return self is not LoadName.FREE


#: The loads of the finite element deck, in the order ``knitcad mesh --help`` lists them.
FE_LOADS: tuple[LoadName, ...] = tuple(n for n in LoadName if n.fe)


def default_load(periodic: bool) -> LoadName:
    """The load of a fabric that names none: ``strain-xx`` for a periodic cell, ``small`` otherwise."""
    return LoadName.STRAIN_XX if periodic else LoadName.SMALL


def _either(names: Iterable[str], last: str) -> str:
    """``a, b or c``."""
    names = list(names)
    return f"{', '.join(names[:-1])} {last} {names[-1]}" if len(names) > 1 else "".join(names)


def check_load(
    load: LoadName | str | None,
    periodic: bool,
    *,
    allowed: Iterable[LoadName] = FE_LOADS,
    flags: bool = True,
) -> LoadName:
    """The load named ``load`` if a fabric of this kind (periodic cell or not) takes it.

    Parameters
    ----------
    load : LoadName or str, optional
        The name (None: :func:`default_load`).
    periodic : bool
        The fabric is a periodic cell.
    allowed : iterable of LoadName
        The loads the caller takes (default the FE deck's, :data:`FE_LOADS`).
    flags : bool
        Word the messages with the command line's options (``--load``,
        ``--periodic``); False: with the Python API's.

    Raises
    ------
    ParameterError
        An unknown name, one the caller does not take, or one that needs
        the other kind of fabric.
    """
    allowed = tuple(allowed)
    if load is None:
        load = default_load(periodic)
    try:
        name = LoadName(load)
    except ValueError:
        name = None
    if name is None or name not in allowed:
        raise ParameterError(f"load must be one of {', '.join(n.value for n in allowed)}, got {load!r}")
    if periodic and name.free_edge:
        cell_loads = [n.value for n in allowed if n.periodic]
        none = LoadName.NONE in allowed
        if flags:
            takes = ", ".join(cell_loads) + " or none" if none else _either(cell_loads, "or")
            raise ParameterError(f"--load {name.value} does not combine with --periodic: a periodic cell takes {takes}")
        raise ParameterError(
            f"a periodic cell takes load {_either(cell_loads, 'or')}{' (or none)' if none else ''}, "
            f"not {name.value!r}: the free-edge load cases do not combine with --periodic"
        )
    if not periodic and name.periodic:
        if flags:
            raise ParameterError(f"--load {name.value} is a periodic cell's load case: add --periodic")
        raise ParameterError(f"load {name.value!r} needs a periodic cell: build the fabric with periodic=True")
    return name

"""The lines of an ABAQUS/CalculiX input deck (``.inp``): numbers, id lists, element records, springs, steps.

Every writer of a deck (:func:`knitcad.fea.deck.write_inp`, the load cases,
:mod:`knitcad.fea.cantilever`) writes its numbers and records with these,
so they read alike in both solvers. No numpy needed.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import NamedTuple

from ..errors import ParameterError

__all__ = ["NodePrint", "boundary_line", "element_lines", "fmt", "id_lines", "spring_lines", "step_lines"]


def fmt(x: float) -> str:
    """Format a real number with a decimal point, as every deck number is written.

    ccx 2.20 misread "5e-05" in a ``*SPRING`` data line (it took it for no value: "no material was
    assigned"); "5.e-05" and "0.00005" read fine.
    """
    x = float(x)
    if not math.isfinite(x):
        raise ParameterError(f"cannot write the non-finite number {x!r} to a deck")
    s = f"{x:.10g}"
    mant, e, exp = s.partition("e")
    if "." not in mant:
        mant += "."
    return mant + (e + exp if e else "")


def id_lines(ids: Iterable[int], per_line: int = 16) -> list[str]:
    """Data lines of a node or element set: ``per_line`` ids a line."""
    ids = list(ids)
    return [", ".join(str(i) for i in ids[k : k + per_line]) for k in range(0, len(ids), per_line)]


def element_lines(first: int, conn: Iterable[Iterable[int]]) -> list[str]:
    """Element data lines, ids from ``first``, node ids (1-based) per row.

    A record of more than 15 nodes continues on a second line (16 entries a line at most).
    """
    lines = []
    for eid, row in enumerate(conn, start=first):
        ids = [str(int(v)) for v in row]
        if len(ids) > 15:
            lines.append(f"{eid}, " + ", ".join(ids[:15]) + ",")
            lines.append(", ".join(ids[15:]))
        else:
            lines.append(f"{eid}, " + ", ".join(ids))
    return lines


def spring_lines(nodes: Iterable[int], first_id: int, stiffness: float) -> tuple[list[str], int]:
    """Grounded ``SPRING1`` elements in x, y, z on ``nodes`` (0-based); returns the lines and the next free id."""
    nodes = [int(nd) for nd in nodes]
    lines = ["** weak grounded springs on the caps of courses held only by contact"]
    eid = first_id
    for dof in (1, 2, 3):
        lines.append(f"*ELEMENT, TYPE=SPRING1, ELSET=STAB_SPRING_{dof}")
        for nd in nodes:
            lines.append(f"{eid}, {nd + 1}")
            eid += 1
        lines += [f"*SPRING, ELSET=STAB_SPRING_{dof}", str(dof), fmt(stiffness)]
    return lines, eid


def boundary_line(nset: str, first: int, last: int, value: float | None = None) -> str:
    """One ``*BOUNDARY`` data line: degrees of freedom ``first..last`` of ``nset`` held, or moved by ``value`` (mm)."""
    return f"{nset}, {first}, {last}" + (f", {fmt(value)}" if value is not None else "")


class NodePrint(NamedTuple):
    """A ``*NODE PRINT`` request of a step: a node set's ``variables`` to the .dat file, its total or per node."""

    nset: str
    variables: str = "RF"
    totals: bool = True


def step_lines(
    *,
    nlgeom: bool,
    max_increments: int | None,
    increment: Sequence[float] | None,
    boundary: Sequence[str],
    prints: Sequence[NodePrint],
    node_file: str | None,
    element_file: str | None = None,
    cloads: Sequence[str] = (),
) -> list[str]:
    """One static ``*STEP`` ... ``*END STEP``: the frame every load case's step is written in.

    Parameters
    ----------
    nlgeom : bool
        Geometric nonlinearity (``*STEP, NLGEOM``).
    max_increments : int, optional
        ``INC=`` (None: the solver's default).
    increment : (4,) float, optional
        ``*STATIC`` initial, period, minimum, maximum increment (None: the solver's default).
    boundary : sequence of str
        ``*BOUNDARY`` data lines (:func:`boundary_line`).
    cloads : sequence of str
        ``*CLOAD`` data lines (node, dof, force); none: no ``*CLOAD``.
    prints : sequence of NodePrint
        ``*NODE PRINT`` requests, in order.
    node_file, element_file : str, optional
        Variables written to the .frd file every increment (``*NODE FILE``, ``*EL FILE``); None: none.
    """
    head = ["*STEP"] + (["NLGEOM"] if nlgeom else []) + ([f"INC={int(max_increments)}"] if max_increments else [])
    lines = [", ".join(head), "*STATIC"]
    if increment is not None:
        lines.append(", ".join(fmt(v) for v in increment))
    lines += ["*BOUNDARY", *boundary]
    if cloads:
        lines += ["*CLOAD", *cloads]
    for p in prints:
        lines += [f"*NODE PRINT, NSET={p.nset}" + (", TOTALS=ONLY" if p.totals else ""), p.variables]
    if node_file:
        lines += ["*NODE FILE", node_file]
    if element_file:
        lines += ["*EL FILE", element_file]
    lines.append("*END STEP")
    return lines

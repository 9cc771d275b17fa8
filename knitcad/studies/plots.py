"""The plots of a study: one PNG per varied input, against loop length (and stiffness, with FEA or a stretch).

``plots/<input>.png`` (``plots/yarn_radius.png``, ...): the input on the x
axis (the patterns as categories), the loop length per stitch on the y axis,
one line per combination of the other varied inputs; a panel with the
initial stiffness when the cases ran CalculiX, and with the rod model's
initial modulus, stress at 30 % and lateral-strain ratio at 10 % when they
were stretched (:data:`STRETCH_PANELS`). Axes are labelled with
their units (:data:`knitcad.studies.results.LABELS`). matplotlib, Agg backend.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..io.atomic import atomic_write
from .results import INPUT_COLUMNS, LABELS

if TYPE_CHECKING:
    import pandas

__all__ = ["varied_inputs", "write_plots"]

#: Lines drawn in one panel before the legend is left out (it would hide the data).
MAX_LEGEND = 16
#: The stretch's columns a study plots (each a panel where any case has it).
STRETCH_PANELS = ("stretch_initial_modulus", "stretch_stress_30", "stretch_lateral_ratio_10")


def varied_inputs(table: pandas.DataFrame) -> list[str]:
    """The input columns whose value differs between cases."""
    return [c for c in INPUT_COLUMNS if c in table and table[c].nunique(dropna=False) > 1]


def write_plots(table: pandas.DataFrame, folder: Path) -> list[Path]:
    """Write one PNG per varied input into ``folder``; remove PNGs of inputs no longer varied.

    Returns
    -------
    list of Path
        The files written (none when no input varies or no case succeeded).
    """
    axes = varied_inputs(table)
    ok = table[table["status"] == "ok"] if "status" in table else table
    folder.mkdir(parents=True, exist_ok=True)
    written = []
    if "loop_length" in ok and ok["loop_length"].notna().any():
        for axis in axes:
            written.append(_plot(ok, axis, [a for a in axes if a != axis], folder / f"{axis}.png"))
    for old in folder.glob("*.png"):
        if old not in written:
            old.unlink(missing_ok=True)
    return written


def _plot(table: pandas.DataFrame, axis: str, others: list[str], path: Path) -> Path:
    import matplotlib
    from pandas.api.types import is_numeric_dtype

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    quantities = ["loop_length"]
    for q in ("fea_initial_stiffness", *STRETCH_PANELS):
        if q in table and table[q].notna().any():
            quantities.append(q)
    categorical = not is_numeric_dtype(table[axis])
    categories = list(dict.fromkeys(table[axis])) if categorical else []
    fig, panels = plt.subplots(1, len(quantities), figsize=(6.4 * len(quantities), 4.8), squeeze=False)
    groups: list[tuple[Any, pandas.DataFrame]] = list(table.groupby(others, sort=True)) if others else [((), table)]
    for ax, q in zip(panels[0], quantities):
        for key, sub in groups:
            sub = sub.sort_values(axis) if not categorical else sub
            x = [categories.index(v) for v in sub[axis]] if categorical else sub[axis]
            keys = key if isinstance(key, tuple) else (key,)
            label = ", ".join(f"{_short(o)} {v:g}" if isinstance(v, float) else f"{v}" for o, v in zip(others, keys))
            ax.plot(x, sub[q], marker="o", label=label or None)
        if categorical:
            ax.set_xticks(range(len(categories)), categories, rotation=20)
        ax.set_xlabel(LABELS.get(axis, axis))
        ax.set_ylabel(LABELS.get(q, q))
        ax.grid(True, alpha=0.3)
        if others and len(groups) <= MAX_LEGEND:
            ax.legend(fontsize="small")
    fig.suptitle(f"{LABELS.get(axis, axis)}: {len(table)} cases")
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110), suffix=".png")
    plt.close(fig)
    return path


def _short(column: str) -> str:
    """``yarn_radius`` -> ``R``: the symbol of an input in a legend."""
    return {"wale_spacing": "W", "course_spacing": "C", "yarn_radius": "R", "gap": "gap"}.get(column, column)

"""``curve.csv`` and ``curve.png``: a force-strain curve, written atomically.

Takes plain arrays, a header and axis labels (this package does not know the
FEA types: each load case names its own columns and axes,
:mod:`knitcad.fea.loadcases`); matplotlib is imported only when the plot is
drawn (Agg backend, no display).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .._types import FloatArray
from .atomic import atomic_write, write_text

__all__ = ["write_curve_csv", "write_curve_png"]


def write_curve_csv(
    path: str | os.PathLike[str],
    strain: FloatArray,
    force: FloatArray,
    force_per_width: FloatArray,
    *,
    header: str,
    extra: dict[str, FloatArray] | None = None,
) -> Path:
    """Write rows of strain, force and force per width, (k,) each; return the path.

    ``header`` names the three columns (``strain,force_N,force_per_width_N_per_mm``...);
    ``extra`` adds columns (name -> (k,) values).
    """
    extra = extra or {}
    cols = [
        np.asarray(strain),
        np.asarray(force),
        np.asarray(force_per_width),
        *(np.asarray(v) for v in extra.values()),
    ]
    rows = [",".join([header, *extra])] + [",".join(f"{c[i]:.8g}" for c in cols) for i in range(len(cols[0]))]
    return write_text(path, "\n".join(rows) + "\n")


def write_curve_png(
    path: str | os.PathLike[str],
    strain: FloatArray,
    force: FloatArray,
    *,
    across: float,
    title: str,
    labels: tuple[str, str, str],
) -> Path:
    """Draw force (N, left axis) and force per unit width (N/mm, right axis) over strain (%); return the path.

    Parameters
    ----------
    path : path-like
        The PNG to write.
    strain, force : (k,) float
        The curve.
    across : float
        Extent across the load (mm) for the second axis.
    title : str
        Plot title (pattern and load case).
    labels : (3,) str
        The x axis, the left and the right axis labels.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.2), dpi=120)
    try:
        ax.plot(100.0 * np.asarray(strain), force, "o-", ms=3, color="tab:blue")
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
        ax.grid(True, alpha=0.3)
        ax.set_xlim(left=0.0)
        ax.set_ylim(bottom=min(0.0, float(np.min(force))) if len(force) else 0.0)

        def to_width(f: Any) -> Any:
            return np.asarray(f) / across

        def to_force(w: Any) -> Any:
            return np.asarray(w) * across

        right = ax.secondary_yaxis("right", functions=(to_width, to_force))
        right.set_ylabel(labels[2])
        ax.set_title(title, fontsize=10)
        fig.tight_layout()
        atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"), suffix=".png")
    finally:
        plt.close(fig)
    return Path(path)

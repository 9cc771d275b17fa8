"""The files of a stretch: curve.csv, curve.png, yarns.json per saved state, previews, report.json.

Writers of :mod:`knitcad.io` do the writing (atomic files, the yarns.json
document, the tube preview); this module says what goes in them.
matplotlib is imported only when the plot is drawn.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from .._types import FloatArray
from ..geometry.centreline import YarnPath, course_name
from ..io.atomic import atomic_write, write_json
from ..io.curve import write_curve_csv
from ..io.yarns_json import yarns_document
from ..knit.pattern import Pattern
from .stretch import MAX_COMPRESSION, MAX_MOVE, RodState, StepRecord, StretchResult

#: The columns of curve.csv after the free strains.
TAIL_COLUMNS = ("energy_N_mm", "residual_N", "max_compression_R", "contacts")


def curve_columns(result: StretchResult) -> dict[str, FloatArray]:
    """The curve's columns by name (units in the names), in order."""
    recs = result.records
    cols: dict[str, FloatArray] = {
        "strain": np.array([r.strain for r in recs]),
        "stress_N_per_mm": np.array([r.stress for r in recs]),
    }
    for name in result.options.case.free_strains:
        cols[f"strain_{name}"] = np.array([r.free_strains[name] for r in recs])
    cols["energy_N_mm"] = np.array([r.energy for r in recs])
    cols["residual_N"] = np.array([r.residual for r in recs])
    cols["max_compression_R"] = np.array([r.max_compression for r in recs])
    cols["contacts"] = np.array([float(r.contacts) for r in recs])
    return cols


def write_curve(path: str | os.PathLike[str], result: StretchResult) -> Path:
    """Write curve.csv (:func:`knitcad.io.curve.write_curve_csv`)."""
    cols = curve_columns(result)
    names = list(cols)
    return write_curve_csv(
        path,
        cols[names[0]],
        cols[names[1]],
        cols[names[2]],
        header=",".join(names[:3]),
        extra={k: cols[k] for k in names[3:]},
    )


def title(result: StretchResult, pattern: Pattern) -> str:
    """The plot's title: pattern, load, reference, material."""
    o = result.options
    return (
        f"{pattern.to_string()} ({pattern.n_cols} x {pattern.n_rows} periodic cell), {o.load}, reference {o.reference}\n"
        f"rod model, E {o.youngs_modulus:g} MPa, nu {o.poisson_ratio:g}, frictionless; {result.stop_reason}"
    )


def write_curve_png(path: str | os.PathLike[str], result: StretchResult, pattern: Pattern) -> Path:
    """Stress against strain (top) and the free strains (bottom), as percentages."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = curve_columns(result)
    free = [k for k in cols if k.startswith("strain_")]
    comp = result.options.case.component
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(6.4, 6.4), dpi=120, sharex=True, height_ratios=[3, 2])
    try:
        eps = 100.0 * cols["strain"]
        ax.plot(eps, cols["stress_N_per_mm"], "o-", ms=2.5, color="tab:blue")
        for s in result.snaps:
            ax.axvline(100.0 * s, color="tab:red", lw=0.8, ls=":")
        ax.set_ylabel(f"stress N_{comp} (N/mm)")
        ax.grid(True, alpha=0.3)
        ax.set_title(title(result, pattern), fontsize=8)
        for k in free:
            ax2.plot(eps, 100.0 * cols[k], "o-", ms=2.0, label=k.replace("strain_", "free strain "))
        ax2.set_xlabel("nominal strain (%)")
        ax2.set_ylabel("free strains (%)")
        ax2.grid(True, alpha=0.3)
        if free:
            ax2.legend(fontsize=8)
        fig.tight_layout()
        atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"), suffix=".png")
    finally:
        plt.close(fig)
    return Path(path)


def state_document(state: RodState, result: StretchResult) -> dict[str, Any]:
    """yarns.json of a state: the package's document, with the lattice and the state's strain."""
    doc = yarns_document(state.centrelines)
    doc["periodic"]["lattice"] = state.lattice_dict
    doc["rod"] = {"load": result.options.load, "reference": result.options.reference, "strain": state.strain}
    return doc


def tiled_paths(state: RodState, tiles: int = 3) -> list[YarnPath]:
    """The state's cell tiled ``tiles`` x ``tiles`` with its own lattice (sheared or not), as continuous yarns."""
    lat = state.lattice
    p1 = np.array([lat[0], lat[1], 0.0])
    p2 = np.array([lat[2], lat[3], 0.0])
    first = -(tiles // 2)
    paths: list[YarnPath] = []
    for b in range(first, first + tiles):
        for j, c in enumerate(state.centrelines.courses):
            poly = c.control_points
            inner = poly[1:-2]
            parts = [inner + a * p1 + b * p2 for a in range(first, first + tiles)]
            cp = np.concatenate([poly[:1] + first * p1 + b * p2, *parts, poly[1:3] + (first + tiles) * p1 + b * p2])
            per = int(c.stitch_breaks[-1]) if c.stitch_breaks.size else inner.shape[0]
            breaks = np.arange(0, tiles * per + 1, max(per // max(len(c.stitch_breaks) - 1, 1), 1))
            paths.append(YarnPath(f"{course_name(j)}@{b}", len(paths), cp, breaks))
    return paths


def write_preview(path: str | os.PathLike[str], state: RodState, result: StretchResult) -> Path:
    """The state's cell tiled 3 x 3, as ``build --periodic`` shows a cell (:func:`knitcad.io.preview.write_preview`)."""
    from ..io.preview import preview_title, write_preview

    fabric = state.centrelines
    rows = [row * 3 for row in fabric.pattern.to_string().split(";")] * 3
    label, numbers = preview_title(fabric.pattern, fabric.params).split("\n", 1)
    heading = f"{label}, {result.options.load} at strain {state.strain:.4g} (rod model), tiled 3 x 3\n{numbers}"
    write_preview(tiled_paths(state), fabric.params.yarn_radius, rows, path, title=heading)
    return Path(path)


def loop_length(state: RodState) -> float:
    """Yarn length per stitch of a state, mm (all courses' lengths over the stitches)."""
    fab = state.centrelines
    return float(sum(c.length for c in fab.courses) / (fab.pattern.n_cols * fab.pattern.n_rows))


def rest_section(result: StretchResult) -> dict[str, Any]:
    """The rest state: periods, spacings, loop length and Munden's constants k_c = l / C, k_w = l / W, k_s = k_c k_w."""
    rest = result.rest
    fab = rest.centrelines
    n, m = fab.pattern.n_cols, fab.pattern.n_rows
    W, C = float(rest.lattice[0]) / n, float(rest.lattice[3]) / m
    ell = loop_length(rest)
    return {
        "lattice_mm": rest.lattice_dict,
        "periods_mm": {"x": float(rest.lattice[0]), "y": float(rest.lattice[3])},
        "wale_spacing_mm": W,
        "course_spacing_mm": C,
        "loop_length_mm": ell,
        "munden": {"k_c": ell / C, "k_w": ell / W, "k_s": (ell / C) * (ell / W)},
        "built": {
            "wale_spacing_mm": float(result.built_lattice[0]) / n,
            "course_spacing_mm": float(result.built_lattice[3]) / m,
        },
    }


def _step(r: StepRecord) -> dict[str, object]:
    return r.as_dict()


def report_document(
    result: StretchResult, pattern: Pattern, files: list[str], extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """report.json of a stretch: the model, its parameters, every step, the stop, timings (and the rest state)."""
    o = result.options
    mat = result.material
    fab = result.rest.centrelines
    doc: dict[str, Any] = {
        "format": "knitcad-stretch-report",
        "format_version": 1,
        "status": "ok" if result.completed else "stopped",
        "pattern": pattern.to_string(),
        "parameters": fab.params.as_dict(),
        "model": {
            "name": "rod model of the periodic cell (knitcad.rod)",
            "stretching": "E A (L - L0)^2 / (2 L0) per segment",
            "bending": "(E I / 2) |kappa - kappa0|^2 ds0, kappa0 carried by the minimal rotation (as-built); "
            "(E I / 2) kappa^2 ds0 (straight)",
            "twist": "not modelled (G J = E I / (1 + nu) reported)",
            "contact": "1/2 sum over both yarns int (E*/4) (2R - g)^2 ds0 for g < 2R (Hertz for crossed cylinders), "
            "frictionless",
            "material": mat.as_dict(),
            "control_points_per_stitch": 16 * o.refinement,
            "contact_samples_per_segment": result.samples_per_segment,
            "unknowns": result.n_unknowns,
            "max_move_R": MAX_MOVE,
            "max_compression_R": MAX_COMPRESSION,
            "equilibrium_tolerance": {"relative": o.tolerance.relative, "absolute_N": o.tolerance.absolute},
        },
        "load": o.load,
        "strain": o.strain,
        "steps": o.steps,
        "reference": o.reference,
        "save_at": list(o.save_at),
        "stop_reason": result.stop_reason,
        "completed": result.completed,
        "strain_reached": result.records[-1].strain if result.records else 0.0,
        "snaps": list(result.snaps),
        "curve": [_step(r) for r in result.records],
        "relaxation": [_step(r) for r in result.relaxation],
        "rest": rest_section(result),
        "timings_s": dict(result.seconds),
        "files": files,
    }
    if extra:
        doc.update(extra)
    return doc


def write_report(
    path: str | os.PathLike[str],
    result: StretchResult,
    pattern: Pattern,
    files: list[str],
    extra: dict[str, Any] | None = None,
) -> Path:
    """Write report.json atomically."""
    return write_json(path, report_document(result, pattern, files, extra))


def saved_name(kind: str, state: RodState, last: bool) -> str:
    """File name of a saved state: ``yarns.json`` / ``preview.png`` for the last, ``yarns_0.1.json`` ... for the others."""
    stem, ext = kind.split(".")
    return kind if last else f"{stem}_{state.strain:g}.{ext}"


def write_all(folder: Path, result: StretchResult, pattern: Pattern, *, previews: bool = True) -> list[str]:
    """Write every file of a finished stretch into ``folder``; return their names (report.json last)."""
    names = ["curve.csv", "curve.png"]
    write_curve(folder / "curve.csv", result)
    write_curve_png(folder / "curve.png", result, pattern)
    for k, state in enumerate(result.states):
        last = k == len(result.states) - 1
        yname = saved_name("yarns.json", state, last)
        write_json(folder / yname, state_document(state, result))
        names.append(yname)
        if previews:
            pname = saved_name("preview.png", state, last)
            write_preview(folder / pname, state, result)
            names.append(pname)
    names.append("report.json")
    write_report(folder / "report.json", result, pattern, names)
    return names

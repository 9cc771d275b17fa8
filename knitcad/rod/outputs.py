"""The files of a stretch: curve.csv, curve.png, yarns.json per saved state, previews, fabric.html, report.json.

Writers of :mod:`knitcad.io` do the writing (atomic files, the yarns.json
document, the tube preview, the viewer page); this module says what goes in
them. matplotlib is imported only when the plot is drawn.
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
from ..knit.assembly import FabricCentrelines
from ..knit.pattern import Pattern
from .continuation import MAX_COMPRESSION, MAX_MOVE
from .results import RodState, StepRecord, StretchResult

#: The columns of curve.csv after the free strains (and a fabric with edges' measures).
TAIL_COLUMNS = ("energy_N_mm", "residual_N", "max_compression_R", "contacts")
#: A fabric with edges: the measures of every state, in curve.csv's order after the lateral strain.
EDGE_COLUMNS = ("fixed_grip_N", "curl_mm", "z_range_mm")


def curve_columns(result: StretchResult) -> dict[str, FloatArray]:
    """The curve's columns by name (units in the names), in order.

    A periodic cell: ``strain, stress_N_per_mm``, the free strains, the tail. A fabric with
    edges: ``strain, stress_N_per_mm, force_N``, the lateral strain (``strain_yy`` at mid-width
    for course tension, ``strain_xx`` at mid-height for wale tension), ``fixed_grip_N``,
    ``curl_mm``, ``z_range_mm``, the tail.
    """
    recs = result.records
    cols: dict[str, FloatArray] = {
        "strain": np.array([r.strain for r in recs]),
        "stress_N_per_mm": np.array([r.stress for r in recs]),
    }
    if not result.periodic:
        cols["force_N"] = np.array([r.measures["force_N"] for r in recs])
    for name in result.case.free_strains:
        cols[f"strain_{name}"] = np.array([r.free_strains[name] for r in recs])
    if not result.periodic:
        for name in EDGE_COLUMNS:
            cols[name] = np.array([r.measures[name] for r in recs])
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


def _what(result: StretchResult, pattern: Pattern) -> str:
    if result.periodic:
        return f"{pattern.n_cols} x {pattern.n_rows} periodic cell"
    return f"{pattern.n_cols} x {pattern.n_rows} fabric with free edges, FE grips"


def title(result: StretchResult, pattern: Pattern) -> str:
    """The plot's title: pattern, load, reference, material."""
    o = result.options
    return (
        f"{pattern.to_string()} ({_what(result, pattern)}), {o.load_name.value}, reference {o.reference}\n"
        f"rod model, E {o.youngs_modulus:g} MPa, nu {o.poisson_ratio:g}, frictionless; {result.stop_reason}"
    )


def write_curve_png(path: str | os.PathLike[str], result: StretchResult, pattern: Pattern) -> Path:
    """Stress against strain (top) and the free (lateral) strains (bottom), as percentages."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = curve_columns(result)
    free = [k for k in cols if k.startswith("strain_")]
    comp = result.case.component
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(6.4, 6.4), dpi=120, sharex=True, height_ratios=[3, 2])
    try:
        eps = 100.0 * cols["strain"]
        ax.plot(eps, cols["stress_N_per_mm"], "o-", ms=2.5, color="tab:blue")
        for s in result.snaps:
            ax.axvline(100.0 * s, color="tab:red", lw=0.8, ls=":")
        per = "" if result.periodic else f" = grip force / {result.width:.4g} mm"
        ax.set_ylabel(f"stress N_{comp} (N/mm){per}")
        ax.grid(True, alpha=0.3)
        ax.set_title(title(result, pattern), fontsize=8)
        where = {"yy": " (at mid-width)", "xx": " (at mid-height)"}
        for k in free:
            label = k.replace("strain_", "free strain " if result.periodic else "lateral strain ")
            if not result.periodic:
                label += where.get(k.replace("strain_", ""), "")
            ax2.plot(eps, 100.0 * cols[k], "o-", ms=2.0, label=label)
        ax2.set_xlabel("nominal strain (%)")
        ax2.set_ylabel("free strains (%)" if result.periodic else "lateral strain (%)")
        ax2.grid(True, alpha=0.3)
        if free:
            ax2.legend(fontsize=8)
        fig.tight_layout()
        atomic_write(path, lambda tmp: fig.savefig(tmp, format="png"), suffix=".png")
    finally:
        plt.close(fig)
    return Path(path)


def state_document(state: RodState, result: StretchResult) -> dict[str, Any]:
    """yarns.json of a state: the package's document, with the lattice (a periodic cell) and the state's strain."""
    doc = yarns_document(state.centrelines)
    if state.lattice is not None:
        doc["periodic"]["lattice"] = state.lattice_dict
    doc["rod"] = {"load": result.options.load_name.value, "reference": result.options.reference, "strain": state.strain}
    return doc


def tiled_paths(state: RodState, tiles: int = 3) -> list[YarnPath]:
    """The state's cell tiled ``tiles`` x ``tiles`` with its own lattice (sheared or not), as continuous yarns."""
    lat = state.lattice
    assert lat is not None, "only a periodic cell tiles"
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


def shown_fabric(state: RodState, tiles: int = 3) -> FabricCentrelines:
    """What the previews and the viewer show of a state: a fabric with edges itself, a periodic cell tiled with its lattice."""
    fab = state.centrelines
    if state.lattice is None:
        return fab
    rows = [row * tiles for row in fab.pattern.rows] * tiles
    return FabricCentrelines(pattern=Pattern(tuple(rows)), params=fab.params, courses=tuple(tiled_paths(state, tiles)))


def write_preview(path: str | os.PathLike[str], state: RodState, result: StretchResult) -> Path:
    """The state: a periodic cell tiled 3 x 3 (as ``build --periodic`` shows a cell), a fabric with edges as it is."""
    from ..io.preview import preview_title
    from ..io.preview import write_preview as write_tubes

    fabric = state.centrelines
    shown = shown_fabric(state)
    label, numbers = preview_title(fabric.pattern, fabric.params).split("\n", 1)
    tiled = ", tiled 3 x 3" if result.periodic else ""
    if state is result.built:
        what = "as built"
    elif result.options.load_name.value == "free":
        what = "at rest (load free, reference " + str(result.options.reference) + ")"
    else:
        what = f"{result.options.load_name.value} at strain {state.strain:.4g}"
    heading = f"{label}, {what} (rod model){tiled}\n{numbers}"
    write_tubes(list(shown.courses), fabric.params.yarn_radius, shown.pattern.to_string(), path, title=heading)
    return Path(path)


def viewer_states(result: StretchResult) -> list[Any]:
    """The strain slider's stops: the built state (when the rest state differs from it), strain 0, the saved states."""
    from ..io.viewer import ViewerState

    stops: list[Any] = []
    if result.built is not None and result.options.reference == "straight":
        stops.append(ViewerState(shown_fabric(result.built), 0.0, None, "as built"))
    stops.append(ViewerState(shown_fabric(result.rest), 0.0, None, "strain 0 (at rest)"))
    for state in result.states:
        if state.strain > 0.0:
            stops.append(ViewerState(shown_fabric(state), state.strain, None, None))
    return stops


def write_viewer(path: str | os.PathLike[str], result: StretchResult, pattern: Pattern) -> Path:
    """``fabric.html`` with the states as the strain slider (:func:`knitcad.io.viewer.write_html`)."""
    from ..io.viewer import write_html

    stops = viewer_states(result)
    tiled = ", tiled 3 x 3" if result.periodic else ""
    heading = f"{pattern.label()}: rod model, {result.options.load_name.value}{tiled}"
    return write_html(path, stops[0].centrelines, states=stops, title=heading)


def loop_length(state: RodState) -> float:
    """Yarn length per stitch of a state, mm (all courses' lengths over the stitches)."""
    fab = state.centrelines
    return float(sum(c.length for c in fab.courses) / (fab.pattern.n_cols * fab.pattern.n_rows))


def rest_section(result: StretchResult) -> dict[str, Any]:
    """The rest state (a periodic cell's periods, loop length, Munden's constants; a fabric with edges' grips).

    A periodic cell: its periods, spacings, loop length and Munden's constants k_c = l / C,
    k_w = l / W, k_s = k_c k_w; a fabric with edges: its grips and the lengths the strain and
    the stress refer to.
    """
    rest = result.rest
    fab = rest.centrelines
    n, m = fab.pattern.n_cols, fab.pattern.n_rows
    ell = loop_length(rest)
    if rest.lattice is None:
        return {
            "state": "the built fabric (reference as-built)",
            "loop_length_mm": ell,
            "gauge_length_mm": result.gauge_length,
            "width_mm": result.width,
            "grip_control_points": {"fixed": result.grips[0], "moving": result.grips[1]},
        }
    assert result.built_lattice is not None
    W, C = float(rest.lattice[0]) / n, float(rest.lattice[3]) / m
    out: dict[str, Any] = {
        "lattice_mm": rest.lattice_dict,
        "periods_mm": {"x": float(rest.lattice[0]), "y": float(rest.lattice[3])},
        "wale_spacing_mm": W,
        "course_spacing_mm": C,
        "loop_length_mm": ell,
        "munden": {"k_c": ell / C, "k_w": ell / W, "k_s": (ell / C) * (ell / W)},
        "built": {
            "wale_spacing_mm": float(result.built_lattice[0]) / n,
            "course_spacing_mm": float(result.built_lattice[3]) / m,
            "loop_length_mm": loop_length(result.built) if result.built is not None else None,
        },
    }
    if result.loop_length:
        out["loop_length_input"] = dict(result.loop_length)
    return out


#: The strains the summary gives the stress at (and the lateral-strain ratio at the first).
SUMMARY_STRAINS = (0.1, 0.3, 0.5)


def _at(eps: FloatArray, values: FloatArray, strain: float) -> float | None:
    """``values`` at ``strain`` by linear interpolation, None beyond the curve (a run that stopped short)."""
    if eps.size < 2 or strain > eps[-1] * (1.0 + 1e-9):
        return None
    return float(np.interp(strain, eps, values))


def curve_summary(result: StretchResult) -> dict[str, Any]:
    """The curve in a few numbers (the docs' tables and a study's results.csv columns).

    ``initial_modulus_N_per_mm``: the first step's secant N(eps_1) / eps_1 (N/mm per unit
    strain); ``stress_10/30/50_N_per_mm``: N at 10 / 30 / 50 % (interpolated between states;
    None where the run did not get); ``lateral_ratio_10``: minus the lateral strain over the
    strain at 10 % (a periodic cell: the free normal strain across the pull; with edges the
    measured lateral strain); ``strain_reached`` and ``stop_reason``.
    """
    eps, N = result.strain, result.stress
    comp = result.case.component
    lateral = {"xx": "yy", "yy": "xx"}.get(comp)
    out: dict[str, Any] = {
        "initial_modulus_N_per_mm": float(N[1] / eps[1]) if eps.size > 1 and eps[1] > 0 else None,
    }
    for s in SUMMARY_STRAINS:
        out[f"stress_{round(100 * s)}_N_per_mm"] = _at(eps, N, s)
    ratio = None
    if lateral is not None and all(lateral in r.free_strains for r in result.records):
        lat = _at(eps, result.free_strain(lateral), SUMMARY_STRAINS[0])
        ratio = None if lat is None else -lat / SUMMARY_STRAINS[0]
    out["lateral_ratio_10"] = ratio
    out["strain_reached"] = float(eps[-1]) if eps.size else 0.0
    out["stop_reason"] = result.stop_reason
    return out


def _step(r: StepRecord) -> dict[str, object]:
    return r.as_dict()


def report_document(
    result: StretchResult, pattern: Pattern, files: list[str], extra: dict[str, Any] | None = None
) -> dict[str, Any]:
    """report.json of a stretch: the model, its parameters, every step, the stop, timings (and the rest state)."""
    o = result.options
    mat = result.material
    fab = result.rest.centrelines
    model: dict[str, Any] = {
        "name": "rod model of the periodic cell (knitcad.rod)"
        if result.periodic
        else "rod model of the fabric with free edges between the FE deck's grips (knitcad.rod)",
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
    }
    if not result.periodic:
        model["grips"] = (
            "tension-course: control points at x < W/2 fixed, x > nW - W/2 moved by S nW along X, both held in Y, Z"
            if result.case.component == "xx"
            else "tension-wale: the bottom course's control points below its mid-height fixed, the top course's "
            "above it moved by S mC along Y, held in X, Z"
        )
        model["lateral_strain"] = (
            "at mid-width: Y distance of the bottom and top courses' control points within W/2 of x = nW/2"
            if result.case.component == "xx"
            else "at mid-height: X distance of the middle course's control points over its first and last stitch"
        )
    doc: dict[str, Any] = {
        "format": "knitcad-stretch-report",
        "format_version": 2,
        "status": "ok" if result.completed else "stopped",
        "pattern": pattern.to_string(),
        "fabric": "periodic cell" if result.periodic else "free edges",
        "parameters": fab.params.as_dict(),
        "model": model,
        "load": o.load_name.value,
        "strain": o.strain,
        "steps": o.steps,
        "reference": o.reference,
        "save_at": list(o.save_at),
        "stop_reason": result.stop_reason,
        "completed": result.completed,
        "strain_reached": result.records[-1].strain if result.records else 0.0,
        "snaps": list(result.snaps),
        "summary": curve_summary(result),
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


def write_all(
    folder: Path,
    result: StretchResult,
    pattern: Pattern,
    *,
    previews: bool = True,
    html: bool = True,
    prefix: str = "",
) -> list[str]:
    """Write every file of a finished stretch into ``folder``; return their names (report.json last).

    ``--load free`` with the straight reference also writes ``preview_built.png`` (the built cell, to
    set beside the rest state's ``preview.png``). ``prefix`` goes before every name (a study's case
    folder: ``stretch_curve.csv``, ..., beside the build's own files).
    """
    names = [prefix + "curve.csv", prefix + "curve.png"]
    write_curve(folder / names[0], result)
    write_curve_png(folder / names[1], result, pattern)
    for k, state in enumerate(result.states):
        last = k == len(result.states) - 1
        yname = prefix + saved_name("yarns.json", state, last)
        write_json(folder / yname, state_document(state, result))
        names.append(yname)
        if previews:
            pname = prefix + saved_name("preview.png", state, last)
            write_preview(folder / pname, state, result)
            names.append(pname)
    if previews and result.built is not None and result.options.load_name.value == "free":
        if result.options.reference == "straight":
            write_preview(folder / (prefix + "preview_built.png"), result.built, result)
            names.append(prefix + "preview_built.png")
    if html:
        write_viewer(folder / (prefix + "fabric.html"), result, pattern)
        names.append(prefix + "fabric.html")
    names.append(prefix + "report.json")
    write_report(folder / names[-1], result, pattern, names)
    return names

"""``report.json``: what a run measured, in a versioned format.

:func:`build_report` assembles the document from the pipeline's results (each
passed explicitly, as plain values of the lower layers); :func:`failure_report`
is what a run that failed before it had results writes; :func:`read_report`
reads a report back and checks it against :data:`REPORT_SCHEMA` for
``knitcad report``.

Every report has ``format`` (``"knitcad-report"``), ``format_version``,
``status`` (``"ok"`` or ``"failed"``; a failed one also has ``failure``:
``stage``, ``kind`` and ``error``), the versions, ``parameters`` and
``pattern``. The JSON is strict: a quantity that does not exist is ``null``
(``geometry_checks.min_gap`` of a one-course fabric: no two pieces of yarn
come near each other; a boolean's ``common_volume`` when it failed, with
``error`` saying why), never NaN or Infinity.

Format version 3 (issue 22) states every minimization of the build
(``minimizations``: the eight cells and the relaxation, each with its method,
iterations, final F, the gradient's stationarity measure against its
tolerance and whether it converged; the same record is in
``relaxation.minimization`` and each cell summary's ``minimization``) and
``warnings``: a minimization that did not converge while the geometry still
passes every check. Versions 1 and 2 still read.

A successful ``knitcad build`` or ``knitcad mesh`` lists the files it wrote
(``files``); a build with ``--formats glb`` has a ``glb`` section (file,
units and scale, the tessellation's chordal and angular deflection and weld
tolerance, mesh, triangle and vertex counts, the largest volume deviation
from the solids and its bound 2 d / R). Both were added to format version 2
as optional keys: an earlier version 2 report lacks them and still reads.
"""

from __future__ import annotations

import json
import platform
from collections.abc import Mapping, Sequence
from importlib import metadata
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._version import __version__
from ..errors import UsageError

if TYPE_CHECKING:  # the results are read, not built, here: no optimizer import for `knitcad report`
    from ..geometry.centreline import YarnPath
    from ..knit.pattern import Pattern
    from ..params import FabricParams
    from ..solve.centreline_checks import CentrelineReport
    from ..solve.relax import RelaxResult

#: Format name and version written into every report.json.
REPORT_FORMAT = "knitcad-report"
#: 3 (issue 22): every minimization's record (``minimizations``; ``relaxation.minimization``;
#: each cell summary's ``minimization``) and ``warnings``. Versions 1 and 2 still read.
REPORT_FORMAT_VERSION = 3


def _package_version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def software_versions() -> dict[str, str | None]:
    """Return the versions a report names, read from package metadata (no kernel import).

    Returns
    -------
    dict
        ``knitcad_version``, ``python``, ``cadquery_version`` and
        ``opencascade_version`` (the version of the ``cadquery-ocp`` wheel,
        which is OpenCascade's version and a build number).
    """
    return {
        "knitcad_version": __version__,
        "python": platform.python_version(),
        "cadquery_version": _package_version("cadquery"),
        "opencascade_version": _package_version("cadquery-ocp"),
    }


def build_report(
    *,
    pattern: Pattern,
    params: FabricParams,
    centrelines: Sequence[YarnPath],
    geometry: CentrelineReport,
    cells_from_cache: bool,
    cell_summaries: Sequence[Mapping[str, Any]],
    relaxation: RelaxResult | None,
    timings: Mapping[str, float],
    solid_volumes: Sequence[float] | None = None,
    sections: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Return the content of ``report.json``.

    Parameters
    ----------
    pattern : Pattern
        The stitch pattern built.
    params : FabricParams
        Its parameters.
    centrelines : sequence of YarnPath
        The final centrelines, one per course.
    geometry : CentrelineReport
        The centreline measurements.
    cells_from_cache : bool
        Whether the unit cells came from the cache.
    cell_summaries : sequence of dict
        One summary per cell (:meth:`knitcad.solve.unit_cells.UnitCellResult.summary`).
    relaxation : RelaxResult or None
        The relaxation run, if any.
    timings : mapping
        Seconds per stage.
    solid_volumes : sequence of float, optional
        Measured volume of each course's solid, when solids were built.
    sections : mapping, optional
        Further top-level sections (``interference``, ``mesh``, ``calculix``),
        already JSON-ready.

    Returns
    -------
    dict
        The report (see the README for the keys).
    """
    vols: Sequence[float | None] = list(solid_volumes) if solid_volumes is not None else [None] * len(centrelines)
    courses = []
    loops: list[float] = []
    for c, v in zip(centrelines, vols, strict=True):
        per = c.stitch_lengths()
        loops.extend(per.tolist())
        courses.append(
            {
                "name": c.name,
                "course": c.course,
                "length": c.length,
                "loop_length_per_stitch": per.tolist(),
                "solid_volume": v,
                "expected_volume": float(np.pi * params.yarn_radius**2 * c.length),
            }
        )
    l_mean = float(np.mean(loops))
    g = geometry
    rep: dict[str, Any] = {
        **_header(pattern.to_string(), pattern.n_cols, pattern.n_rows, params.as_dict()),
        "courses": courses,
        "contacts": [c.as_dict() for c in g.contacts],
        "geometry_checks": {
            "passed": g.passed,
            "failures": list(g.failures),
            "min_gap": g.min_gap,
            "min_gap_at": g.min_gap_where,
            "max_contact_deviation": g.max_contact_deviation,
            "min_curvature_radius": g.min_curvature_radius,
            "max_length_deviation": g.max_length_deviation,
        },
        "loop_length": {
            "model_mean_per_stitch": l_mean,
            "peirce": params.peirce_loop_length,
            "munden": {
                "Kc": l_mean / params.course_spacing,
                "Kw": l_mean / params.wale_spacing,
                "Ks": l_mean**2 / (params.course_spacing * params.wale_spacing),
                "Kc_over_Kw": params.wale_spacing / params.course_spacing,
            },
        },
        "cells": {"from_cache": cells_from_cache, "summaries": list(cell_summaries)},
        "relaxation": None
        if relaxation is None
        else {
            "iterations": relaxation.minimization.nit,
            "evaluations": relaxation.minimization.nfev,
            "converged": relaxation.minimization.converged,
            "message": relaxation.minimization.message,
            "free_variables": relaxation.n_free,
            "contacts": relaxation.n_contacts,
            "energy_before": relaxation.initial_energy.total,
            "energy_after": relaxation.energy.total,
            "minimization": _minimization(relaxation.minimization.summary()),
        },
        "minimizations": minimization_records(cell_summaries, relaxation),
        "timings_seconds": dict(timings),
    }
    warnings = minimization_warnings(rep["minimizations"])
    if warnings:
        rep["warnings"] = warnings
    rep.update(sections or {})
    return rep


def _minimization(summary: Mapping[str, Any]) -> dict[str, Any]:
    """A minimizer's summary made strict JSON (a NaN becomes null)."""
    return {k: (None if isinstance(v, float) and not np.isfinite(v) else v) for k, v in summary.items()}


def minimization_records(
    cell_summaries: Sequence[Mapping[str, Any]], relaxation: RelaxResult | None
) -> list[dict[str, Any]]:
    """Return one record per minimization of the build: the eight cells (when their summaries hold one), then the relaxation.

    Each: ``stage`` (``"cell PPP/LP"``, ``"relaxation"``), ``method``,
    ``iterations``, ``evaluations``, ``final_energy``, ``gradient_norm``
    against ``tolerance`` (the stationarity measure, ``docs/minimizer.md``),
    ``converged``, ``message``.
    """
    out = []
    for s in cell_summaries:
        m = s.get("minimization")
        if isinstance(m, Mapping):
            out.append({"stage": f"cell {s.get('context')}", **_minimization(m)})
    if relaxation is not None:
        out.append({"stage": "relaxation", **_minimization(relaxation.minimization.summary())})
    return out


def minimization_warnings(records: Sequence[Mapping[str, Any]]) -> list[str]:
    """Return a warning for every minimization that did not converge (the build's checks decide the rest)."""
    out = []
    for r in records:
        if not r.get("converged", True):
            out.append(
                f"{r.get('stage')}: the minimizer did not converge (gradient {r.get('gradient_norm'):.3g}, "
                f"tolerance {r.get('tolerance'):.3g}: {r.get('message')}); the geometry still passes its checks"
            )
    return out


def _header(pattern: str, cols: int, rows: int, parameters: dict[str, float], status: str = "ok") -> dict[str, Any]:
    return {
        "format": REPORT_FORMAT,
        "format_version": REPORT_FORMAT_VERSION,
        "status": status,
        **software_versions(),
        "parameters": parameters,
        "pattern": pattern,
        "pattern_size": {"columns": cols, "rows": rows},
    }


def failure_section(stage: str | None, error: BaseException) -> dict[str, Any]:
    """Return the ``failure`` block of a failed run's report.

    Parameters
    ----------
    stage : str or None
        The stage that was running (``cells``, ``relax``, ``solids``, ...).
    error : BaseException
        What went wrong.

    Returns
    -------
    dict
        ``{"stage": ..., "kind": <exception class>, "error": <message>}``.
    """
    return {"stage": stage, "kind": type(error).__name__, "error": " ".join(str(error).split())}


def failure_report(
    *, pattern: Pattern, params: FabricParams, stage: str | None, error: BaseException, timings: Mapping[str, float]
) -> dict[str, Any]:
    """Return the report of a run that failed before it had centrelines to report.

    Parameters
    ----------
    pattern, params : Pattern, FabricParams
        What was being built.
    stage : str or None
        The stage that failed.
    error : BaseException
        The failure.
    timings : mapping
        Seconds per stage until then.

    Returns
    -------
    dict
        The header, ``failure`` and ``timings_seconds``.
    """
    return {
        **_header(pattern.to_string(), pattern.n_cols, pattern.n_rows, params.as_dict(), status="failed"),
        "failure": failure_section(stage, error),
        "timings_seconds": dict(timings),
    }


# -- the schema -------------------------------------------------------------
#
# A small declarative schema of what readers rely on: a type (NUMBER, STR,
# BOOL, INT), Nullable(spec), [spec] for a list of spec, and a dict of
# key -> spec in which a key starting with "?" may be absent. Keys not named
# are allowed (sections a later version adds).


class Nullable:
    """A value of ``spec``, or null."""

    def __init__(self, spec: Any) -> None:
        self.spec = spec


NUMBER, STR, BOOL, INT = "number", "string", "boolean", "integer"
_NUM = Nullable(NUMBER)

#: One minimization's record (:meth:`knitcad.solve.minimize.MinimizeResult.summary`).
_MINIMIZATION: dict[str, Any] = {
    "method": STR,
    "iterations": INT,
    "evaluations": INT,
    "?hessian_evaluations": INT,
    "final_energy": NUMBER,
    "gradient_norm": NUMBER,
    "tolerance": _NUM,
    "converged": BOOL,
    "message": STR,
    "?seconds": NUMBER,
}

#: What ``report.json`` holds, as far as any reader relies on it.
REPORT_SCHEMA: dict[str, Any] = {
    "format": STR,
    "format_version": INT,
    "status": STR,
    "knitcad_version": STR,
    "python": STR,
    "cadquery_version": Nullable(STR),
    "opencascade_version": Nullable(STR),
    "parameters": {"wale_spacing": NUMBER, "course_spacing": NUMBER, "yarn_radius": NUMBER, "contact_gap": NUMBER},
    "pattern": STR,
    "pattern_size": {"columns": INT, "rows": INT},
    "?failure": {"stage": Nullable(STR), "kind": STR, "error": STR},
    "?courses": [
        {
            "name": STR,
            "course": INT,
            "length": NUMBER,
            "loop_length_per_stitch": [NUMBER],
            "solid_volume": _NUM,
            "expected_volume": NUMBER,
        }
    ],
    "?contacts": [
        {"courses": [INT], "stitch": INT, "location": [NUMBER], "gap": NUMBER, "upper_course_in_front": BOOL}
    ],
    "?geometry_checks": {
        "passed": BOOL,
        "failures": [STR],
        "min_gap": _NUM,
        "min_gap_at": STR,
        "max_contact_deviation": NUMBER,
        "min_curvature_radius": _NUM,
        "max_length_deviation": NUMBER,
    },
    "?loop_length": {
        "model_mean_per_stitch": NUMBER,
        "peirce": NUMBER,
        "munden": {"Kc": NUMBER, "Kw": NUMBER, "Ks": NUMBER, "Kc_over_Kw": NUMBER},
    },
    # Version 1 reports (per-stitch booleans) lack the keys marked "?" here.
    "?interference": {
        "passed": BOOL,
        "?strict": BOOL,
        "failures": [STR],
        "?surface_tolerance": NUMBER,
        "?clearance": NUMBER,
        "?booleans": INT,
        "?courses": [{"name": STR, "proof": STR, "passed": BOOL, "margin": NUMBER}],
        "pairs": [
            {
                "a": STR,
                "b": STR,
                "?proof": STR,
                "passed": BOOL,
                "?centreline_gap": _NUM,
                "?margin": _NUM,
                "common_volume": _NUM,
                "relative_common_volume": _NUM,
                "?depth": _NUM,
            }
        ],
    },
    "?cad": {"tube_surface_tolerance": NUMBER, "max_surface_error": NUMBER, "spans": INT},
    # Added in version 2 without a version change (optional: older version 2 reports lack them).
    "?files": [STR],
    "?glb": {
        "file": STR,
        "units": STR,
        "scale": NUMBER,
        "chordal_deflection": NUMBER,
        "angular_deflection": NUMBER,
        "weld_tolerance": NUMBER,
        "watertight": BOOL,
        "meshes": INT,
        "triangles": INT,
        "vertices": INT,
        "max_volume_deviation": NUMBER,
        "volume_bound": NUMBER,
    },
    # Issue 14 added the "?" keys: hexahedral quality, the load case, the solver's curve.
    "?mesh": {
        "element_type": STR,
        "n_nodes": INT,
        "n_elements": INT,
        "?elements": STR,
        "?load": STR,
        "?min_scaled_jacobian": NUMBER,
        "?max_aspect_ratio": NUMBER,
        "?courses": [{"name": STR, "elements": INT, "min_scaled_jacobian": NUMBER, "?max_aspect_ratio": NUMBER}],
    },
    "?calculix": {
        "passed": BOOL,
        "?wall_time": NUMBER,
        "?increments": INT,
        "?curve": {
            "load": STR,
            "strain": [NUMBER],
            "force_N": [NUMBER],
            "force_per_width_N_per_mm": [NUMBER],
            "strain_reached": NUMBER,
        },
    },
    # Version 3 (issue 22): every minimization's record, and warnings.
    "?relaxation": Nullable(
        {
            "iterations": INT,
            "evaluations": INT,
            "converged": BOOL,
            "?message": STR,
            "?energy_before": NUMBER,
            "?energy_after": NUMBER,
            "?minimization": _MINIMIZATION,
        }
    ),
    "?minimizations": [{"stage": STR, **_MINIMIZATION}],
    "?warnings": [STR],
    "?timings_seconds": {},
}


def _type_ok(value: Any, kind: str) -> bool:
    if kind == NUMBER:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if kind == INT:
        return isinstance(value, int) and not isinstance(value, bool)
    if kind == STR:
        return isinstance(value, str)
    return isinstance(value, bool)


def schema_errors(value: Any, spec: Any, where: str = "") -> list[str]:
    """Return every place where ``value`` does not follow ``spec`` (empty when it does).

    Parameters
    ----------
    value : object
        Parsed JSON.
    spec : object
        A schema in the form of :data:`REPORT_SCHEMA`.
    where : str
        The path of ``value``, for the messages.

    Returns
    -------
    list of str
        One ``"path: what is wrong"`` per problem.
    """
    if isinstance(spec, Nullable):
        return [] if value is None else schema_errors(value, spec.spec, where)
    if isinstance(spec, str):
        if _type_ok(value, spec):
            return []
        return [f"{where or 'the file'} must be a {spec}, got {json.dumps(value)[:40]}"]
    if isinstance(spec, list):
        if not isinstance(value, list):
            return [f"{where} must be a list"]
        return [e for k, v in enumerate(value) for e in schema_errors(v, spec[0], f"{where}[{k}]")]
    if not isinstance(value, dict):
        return [f"{where or 'the file'} must be an object"]
    errors = []
    for key, sub in spec.items():
        name = key.lstrip("?")
        path = f"{where}.{name}" if where else name
        if name not in value:
            if not key.startswith("?"):
                errors.append(f"{path} is missing")
            continue
        errors += schema_errors(value[name], sub, path)
    if not spec and where.endswith("timings_seconds"):
        errors += [f"{where}.{k} must be a number" for k, v in value.items() if not _type_ok(v, NUMBER)]
    return errors


def read_report(path: str | Path) -> dict[str, Any]:
    """Read a ``report.json`` back.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    dict
        Its content.

    Raises
    ------
    UsageError
        The file is missing, unreadable, not JSON, not a knitcad report, of a
        format version this knitcad does not read, or not following
        :data:`REPORT_SCHEMA`.
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UsageError(f"{p}: no such file") from None
    except OSError as exc:
        raise UsageError(f"{p}: cannot read: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UsageError(f"{p}: not a JSON report ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != REPORT_FORMAT:
        found = data.get("format") if isinstance(data, dict) else None
        what = f"its format is {found!r}" if found else "it names no format"
        raise UsageError(f"{p}: not a knitcad report ({what}; expected {REPORT_FORMAT!r})")
    version = data.get("format_version")
    if not (isinstance(version, int) and 1 <= version <= REPORT_FORMAT_VERSION):
        raise UsageError(
            f"{p}: report format version {version!r} is not one this knitcad reads "
            f"(1 to {REPORT_FORMAT_VERSION}); use the knitcad that wrote it"
        )
    errors = schema_errors(data, REPORT_SCHEMA)
    if errors:
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise UsageError(f"{p}: not a valid knitcad report: {errors[0]}{more}")
    return data

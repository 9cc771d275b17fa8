"""The results of a study: one row per case, ``results.csv`` (and Parquet when pyarrow is there).

A row is plain data (numbers, strings, None), made in the worker from the
case's own ``report.json`` content, so the table says exactly what the case
folders say. Columns, in this order (lengths in mm, times in s, sizes in
bytes; a quantity a case did not measure is empty):

- ``case``, ``case_id``, ``status`` (``ok`` or ``failed``);
- the inputs: ``pattern`` (as the study wrote it), ``wale_spacing``,
  ``course_spacing``, ``yarn_radius``, ``gap``, ``n_cols``, ``n_rows``, ``stitches``;
- the geometry: ``loop_length`` (mean per stitch), ``peirce_loop_length``
  (2C + W + 5.94 d), ``peirce_ratio`` (the first over the second),
  ``munden_kc``, ``munden_kw``, ``munden_ks``, ``munden_kc_over_kw``,
  ``min_gap``, ``max_contact_deviation``, ``min_curvature_radius``,
  ``max_length_deviation``, ``contacts``;
- the interference check when it ran: ``near_pairs``, ``booleans``;
- the FEA when it ran: ``fea_nodes``, ``fea_elements``, ``fea_initial_stiffness``
  (N/mm), ``fea_final_force`` (N), ``fea_final_strain``;
- the rod model's stretch when it ran (:func:`knitcad.rod.outputs.curve_summary`):
  ``stretch_initial_modulus`` (N/mm per unit strain), ``stretch_stress_10``,
  ``stretch_stress_30``, ``stretch_stress_50`` (N/mm; empty beyond the strain
  reached), ``stretch_lateral_ratio_10``, ``stretch_strain_reached``,
  ``stretch_stop_reason``;
- ``bytes_<file>`` per file written (``bytes_yarns_json``, ...);
- ``seconds_<stage>`` per stage (:attr:`knitcad.api.FabricModel.timings`,
  ``seconds_total`` the whole case on its worker);
- ``worker`` (host:pid), ``failed_stage``, ``error``.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..io.atomic import atomic_write
from .study import Case

if TYPE_CHECKING:
    import pandas

__all__ = [
    "INPUT_COLUMNS",
    "LABELS",
    "STRETCH_COLUMNS",
    "case_row",
    "input_columns",
    "report_columns",
    "results_table",
    "write_results",
]

#: The input columns that can vary (the study's keys, as column names).
INPUT_COLUMNS = ("pattern", "wale_spacing", "course_spacing", "yarn_radius", "gap")
#: Column -> axis label with its unit (the plots).
LABELS = {
    "pattern": "pattern",
    "wale_spacing": "wale spacing W (mm)",
    "course_spacing": "course spacing C (mm)",
    "yarn_radius": "yarn radius R (mm)",
    "gap": "contact gap (mm)",
    "loop_length": "loop length per stitch (mm)",
    "fea_initial_stiffness": "initial stiffness (N/mm)",
    "stretch_initial_modulus": "rod model: initial modulus (N/mm)",
    "stretch_stress_10": "rod model: stress at 10 % (N/mm)",
    "stretch_stress_30": "rod model: stress at 30 % (N/mm)",
    "stretch_stress_50": "rod model: stress at 50 % (N/mm)",
    "stretch_lateral_ratio_10": "rod model: lateral-strain ratio at 10 %",
}
#: ``report.json``'s stretch summary key -> its results.csv column.
STRETCH_COLUMNS = {
    "initial_modulus_N_per_mm": "stretch_initial_modulus",
    "stress_10_N_per_mm": "stretch_stress_10",
    "stress_30_N_per_mm": "stretch_stress_30",
    "stress_50_N_per_mm": "stretch_stress_50",
    "lateral_ratio_10": "stretch_lateral_ratio_10",
    "strain_reached": "stretch_strain_reached",
    "stop_reason": "stretch_stop_reason",
}


def input_columns(case: Case) -> dict[str, Any]:
    """The columns that say which case a row is."""
    p = case.params
    return {
        "case": case.number,
        "pattern": case.pattern_spec,
        "wale_spacing": p.wale_spacing,
        "course_spacing": p.course_spacing,
        "yarn_radius": p.yarn_radius,
        "gap": p.contact_gap,
        "n_cols": case.pattern.n_cols,
        "n_rows": case.pattern.n_rows,
        "stitches": case.pattern.n_cols * case.pattern.n_rows,
    }


def report_columns(report: Mapping[str, Any]) -> dict[str, Any]:
    """The measured columns, read from a case's report (``report.json``'s content)."""
    ll = report.get("loop_length") or {}
    munden = ll.get("munden") or {}
    checks = report.get("geometry_checks") or {}
    loop, peirce = ll.get("model_mean_per_stitch"), ll.get("peirce")
    row: dict[str, Any] = {
        "loop_length": loop,
        "peirce_loop_length": peirce,
        "peirce_ratio": loop / peirce if loop is not None and peirce else None,
        "munden_kc": munden.get("Kc"),
        "munden_kw": munden.get("Kw"),
        "munden_ks": munden.get("Ks"),
        "munden_kc_over_kw": munden.get("Kc_over_Kw"),
        "min_gap": checks.get("min_gap"),
        "max_contact_deviation": checks.get("max_contact_deviation"),
        "min_curvature_radius": checks.get("min_curvature_radius"),
        "max_length_deviation": checks.get("max_length_deviation"),
        "contacts": len(report["contacts"]) if "contacts" in report else None,
    }
    interference = report.get("interference")
    if interference is not None:
        row["near_pairs"] = interference.get("near_pairs")
        row["booleans"] = interference.get("booleans")
    summary = (report.get("stretch") or {}).get("summary")
    if summary is not None:
        row.update({column: summary.get(key) for key, column in STRETCH_COLUMNS.items()})
    return row


def case_row(
    case: Case,
    case_id: str,
    *,
    status: str,
    report: Mapping[str, Any] | None,
    fea: Mapping[str, Any] | None,
    files: Mapping[str, int],
    timings: Mapping[str, float],
    worker: str,
    failure: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Return a case's row (see the module notes for the columns).

    Parameters
    ----------
    case : Case
        The case.
    case_id : str
        Its id.
    status : str
        ``ok`` or ``failed``.
    report : mapping or None
        Its report (None when it failed before it had centrelines).
    fea : mapping or None
        The ``fea_*`` columns, when it ran CalculiX.
    files : mapping
        File name -> bytes.
    timings : mapping
        Stage -> seconds.
    worker : str
        ``host:pid`` of the process that ran it.
    failure : mapping, optional
        The report's ``failure`` block (``stage``, ``error``).
    """
    row: dict[str, Any] = {"case": case.number, "case_id": case_id, "status": status}
    row.update(input_columns(case))
    row.update(report_columns(report) if report is not None and "loop_length" in report else {})
    row.update(fea or {})
    row.update({"bytes_" + name.replace(".", "_"): size for name, size in files.items()})
    row.update({"seconds_" + stage: float(s) for stage, s in timings.items()})
    row["worker"] = worker
    row["failed_stage"] = None if failure is None else failure.get("stage")
    row["error"] = None if failure is None else failure.get("error")
    return row


def results_table(rows: Sequence[Mapping[str, Any]]) -> pandas.DataFrame:
    """Return the rows as a DataFrame, in case order, with every column any row has."""
    import pandas

    columns: dict[str, None] = {}
    for r in rows:
        columns.update(dict.fromkeys(r))
    ordered = sorted(rows, key=lambda r: int(r["case"]))
    return pandas.DataFrame([{c: r.get(c) for c in columns} for r in ordered], columns=list(columns))


def write_results(table: pandas.DataFrame, out: Path) -> list[Path]:
    """Write ``out/results.csv`` (and ``results.parquet`` if pyarrow is installed), atomically."""
    written = [atomic_write(out / "results.csv", lambda tmp: table.to_csv(tmp, index=False), suffix=".csv")]
    if importlib.util.find_spec("pyarrow") is not None:
        written.append(
            atomic_write(out / "results.parquet", lambda tmp: table.to_parquet(tmp, index=False), suffix=".parquet")
        )
    return written

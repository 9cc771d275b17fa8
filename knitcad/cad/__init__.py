"""The CAD stage: swept yarn solids, interference booleans, STEP/IGES export.

This is the only knitcad package that imports the OpenCascade kernel (OCP /
cadquery). Inputs are :class:`knitcad.centreline.YarnPath` objects; outputs
are :class:`YarnSolid` records (OCP ``TopoDS_Solid`` plus measured volume and
area), interference reports and files.
"""

from __future__ import annotations

from .export import (
    course_colors,
    export_iges,
    export_step,
    iges_entity_counts,
    iges_spline_degrees,
    read_iges,
    read_step,
    to_assembly,
)
from .interference import (
    InterferenceReport,
    PairResult,
    centreline_distance,
    check_interference,
)
from .solids import SweepError, SweepMethod, YarnSolid, cubic_solids, sweep_fabric, sweep_piece, sweep_yarn

__all__ = [
    "SweepError",
    "SweepMethod",
    "YarnSolid",
    "sweep_yarn",
    "sweep_piece",
    "sweep_fabric",
    "cubic_solids",
    "InterferenceReport",
    "PairResult",
    "centreline_distance",
    "check_interference",
    "course_colors",
    "to_assembly",
    "export_step",
    "export_iges",
    "read_step",
    "read_iges",
    "iges_entity_counts",
    "iges_spline_degrees",
]


def kernel_versions() -> dict[str, str | None]:
    """Versions of cadquery and of the OpenCascade kernel (as OCP reports it)."""
    out: dict[str, str | None] = {"cadquery": None, "opencascade": None}
    try:
        import cadquery

        out["cadquery"] = cadquery.__version__
    except Exception:  # noqa: BLE001 - informative only
        pass
    try:
        import OCP

        out["opencascade"] = getattr(OCP, "__version__", None)
    except Exception:  # noqa: BLE001
        pass
    return out

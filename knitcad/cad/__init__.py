"""The CAD stage: swept yarn solids, interference booleans, STEP/IGES export.

This is the only knitcad package that imports the OpenCascade kernel (OCP /
cadquery). Inputs are :class:`knitcad.centreline.YarnPath` objects; outputs
are :class:`YarnSolid` records (OCP ``TopoDS_Solid`` plus measured volume and
area), interference reports and files.
"""

from __future__ import annotations

from .export import course_colors, export_iges, export_step, iges_entity_counts, read_iges, read_step
from .interference import (
    InterferenceReport,
    PairResult,
    centreline_distance,
    check_interference,
)
from .solids import SweepError, YarnSolid, sweep_fabric, sweep_piece, sweep_yarn

__all__ = [
    "SweepError",
    "YarnSolid",
    "sweep_yarn",
    "sweep_piece",
    "sweep_fabric",
    "InterferenceReport",
    "PairResult",
    "centreline_distance",
    "check_interference",
    "course_colors",
    "export_step",
    "export_iges",
    "read_step",
    "read_iges",
    "iges_entity_counts",
]

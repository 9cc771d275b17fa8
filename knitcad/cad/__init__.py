"""The CAD stage: yarn solids, the interference check, STEP/IGES/glb export and validation.

May import: :mod:`knitcad.io`, :mod:`knitcad.solve`, :mod:`knitcad.geometry`,
:mod:`knitcad.params`, :mod:`knitcad.sizing`, :mod:`knitcad.parallel`,
:mod:`knitcad.errors`, OCP/cadquery and trimesh (the glb writer, imported
when it writes): this is the only knitcad package that imports the
OpenCascade kernel, and every kernel call sits in
:mod:`knitcad.cad._occ`, :mod:`knitcad.cad._brep` or beside the writer that
needs it. Inputs are :class:`~knitcad.geometry.centreline.YarnPath` objects;
outputs are :class:`YarnSolid` records (OCP ``TopoDS_Solid`` plus its tube and
measured volume and area), interference reports and files.
"""

from __future__ import annotations

from .files import (
    StepWriter,
    iges_entity_counts,
    iges_spline_degrees,
    read_iges,
    read_step,
    to_assembly,
    write_iges,
    write_step,
)
from .gltf import GLB_SCALE, GlbExport, GlbMesh, write_glb
from .interference import CourseRecord, InterferenceReport, Proof, check_interference
from .pairs import PairRecord
from .solids import SolidMethod, YarnSolid, YarnSolidError, make_piece_solid, make_yarn_solid, make_yarn_solids
from .step_validation import StepReadError, StepValidationReport, validate_step_file

__all__ = [
    "GLB_SCALE",
    "CourseRecord",
    "GlbExport",
    "GlbMesh",
    "InterferenceReport",
    "PairRecord",
    "Proof",
    "StepReadError",
    "StepValidationReport",
    "StepWriter",
    "YarnSolidError",
    "SolidMethod",
    "YarnSolid",
    "check_interference",
    "write_glb",
    "write_iges",
    "write_step",
    "iges_entity_counts",
    "iges_spline_degrees",
    "read_iges",
    "read_step",
    "make_yarn_solids",
    "make_piece_solid",
    "make_yarn_solid",
    "to_assembly",
    "validate_step_file",
]

"""Finite element meshes and decks of the yarns.

May import: :mod:`knitcad.io`, :mod:`knitcad.geometry`, :mod:`knitcad.params`,
:mod:`knitcad.errors`, and gmsh: this is the only knitcad package that
imports gmsh (never the CAD kernel). meshio is imported only to write VTU.

- :func:`mesh_centrelines` (pure numpy): centrelines -> :class:`HexMesh`,
  structured O-grid hexahedra swept along each yarn (C3D20R by default).
- :func:`mesh_step` (gmsh, in a child process under a timeout): STEP file with
  one solid per course -> :class:`VolumeMesh` (C3D4 or C3D10, per-course
  elements, surfaces, end-cap node sets, SICN quality).
- :func:`mesh_periodic_cell` (pure numpy): a periodic cell -> :class:`HexMesh`
  with conformal cut faces and its node pairs (:class:`PeriodicPairs`).
- :func:`find_touching_pairs`: which yarns touch (or pass the designed pairs).
- :func:`write_inp`: ABAQUS input deck, also valid for CalculiX 2.20, with a
  :class:`LoadCase` (small step, NLGEOM tension tests, a periodic cell's
  macroscopic strain :class:`PeriodicStep`, or none).
- :func:`run_calculix`: run ``ccx`` on a deck and read the reaction forces
  (per increment; a run stopped early can be kept).
- :mod:`knitcad.fea.pipeline`: mesh -> deck -> VTU -> CalculiX -> force-strain curve.
"""

from .abaqus import (
    ContactSettings,
    DeckSummary,
    LoadCase,
    Material,
    PeriodicStep,
    StaticStep,
    TensionStep,
    TransverselyIsotropic,
    course_label,
    write_inp,
)
from .calculix import CalculixError, CalculixResult, parse_dat_totals, read_frd_displacements, run_calculix
from .hexmesh import HexMesh, SweepSettings, mesh_centrelines
from .mesh import CourseMesh, VolumeMesh, find_touching_pairs, mesh_step, surface_gap
from .periodic import PeriodicPairs, mesh_periodic_cell

__all__ = [
    "CalculixError",
    "CalculixResult",
    "ContactSettings",
    "CourseMesh",
    "DeckSummary",
    "HexMesh",
    "LoadCase",
    "Material",
    "PeriodicPairs",
    "PeriodicStep",
    "StaticStep",
    "SweepSettings",
    "TensionStep",
    "TransverselyIsotropic",
    "VolumeMesh",
    "course_label",
    "find_touching_pairs",
    "mesh_centrelines",
    "mesh_periodic_cell",
    "mesh_step",
    "parse_dat_totals",
    "read_frd_displacements",
    "run_calculix",
    "surface_gap",
    "write_inp",
]

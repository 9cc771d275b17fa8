"""Finite element meshes and decks of the yarns.

May import: :mod:`knitcad.io`, :mod:`knitcad.solve` (a periodic cell's
pieces), :mod:`knitcad.knit`, :mod:`knitcad.geometry`, :mod:`knitcad.params`,
:mod:`knitcad.loads`, :mod:`knitcad.errors`, and gmsh: this is the only
knitcad package that imports gmsh (never the CAD kernel), and only in the
mesher's child process (:mod:`.gmsh_worker`). meshio is imported only to
write VTU. The names below are imported on first use, so
``import knitcad.fea.options`` stays light.

One module a job:

- :mod:`.options`: :class:`MeshOptions`, every choice of the mesh stage.
- Hexahedra (pure numpy): :mod:`.hexsettings` (:class:`HexSettings`),
  :mod:`.section` (the O-grid), :mod:`.extrude` (one yarn, :func:`~.extrude.extrude_yarn`),
  :mod:`.hexmesh` (:func:`mesh_centrelines` -> :class:`HexMesh`, C3D20R by
  default), :mod:`.periodic` (:func:`mesh_periodic_cell`, a periodic cell
  with conformal cut faces and its :class:`PeriodicPairs`).
- Tetrahedra: :mod:`.tetmesh` (:func:`tet_mesh_step`: a STEP file -> :class:`TetMesh`,
  C3D4 or C3D10, gmsh in a child process under a timeout),
  :mod:`.touching` (:func:`find_touching_pairs`, :func:`surface_gap`).
- The deck: :mod:`.deck` (:func:`write_inp`, ABAQUS input also valid for
  CalculiX 2.20), its parts :mod:`.inp` (lines), :mod:`.materials`,
  :mod:`.contact`, :mod:`.periodic_bc`, and the load cases
  :mod:`.loadcases` (:class:`SmallStep`, :class:`TensionStep`,
  :class:`PeriodicStep`, :class:`NoStep`).
- :mod:`.calculix`: :func:`run_calculix` runs ``ccx`` and reads the reaction
  forces (per increment; a run stopped early can be kept); :mod:`.curve`
  the force-strain curve; :mod:`.vtu` the VTU files.
- :mod:`.pipeline`: mesh -> deck -> VTU -> CalculiX -> curve.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

#: Public name -> the module (under knitcad.fea) that defines it.
_PUBLIC = {
    "CalculixError": "calculix",
    "CalculixResult": "calculix",
    "parse_dat_totals": "calculix",
    "read_frd_displacements": "calculix",
    "run_calculix": "calculix",
    "ContactSettings": "contact",
    "DeckSummary": "deck",
    "course_label": "deck",
    "write_inp": "deck",
    "HexMesh": "hexmesh",
    "mesh_centrelines": "hexmesh",
    "HexSettings": "hexsettings",
    "LoadCase": "loadcases",
    "NoStep": "loadcases",
    "PeriodicStep": "loadcases",
    "SmallStep": "loadcases",
    "TensionStep": "loadcases",
    "Material": "materials",
    "TransverselyIsotropic": "materials",
    "MeshOptions": "options",
    "mesh_periodic_cell": "periodic",
    "PeriodicPairs": "periodic_pairs",
    "TetCourseMesh": "tetmesh",
    "TetMesh": "tetmesh",
    "tet_mesh_step": "tetmesh",
    "find_touching_pairs": "touching",
    "surface_gap": "touching",
}

__all__ = [
    "CalculixError",
    "CalculixResult",
    "ContactSettings",
    "DeckSummary",
    "HexMesh",
    "HexSettings",
    "LoadCase",
    "Material",
    "MeshOptions",
    "NoStep",
    "PeriodicPairs",
    "PeriodicStep",
    "SmallStep",
    "TensionStep",
    "TetCourseMesh",
    "TetMesh",
    "TransverselyIsotropic",
    "course_label",
    "find_touching_pairs",
    "mesh_centrelines",
    "mesh_periodic_cell",
    "parse_dat_totals",
    "read_frd_displacements",
    "run_calculix",
    "surface_gap",
    "tet_mesh_step",
    "write_inp",
]

if TYPE_CHECKING:
    from .calculix import CalculixError, CalculixResult, parse_dat_totals, read_frd_displacements, run_calculix
    from .contact import ContactSettings
    from .deck import DeckSummary, course_label, write_inp
    from .hexmesh import HexMesh, mesh_centrelines
    from .hexsettings import HexSettings
    from .loadcases import LoadCase, NoStep, PeriodicStep, SmallStep, TensionStep
    from .materials import Material, TransverselyIsotropic
    from .options import MeshOptions
    from .periodic import mesh_periodic_cell
    from .periodic_pairs import PeriodicPairs
    from .tetmesh import TetCourseMesh, TetMesh, tet_mesh_step
    from .touching import find_touching_pairs, surface_gap


def __getattr__(name: str) -> Any:
    """Import a public name on first use (PEP 562)."""
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'knitcad.fea' has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """List the public names, imported or not."""
    return sorted(set(globals()) | set(_PUBLIC))

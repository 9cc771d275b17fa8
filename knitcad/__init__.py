"""knitcad: optimized yarn-level B-rep geometry of knitted fabrics for FEA.

The public API is imported lazily: ``import knitcad`` loads none of numba,
OpenCascade, gmsh, matplotlib, dask or pandas; each name below is imported on first use.

The pipeline, one sub-package a stage: :mod:`knitcad.knit` (patterns, cells,
assembly) -> :mod:`knitcad.geometry` (splines, centrelines, frames, tubes) ->
:mod:`knitcad.solve` (energy, cell optimization, relaxation) ->
:mod:`knitcad.io` (files) -> :mod:`knitcad.cad` | :mod:`knitcad.fea` ->
:mod:`knitcad.api` -> :mod:`knitcad.studies` (parameter studies on Dask,
``knitcad.sweep``) -> :mod:`knitcad.cli`.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from ._version import __version__

#: Public name -> module that defines it.
_PUBLIC = {
    "build": "knitcad.api",
    "FabricModel": "knitcad.api",
    "UnitCellLibrary": "knitcad.api",
    "load_or_optimize_unit_cells": "knitcad.api",
    "BuildOutputs": "knitcad.api",
    "write_build_outputs": "knitcad.api",
    "FabricParams": "knitcad.params",
    "Tolerances": "knitcad.params",
    "DEFAULT_TOLERANCES": "knitcad.params",
    "Pattern": "knitcad.knit.pattern",
    "Stitch": "knitcad.knit.pattern",
    "parse_pattern": "knitcad.knit.pattern",
    "preset": "knitcad.knit.pattern",
    "read_pattern_file": "knitcad.knit.pattern",
    "resolve_pattern": "knitcad.knit.pattern",
    "KnitcadError": "knitcad.errors",
    "UsageError": "knitcad.errors",
    "PatternError": "knitcad.errors",
    "ParameterError": "knitcad.errors",
    "OptimizationError": "knitcad.errors",
    "GeometryError": "knitcad.errors",
    "CadError": "knitcad.errors",
    "InterferenceError": "knitcad.errors",
    "MeshError": "knitcad.errors",
    "SolverError": "knitcad.errors",
    "SizeError": "knitcad.sizing",
    "StudyError": "knitcad.errors",
    "sweep": "knitcad.studies.driver",
}

__all__ = [
    "DEFAULT_TOLERANCES",
    "BuildOutputs",
    "CadError",
    "UnitCellLibrary",
    "FabricModel",
    "FabricParams",
    "GeometryError",
    "InterferenceError",
    "KnitcadError",
    "MeshError",
    "OptimizationError",
    "ParameterError",
    "Pattern",
    "PatternError",
    "SizeError",
    "SolverError",
    "Stitch",
    "StudyError",
    "Tolerances",
    "UsageError",
    "__version__",
    "build",
    "load_or_optimize_unit_cells",
    "write_build_outputs",
    "parse_pattern",
    "preset",
    "read_pattern_file",
    "resolve_pattern",
    "sweep",
]

if TYPE_CHECKING:
    from .api import FabricModel, UnitCellLibrary, build, load_or_optimize_unit_cells
    from .errors import (
        CadError,
        GeometryError,
        InterferenceError,
        KnitcadError,
        MeshError,
        OptimizationError,
        ParameterError,
        PatternError,
        SolverError,
        StudyError,
        UsageError,
    )
    from .knit.pattern import Pattern, Stitch, parse_pattern, preset, read_pattern_file, resolve_pattern
    from .params import DEFAULT_TOLERANCES, FabricParams, Tolerances
    from .sizing import SizeError
    from .studies.driver import sweep


#: Old public name -> its new name (CHANGELOG.md); they work, with a DeprecationWarning, for one release.
_RENAMED = {
    "CellLibrary": "UnitCellLibrary",
    "load_or_optimize_cells": "load_or_optimize_unit_cells",
}


def __getattr__(name: str) -> Any:
    """Import a public name on first use (PEP 562); an old name warns and gives the new one."""
    if name in _RENAMED:
        from ._deprecation import warn_renamed

        warn_renamed(f"knitcad.{name}", f"knitcad.{_RENAMED[name]}")
        return __getattr__(_RENAMED[name])
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'knitcad' has no attribute {name!r}")
    value = getattr(import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """List the public names, imported or not."""
    return sorted(set(globals()) | set(_PUBLIC))

"""The Python API: ``knitcad.build(pattern, params)`` and the :class:`FabricModel` it returns.

:func:`build` runs the pipeline eagerly up to checked centrelines -- parse,
load or optimize the eight unit cells, assemble, relax, measure -- and the
model runs the CAD and FEA stages on demand. The CAD and FEA packages are
imported inside the methods that need them, so ``build`` itself never loads
the kernel.

May import: every layer below it (:mod:`knitcad.cad`, :mod:`knitcad.fea`
when a stage runs, and the core). One module a job: :mod:`.unit_cells`
(the eight unit cells, cached), :mod:`.builder` (:func:`build`),
:mod:`.model` (:class:`FabricModel`, and what differs between a free-edge
fabric and a periodic cell), :mod:`.formats` (the table of output formats),
:mod:`.outputs` (the one writer of a build's files).

Names are imported on first use (PEP 562), so the command line reads the
format table (:mod:`knitcad.api.formats`) without loading the optimizer.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

#: Public name -> the module of this package that defines it.
_PUBLIC = {
    "DEFAULT_PATTERN": "builder",
    "build": "builder",
    "FabricModel": "model",
    "UnitCellLibrary": "unit_cells",
    "load_or_optimize_unit_cells": "unit_cells",
    "DEFAULT_FORMATS": "formats",
    "FORMATS": "formats",
    "OutputFormat": "formats",
    "parse_formats": "formats",
    "BuildOutputs": "outputs",
    "WrittenOutputs": "outputs",
    "write_build_outputs": "outputs",
}

__all__ = [
    "DEFAULT_FORMATS",
    "DEFAULT_PATTERN",
    "FORMATS",
    "BuildOutputs",
    "FabricModel",
    "OutputFormat",
    "UnitCellLibrary",
    "WrittenOutputs",
    "build",
    "load_or_optimize_unit_cells",
    "parse_formats",
    "write_build_outputs",
]

if TYPE_CHECKING:
    from .builder import DEFAULT_PATTERN, build
    from .formats import DEFAULT_FORMATS, FORMATS, OutputFormat, parse_formats
    from .model import FabricModel
    from .outputs import BuildOutputs, WrittenOutputs, write_build_outputs
    from .unit_cells import UnitCellLibrary, load_or_optimize_unit_cells


def __getattr__(name: str) -> Any:
    """Import a public name on first use (PEP 562)."""
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'knitcad.api' has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """List the public names, imported or not."""
    return sorted(set(globals()) | set(_PUBLIC))

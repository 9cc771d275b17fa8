"""knitcad: optimized yarn-level B-rep geometry of knitted fabrics for FEA."""

from __future__ import annotations

__version__ = "0.1.0"

from .errors import (  # noqa: F401
    CadError,
    GeometryError,
    KnitcadError,
    OptimizationError,
    ParameterError,
    PatternError,
    UsageError,
)
from .params import DEFAULT_TOLERANCES, FabricParams, Tolerances  # noqa: F401
from .pattern import Pattern, Stitch, parse_pattern, preset, read_pattern_file, resolve_pattern  # noqa: F401,E402
from .model import KnitFabric, build, optimized_cells  # noqa: F401,E402

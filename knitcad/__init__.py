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

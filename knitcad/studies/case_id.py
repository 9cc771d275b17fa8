"""A case's id: the hash of everything that makes its results.

The pattern (as stitches, so ``jersey:2x2`` and ``kk;kk`` are one case), the
parameters, the knitcad version, the unit-cell geometry's version, the energy
weights, the tolerances and the outputs asked for. Change any of them and the
case runs again; change nothing and a finished case is not run twice.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict

from .._version import __version__
from ..io.cache import GEOMETRY_VERSION
from ..params import DEFAULT_TOLERANCES, Tolerances
from ..solve.energy import DEFAULT_WEIGHTS, EnergyWeights
from .study import Case, Outputs

__all__ = ["ID_LENGTH", "case_id", "case_key"]

#: Hex digits of the id (64 bits: no collision in any study that fits on a disk).
ID_LENGTH = 16


def case_key(
    case: Case,
    outputs: Outputs,
    *,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
) -> dict[str, object]:
    """Return what the id hashes, as a JSON-ready dict (kept in the case's marker)."""
    return {
        "knitcad": __version__,
        "geometry_version": GEOMETRY_VERSION,
        "pattern": case.pattern.to_string(),
        "parameters": case.params.as_dict(),
        "tolerances": asdict(tolerances),
        "weights": asdict(weights),
        "outputs": outputs.as_dict(),
    }


def case_id(
    case: Case,
    outputs: Outputs,
    *,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
) -> str:
    """Return the case's id: :data:`ID_LENGTH` hex digits of the SHA-256 of :func:`case_key`."""
    key = case_key(case, outputs, tolerances=tolerances, weights=weights)
    blob = json.dumps(key, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(blob.encode()).hexdigest()[:ID_LENGTH]

"""On-disk cache of optimized unit cells, keyed by parameters, weights and geometry version.

Entries live under ``$KNITCAD_CACHE`` (default: the user
cache directory, e.g. ``~/.cache/knitcad``). An entry is trusted only if it
parses, carries the key it is filed under and holds eight finite cells of the
right shape; anything else is ignored (and rebuilt by the caller).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict
from pathlib import Path

import numpy as np

from ..knit.unit_cells import UnitCellNodes
from ..params import FabricParams
from ..solve.energy import STATIONARITY_TOLERANCE, EnergyWeights
from .atomic import write_json

#: Bump when the cell geometry (tables, links, locks, energies, the minimizer) changes.
#: 15: cells minimized by Newton to stationarity (issue 22), the interpenetration hinge rounded.
GEOMETRY_VERSION = 15

#: The minimizer the cached cells come from: part of the key.
SOLVER = "newton"


def cache_dir() -> Path:
    """Return the cache folder: ``$KNITCAD_CACHE``, else the user cache directory."""
    env = os.environ.get("KNITCAD_CACHE")
    if env:
        return Path(env)
    import platformdirs

    return Path(platformdirs.user_cache_dir("knitcad"))


def cache_key(
    params: FabricParams, weights: EnergyWeights, stationarity_tolerance: float = STATIONARITY_TOLERANCE
) -> str:
    """Return the key of a cache entry: a hash of the parameters, weights, solver and its tolerance, geometry version.

    A cell minimized to another stationarity tolerance (or by another
    minimizer) is another entry.
    """
    blob = json.dumps(
        {
            "params": params.as_dict(),
            "weights": asdict(weights),
            "geometry_version": GEOMETRY_VERSION,
            "solver": {"method": SOLVER, "stationarity_tolerance": float(stationarity_tolerance)},
        },
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


def entry_path(key: str) -> Path:
    """Return the file of the entry with ``key``."""
    return cache_dir() / f"cells-{key}.json"


def load_unit_cells(
    params: FabricParams, weights: EnergyWeights
) -> tuple[tuple[UnitCellNodes, ...], list[dict]] | None:
    """The cached cells and their summaries, or None when absent, stale or corrupt."""
    key = cache_key(params, weights)
    path = entry_path(key)
    try:
        data = json.loads(path.read_text())
        if data.get("key") != key or data.get("geometry_version") != GEOMETRY_VERSION:
            return None
        cells = []
        for c in data["cells"]:
            leg = np.asarray(c["leg"], dtype=float)
            head = np.asarray(c["head"], dtype=float)
            if (
                leg.shape != (7, 3)
                or head.shape != (7, 3)
                or not (np.all(np.isfinite(leg)) and np.all(np.isfinite(head)))
            ):
                return None
            cells.append(UnitCellNodes(leg=leg, head=head))
        if len(cells) != 8:
            return None
        summaries = data.get("summaries", [{}] * 8)
        if not isinstance(summaries, list) or len(summaries) != 8:
            return None
        return tuple(cells), summaries
    except (OSError, ValueError, KeyError, TypeError):
        return None


def store_unit_cells(
    params: FabricParams, weights: EnergyWeights, cells: tuple[UnitCellNodes, ...], summaries: list[dict]
) -> Path | None:
    """Write an entry atomically; a cache that cannot be written is skipped."""
    key = cache_key(params, weights)
    path = entry_path(key)
    data = {
        "key": key,
        "geometry_version": GEOMETRY_VERSION,
        "params": params.as_dict(),
        "weights": asdict(weights),
        "solver": {"method": SOLVER, "stationarity_tolerance": STATIONARITY_TOLERANCE},
        "cells": [{"leg": c.leg.tolist(), "head": c.head.tolist()} for c in cells],
        "summaries": summaries,
    }
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        return write_json(path, data, indent=None)
    except OSError:
        return None

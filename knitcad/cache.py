"""On-disk cache of optimized cells, keyed by parameters, weights and geometry version.

Pure Python/numpy. Entries live under ``$KNITCAD_CACHE`` (default: the user
cache directory, e.g. ``~/.cache/knitcad``). An entry is trusted only if it
parses, carries the key it is filed under and holds eight finite cells of the
right shape; anything else is ignored (and rebuilt by the caller).
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import asdict
from pathlib import Path

import numpy as np

from .cells import CellNodes
from .energy import EnergyWeights
from .params import FabricParams

#: Bump when the cell geometry (tables, links, locks, energies) changes.
GEOMETRY_VERSION = 12


def cache_dir() -> Path:
    env = os.environ.get("KNITCAD_CACHE")
    if env:
        return Path(env)
    import platformdirs

    return Path(platformdirs.user_cache_dir("knitcad"))


def cache_key(params: FabricParams, weights: EnergyWeights) -> str:
    blob = json.dumps(
        {"params": params.as_dict(), "weights": asdict(weights), "geometry_version": GEOMETRY_VERSION},
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()[:32]


def entry_path(key: str) -> Path:
    return cache_dir() / f"cells-{key}.json"


def load_cells(params: FabricParams, weights: EnergyWeights) -> tuple[tuple[CellNodes, ...], list[dict]] | None:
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
            if leg.shape != (7, 3) or head.shape != (7, 3) or not (np.all(np.isfinite(leg)) and np.all(np.isfinite(head))):
                return None
            cells.append(CellNodes(leg=leg, head=head))
        if len(cells) != 8:
            return None
        summaries = data.get("summaries", [{}] * 8)
        if not isinstance(summaries, list) or len(summaries) != 8:
            return None
        return tuple(cells), summaries
    except (OSError, ValueError, KeyError, TypeError):
        return None


def store_cells(params: FabricParams, weights: EnergyWeights, cells: tuple[CellNodes, ...], summaries: list[dict]) -> Path | None:
    """Write an entry atomically; a cache that cannot be written is skipped."""
    key = cache_key(params, weights)
    path = entry_path(key)
    data = {
        "key": key,
        "geometry_version": GEOMETRY_VERSION,
        "params": params.as_dict(),
        "weights": asdict(weights),
        "cells": [{"leg": c.leg.tolist(), "head": c.head.tolist()} for c in cells],
        "summaries": summaries,
    }
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".cells-", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "w") as fh:
                json.dump(data, fh)
            os.replace(tmp, path)
        finally:
            if os.path.exists(tmp):
                os.unlink(tmp)
    except OSError:
        return None
    return path

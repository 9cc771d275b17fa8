"""Compiled inner loops of the rod model: elastic energy of the yarns and their contact.

Numba (nopython, cached on disk under a hash of these sources and of the
optimizer's kernels they call, as :mod:`knitcad.solve.kernels` does). Each
kernel returns an energy, its gradient with respect to the control points
(N, 3) and its exact Hessian as COO triplets over node coordinates
(``3 node + axis``); the mathematics is in :mod:`knitcad.rod.energy`.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numba


def _cache_dir() -> Path:
    """The on-disk cache of these kernels, named by a hash of their sources and of the solve kernels they inline."""
    here = Path(__file__).parent
    solve = here.parent.parent / "solve" / "kernels"
    digest = hashlib.sha256(numba.__version__.encode())
    for source in sorted([*here.glob("*.py"), *solve.glob("*.py")]):
        digest.update(source.name.encode() + b"\0" + source.read_bytes())
    name = f"knitcad-rod-kernels-{digest.hexdigest()[:16]}"
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / name
    for parent in (here / "__pycache__", Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "knitcad"):
        if os.access(parent, os.W_OK) or (not parent.exists() and os.access(parent.parent, os.W_OK)):
            return parent / name
    return here / "__pycache__" / name


_config: Any = numba.config
_saved_cache_dir = _config.CACHE_DIR
_config.CACHE_DIR = str(_cache_dir())
try:
    from .contact import contact_energy
    from .elastic import elastic_energy
finally:
    _config.CACHE_DIR = _saved_cache_dir

__all__ = ["contact_energy", "elastic_energy"]

"""Compiled inner loops of the optimizer: segments, closest points, contacts, energy.

Numba (nopython, compiled once and cached on disk, see :func:`_cache_dir`). Why a
compiler rather than numpy: one evaluation of the cost function is a few
thousand 2 x 2 Newton solves, segment-pair tests and small scatters. As numpy
array code each costs microseconds of interpreter overhead, about 8 ms per
evaluation of a cell; compiled, the same arithmetic takes about a hundredth of
that. The mathematics is documented where it is used
(:mod:`knitcad.solve.energy`, :mod:`knitcad.solve.proximity`); these functions
are its loops, and take the :class:`~knitcad.geometry.curveset.CurveSet`
tables as plain arrays. Conventions: :mod:`.segments`.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from typing import Any

import numba
import numpy as np


def _cache_dir() -> Path:
    """The on-disk cache of compiled kernels, named by a hash of their sources.

    Numba's own cache is keyed by each function's file time stamp only, so a
    kernel that inlines a helper from a sibling module keeps loading stale
    machine code after the helper changes (it did: results then depended on
    which checkout had compiled first). Hashing every kernel source and the
    numba version into the directory name makes any edit a fresh compile.
    ``NUMBA_CACHE_DIR`` is honoured as the parent directory; an installed
    package that cannot write beside itself uses ``~/.cache/knitcad``.
    """
    here = Path(__file__).parent
    digest = hashlib.sha256(numba.__version__.encode())
    for source in sorted(here.glob("*.py")):
        digest.update(source.name.encode() + b"\0" + source.read_bytes())
    name = f"knitcad-kernels-{digest.hexdigest()[:16]}"
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / name
    for parent in (here / "__pycache__", Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "knitcad"):
        if os.access(parent, os.W_OK) or (not parent.exists() and os.access(parent.parent, os.W_OK)):
            return parent / name
    return here / "__pycache__" / name


# The cache locator is chosen when each @njit(cache=True) is decorated, so the
# directory is set around the imports below and restored: no global is left
# changed. If it cannot be created, numba falls back to its usual locations.
_config: Any = numba.config  # its settings are set at run time, unknown to mypy
_saved_cache_dir = _config.CACHE_DIR
_config.CACHE_DIR = str(_cache_dir())
try:
    from .closest import close_pairs, close_pairs_among, refine_one
    from .contacts import contact_minima, crossings
    from .energy import T_BENDING, T_CONTACT, T_CURVATURE, T_LENGTH, T_PENETRATION, energy, group_lengths
    from .hessian import BAND, hessian, to_dense, to_variable_csr
    from .segments import MIN_YARN_SEPARATION, POWER, coefficients, polyline_crossings, segment_boxes
finally:
    _config.CACHE_DIR = _saved_cache_dir

__all__ = [
    "BAND",
    "MIN_YARN_SEPARATION",
    "POWER",
    "T_BENDING",
    "T_CONTACT",
    "T_CURVATURE",
    "T_LENGTH",
    "T_PENETRATION",
    "close_pairs",
    "close_pairs_among",
    "coefficients",
    "contact_minima",
    "crossings",
    "energy",
    "group_lengths",
    "hessian",
    "polyline_crossings",
    "refine_one",
    "segment_boxes",
    "to_dense",
    "to_variable_csr",
    "warm_up",
]


def warm_up() -> str:
    """Compile or load every kernel (the Hessian's too) by running it on two small crossing curves.

    Compiling takes about half a minute on the first run after an install;
    loading the cached code about a second. Returns the numba version.
    """
    # Two 7-node curves crossing in XY, one above the other.
    s = np.linspace(-3.0, 3.0, 7)
    nodes = np.concatenate([np.stack([s, 0 * s, 0 * s + 1.0], 1), np.stack([0 * s, s, 0 * s - 1.0], 1)])
    window = np.concatenate(
        [np.arange(4)[None, :] + np.arange(4)[:, None], 7 + np.arange(4)[None, :] + np.arange(4)[:, None]]
    )
    seg_piece = np.repeat(np.arange(2), 4).astype(np.int64)
    seg_local = np.tile(np.arange(4), 2).astype(np.int64)
    seg_pos = np.tile(np.arange(4) + 0.5, 2)
    active = np.ones(8, dtype=np.bool_)
    seg0 = np.array([0, 4], dtype=np.int64)
    nseg = np.array([4, 4], dtype=np.int64)
    one = np.zeros(1, dtype=np.int64)
    half = np.array([2.0])
    groups = np.arange(8, dtype=np.int64).reshape(2, 4)
    gt = np.array([0.25, 0.75])
    gw = np.array([0.5, 0.5])
    static = (
        window.astype(np.int64),
        seg_piece,
        seg_local,
        seg_piece,
        seg_pos,
        active,
        seg0,
        nseg,
        one,
        one + 1,
        half,
        half,
        groups,
        np.array([6.0, 6.0]),
        0.75,
        1.505,
        12.8,
        1.0,
        1.0,
        1.0,
        100.0,
        1.0,
        1.35,
        1.25,
        16,
        8,
        0.35,
        9,
        gt,
        gt,
        gw,
    )
    energy(nodes, *static)
    band, ci, cj, cv = hessian(nodes, *static)
    to_dense(band, ci, cj, cv)
    var = np.arange(3 * nodes.shape[0], dtype=np.int64)
    to_variable_csr(band, ci, cj, cv, var, np.ones(var.size), var.size)
    coef = coefficients(nodes, window.astype(np.int64))
    close_pairs(
        coef, window.astype(np.int64), seg_piece, seg_local, seg_piece, seg_pos, active, seg0, nseg, 3.0, 6, True
    )
    group_lengths(coef, groups, gt, gw)
    polyline_crossings(nodes[:7, :2].copy(), nodes[7:, :2].copy())
    return f"numba {numba.__version__}"

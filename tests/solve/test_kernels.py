"""Compiled kernels against plain numpy references."""

from __future__ import annotations

import numpy as np
import pytest

from knitcad.solve.kernels import polyline_crossings


def _brute_force_crossings(A: np.ndarray, B: np.ndarray) -> list[tuple[int, int, float, float]]:
    """Every segment pair (i, j) of A (n+1, 2) and B (m+1, 2), half-open [0, 1) on both."""
    out = []
    for i in range(len(A) - 1):
        da = A[i + 1] - A[i]
        for j in range(len(B) - 1):
            db = B[j + 1] - B[j]
            den = da[0] * db[1] - da[1] * db[0]
            if abs(den) <= 1e-14:
                continue
            r = B[j] - A[i]
            ta = (r[0] * db[1] - r[1] * db[0]) / den
            tb = (r[0] * da[1] - r[1] * da[0]) / den
            if 0.0 <= ta < 1.0 and 0.0 <= tb < 1.0:
                out.append((i, j, ta, tb))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_polyline_crossings_match_brute_force(seed: int) -> None:
    rng = np.random.default_rng(seed)
    # Two wiggly polylines running along x, crossing each other many times.
    x = np.linspace(0.0, 40.0, 241)
    A = np.column_stack([x, np.sin(x * 1.3) + 0.2 * rng.standard_normal(x.size)])
    B = np.column_stack([x[::-1] + 0.05, np.cos(x * 0.9) + 0.2 * rng.standard_normal(x.size)])
    i, j, ta, tb = polyline_crossings(A, B)
    got = sorted(zip(i.tolist(), j.tolist(), ta.tolist(), tb.tolist()))
    want = sorted(_brute_force_crossings(A, B))
    assert len(want) > 20  # the case really crosses
    assert [(g[0], g[1]) for g in got] == [(w[0], w[1]) for w in want]
    # Same arithmetic, so the parameters agree to rounding.
    np.testing.assert_allclose([g[2:] for g in got], [w[2:] for w in want], rtol=0, atol=1e-12)
    # Each reported parameter pair is a true intersection point.
    pa = A[i] + ta[:, None] * (A[i + 1] - A[i])
    pb = B[j] + tb[:, None] * (B[j + 1] - B[j])
    np.testing.assert_allclose(pa, pb, rtol=0, atol=1e-9)


def _box_pairs_brute_force(lo: np.ndarray, hi: np.ndarray, margin: float) -> set[tuple[int, int]]:
    """The pairs (a < b) of finite boxes closer than ``margin`` in every axis."""
    ok = np.isfinite(lo).all(axis=1) & np.isfinite(hi).all(axis=1)
    out = set()
    for a in range(len(lo)):
        for b in range(a + 1, len(lo)):
            if ok[a] and ok[b] and np.all(lo[b] <= hi[a] + margin) and np.all(lo[a] <= hi[b] + margin):
                out.add((a, b))
    return out


def _wild_boxes(seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Unit boxes on a strip of rows, some of them non-finite or far out (a line search's wild trial point)."""
    rng = np.random.default_rng(seed)
    lo = np.column_stack([rng.uniform(0, 40, 200), rng.uniform(0, 30, 200), rng.uniform(-1, 1, 200)])
    hi = lo + rng.uniform(0.5, 2.0, (200, 3))
    for k, (a, b) in enumerate([(np.nan, np.nan), (np.nan, 1.0), (-np.inf, np.inf), (1e300, 2e300), (-1e300, 1.0)]):
        lo[10 * k, 1], hi[10 * k, 1] = a, b
    return lo, hi


@pytest.mark.parametrize("seed", [0, 1])
def test_box_pairs_of_non_finite_and_far_boxes_are_a_superset(seed: int) -> None:
    """Boxes at NaN, infinity or 1e300 land in a strip that exists: every near finite pair is still found."""
    from knitcad.solve.kernels.segments import box_pairs

    lo, hi = _wild_boxes(seed)
    got = {tuple(p) for p in box_pairs(lo, hi, 0.5).tolist()}
    want = _box_pairs_brute_force(lo, hi, 0.5)
    assert len(want) > 50
    assert want <= got


STRIP_SCRIPT = """
import sys
import numpy as np
sys.path.insert(0, sys.argv[1])
from test_kernels import _wild_boxes
from knitcad.solve.kernels.segments import box_pairs, sampled_pairs
lo, hi = _wild_boxes(0)
print(len(box_pairs(lo, hi, 0.5)))
nan = np.full((50, 3), np.nan)  # every node of a trial point non-finite
print(len(sampled_pairs(nan, nan, 1.0, np.full((50, 6, 3), np.nan))))
"""


def test_box_pairs_never_index_outside_their_arrays(tmp_path) -> None:
    """With numba's bounds checks on (a fresh compile), non-finite boxes raise no IndexError.

    Before the strip index was clamped, ``int(NaN)`` (-2**63) indexed the
    strip counts: with bounds checks an IndexError, without them a write past
    the array (``knitcad cells -W 1e100`` died of heap corruption).
    """
    import os
    import subprocess
    import sys
    from pathlib import Path

    env = {**os.environ, "NUMBA_BOUNDSCHECK": "1", "NUMBA_CACHE_DIR": str(tmp_path)}
    proc = subprocess.run(
        [sys.executable, "-c", STRIP_SCRIPT, str(Path(__file__).parent)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert [int(x) for x in proc.stdout.split()][1] == 0

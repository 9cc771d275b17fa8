"""The cell cache: round trip, corrupt and stale entries, the key."""

from __future__ import annotations

import numpy as np

from knitcad.api import load_or_optimize_unit_cells
from knitcad.io.cache import cache_key, entry_path, load_unit_cells
from knitcad.params import FabricParams
from knitcad.solve.energy import DEFAULT_WEIGHTS

BASE = FabricParams()


def test_cache_round_trip_and_corrupt_entry(tmp_path, monkeypatch):
    monkeypatch.setenv("KNITCAD_CACHE", str(tmp_path))
    p = FabricParams(wale_spacing=20.0)
    first = load_or_optimize_unit_cells(p)
    assert not first.from_cache
    path = entry_path(cache_key(p, DEFAULT_WEIGHTS))
    assert path.is_file()
    second = load_or_optimize_unit_cells(p)
    assert second.from_cache
    for a, b in zip(first.cells.nodes, second.cells.nodes):
        np.testing.assert_array_equal(a.leg, b.leg)
        np.testing.assert_array_equal(a.head, b.head)
    # A corrupt entry is ignored, never trusted, and rebuilt.
    path.write_text("{ not json")
    assert load_unit_cells(p, DEFAULT_WEIGHTS) is None
    third = load_or_optimize_unit_cells(p)
    assert not third.from_cache
    assert load_unit_cells(p, DEFAULT_WEIGHTS) is not None
    # A stale entry (another key inside) is ignored too.
    text = path.read_text().replace(cache_key(p, DEFAULT_WEIGHTS), "0" * 32)
    path.write_text(text)
    assert load_unit_cells(p, DEFAULT_WEIGHTS) is None
    # --no-cache: neither read nor written.
    path.unlink()
    fourth = load_or_optimize_unit_cells(p, use_cache=False)
    assert not fourth.from_cache and not path.exists()


def test_cache_key_depends_on_parameters_and_weights():
    a = cache_key(BASE, DEFAULT_WEIGHTS)
    assert a != cache_key(BASE.scaled(yarn_radius=0.8), DEFAULT_WEIGHTS)
    assert a != cache_key(BASE, type(DEFAULT_WEIGHTS)(alpha=2.0))
    assert a == cache_key(FabricParams(), DEFAULT_WEIGHTS)


def test_cache_key_depends_on_the_solver_tolerance():
    """A cell minimized to another stationarity tolerance is another entry."""
    from knitcad.solve.energy import STATIONARITY_TOLERANCE

    a = cache_key(BASE, DEFAULT_WEIGHTS)
    assert a == cache_key(BASE, DEFAULT_WEIGHTS, STATIONARITY_TOLERANCE)
    assert a != cache_key(BASE, DEFAULT_WEIGHTS, 10 * STATIONARITY_TOLERANCE)

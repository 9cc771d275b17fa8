"""Shared fixtures: one cell cache for the whole session, never the user's."""

from __future__ import annotations

import os

import pytest


@pytest.fixture(scope="session", autouse=True)
def _session_cell_cache(tmp_path_factory):
    """Optimized cells are cached under a session temporary directory, so the
    test run neither reads nor writes the user's cache and each parameter set
    is optimized once per session."""
    old = os.environ.get("KNITCAD_CACHE")
    os.environ["KNITCAD_CACHE"] = str(tmp_path_factory.mktemp("knitcad-cache"))
    yield
    if old is None:
        os.environ.pop("KNITCAD_CACHE", None)
    else:
        os.environ["KNITCAD_CACHE"] = old

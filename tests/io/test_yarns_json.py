"""yarns.json: format, exact round trip of the centrelines, atomic writes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cases import assemble_spec

from knitcad.geometry.spline import CatmullRom, bernstein
from knitcad.io.yarns_json import YARNS_FORMAT_VERSION, write_yarns_json
from knitcad.knit.pattern import resolve_pattern
from knitcad.params import FabricParams

EXACT = 1e-12
PARAMS = FabricParams()
SPECS = ["jersey:5x4", "rib1x1:6x4", "garter:4x6", "seed:5x5", "paper"]


@pytest.mark.parametrize("spec", SPECS)
def test_yarns_json_round_trip(spec, initial_unit_cells, tmp_path):
    pat, fab = assemble_spec(spec, initial_unit_cells)
    out = write_yarns_json(tmp_path / "yarns.json", fab)
    assert out == tmp_path / "yarns.json"
    # Atomic write: only the target is left behind.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["yarns.json"]
    data = json.loads(out.read_text())
    assert data["format_version"] == YARNS_FORMAT_VERSION
    assert data["parameters"] == PARAMS.as_dict()
    assert data["pattern"] == pat.to_string()
    assert resolve_pattern(data["pattern"]) == pat
    assert len(data["courses"]) == pat.n_rows
    t = np.linspace(0.0, 1.0, 7)
    B = bernstein(t)  # (7, 4)
    for c, d in zip(fab.courses, data["courses"]):
        assert d["name"] == c.name and d["course"] == c.course
        cr = np.array(d["catmull_rom_points"])
        bez = np.array(d["bezier_segments"])
        np.testing.assert_array_equal(cr, c.control_points)  # JSON floats round-trip exactly
        assert bez.shape == (c.n_segments, 4, 3)
        np.testing.assert_array_equal(d["stitch_breaks"], c.stitch_breaks)
        assert abs(d["length"] - c.length) <= 1e-12 * c.length
        # Evaluating the stored Bezier segments reproduces the spline.
        pts = np.einsum("qj,sjd->sqd", B, bez).reshape(-1, 3)
        u = (np.arange(c.n_segments)[:, None] + t[None, :]).reshape(-1)
        np.testing.assert_allclose(pts, CatmullRom(cr).evaluate(u), rtol=0, atol=EXACT)
        np.testing.assert_allclose(pts, c.spline.evaluate(u), rtol=0, atol=EXACT)


def test_yarns_json_failed_write_leaves_old_file_and_no_temp(initial_unit_cells, tmp_path, monkeypatch):
    """Atomic: a write that fails half-way leaves the previous file intact
    and no temporary file behind."""
    _, fab = assemble_spec("paper", initial_unit_cells)
    target = tmp_path / "yarns.json"
    write_yarns_json(target, fab)
    before = target.read_bytes()

    import knitcad.io.atomic as atomic

    def broken_dump(obj, fh, **kw):
        fh.write('{"format": "knitcad-yarns", "trunc')
        raise RuntimeError("disk full")

    monkeypatch.setattr(atomic.json, "dump", broken_dump)
    with pytest.raises(RuntimeError, match="disk full"):
        write_yarns_json(target, fab)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["yarns.json"]

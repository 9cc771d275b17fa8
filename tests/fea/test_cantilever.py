"""The element-accuracy check: a straight tube clamped at one end, a tip load, against Euler-Bernoulli."""

from __future__ import annotations

import pytest

from knitcad.fea.cantilever import euler_bernoulli_deflection, hex_cantilever_mesh, run_cantilever


def test_cantilever_default_hex_within_5_percent(ccx, tmp_path):
    """A straight tube of 40 R, clamped, tip load: Euler-Bernoulli within 5 % (measured -0.29 %)."""
    R = 0.75
    L = 40 * R
    mesh = hex_cantilever_mesh(R, L)
    assert mesh.element_type == "C3D20R" and mesh.settings.around == 8
    res = run_cantilever(mesh, tmp_path, length=L, radius=R)
    assert res.reference == pytest.approx(euler_bernoulli_deflection(0.01, L, R, 1000.0))
    assert res.deflection > 0
    assert abs(res.error) < 0.05
    assert abs(res.error) < 0.01  # the measured value; a regression in the section or the extrusion shows here


def test_cantilever_deck_uses_the_shared_step_frame(tmp_path, monkeypatch):
    """The deck as CalculiX would read it: clamp, tip loads in +Y summing to P, one static step."""
    import knitcad.fea.cantilever as cantilever

    def fake_run(inp, workdir, **kw):
        raise RuntimeError(inp.read_text())

    monkeypatch.setattr(cantilever, "run_calculix", fake_run)
    R, L = 0.75, 30.0
    with pytest.raises(RuntimeError) as info:
        run_cantilever(hex_cantilever_mesh(R, L), tmp_path, length=L, radius=R, load=0.01)
    text = str(info.value)
    step = text[text.index("*STEP") :]
    assert step.startswith("*STEP\n*STATIC\n*BOUNDARY\nCLAMP, 1, 3\n*CLOAD\n")
    assert step.endswith("*NODE PRINT, NSET=CLAMP, TOTALS=ONLY\nRF\n*NODE FILE\nU\n*END STEP\n")
    loads = [float(line.split(",")[2]) for line in step.split("*CLOAD\n")[1].split("*NODE PRINT")[0].splitlines()]
    assert sum(loads) == pytest.approx(0.01, rel=1e-8)  # the deck's 10 digits; corner loads of 8-node faces are < 0
    assert "*MATERIAL, NAME=YARN\n*ELASTIC\n1000., 0.35\n*SOLID SECTION, ELSET=YARN, MATERIAL=YARN\n" in text

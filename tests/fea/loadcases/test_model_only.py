"""The load ``none``: the model data only, for a free-edge fabric or a periodic cell."""

from __future__ import annotations

import pytest

from knitcad.errors import ParameterError
from knitcad.fea.deck import write_inp
from knitcad.fea.loadcases import FabricExtent, NoStep
from knitcad.fea.options import MeshOptions
from knitcad.loads import LoadName
from knitcad.params import FabricParams


def test_no_step_and_no_springs(mesh2, tmp_path):
    d = write_inp(mesh2, tmp_path / "m.inp", contact_pairs=[(0, 1)], load_case=NoStep())
    text = (tmp_path / "m.inp").read_text()
    assert "*STEP" not in text and "SPRING" not in text and "*NODE PRINT" not in text
    assert text.rstrip().endswith("C01_NEAR_C00, C00_NEAR_C01")  # the contact pair is the last card
    assert (d.load, d.fixed_sets, d.pulled_sets, d.load_report) == (LoadName.NONE, (), (), {})


def test_the_model_only_takes_either_fabric():
    case = NoStep.from_options(LoadName.NONE, MeshOptions(load="none"), FabricExtent(FabricParams(), 2, 2))
    assert case == NoStep() and case.load is LoadName.NONE
    case.check(periodic=True)
    case.check(periodic=False)
    with pytest.raises(ParameterError, match="--run-ccx with --load none: the deck has no step"):
        MeshOptions(load="none", run_ccx=True)

"""Old public names work for one release and warn (CHANGELOG.md lists every rename)."""

from __future__ import annotations

import pytest

import knitcad


@pytest.mark.parametrize(
    ("old", "new"),
    [("CellLibrary", "UnitCellLibrary"), ("load_or_optimize_cells", "load_or_optimize_unit_cells")],
)
def test_old_top_level_names_warn_and_are_the_new_ones(old: str, new: str) -> None:
    with pytest.warns(DeprecationWarning, match=f"knitcad.{old} is deprecated.*knitcad.{new}"):
        value = getattr(knitcad, old)
    assert value is getattr(knitcad, new)


@pytest.mark.parametrize(("old", "new"), [("geometry", "measurements"), ("library", "unit_cells")])
def test_old_fabric_model_attributes_warn_and_forward(old: str, new: str) -> None:
    fabric = knitcad.build("kp;pk")
    with pytest.warns(DeprecationWarning, match=f"FabricModel.{old} is deprecated"):
        value = getattr(fabric, old)
    assert value is getattr(fabric, new)


def test_old_periodic_cell_name_forwards() -> None:
    cell = knitcad.build("k", periodic=True)
    with pytest.warns(DeprecationWarning, match="FabricModel.cell is deprecated"):
        assert cell.cell is cell.periodic_cell

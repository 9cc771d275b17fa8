"""What every load case is: one class for each load of the deck, asked by the writer for its plan."""

from __future__ import annotations

import pytest

from knitcad.errors import ParameterError
from knitcad.fea.loadcases import LOAD_CASES, FabricExtent, LoadCase, NoStep, PeriodicStep, SmallStep, TensionStep
from knitcad.fea.loadcases import load_case as make
from knitcad.fea.loadcases.base import cap_nodes
from knitcad.fea.options import MeshOptions
from knitcad.loads import FE_LOADS, LoadName
from knitcad.params import FabricParams

FABRIC = FabricExtent(FabricParams(), 4, 3)


def test_every_load_of_the_deck_has_its_class():
    assert set(LOAD_CASES) == set(FE_LOADS) and LoadName.FREE not in LOAD_CASES
    for name, cls in LOAD_CASES.items():
        assert issubclass(cls, LoadCase) and name in cls.names
        case = make(name, MeshOptions(), FABRIC)
        assert isinstance(case, cls) and case.load is name
    assert {cls for cls in LOAD_CASES.values()} == {SmallStep, TensionStep, PeriodicStep, NoStep}


def test_the_fabric_extent_is_n_wales_by_m_courses():
    p = FabricParams()
    assert (FABRIC.width, FABRIC.height) == (4 * p.wale_spacing, 3 * p.course_spacing)


@pytest.mark.parametrize("name", list(FE_LOADS))
def test_each_load_case_checks_the_fabric_kind_by_the_one_rule(name):
    """A load case refuses the other kind of fabric with knitcad.loads.check_load's own message."""
    case = make(name, MeshOptions(), FABRIC)
    for periodic in (False, True):
        if (periodic and name.free_edge) or (not periodic and name.periodic):
            with pytest.raises(ParameterError, match="periodic"):
                case.check(periodic=periodic)
        else:
            case.check(periodic=periodic)


def test_cap_nodes_are_both_caps_of_the_courses(mesh2):
    import numpy as np

    both = cap_nodes(mesh2, [0, 1])
    expect = np.unique(np.concatenate([*mesh2.courses[0].cap_nodes, *mesh2.courses[1].cap_nodes]))
    np.testing.assert_array_equal(both, expect)
    assert cap_nodes(mesh2, []).size == 0

"""The load names and the one rule of which fabric takes which load (knitcad.loads)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from knitcad.errors import ParameterError
from knitcad.loads import FE_LOADS, LoadName, check_load, default_load


def test_names_and_kinds():
    assert [n.value for n in FE_LOADS] == [
        "small", "tension-course", "tension-wale", "none", "strain-xx", "strain-yy", "strain-xy"
    ]  # fmt: skip
    assert {n for n in LoadName if n.periodic} == {
        LoadName.STRAIN_XX, LoadName.STRAIN_YY, LoadName.STRAIN_XY, LoadName.FREE
    }  # fmt: skip
    assert {n for n in LoadName if n.free_edge} == {LoadName.SMALL, LoadName.TENSION_COURSE, LoadName.TENSION_WALE}
    assert not LoadName.NONE.periodic and not LoadName.NONE.free_edge  # either fabric
    assert not LoadName.FREE.fe  # the rod model's rest state: no FE deck takes it
    assert (default_load(False), default_load(True)) == (LoadName.SMALL, LoadName.STRAIN_XX)


def test_check_load_takes_names_and_defaults():
    assert check_load(None, False) is LoadName.SMALL and check_load(None, periodic=True) is LoadName.STRAIN_XX
    assert check_load("tension-wale", False) is LoadName.TENSION_WALE
    assert check_load(LoadName.NONE, True) is LoadName.NONE
    assert check_load("free", True, allowed=(LoadName.FREE, LoadName.STRAIN_XX)) is LoadName.FREE


@pytest.mark.parametrize(
    ("load", "periodic", "flags", "message"),
    [
        # The command line's words (knitcad mesh prints them, exit 2).
        ("tension-course", True, True,
         "--load tension-course does not combine with --periodic: a periodic cell takes strain-xx, strain-yy, "
         "strain-xy or none"),
        ("strain-xx", False, True, "--load strain-xx is a periodic cell's load case: add --periodic"),
        # The Python API's.
        ("small", True, False,
         "a periodic cell takes load strain-xx, strain-yy or strain-xy (or none), not 'small': the free-edge load "
         "cases do not combine with --periodic"),
        ("strain-xy", False, False, "load 'strain-xy' needs a periodic cell: build the fabric with periodic=True"),
        ("free", True, True, "load must be one of small, tension-course, tension-wale, none, strain-xx, strain-yy, "
                             "strain-xy, got 'free'"),
        ("pull", False, False, "load must be one of small, "),
    ],
)  # fmt: skip
def test_check_load_says_what_is_wrong(load, periodic, flags, message):
    with pytest.raises(ParameterError) as info:
        check_load(load, periodic, flags=flags)
    assert str(info.value).startswith(message), str(info.value)


def test_the_allowed_loads_name_the_cell_loads():
    allowed = (LoadName.FREE, LoadName.STRAIN_XX, LoadName.SMALL)
    with pytest.raises(ParameterError, match="a periodic cell takes load free or strain-xx, not .small."):
        check_load("small", True, allowed=allowed, flags=False)


def test_importing_the_loads_is_light():
    code = "import sys, knitcad.loads\nassert 'numpy' not in sys.modules, 'numpy'\n"
    subprocess.run([sys.executable, "-c", code], check=True)

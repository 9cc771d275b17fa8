"""Every choice of the mesh stage in one value: what MeshOptions takes, refuses and resolves; light to import."""

from __future__ import annotations

import subprocess
import sys

import pytest

from knitcad.errors import ParameterError
from knitcad.fea.materials import Material, TransverselyIsotropic
from knitcad.fea.options import MeshOptions
from knitcad.loads import LoadName


def test_importing_the_options_loads_no_heavy_module():
    """The CLI builds MeshOptions before any mesh: no numpy, scipy, gmsh, meshio or matplotlib behind it."""
    code = (
        "import sys, knitcad.fea.options\n"
        "heavy = [m for m in ('numpy', 'scipy', 'gmsh', 'meshio', 'matplotlib', 'cadquery', 'OCP') if m in sys.modules]\n"
        "assert not heavy, heavy\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_defaults_are_the_measured_ones():
    o = MeshOptions()
    assert (o.elements, o.resolved_element_type, o.around, o.load, o.strain, o.friction) == (
        "hex", "C3D20R", 8, None, 0.01, 0.2
    )  # fmt: skip
    assert o.material == Material() and (o.run_ccx, o.ccx_timeout, o.threads) == (False, 600.0, 2)
    s = o.hex_settings()
    assert (s.element_type, s.around, s.element_size) == ("C3D20R", 8, None)
    assert MeshOptions(elements="tet").resolved_element_type == "C3D4"
    assert MeshOptions(elements="tet", order=2).resolved_element_type == "C3D10"
    assert MeshOptions(element_type="c3d8").element_type == "C3D8"


def test_values_are_taken_by_name_and_as_tuples():
    assert MeshOptions(load="tension-wale").load is LoadName.TENSION_WALE
    assert MeshOptions(increment=[0.1, 1, 1e-5, 0.25]).increment == (0.1, 1.0, 1e-5, 0.25)
    assert MeshOptions(material=None).material == Material()  # None is the default


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"elements": "quad"}, "elements must be 'hex' or 'tet', got 'quad'"),
        ({"load": "free"}, "load must be one of small, tension-course, tension-wale, none, strain-xx, strain-yy, "
                           "strain-xy, got 'free'"),
        ({"load": "pull"}, "load must be one of small, "),
        ({"order": 3}, "order must be 1 or 2, got 3"),
        ({"order": 2}, "--order applies to tetrahedra"),
        ({"element_type": "C3D10"}, "element type C3D10 is not a hexahedron"),
        ({"elements": "tet", "element_type": "C3D8"}, "element type C3D8 is not a tetrahedron"),
        ({"elements": "tet", "element_type": "C3D4", "order": 2}, "element type C3D4 contradicts order 2"),
        ({"around": 10}, "around must be a multiple of 4 and at least 8, got 10"),
        ({"element_size": -1.0}, "element size must be a positive number, got -1.0"),
        ({"strain": 1.5}, "strain is a fraction (0.05 = 5 %), must be below 1, got 1.5"),
        ({"friction": -0.1}, "friction must be a number >= 0, got -0.1"),
        ({"ccx_timeout": 0}, "CalculiX timeout must be a positive number, got 0"),
        ({"material": "nylon"}, "material must be a Material or TransverselyIsotropic, got 'nylon'"),
        ({"increment": (0.1, 1.0)}, "increment must be 4 positive numbers"),
        ({"threads": 0}, "threads must be a positive integer, got 0"),
        ({"elements": "tet", "load": "strain-xx"}, "a periodic cell is meshed with hexahedra only (--elements hex)"),
        ({"run_ccx": True, "load": "none"}, "--run-ccx with --load none: the deck has no step"),
        ({"elements": "tet", "material": TransverselyIsotropic()}, "a transversely isotropic material needs --elements hex"),
    ],
)  # fmt: skip
def test_bad_values_name_what_is_wrong(options: dict, message: str):
    with pytest.raises(ParameterError) as info:
        MeshOptions(**options)
    assert str(info.value).startswith(message), str(info.value)

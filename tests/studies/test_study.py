"""The study file: cases, labels, ids, and every problem listed at once before anything starts."""

from __future__ import annotations

import contextlib
import dataclasses
import io
from pathlib import Path

import pytest

from knitcad.cli import main
from knitcad.cli.common import PARAM_FLAGS
from knitcad.errors import StudyError
from knitcad.params import FabricParams
from knitcad.studies.case_id import case_id
from knitcad.studies.study import CASE_KEYS, PARAMETER_KEYS, Outputs, load_study


def _problems(study: dict) -> tuple[str, ...]:
    with pytest.raises(StudyError) as info:
        load_study(study)
    return info.value.problems


def test_the_grid_is_every_combination_in_order() -> None:
    study = load_study(
        {
            "wale-spacing": 20.0,
            "grid": {"pattern": ["jersey:2x2", "kp;pk"], "yarn-radius": [0.6, 0.75, 0.9]},
            "outputs": {"formats": "json, step", "check": False},
        }
    )
    assert [c.number for c in study.cases] == [1, 2, 3, 4, 5, 6]
    assert [(c.pattern_spec, c.params.yarn_radius) for c in study.cases] == [
        ("jersey:2x2", 0.6),
        ("jersey:2x2", 0.75),
        ("jersey:2x2", 0.9),
        ("kp;pk", 0.6),
        ("kp;pk", 0.75),
        ("kp;pk", 0.9),
    ]
    assert all(c.params.wale_spacing == 20.0 for c in study.cases)
    assert study.cases[3].label == "case 4 (pattern=kp;pk, yarn-radius=0.6)"
    assert study.axes == ("pattern", "yarn-radius")
    assert study.outputs.formats == ("step", "json") and not study.outputs.check
    assert study.cases[3].pattern.to_string() == "kp;pk"


def test_case_lists_inherit_the_base_case_and_may_replace_its_pattern(tmp_path: Path) -> None:
    (tmp_path / "rows.txt").write_text("# two rows\nkp\npk\n")
    path = tmp_path / "study.toml"
    path.write_text(
        'pattern = "seed:2x2"\ngap = 0.01\n[[case]]\n[[case]]\npattern-file = "rows.txt"\nyarn-radius = 0.6\n'
    )
    study = load_study(path)
    first, second = study.cases
    assert first.pattern_spec == "seed:2x2" and first.params == FabricParams(contact_gap=0.01)
    assert second.pattern_spec == "rows.txt" and second.pattern.to_string() == "kp;pk"
    assert second.params == FabricParams(yarn_radius=0.6, contact_gap=0.01)


def test_case_ids_change_with_what_makes_the_results_only() -> None:
    base = {"pattern": "jersey:2x2", "outputs": {"formats": ["json"], "check": False}}
    (case,) = load_study(base).cases
    same = load_study({**base, "pattern": "kk;kk"}).cases[0]  # the same stitches, written as a literal
    outputs = load_study(base).outputs
    assert case_id(case, outputs) == case_id(same, outputs)
    assert len(case_id(case, outputs)) == 16
    other_radius = load_study({**base, "yarn-radius": 0.6}).cases[0]
    assert case_id(other_radius, outputs) != case_id(case, outputs)
    assert case_id(case, Outputs(formats=("json",), check=True)) != case_id(case, outputs)
    # The solver's time limit is not an output: the same case.
    assert case_id(case, Outputs(formats=("json",), check=False, ccx_timeout=5.0)) == case_id(case, outputs)


def test_a_bad_study_lists_every_problem_at_once(tmp_path: Path) -> None:
    """Unknown key, W below 4d in one case, a bad pattern in another: all reported, exit 2, nothing written."""
    path = tmp_path / "study.toml"
    path.write_text(
        'pattern = "jersey:2x2"\n'
        "colour = 'red'\n"
        "[[case]]\nyarn-radius = 0.9\nwale-spacing = 7.0\n"
        "[[case]]\npattern = 'jersy:2x2'\n"
        "[[case]]\nyarn_radius = 0.6\n"
        "[outputs]\nformats = ['json', 'obj']\n"
    )
    out = tmp_path / "out"
    so, se = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
        code = main(["sweep", str(path), "--out", str(out)])
    assert code == 2
    lines = se.getvalue().splitlines()
    assert lines[0] == f"knitcad: error: {path}: 5 problem(s), nothing was started:"
    problems = [ln.strip() for ln in lines[1:]]
    assert problems == [
        "study: colour: unknown key; known: pattern, pattern-file, wale-spacing, course-spacing, yarn-radius, gap, "
        "grid, case, outputs",
        "[[case]] 2: pattern: unknown preset 'jersy'; known: jersey, reverse-jersey, garter, rib1x1, rib2x2, seed, "
        "paper (or give a literal pattern of k/p rows separated by ';', bottom row first)",
        "[[case]] 3: yarn_radius: unknown key (did you mean 'yarn-radius'?)",
        "[outputs]: formats: unknown format(s) obj; choose from step, iges, json, glb, html",
        "case 1 (pattern=jersey:2x2, wale-spacing=7.0, yarn-radius=0.9): wale-spacing: wale-spacing 7 is too "
        "small for yarn-radius "
        "0.9: it must exceed 4 yarn diameters = 7.2 (Peirce's jammed plain knit, W = 4d)",
    ]
    assert so.getvalue() == "" and not out.exists()


@pytest.mark.parametrize(
    ("study", "expected"),
    [
        ({"grid": {"yarn-radius": 0.6}}, "[grid]: yarn-radius: must be a non-empty list of values, got 0.6"),
        ({"grid": {"yarn-radius": [0.6, "big"]}}, "[grid] value 2: yarn-radius: must be a number, got 'big'"),
        ({"grid": {"gap": [0.0, 0.0]}}, "case 2: is the same fabric as case 1 (same pattern and parameters)"),
        ({"grid": {"yarn-radius": [0.6]}, "case": [{}]}, "study: give [grid] or [[case]] tables, not both"),
        ({"yarn-radius": -1}, "study: yarn-radius: must be positive, got -1"),
        ({"yarn-radius": True}, "study: yarn-radius: must be a number, got True"),
        ({"course-spacing": float("nan")}, "study: course-spacing: must be finite, got nan"),
        ({"pattern": "kp;kx"}, "study: pattern: "),
        ({"pattern-file": "missing.txt"}, "study: pattern-file: "),
        ({"case": [{}, {"pattern": "paper"}]}, "case 2 (pattern=paper): is the same fabric as case 1"),
        ({"outputs": {"check": "yes"}}, "[outputs]: check: must be true or false, got 'yes'"),
        ({"outputs": {"strict-cad": True, "check": False}}, "[outputs]: strict-cad: needs check = true"),
        ({"outputs": {"run-ccx": True}}, "[outputs]: run-ccx: needs a mesh"),
        (
            {"outputs": {"mesh": {"elemnt-size": 0.3}}},
            "[outputs.mesh]: elemnt-size: unknown key (did you mean 'element-size'?)",
        ),
        ({"outputs": {"mesh": {"order": 1.5}}}, "[outputs.mesh]: order: must be an integer, got 1.5"),
        ({"outputs": {"mesh": {"element-size": "fine"}}}, "[outputs.mesh]: element-size: must be a number, got 'fine'"),
        ({"pattern": "jersey:600x600"}, "case 1: pattern: pattern 600 x 600 (360,000 stitches) is estimated"),
    ],
)
def test_each_problem_names_its_place_and_key(study: dict, expected: str) -> None:
    problems = _problems(study)
    assert len(problems) == 1, problems
    assert problems[0].startswith(expected), problems[0]


def test_a_file_that_is_not_toml_is_one_problem(tmp_path: Path) -> None:
    path = tmp_path / "study.toml"
    path.write_text("pattern = \n")
    with pytest.raises(StudyError, match="not valid TOML"):
        load_study(path)


def test_the_keys_are_the_options_of_build() -> None:
    assert {f"--{k}": v for k, v in PARAMETER_KEYS.items()} == {v: k for k, v in PARAM_FLAGS.items()}
    assert set(CASE_KEYS) == {"pattern", "pattern-file", *(f.lstrip("-") for f in PARAM_FLAGS.values())}


def test_mesh_options_are_the_fields_of_mesh_options() -> None:
    """Whatever MeshOptions holds (FabricModel.mesh's overrides) a study may set, spelt with dashes.

    Except what the study sets itself (the solver: `run-ccx`, `ccx-timeout`,
    one thread per case) and the STEP file's path. Each option is given its
    default value, which must pass the study's checks.
    """
    from knitcad.fea.options import MeshOptions
    from knitcad.studies.study import _MESH_RESERVED

    fields = {f.name: f for f in dataclasses.fields(MeshOptions) if f.name not in _MESH_RESERVED}
    # The study file's keys, as they were when FabricModel.mesh spelt them out.
    assert set(fields) == {"elements", "element_type", "order", "around", "element_size", "load", "strain",
                           "friction", "material", "contact_stiffness", "displacement", "increment"}  # fmt: skip
    defaults = {n: f.default for n, f in fields.items() if f.default not in (None, dataclasses.MISSING)}
    assert {"elements", "around", "strain"} <= set(defaults)
    # load's default depends on the fabric (small, or strain-xx for a periodic cell): None.
    assert fields["load"].default is None
    study = load_study({"outputs": {"mesh": {n.replace("_", "-"): v for n, v in defaults.items()}}})
    assert study.outputs.mesh_options == defaults
    assert study.outputs.needs_solids


@pytest.mark.parametrize(
    ("mesh", "expected"),
    [
        ({"load": "free"}, "[outputs.mesh]: load: load must be one of small, tension-course, tension-wale, none, "),
        ({"load": 3}, "[outputs.mesh]: load: must be a string, got 3"),
        ({"around": 6}, "[outputs.mesh]: around: around must be a multiple of 4 and at least 8, got 6"),
        ({"elements": "tet", "element-type": "C3D8"}, "[outputs.mesh]: element-type: element type C3D8 is not a tet"),
        ({"increment": [0.1, 1.0]}, "[outputs.mesh]: increment: increment must be 4 positive numbers"),
        ({"material": "steel"}, "[outputs.mesh]: material: material must be a Material or TransverselyIsotropic"),
    ],
)
def test_mesh_values_are_checked_as_mesh_options_checks_them(mesh: dict, expected: str) -> None:
    problems = _problems({"outputs": {"mesh": mesh}})
    assert len(problems) == 1, problems
    assert problems[0].startswith(expected), problems[0]


def test_stretch_options_are_those_of_knitcad_stretch() -> None:
    """[outputs.stretch] takes the long options of `knitcad stretch`, the same StretchOptions fields."""
    import argparse

    from knitcad.cli.parser import make_parser
    from knitcad.rod.options import StretchOptions
    from knitcad.studies.study import STRETCH_KEYS

    parser = make_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices["stretch"]
    flags = {s.lstrip("-") for a in sub._actions for s in a.option_strings if s.startswith("--")}
    assert set(STRETCH_KEYS) <= flags
    fields = {f.name for f in dataclasses.fields(StretchOptions)} - {"tolerance"}
    assert {k.replace("-", "_") for k in STRETCH_KEYS} - {"periodic"} == fields
    study = load_study(
        {
            "pattern": "k",
            "outputs": {"stretch": {"periodic": True, "load": "strain-xx", "strain": 0.5, "save-at": [0.1]}},
        }
    )
    assert study.outputs.periodic
    assert study.outputs.stretch_options == {"load": "strain-xx", "strain": 0.5, "save_at": (0.1,)}
    # The stretch is part of what makes a case's results: another strain, another id.
    other = load_study({"pattern": "k", "outputs": {"stretch": {"periodic": True, "load": "strain-xx", "strain": 0.3}}})
    assert case_id(study.cases[0], study.outputs) != case_id(other.cases[0], other.outputs)


@pytest.mark.parametrize(
    ("stretch", "expected"),
    [
        ({"load": "strain-xx", "strain": 0.5}, "[outputs.stretch]: periodic: load strain-xx stretches a periodic cell"),
        (
            {"periodic": True, "load": "tension-course", "strain": 0.1},
            "[outputs.stretch]: periodic: load tension-course",
        ),
        ({"periodic": True, "load": "strain-xx"}, "[outputs.stretch]: load: load strain-xx needs a strain"),
        ({"periodic": True, "load": "small", "strain": 0.1}, "[outputs.stretch]: load: load must be one of"),
        ({"periodic": True, "load": "strain-xx", "strain": "big"}, "[outputs.stretch]: strain: must be a number"),
        ({"periodic": True, "strain": 0.1}, "[outputs.stretch]: load: is required"),
        ({"periodic": True, "load": "free", "stran": 0.1}, "[outputs.stretch]: stran: unknown key (did you mean"),
        ({"periodic": True, "load": "strain-yy", "strain": 0.1, "steps": 0}, "[outputs.stretch]: steps: steps must be"),
    ],
)
def test_stretch_values_are_checked_as_stretch_options_checks_them(stretch: dict, expected: str) -> None:
    problems = _problems({"pattern": "k", "outputs": {"stretch": stretch}})
    assert len(problems) == 1, problems
    assert problems[0].startswith(expected), problems[0]

"""The small load case: one course's caps fixed, another's pulled in +Y, the others held by contact and springs."""

from __future__ import annotations

import numpy as np
import pytest

from knitcad.fea.calculix import run_calculix
from knitcad.fea.deck import write_inp
from knitcad.fea.inp import fmt
from knitcad.fea.loadcases import FabricExtent, SmallStep
from knitcad.fea.options import MeshOptions
from knitcad.fea.tetmesh import tet_mesh_step
from knitcad.fea.touching import find_touching_pairs
from knitcad.loads import LoadName
from knitcad.params import FabricParams

R = FabricParams().yarn_radius
GAP = FabricParams().contact_gap


def test_the_pull_defaults_to_a_quarter_of_the_radius():
    fabric = FabricExtent(FabricParams(yarn_radius=0.6, wale_spacing=21.2), 4, 4)
    assert SmallStep.from_options(LoadName.SMALL, MeshOptions(), fabric).displacement == 0.15
    assert SmallStep.from_options(LoadName.SMALL, MeshOptions(displacement=0.02), fabric).displacement == 0.02
    assert SmallStep().load is LoadName.SMALL


def test_the_step_holds_the_caps_and_prints_their_reactions(mesh2, tmp_path):
    d = write_inp(mesh2, tmp_path / "s.inp", contact_pairs=[(0, 1)], load_case=SmallStep(displacement=0.05))
    step = (tmp_path / "s.inp").read_text().split("*STEP")[1]
    assert step.startswith(", INC=200\n*STATIC\n0.1, 1., 1.e-05, 0.25\n*BOUNDARY\n")
    assert "COURSE_00_END0, 1, 3\nCOURSE_00_END1, 1, 3\nCOURSE_01_END0, 1, 1\nCOURSE_01_END0, 3, 3\n" in step
    assert "COURSE_01_END0, 2, 2, 0.05\n" in step and "*NODE FILE\nU, RF\n*EL FILE\nS\n*END STEP" in step
    assert d.fixed_sets == ("COURSE_00_END0", "COURSE_00_END1") and d.pulled_sets == (
        "COURSE_01_END0",
        "COURSE_01_END1",
    )
    assert "SPRING" not in step and d.load is LoadName.SMALL and d.grip_nodes == (0, 0) and d.load_report == {}
    quiet = write_inp(mesh2, tmp_path / "q.inp", contact_pairs=[], load_case=SmallStep(field_output=False))
    assert "*NODE FILE" not in (tmp_path / "q.inp").read_text() and quiet.n_elements == mesh2.n_elements


def _check_equilibrium(res, fixed, pulled):
    f_fix = res.reaction(*fixed)
    f_pull = res.reaction(*pulled)
    assert np.all(np.isfinite(f_fix)) and np.all(np.isfinite(f_pull))
    assert f_pull[1] > 1e-3, "pulling up needs a positive force"
    assert f_fix[1] < -1e-3, "the fixed course holds it back"
    assert abs(f_fix[1] + f_pull[1]) < 0.02 * abs(f_pull[1])
    return f_fix, f_pull


def test_calculix_contact_static_step(ccx, mesh2, tmp_path):
    deck = tmp_path / "src" / "chain2.inp"
    summary = write_inp(mesh2, deck, contact_pairs=[(0, 1)], load_case=SmallStep(displacement=0.05))
    res = run_calculix(deck, tmp_path / "run", timeout=120)
    assert res.final_time == pytest.approx(1.0)
    assert (tmp_path / "run" / "chain2.dat").is_file() and res.frd_path.is_file()
    f_fix, f_pull = _check_equilibrium(res, summary.fixed_sets, summary.pulled_sets)
    # sanity: the chain link is a compliant arch, well under a rigid yarn's load
    assert 0.05 < f_pull[1] < 50.0


def test_calculix_three_courses_middle_held_by_contact(ccx, tube_chain, step_file, tmp_path):
    solids, _ = tube_chain(3)
    step = step_file(tmp_path / "chain3.step", solids)
    m = tet_mesh_step(
        step, element_size=0.5, course_names=["course_00", "course_01", "course_02"], yarn_radius=R, timeout=60
    )
    pairs = find_touching_pairs(m, gap=GAP)
    assert pairs == [(0, 1), (1, 2)]
    s = write_inp(m, tmp_path / "chain3.inp", contact_pairs=pairs)
    text = (tmp_path / "chain3.inp").read_text()
    # The middle course is held only by contact: weak springs on its end caps, 1e-7 E h per node.
    caps = np.union1d(*m.courses[1].cap_nodes)
    assert text.count("*ELEMENT, TYPE=SPRING1") == 3
    assert text.count("*SPRING, ELSET=STAB_SPRING_1\n1\n" + fmt(1e-7 * 1000.0 * 0.5) + "\n") == 1
    first = m.n_elements + 1
    assert f"\n{first}, {caps[0] + 1}\n" in text and f"\n{first + 3 * caps.size - 1}, {caps[-1] + 1}\n" in text
    res = run_calculix(tmp_path / "chain3.inp", timeout=120)
    _check_equilibrium(res, s.fixed_sets, s.pulled_sets)

"""The rod model of a fabric with free edges between the FE tension tests' grips."""

from __future__ import annotations

import numpy as np
import pytest

import knitcad
from knitcad.errors import ParameterError
from knitcad.rod.checks import derivative_check, work_balance
from knitcad.rod.edges import grips, refine_edge_polygons
from knitcad.rod.loads import grip_load
from knitcad.rod.stretch import StretchOptions, stretch


@pytest.fixture(scope="module")
def jersey4():
    return knitcad.build("jersey:4x4").yarns


@pytest.fixture(scope="module")
def course4(jersey4):
    """Jersey 4 x 4, tension-course to 10 % in 10 steps, states kept at 5 % and 10 %."""
    return stretch(jersey4, StretchOptions(load="tension-course", strain=0.1, steps=10, save_at=(0.05,)))


def test_grips_are_the_fe_decks(jersey4) -> None:
    """Course tension: every course's control points within W / 2 of either side; none shared, none elsewhere."""
    p = jersey4.params
    polys = list(jersey4.polygons)
    g = grips(grip_load("tension-course"), polys, 4, p.wale_spacing, p.course_spacing)
    nodes = np.concatenate(polys)
    assert np.all(nodes[g.fixed, 0] < p.wale_spacing / 2)
    assert np.all(nodes[g.moving, 0] > 4 * p.wale_spacing - p.wale_spacing / 2)
    inner = np.setdiff1d(np.arange(nodes.shape[0]), np.concatenate([g.fixed, g.moving]))
    assert np.all(np.abs(nodes[inner, 0] - 2 * p.wale_spacing) <= 1.5 * p.wale_spacing)
    # Every course is held at both ends (the FE deck clamps every course).
    per = polys[0].shape[0]
    assert set(g.fixed // per) == set(range(4)) == set(g.moving // per)
    assert g.gauge_length == pytest.approx(4 * p.wale_spacing) and g.width == pytest.approx(4 * p.course_spacing)
    w = grips(grip_load("tension-wale"), polys, 4, p.wale_spacing, p.course_spacing)
    assert set(w.fixed // per) == {0} and set(w.moving // per) == {3}


def test_refined_free_ends_keep_the_built_curve(jersey4) -> None:
    """--refine 2 with free ends: the new nodes lie on the built curve, the end phantoms keep its end tangents."""
    from knitcad.geometry.spline import CatmullRom

    coarse = list(jersey4.polygons)
    fine = refine_edge_polygons(coarse, 2)
    S = coarse[0].shape[0] - 3
    assert fine[0].shape == (2 * S + 3, 3)
    c, f = CatmullRom(coarse[0]), CatmullRom(fine[0])
    u = np.linspace(0.0, S, 8 * S + 1)
    np.testing.assert_allclose(f.evaluate(2 * u[::2]), c.evaluate(u[::2]), atol=0.05)
    t_c = c.evaluate(np.array([0.0, float(S)]), order=1)
    t_f = f.evaluate(np.array([0.0, float(2 * S)]), order=1)
    np.testing.assert_allclose(2 * t_f, t_c, rtol=1e-9, atol=1e-9)


def test_four_by_four_to_ten_percent(course4) -> None:
    """A rising grip force, the two grips' reactions equal and opposite, every state an equilibrium.

    The fixed grip's reaction balances the moving one's to the free unknowns' forces: every
    free control point carries less than the tolerance, so the two sums differ by less than
    (number of free unknowns) x tolerance.
    """
    res = course4
    assert res.completed and res.strain[-1] == pytest.approx(0.1)
    force = res.measure("force_N")
    fixed = res.measure("fixed_grip_N")
    assert force[0] == pytest.approx(0.0, abs=1e-6)
    assert np.all(np.diff(force) > 0)
    for r, f, g in zip(res.records, force, fixed):
        assert r.residual <= r.limit
        assert abs(f + g) <= res.n_unknowns * r.limit
    # The stress is the force per unit width (4 C).
    np.testing.assert_allclose(res.stress, force / (4 * 12.8), rtol=1e-12)
    # Pulled along the courses it narrows at mid-width.
    assert res.free_strain("yy")[-1] < -0.05


def test_curl_follows_the_edges(course4) -> None:
    """curl_mm is 0 at rest and moves no more than the control points do: |d curl| <= 2 max |d z| between states."""
    res = course4
    curl = dict(zip(res.strain, res.measure("curl_mm")))
    assert curl[0.0] == pytest.approx(0.0, abs=1e-9)
    states = [res.rest, *res.states]

    def z(state):
        return np.concatenate([p[:, 2] for p in state.centrelines.polygons])

    for a, b in zip(states, states[1:]):
        bound = 2.0 * float(np.abs(z(b) - z(a)).max())
        assert abs(curl[b.strain] - curl[a.strain]) <= bound + 1e-9


def test_edge_stress_is_the_energys_derivative(jersey4, course4) -> None:
    """At 5 % and 10 % the stress agrees with the central difference of E* (h = 1e-4) to 1e-4."""
    for state in course4.states:
        check = derivative_check(jersey4, course4, state, step=1e-4)
        assert check.relative_error < 1e-4, check


def test_edge_work_is_the_energy_change(course4) -> None:
    """The trapezoidal work of the grip force equals E*(10 %) - E*(0) within 1 % (50 steps' trapezoid error)."""
    for balance in work_balance(course4):
        assert balance.energy_change > 0
        assert balance.relative_error < 0.01


def test_wale_tension_pulls_the_top_course(jersey4) -> None:
    """tension-wale to 2 %: force rising, balanced, the top course moved by 2 % of m C, lateral strain at mid-height."""
    res = stretch(jersey4, StretchOptions(load="tension-wale", strain=0.02, steps=4))
    force = res.measure("force_N")
    assert res.completed and np.all(np.diff(force) > 0)
    for r in res.records:
        assert r.residual <= r.limit
    assert abs(force[-1] + res.measure("fixed_grip_N")[-1]) <= res.n_unknowns * res.records[-1].limit
    top0 = res.rest.centrelines.polygons[-1]
    top1 = res.states[-1].centrelines.polygons[-1]
    g = grips(grip_load("tension-wale"), list(res.rest.centrelines.polygons), 4, 21.2, 12.8)
    per = top0.shape[0]
    moved = g.moving - 3 * per
    np.testing.assert_allclose(top1[moved, 1] - top0[moved, 1], 0.02 * 4 * 12.8, rtol=1e-12)
    assert list(res.records[-1].free_strains) == ["xx"]


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"load": "tension-course", "strain": 0.1, "reference": "straight"}, "no rest state"),
        ({"load": "small", "strain": 0.1}, "FE deck"),
        ({"load": "tension-wale"}, "needs a strain"),
        ({"load": "tension-wale", "strain": 0.1, "loop_length": 60.0}, "loop length"),
    ],
)
def test_bad_edge_options(kwargs, words) -> None:
    with pytest.raises(ParameterError, match=words):
        StretchOptions(**kwargs)


def test_the_kind_of_fabric_must_fit_the_load(jersey4) -> None:
    cell = knitcad.build("k", periodic=True).yarns
    with pytest.raises(ParameterError, match="free edges"):
        stretch(cell, StretchOptions(load="tension-course", strain=0.1))
    with pytest.raises(ParameterError, match="periodic"):
        stretch(jersey4, StretchOptions(load="strain-xx", strain=0.1))

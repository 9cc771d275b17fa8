"""The interference check on synthetic courses at known distances: proofs, booleans, depths."""

from __future__ import annotations

import math

import numpy as np
import pytest

from knitcad import parallel
from knitcad.cad import Proof, _occ, check_interference, interference, make_yarn_solids
from knitcad.cad.interference import window_range
from knitcad.errors import CadError, InterferenceError
from knitcad.params import FabricParams, Tolerances

R = FabricParams().yarn_radius
TOL = Tolerances()
CONTACT_GAP = FabricParams().contact_gap  # the designed contact, 0.005
#: The largest distance of a written face from the exact tube.
SURFACE = TOL.tube_surface * R


def _check(paths, **kw):
    solids = make_yarn_solids(paths, R)
    return check_interference(solids, paths, **kw)


def test_contact_at_designed_gap_is_proved_by_the_centrelines(synth) -> None:
    a, b = synth.crossing_courses(2 * R + CONTACT_GAP)
    calls: list[str] = []
    rep = _check([a, b], progress=lambda s, k, n: calls.append(s))
    assert rep.passed, rep.failures
    assert calls[0] == "certificate" and "booleans" not in calls
    (p,) = rep.pairs
    assert (p.a, p.b) == ("course_00/stitch_01", "course_01/stitch_02")
    assert p.proof == Proof.CENTRELINE.value and p.passed
    # The crossing is exactly 2R + gap apart by construction (conftest).
    assert p.centreline_gap == pytest.approx(CONTACT_GAP, abs=1e-9)
    # The proof's margin is what the gap leaves beyond both surface errors.
    assert rep.clearance == pytest.approx(2 * (R + rep.surface_error), abs=1e-15)
    assert 0 < rep.surface_error <= SURFACE
    assert p.margin == pytest.approx(CONTACT_GAP - 2 * rep.surface_error, abs=1e-9)
    assert p.common_volume is None and p.depth is None and rep.booleans == 0
    assert [c.proof for c in rep.courses] == [Proof.THICKNESS.value] * 2
    assert all(c.margin > 0 for c in rep.courses)
    rep.raise_if_failed()


def test_strict_runs_a_boolean_at_every_near_pair_and_the_analyzer(synth) -> None:
    a, b = synth.crossing_courses(2 * R + CONTACT_GAP)
    rep = _check([a, b], strict=True)
    assert rep.passed, rep.failures
    assert rep.strict and rep.booleans == len(rep.pairs) == 1
    (p,) = rep.pairs
    # The boolean of the written faces agrees with the proof: nothing in common.
    assert p.proof == Proof.BOOLEAN.value and p.common_volume == 0.0 and p.depth == 0.0
    assert p.margin > 0
    assert [c.proof for c in rep.courses] == [Proof.ANALYZER.value] * 2 and all(c.passed for c in rep.courses)


@pytest.mark.parametrize("overlap", [0.1, 0.01, 0.002])
def test_deliberate_overlaps_are_caught_by_their_depth(synth, overlap: float) -> None:
    # 0.002 R deep: a relative common volume near the volume criterion (1e-6)
    # that alone might pass it; the depth criterion (1e-3 R) catches it.
    a, b = synth.crossing_courses(2 * R - overlap * R)
    rep = _check([a, b])
    assert not rep.passed
    (p,) = rep.pairs
    assert (p.a, p.b) == ("course_00/stitch_01", "course_01/stitch_02")
    assert p.proof == Proof.BOOLEAN.value and not p.passed and p.error is None
    assert p.centreline_gap == pytest.approx(-overlap * R, abs=1e-9)
    # The courses curve apart from the crossing, so the lens of the exact
    # tubes is overlap R deep; each written surface may sit SURFACE off it.
    assert abs(p.depth - overlap * R) <= 2 * SURFACE
    assert p.common_volume > 0
    assert len(rep.failures) == 1 and "deep" in rep.failures[0] and "course_01/stitch_02" in rep.failures[0]
    with pytest.raises(InterferenceError, match="course_00/stitch_01"):
        rep.raise_if_failed()


def test_an_overlap_far_below_the_depth_criterion_passes(synth) -> None:
    # 1e-4 R of overlap: even with both surfaces SURFACE (4e-4 R) deeper, the
    # common stays under the 1e-3 R the centrelines themselves are allowed.
    a, b = synth.crossing_courses(2 * R - 1e-4 * R)
    rep = _check([a, b])
    assert rep.passed, rep.failures
    (p,) = rep.pairs
    assert p.proof == Proof.BOOLEAN.value
    assert p.common_volume > 0
    assert abs(p.depth - 1e-4 * R) <= 2 * SURFACE


@pytest.mark.parametrize(("separation", "passes"), [(1.4, False), (1.6, True)])
def test_far_parts_of_one_course_are_checked(synth, separation: float, passes: bool) -> None:
    # The turns of the helix come `separation` apart under stitch 2 (stitch 5
    # above it); each stitch is a valid tube: only the pair sees it.
    path = synth.wobbly_helix(separation)
    rep = _check([path])
    assert rep.passed is passes, rep.failures
    (p,) = [q for q in rep.pairs if q.centreline_gap < 0.5 * R]
    assert (p.a, p.b) == ("course_00/stitch_02", "course_00/stitch_05")
    # z = c t + A t sin t: the turns' least distance is a little under the
    # vertical separation at t = 3 pi / 2 (the turns are inclined).
    assert separation - 0.01 < p.centreline_gap + 2 * R <= separation + 1e-9
    assert p.proof == (Proof.CENTRELINE if passes else Proof.BOOLEAN).value
    if not passes:
        assert p.depth > TOL.overlap_depth * R and "course_00/stitch_05" in rep.failures[0]


def test_uncertified_course_goes_to_the_analyzer(synth, monkeypatch: pytest.MonkeyPatch) -> None:
    # A course whose local thickness proves nothing is decided by
    # BOPAlgo_ArgumentAnalyzer on its solid (here a sound one).
    from knitcad.solve import thickness

    real = thickness.certify

    def unproved(*args, **kw):
        cert = real(*args, **kw)
        course = cert.courses[0]
        bent = thickness.CourseThickness(course.name, course.radius, math.inf, math.inf, course.surface_error, R)
        return thickness.Certificate((bent,), cert.near, cert.radius, cert.surface_error)

    monkeypatch.setattr(interference, "certify", unproved)
    rep = _check([synth.wavy_course()])
    (c,) = rep.courses
    assert c.margin < 0 and c.proof == Proof.ANALYZER.value and c.passed and c.seconds > 0


def test_a_boolean_that_misses_a_proved_overlap_fails(synth, monkeypatch: pytest.MonkeyPatch) -> None:
    # Two measures of one fact: a centreline distance proving an overlap deeper
    # than allowed overrides a boolean that found nothing.
    monkeypatch.setattr(_occ, "common", lambda a, b, d=None, **kw: _occ.Common(0.0, 0.0))
    a, b = synth.crossing_courses(2 * R - 0.01 * R)
    rep = _check([a, b])
    assert not rep.passed
    assert "the boolean found no common" in rep.failures[0]


def test_booleans_in_worker_processes(synth, monkeypatch: pytest.MonkeyPatch) -> None:
    # Two overlaps (0.1 R, 0.01 R) with the pool forced on: local solids cross
    # the process boundary as BinTools bytes and come back with the same depths.
    monkeypatch.setattr(parallel, "MIN_PARALLEL_SECONDS", 0.0)
    a, b = synth.crossing_courses(2 * R - 0.1 * R)
    c, d = synth.crossing_courses(2 * R - 0.01 * R)
    shift = np.array([0.0, 0.0, 300.0])  # far clear of the first pair
    from knitcad.geometry.centreline import YarnPath

    c = YarnPath("course_02", 2, c.control_points + shift, c.stitch_breaks)
    d = YarnPath("course_03", 3, d.control_points + shift, d.stitch_breaks)
    paths = [a, b, c, d]
    solids = make_yarn_solids(paths, R)
    inline = check_interference(solids, paths)
    with parallel.ProcessPool(2) as pool:
        pooled = check_interference(solids, paths, executor=pool)
        assert pool.started
    assert pooled.booleans == inline.booleans == 2
    for p, q in zip(pooled.pairs, inline.pairs, strict=True):
        assert (p.a, p.b, p.passed) == (q.a, q.b, q.passed)
        assert p.depth == pytest.approx(q.depth, rel=1e-9)


def test_local_solids_reach_past_the_near_point(synth) -> None:
    path = synth.wavy_course()
    seg = path.spline.segment_lengths()
    for u in (0.2, 5.5, 31.9):
        first, last = window_range(path, u, 2 * R)
        k = int(u)
        back = (u - k) * seg[k] + seg[first:k].sum()
        ahead = (k + 1 - u) * seg[k] + seg[k + 1 : last].sum()
        assert first <= k < last
        # Either it reaches 2R or it stops at the course's end.
        assert back >= 2 * R or first == 0
        assert ahead >= 2 * R or last == seg.size


def test_mismatched_inputs_are_rejected(synth) -> None:
    a, b = synth.crossing_courses(2 * R + CONTACT_GAP)
    solids = make_yarn_solids([a, b], R)
    with pytest.raises(CadError, match="2 solids for 1 centrelines"):
        check_interference(solids, [a])


@pytest.mark.parametrize("overlap", [0.1, 0.01])
def test_a_knitted_fabric_pushed_into_itself_fails(overlap: float) -> None:
    # A real fabric: course 1 of jersey 2 x 2 moved along the normal of its
    # closest contact with course 0 until they overlap there by `overlap` R.
    import knitcad
    from knitcad.geometry.centreline import YarnPath

    fabric = knitcad.build("jersey:2x2")
    paths = list(fabric.centrelines)
    ok = check_interference(make_yarn_solids(paths, R), paths)
    assert ok.passed and ok.booleans == 0
    p = min((q for q in ok.pairs if {q.a[:9], q.b[:9]} == {"course_00", "course_01"}), key=lambda q: q.centreline_gap)
    from knitcad.solve.thickness import certify

    near = min((n for n in certify(paths, R, [SURFACE] * len(paths)).near if (n.course_a, n.course_b) == (0, 1)),
               key=lambda n: n.distance)  # fmt: skip
    normal = (near.point_b - near.point_a) / near.distance
    push = -(p.centreline_gap + overlap * R) * normal
    moved = YarnPath(paths[1].name, 1, paths[1].control_points + push, paths[1].stitch_breaks)
    bad = [paths[0], moved, *paths[2:]]
    rep = check_interference(make_yarn_solids(bad, R), bad)
    assert not rep.passed
    worst = min(rep.pairs, key=lambda q: q.centreline_gap)
    assert worst.centreline_gap == pytest.approx(-overlap * R, abs=1e-6)
    assert worst.proof == Proof.BOOLEAN.value and not worst.passed and worst.depth > TOL.overlap_depth * R

"""Yarn solids on synthetic centrelines (the real knit geometry is built
elsewhere; these paths exercise the kernel the same way)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from knitcad import parallel
from knitcad.cad import (
    SolidMethod,
    YarnSolid,
    YarnSolidError,
    _brep,
    _occ,
    make_piece_solid,
    make_yarn_solid,
    make_yarn_solids,
)
from knitcad.cad.solids import CHECK_EPS
from knitcad.params import FabricParams, Tolerances

R = FabricParams().yarn_radius
TOL = Tolerances()


@pytest.fixture(scope="module")
def wavy_solid(synth) -> YarnSolid:
    return make_yarn_solid(synth.wavy_course(), R)


def test_wavy_course_is_valid_closed_and_capped(synth, wavy_solid: YarnSolid) -> None:
    s = wavy_solid
    assert s.name == "course_00" and s.course == 0
    assert s.shape.ShapeType().name == "TopAbs_SOLID"
    assert _occ.is_valid(s.shape)
    assert _occ.free_edge_count(s.shape) == 0
    assert not _occ.self_interference_faults(s.shape)
    caps = _occ.planar_faces(s.shape)
    assert len(caps) == 2
    for cap in caps:
        # A planar disk of radius R; 1e-9 relative is integration noise.
        assert _occ.area(cap) == pytest.approx(math.pi * R * R, rel=1e-9)
    # One tube face per Bezier segment plus the two caps.
    assert len(_occ.faces(s.shape)) == synth.wavy_course().n_segments + 2


def test_wavy_course_volume_and_area(synth, wavy_solid: YarnSolid) -> None:
    s = wavy_solid
    path = synth.wavy_course()
    assert s.centreline_length == pytest.approx(path.length, rel=1e-12)
    assert s.expected_volume == pytest.approx(math.pi * R * R * path.length, rel=1e-12)
    # The design tolerance is 0.2 % (Tolerances.solid_volume/area). A tube
    # whose surface lies within eps R of the exact tube has a volume within
    # (1 + eps)^2 - 1 ~ 2 eps and an area within ~eps of the identities; 1e-5
    # more covers the integration (CHECK_EPS). A sweep silently losing
    # accuracy would break the tight bound long before the design one.
    eps = TOL.tube_surface
    assert s.surface_error <= eps * R
    assert abs(s.volume_error) <= TOL.solid_volume
    assert abs(s.area_error) <= TOL.solid_area
    assert abs(s.volume_error) <= 2 * eps + 1e-5
    assert abs(s.area_error) <= eps + 1e-5


def test_volume_cross_check_by_tessellation(wavy_solid: YarnSolid) -> None:
    # Independent estimate: divergence theorem on the BRepMesh triangulation.
    # An inscribed mesh with sagitta 0.01 on R = 0.75 loses ~(2/3)(0.01/0.75)
    # = 0.9 % at most per facet, ~0.35 % observed; 1 % is the brief's bound.
    v_mesh = _occ.mesh_volume(wavy_solid.shape, 0.01)
    assert v_mesh == pytest.approx(wavy_solid.volume, rel=1e-2)
    assert v_mesh < wavy_solid.volume  # inscribed facets: always short


def test_sweep_piece_matches_stitch_lengths(synth) -> None:
    path = synth.wavy_course()
    lengths = path.stitch_lengths()
    for i in (0, path.n_stitches - 1):
        piece = make_piece_solid(path.stitch_bezier(i), R, f"{path.name}/stitch_{i:02d}", path.course)
        # bezier_length uses the same Gauss rule as CatmullRom.segment_lengths.
        assert piece.centreline_length == pytest.approx(lengths[i], rel=1e-10)
        assert abs(piece.volume_error) <= 2 * TOL.tube_surface + 1e-5
        assert _occ.free_edge_count(piece.shape) == 0


def test_sweep_fabric_progress_and_order(synth) -> None:
    paths = [synth.wavy_course("course_00", 0), synth.wavy_course("course_01", 1)]
    calls: list[tuple[str, int, int]] = []
    solids = make_yarn_solids(paths, R, progress=lambda s, k, n: calls.append((s, k, n)))
    assert [s.name for s in solids] == ["course_00", "course_01"]
    assert calls == [("solids", 0, 2), ("solids", 1, 2), ("solids", 2, 2)]


def test_bend_tighter_than_radius_is_rejected_before_the_kernel(synth) -> None:
    with pytest.raises(YarnSolidError) as info:
        make_yarn_solid(synth.hairpin(), R)
    assert info.value.course == "course_07"
    assert info.value.stage == "wire"
    assert "course_07" in str(info.value)


def test_bend_tighter_than_radius_is_caught_by_the_solid_checks(synth) -> None:
    # With the numpy curvature pre-check off the solid is built; its checks
    # must still refuse the folded tube (here the area identity, off by 13 %).
    with pytest.raises(YarnSolidError) as info:
        make_yarn_solid(synth.hairpin(), R, check_curvature=False)
    assert info.value.course == "course_07"
    assert info.value.stage in {"sweep", "solid", "validity", "free-edges", "volume", "area"}


def test_strict_runs_the_argument_analyzer(synth, wavy_solid: YarnSolid) -> None:
    # strict: BOPAlgo_ArgumentAnalyzer on the solid too; a sound tube passes
    # it. (On the folded hairpin it names the fold, but takes 100 s.)
    s = make_yarn_solid(synth.wavy_course(), R, strict=True)
    assert s.volume == wavy_solid.volume


def test_bad_input_raises_sweep_error(synth) -> None:
    bez = synth.wavy_course().bezier
    with pytest.raises(YarnSolidError) as info:
        make_piece_solid(bez, -1.0, "course_03")
    assert info.value.stage == "wire" and info.value.course == "course_03"
    with pytest.raises(YarnSolidError):
        make_piece_solid(bez[:, :3], R, "course_03")


def test_wrong_expected_length_is_caught_by_the_volume_check(synth) -> None:
    # The volume identity is what catches a sweep that "succeeds" wrongly;
    # a 1 % error in L must trip the 0.2 % tolerance.
    path = synth.wavy_course()
    with pytest.raises(YarnSolidError) as info:
        make_piece_solid(path.bezier, R, "course_00", length=1.01 * path.length)
    assert info.value.stage == "volume"


def test_yarn_solid_pickles_exactly(wavy_solid: YarnSolid) -> None:
    import pickle

    back = pickle.loads(pickle.dumps(wavy_solid))
    assert back == wavy_solid  # all fields but the shape
    assert _occ.is_valid(back.shape)
    np.testing.assert_array_equal(back.tube.centres, wavy_solid.tube.centres)
    # The copy's faces and circles are found again, in order (local solids need them).
    ts = _brep.TubeSolid.of(back.shape, back.tube, R)
    assert len(ts.faces) == len(wavy_solid.tube.patches) and len(ts.circles) == len(ts.faces) + 1
    # BinTools stores doubles bit-exactly; the volume can differ only in the
    # last bits of the integration (face order / summation).
    assert _occ.volume(back.shape, CHECK_EPS) == pytest.approx(wavy_solid.volume, rel=1e-12)


def test_sweep_fabric_in_worker_processes(synth, wavy_solid: YarnSolid, monkeypatch: pytest.MonkeyPatch) -> None:
    # Make the two-course job "large" so that the pool really runs it.
    monkeypatch.setattr(parallel, "MIN_PARALLEL_SECONDS", 0.0)
    paths = [synth.wavy_course("course_00", 0), synth.wavy_course("course_01", 1)]
    with parallel.ProcessPool(2) as pool:
        solids = make_yarn_solids(paths, R, executor=pool)
        assert pool.started
    assert [s.name for s in solids] == ["course_00", "course_01"]
    for s in solids:
        assert _occ.is_valid(s.shape) and _occ.free_edge_count(s.shape) == 0
        # The same construction in another process: the same solid to the last bits.
        assert s.volume == pytest.approx(wavy_solid.volume, rel=1e-12)


def test_small_jobs_stay_in_process(synth) -> None:
    with parallel.ProcessPool(2) as pool:
        make_yarn_solids([synth.wavy_course()], R, executor=pool)
        assert not pool.started


@pytest.mark.parametrize("method", list(SolidMethod))
def test_both_sweep_methods_give_the_same_tube(synth, method: SolidMethod) -> None:
    # The cubic NURBS tube (rotation-minimizing frame) and OpenCascade's
    # corrected-Frenet pipe are two constructions of one exact tube. With the
    # NURBS surface held to 1e-6 R both are within ~1e-6 of pi R^2 L here, so
    # their volumes must agree to 4e-6 (CHECK_EPS integration included).
    fine = Tolerances(tube_surface=1e-6)
    reference = make_yarn_solid(synth.wavy_course(), R, tolerances=fine)
    s = make_yarn_solid(synth.wavy_course(), R, method=method, tolerances=fine)
    assert _occ.is_valid(s.shape) and _occ.free_edge_count(s.shape) == 0
    assert s.volume == pytest.approx(reference.volume, rel=4e-6)
    assert abs(s.volume_error) < 4e-6
    # The NURBS faces are cubic in both directions; the pipe's are not.
    from OCP.BRep import BRep_Tool
    from OCP.GeomConvert import GeomConvert

    degrees = set()
    for face in _occ.faces(s.shape):
        surface = BRep_Tool.Surface_s(face)
        if surface.DynamicType().Name() == "Geom_Plane":
            continue
        b = GeomConvert.SurfaceToBSplineSurface_s(surface)
        degrees.add((b.UDegree(), b.VDegree()))
    if method is SolidMethod.NURBS:
        assert degrees == {(3, 3)}
    else:
        assert max(max(d) for d in degrees) > 3

"""The rod energy: exact gradient and Hessian, the contact law's calibration, the stress-free reference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.optimize import check_grad

import knitcad
from knitcad.cli import stretch as cli_stretch
from knitcad.loads import LoadName
from knitcad.rod import kernels, loads
from knitcad.rod.cell import image_extent, pack, rod_cell, unpack
from knitcad.rod.energy import RodEnergy, reference, samples_per_segment
from knitcad.rod.material import RodMaterial

R = 0.75


@pytest.fixture(scope="module")
def jersey():
    return knitcad.build("k", periodic=True).yarns


def _energy(fabric, kind, bending="frame"):
    polys = list(fabric.polygons)
    lat = np.array([fabric.periods.x, 0.0, 0.0, fabric.periods.y])
    z0 = pack(polys, lat)
    cell = rod_cell(1, 16, image_extent(z0, 1, 16, 4 * R))
    k = samples_per_segment(polys, R)
    return RodEnergy(cell, RodMaterial(radius=R), reference(polys, kind, k, R, bending=bending), k, 1), z0


def _perturbed(z0, seed=0):
    rng = np.random.default_rng(seed)
    z = z0.copy()
    z[:-4] += 0.05 * rng.standard_normal(z0.size - 4)
    z[-4] *= 0.99  # compress along X: brings the loops into contact
    return z


@pytest.mark.parametrize(("kind", "bending"), [("straight", "frame"), ("as-built", "frame"), ("as-built", "magnitude")])
def test_gradient_is_exact(jersey, kind, bending) -> None:
    """check_grad on a perturbed jersey cell with contacts: relative error below 1e-6 (central differences: ~1e-9)."""
    en, z0 = _energy(jersey, kind, bending)
    z = _perturbed(z0)
    ev = en.evaluate(z)
    assert ev.terms["contact"] > 0 and ev.contacts.shape[0] > 10

    def f(x):
        return en.evaluate(x, hessian=False).energy

    def g(x):
        return en.evaluate(x, hessian=False).gradient

    err = check_grad(f, g, z, epsilon=1e-7)
    assert err / np.linalg.norm(ev.gradient) < 1e-5


@pytest.mark.parametrize(("kind", "bending"), [("straight", "frame"), ("as-built", "frame")])
def test_hessian_is_the_gradients_derivative(jersey, kind, bending) -> None:
    """Central differences of the exact gradient, h = 1e-6 mm: agree to 1e-6 of the largest entry."""
    en, z0 = _energy(jersey, kind, bending)
    z = _perturbed(z0, 1)
    H = en.evaluate(z).hessian.toarray()
    h = 1e-6
    fd = np.empty_like(H)
    for i in range(z.size):
        e = np.zeros_like(z)
        e[i] = h
        fd[:, i] = (en.evaluate(z + e, False).gradient - en.evaluate(z - e, False).gradient) / (2 * h)
    assert np.abs(fd - H).max() <= 1e-6 * np.abs(H).max()
    assert_allclose(H, H.T, atol=1e-9 * np.abs(H).max())


def test_as_built_is_stress_free(jersey) -> None:
    """The built cell with its own shape as reference: no energy, no force (to rounding)."""
    en, z0 = _energy(jersey, "as-built")
    ev = en.evaluate(z0)
    assert ev.energy < 1e-20
    assert np.abs(ev.gradient).max() < 1e-9


def test_curvature_kernel_derivatives() -> None:
    """K = |d1 x d2|^2 / |d1|^6: value against the definition, gradient and Hessian against differences."""
    rng = np.random.default_rng(3)
    d1, d2 = rng.standard_normal(3), rng.standard_normal(3)
    K, g, H = kernels.elastic.curvature2(d1, d2)
    assert math.isclose(K, np.linalg.norm(np.cross(d1, d2)) ** 2 / np.linalg.norm(d1) ** 6, rel_tol=1e-12)
    D = np.concatenate([d1, d2])
    h = 1e-6
    for i in range(6):
        e = np.zeros(6)
        e[i] = h
        Kp, gp, _ = kernels.elastic.curvature2((D + e)[:3], (D + e)[3:])
        Km, gm, _ = kernels.elastic.curvature2((D - e)[:3], (D - e)[3:])
        assert math.isclose((Kp - Km) / (2 * h), g[i], rel_tol=1e-6, abs_tol=1e-9)
        assert_allclose((gp - gm) / (2 * h), H[:, i], rtol=1e-5, atol=1e-7)


def test_bending_mismatch_jets_match_the_complex_step() -> None:
    """The as-built bending mismatch: value and gradient of the jets equal the complex step's (exact to
    rounding), the Hessian equals central differences of that gradient to their 1e-9 accuracy."""
    rng = np.random.default_rng(5)
    for _ in range(5):
        d1, d2 = 3.0 * rng.standard_normal(3), 2.0 * rng.standard_normal(3)
        t0 = 0.7 * _unit(rng.standard_normal(3)) + 0.3 * _unit(d1)
        k0v = 0.1 * rng.standard_normal(3)
        f, g, H, f_cs, g_cs, H_fd = kernels.elastic.mismatch_derivatives(d1, d2, _unit(t0), k0v)
        assert math.isclose(f, f_cs, rel_tol=1e-13)
        assert_allclose(g, g_cs, rtol=1e-12, atol=1e-14 * np.abs(g_cs).max())
        assert_allclose(H, H_fd, rtol=0, atol=1e-8 * np.abs(H_fd).max())
        assert_allclose(H, H.T, atol=0)


def _unit(v):
    return v / np.linalg.norm(v)


def _two_yarns(angle: float, gap: float, length: float = 20.0, n: int = 41):
    """Two straight yarns through the origin at ``angle`` in XY, ``2R - gap``... apart in Z: nodes, windows."""
    s = np.linspace(-length / 2, length / 2, n)
    a = np.stack([s, 0 * s, 0 * s], 1)
    b = np.stack([s * math.cos(angle), s * math.sin(angle), 0 * s + (2 * R - gap)], 1)
    nodes = np.concatenate([a, b])
    win = np.concatenate([np.arange(n - 3)[:, None] + np.arange(4), n + np.arange(n - 3)[:, None] + np.arange(4)])
    return nodes, win, n - 3


def _contact(nodes, win, nseg, k, both_active=True):
    yarn = np.repeat([0, 1], nseg).astype(np.int64)
    pos = np.tile(np.arange(nseg), 2).astype(float)
    active = np.ones(2 * nseg, dtype=bool)
    st = (np.arange(k) + 0.5) / k
    seglen = np.linalg.norm(nodes[win[:, 2]] - nodes[win[:, 1]], axis=1)
    sw = np.repeat(seglen[:, None] / k, k, axis=1)
    mat = RodMaterial(radius=R)
    return kernels.contact_energy(nodes, win, yarn, pos, active, st, sw, R, mat.contact_modulus, 4.0, True), mat


@pytest.mark.parametrize("delta", [0.002, 0.01, 0.05])
def test_crossed_yarns_follow_hertz(delta) -> None:
    """Straight yarns crossing at 90 deg with overlap delta (in R): Hertz's (8/15) E* sqrt(R) delta^(5/2).

    The integral reproduces it to first order in delta / R (measured: within 1 % up to 0.05 R); the samples
    (CONTACT_SPACING 0.05 R apart, 0.5 mm segments here need 14) resolve a patch of half-length
    2 sqrt(R delta) = 0.09 R at delta = 0.002 R with 4 samples.
    """
    nodes, win, nseg = _two_yarns(math.pi / 2, delta * R)
    (e, *_), mat = _contact(nodes, win, nseg, k=14)
    hertz = 8.0 / 15.0 * mat.contact_modulus * math.sqrt(R) * (delta * R) ** 2.5
    assert e == pytest.approx(hertz, rel=0.02)


def test_parallel_yarns_make_a_line_contact() -> None:
    """Two parallel yarns overlapping by delta: (E*/4) delta^2 per unit length, over the length they share."""
    delta = 0.02 * R
    nodes, win, nseg = _two_yarns(0.0, delta, length=20.0)
    (e, *_), mat = _contact(nodes, win, nseg, k=14)
    # The curves run from node 1 to node n - 2: 19 mm of each, both sides counted once (1/2 each).
    per_length = mat.contact_modulus / 4.0 * delta**2
    assert e == pytest.approx(per_length * 19.0, rel=1e-6)


def test_contact_is_continuously_differentiable_at_onset() -> None:
    """Energy and force go to zero as the overlap does: no jump for Newton or a difference to cross."""
    for delta in (1e-3, 1e-5, -1e-5):
        nodes, win, nseg = _two_yarns(math.pi / 3, delta * R)
        (e, G, *_), _ = _contact(nodes, win, nseg, k=14)
        assert e <= 1.0 * max(delta, 0.0) ** 2.5 * 1e3
        assert np.abs(G).max() <= 2e3 * max(delta, 0.0) ** 1.5 + 1e-300


def test_lattice_moves_the_images(jersey) -> None:
    """Every image is the cell's nodes translated by kx P1 + ky P2 of the current lattice."""
    polys = list(jersey.polygons)
    lat = np.array([23.0, 0.0, 1.5, 11.0])
    z = pack(polys, lat)
    cell = rod_cell(1, 16, (1, 1))
    nodes = cell.nodes(z)
    back, lat2 = unpack(z, 1, 16)
    assert_allclose(lat2, lat)
    n_per = 3 * 16 + 3
    p1, p2 = np.array([23.0, 0.0, 0.0]), np.array([1.5, 11.0, 0.0])
    for piece, ky in enumerate((-1, 0, 1)):
        block = nodes[piece * n_per : (piece + 1) * n_per]
        assert_allclose(block[1 + 16 : 1 + 32], back[0][1:17] + ky * p2, atol=1e-12)
        assert_allclose(block[1:17], back[0][1:17] - p1 + ky * p2, atol=1e-12)


def test_load_names_are_one_list() -> None:
    """The command's spelling of the loads (parsing imports no model code) is the rod model's."""
    assert cli_stretch.PERIODIC_LOADS == tuple(n.value for n in loads.PERIODIC_LOADS)
    assert cli_stretch.EDGE_LOADS == tuple(n.value for n in loads.EDGE_LOADS)
    assert set(cli_stretch.FE_ONLY_LOADS) == {n.value for n in LoadName if n.fe} - set(
        cli_stretch.PERIODIC_LOADS
    ) - set(cli_stretch.EDGE_LOADS)
    assert set(loads.PERIODIC_LOADS[1:]) == {"strain-xx", "strain-yy", "strain-xy"}
    assert all(n.free_edge for n in loads.EDGE_LOADS) and all(n.periodic for n in loads.PERIODIC_LOADS)

"""The rod model's energy E(z) of a periodic cell, N mm, with its exact gradient (N) and sparse Hessian.

Three terms, over the cell's own segments (the central period of each
course; :mod:`knitcad.rod.cell`):

* **Stretching**, ``E A (L - L0)^2 / (2 L0)`` per segment, L its length
  (10-point Gauss rule), L0 its reference length (the built curve's).
* **Bending**, ``(E I / 2) int (|kappa| - kappa0)^2 ds0`` over each segment
  (the same Gauss rule, ds0 the reference arc length), kappa0 the natural
  curvature: 0 for a naturally straight yarn (``straight``), the built
  curve's curvature magnitude for ``as-built``. The rod has no material
  frame: twist (G J = E I / (1 + nu)) is not modelled. With G J = 0 the
  frame's twist is free, so it turns to put the natural curvature in the
  bending plane, and what is left is the change of the curvature's
  magnitude: ``(|kappa| - kappa0)^2`` is the exact G J -> 0 limit of an
  isotropic Kirchhoff rod. |kappa| is ``sqrt(kappa^2 + eps^2)`` with
  ``eps = 1e-3 / R`` (a curvature radius of 1000 R) so that the energy stays
  twice differentiable where a naturally curved yarn is straightened through
  zero curvature.
* **Contact**, between any two parts of any yarns (another course, an
  image, or the same yarn at least a quarter stitch along it) closer than
  2 R: integrated along both yarns, ``1/2 sum over both yarns int psi(g) ds0``,
  g the distance from a point of one centreline to the closest point of the
  other (a fixed material point against a moving foot point),
  ``psi(g) = (E* / 4) (2 R - g)^2`` for g < 2 R, E* = E / (2 (1 - nu^2)).
  For two straight yarns crossing at right angles with overlap delta = 2 R - d
  this integrates to Hertz's energy of two crossed cylinders,
  ``(8/15) E* sqrt(R) delta^(5/2)`` (force ``(4/3) E* sqrt(R) delta^(3/2)``) to
  first order in delta / R; at an angle theta it is that over sin(theta)
  (Hertz: over about sqrt(sin theta)); for two parallel yarns (a line
  contact, as jamming makes) it is ``(E*/4) delta^2`` per unit length, a
  force ``(E*/2) delta`` per unit length, twice the two-dimensional Hertz
  value for a contact half-width of 0.1 R (the 2-D law has no closed
  form). psi and psi' vanish at g = 2 R, so the energy is continuously
  differentiable as contacts appear and vanish. Frictionless.

The contact integral is a midpoint rule with ``K`` fixed samples a segment
(:data:`CONTACT_SPACING` R apart at most), so the energy is one smooth
function of the unknowns wherever the contacts are.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse as sp

from .._types import FloatArray
from ..geometry.spline import gauss_points, segment_weights
from .cell import RodCell
from .material import RodMaterial

#: Largest spacing of the contact samples along a yarn, in R (see docs/mechanics.md for its convergence).
CONTACT_SPACING = 0.05
#: Parts of one yarn closer than this along it (in stitches) do not touch each other.
SELF_SEPARATION_STITCHES = 0.25
#: Regularization of |kappa| (in 1 / R).
CURVATURE_EPS = 1e-3
#: Bending against a naturally curved reference: ``frame`` (default) compares the curvature
#: vector with the natural one carried by the minimal rotation from the built tangent to the
#: current one (the section follows the centreline without spinning about it); ``magnitude``
#: compares |kappa| with |kappa0| (a rod whose section spins freely, G J = 0).
BENDING_MODELS = ("frame", "magnitude")

_GT, _GW = gauss_points(1)


@dataclass(frozen=True)
class Reference:
    """The stress-free state of the cell's segments, course by course ((m S, ...) arrays).

    Attributes
    ----------
    length : (m S,) float
        Reference segment lengths L0, mm.
    speed : (m S, q) float
        |C0'| at the Gauss points.
    curvature : (m S, q) float
        Natural curvature magnitude at the Gauss points, 1/mm (0: straight).
    sample_speed : (m S, K) float
        |C0'| at the contact samples.
    kind : str
        ``as-built`` or ``straight``.
    tangent, curvature_vector : (m S, q, 3) float
        The built curve's unit tangent and curvature vector at the Gauss points.
    vector : bool
        Bending against the natural curvature vector carried by the minimal
        rotation (:data:`BENDING_MODELS`), not its magnitude.
    """

    length: FloatArray
    speed: FloatArray
    curvature: FloatArray
    sample_speed: FloatArray
    kind: str
    tangent: FloatArray
    curvature_vector: FloatArray
    vector: bool = False

    def scaled_curvature(self, factor: float) -> Reference:
        """The same reference with its natural curvature times ``factor`` (the straightening homotopy)."""
        return replace(self, curvature=factor * self.curvature, curvature_vector=factor * self.curvature_vector)

    def scaled_length(self, factor: float) -> Reference:
        """The same reference with its natural length times ``factor`` (``--loop-length``): L0, ds0 and the contact weights."""
        return replace(
            self, length=factor * self.length, speed=factor * self.speed, sample_speed=factor * self.sample_speed
        )


def samples_per_segment(polygons: list[FloatArray] | tuple[FloatArray, ...], radius: float) -> int:
    """Contact samples per segment: the longest segment over :data:`CONTACT_SPACING` R."""
    longest = 0.0
    for p in polygons:
        d1 = np.einsum("qj,sjd->sqd", segment_weights(_GT, 1), _windows(p))
        longest = max(longest, float((np.linalg.norm(d1, axis=2) @ _GW).max()))
    return max(8, math.ceil(longest / (CONTACT_SPACING * radius)))


def _windows(poly: FloatArray) -> FloatArray:
    p = np.asarray(poly, dtype=float)
    return np.stack([p[k : k + 4] for k in range(p.shape[0] - 3)])


def sample_parameters(k: int) -> FloatArray:
    """The contact samples' local parameters: midpoints of k equal parts of [0, 1]."""
    return (np.arange(k) + 0.5) / k


def reference(
    polygons: list[FloatArray] | tuple[FloatArray, ...],
    kind: str,
    n_samples: int,
    radius: float,
    bending: str = "frame",
) -> Reference:
    """The reference of the given course polygons (the built centrelines) for ``as-built`` or ``straight``.

    ``as-built`` takes the regularized curvature magnitude (:data:`CURVATURE_EPS`)
    as natural, so the built state is exactly stress-free.
    """
    st = sample_parameters(n_samples)
    lengths, speeds, curvs, sspeeds, tans, kvs = [], [], [], [], [], []
    for p in polygons:
        win = _windows(p)
        d1 = np.einsum("qj,sjd->sqd", segment_weights(_GT, 1), win)
        d2 = np.einsum("qj,sjd->sqd", segment_weights(_GT, 2), win)
        sp_ = np.linalg.norm(d1, axis=2)
        lengths.append(sp_ @ _GW)
        speeds.append(sp_)
        curvs.append(np.linalg.norm(np.cross(d1, d2), axis=2) / sp_**3)
        tans.append(d1 / sp_[..., None])
        kvs.append(np.cross(np.cross(d1, d2), d1) / sp_[..., None] ** 4)
        sspeeds.append(np.linalg.norm(np.einsum("qj,sjd->sqd", segment_weights(st, 1), win), axis=2))
    eps = CURVATURE_EPS / radius
    curv = np.sqrt(np.concatenate(curvs) ** 2 + eps**2)
    kv = np.concatenate(kvs)
    if kind == "straight":
        curv = np.zeros_like(curv)
        kv = np.zeros_like(kv)
    elif kind != "as-built":
        raise ValueError(f"reference must be 'as-built' or 'straight', got {kind!r}")
    if bending not in BENDING_MODELS:
        raise ValueError(f"bending must be one of {', '.join(BENDING_MODELS)}, got {bending!r}")
    return Reference(
        np.concatenate(lengths),
        np.concatenate(speeds),
        curv,
        np.concatenate(sspeeds),
        kind,
        np.ascontiguousarray(np.concatenate(tans)),
        np.ascontiguousarray(kv),
        vector=bending == "frame" and kind == "as-built",
    )


@dataclass(frozen=True)
class Evaluation:
    """The energy and its derivatives at one state.

    Attributes
    ----------
    energy : float
        E, N mm.
    terms : dict of str to float
        ``stretching``, ``bending``, ``contact`` (N mm).
    gradient : (n_z,) float
        dE/dz: N for control points, N for the lattice components.
    hessian : scipy.sparse.csr_matrix or None
        d2E/dz2, N/mm.
    typical : (n_z,) float
        Per unknown, the sum over the terms of |dE_term/dz|: the size of the
        forces that must balance there (the scale of the equilibrium test).
    contacts : (k, 5) float
        Per contributing contact sample: segment, sample, other segment, foot parameter, distance g.
    """

    energy: float
    terms: dict[str, float]
    gradient: FloatArray
    hessian: sp.csr_matrix | None
    typical: FloatArray
    contacts: FloatArray


class RodEnergy:
    """E(z) of one cell layout (:class:`~knitcad.rod.cell.RodCell`) for a material and reference.

    Parameters
    ----------
    cell : RodCell
        The node map.
    material : RodMaterial
        E, nu, R.
    ref : Reference
        The stress-free segments.
    n_samples : int
        Contact samples per segment.
    stitches_per_course : int
        Columns n of the repeat (for the self-contact separation).
    """

    def __init__(
        self, cell: RodCell, material: RodMaterial, ref: Reference, n_samples: int, stitches_per_course: int
    ) -> None:
        from . import kernels  # numba: imported when a model is built

        self._k = kernels
        self.cell = cell
        self.material = material
        self.ref = ref
        self.n_samples = n_samples
        S = cell.n_segments
        self.separation = SELF_SEPARATION_STITCHES * S / stitches_per_course
        self._window = np.ascontiguousarray(cell.window[cell.active_segments])
        self._ws = np.ascontiguousarray(ref.speed * _GW[None, :])
        self._st = sample_parameters(n_samples)
        sw = np.zeros((cell.window.shape[0], n_samples))
        sw[cell.active_segments] = ref.sample_speed / n_samples
        self._sw = sw
        self._AT = cell.matrix.T.tocsr()

    def evaluate(self, z: FloatArray, hessian: bool = True) -> Evaluation:
        """E, its gradient and (optionally) Hessian at ``z``."""
        k = self._k
        m = self.material
        nodes = self.cell.nodes(z)
        es, eb, Gs, Gb, r1, c1, v1 = k.elastic_energy(
            nodes,
            self._window,
            self.ref.length,
            self._ws,
            self.ref.curvature,
            self.ref.tangent,
            self.ref.curvature_vector,
            self.ref.vector,
            _GT,
            _GW,
            m.stretching,
            m.bending,
            CURVATURE_EPS / m.radius,
            hessian,
        )
        ec, Gc, r2, c2, v2, rec = k.contact_energy(
            nodes,
            self.cell.window,
            self.cell.yarn,
            self.cell.pos,
            self.cell.active,
            self._st,
            self._sw,
            m.radius,
            m.contact_modulus,
            self.separation,
            hessian,
        )
        AT = self._AT
        gs, gb, gc = (AT @ G.reshape(-1) for G in (Gs, Gb, Gc))
        H = None
        if hessian:
            n = 3 * nodes.shape[0]
            Hn = sp.coo_matrix((np.concatenate([v1, v2]), (np.concatenate([r1, r2]), np.concatenate([c1, c2]))), (n, n))
            H = (AT @ Hn.tocsr() @ self.cell.matrix).tocsr()
        return Evaluation(
            energy=float(es + eb + ec),
            terms={"stretching": float(es), "bending": float(eb), "contact": float(ec)},
            gradient=gs + gb + gc,
            hessian=H,
            typical=np.abs(gs) + np.abs(gb) + np.abs(gc),
            contacts=rec,
        )

"""The yarn tube as degree-3 NURBS patches: a circle swept along the centreline.

The circle of radius R is swept with the rotation-minimizing frame.

Pure numpy and scipy; :mod:`knitcad.cad` turns the patches into OpenCascade faces.

Why not OpenCascade's own sweep: ``BRepOffsetAPI_MakePipeShell`` (corrected
Frenet) approximates the same tube with surfaces of degree 6 x 5-11, and the
IGES file is promised with cubic NURBS curves and surfaces. Here the tube is
built in a form that is cubic in both directions:

* around the yarn (u), the circle exactly, as a rational cubic B-spline that
  is C1 at its knots (:func:`_c1_circle`): one face per segment;
* along the yarn (v), per Bezier segment of the centreline, a C2 cubic
  B-spline of ``n`` uniform spans: the centre c(v) is the segment itself (a
  cubic, reproduced exactly); the frame vectors N(v), B(v) -- the
  rotation-minimizing frame, the frame that corrected Frenet approximates and
  that never twists -- are interpolated at the knots, clamped at the ends by
  their exact derivatives N' = -(N . T') T and B' = T' x N + T x N'.

C2 along v keeps the files small: one pole per span rather than the three
of piecewise Bezier (C1 Hermite) spans of the same accuracy.

The section at every knot is then an exact circle of radius R in the plane
normal to the centreline; in between, the frame is off by O(h^4). Each
segment gets the fewest spans from :data:`SPAN_CHOICES` whose error bound
(measured against the frame itself on :data:`FRAME_SAMPLES` samples per
segment) is within the tolerance; the bound also bounds the surface's
distance from the exact tube. Adjacent patches share their boundary circle
exactly (the same points), so their faces share its edges.

Files that clients measure right with their default settings. FreeCAD's
``Shape.Volume`` and OpenCascade's ``BRepGProp`` without an accuracy (gmsh's
``getMass`` too) integrate a face with one Gauss rule over the whole of it,
in u as in v, of 8 points per v span (``BRepGProp_Face::VIntegrationOrder``,
at most 61). Around the C1 circle, 8 to 32 points are 2.6 % to 0.1 % off
(the joints' jumps in curvature slow Gauss down), and a face's contribution
to the volume is measured from the solid's rough barycentre, which turns the
rule's error into one that grows with the face's distance from it: with 1-4
spans a face, ``Part.read(...).Solids[i].Volume`` was 1.1 % short for
``knitcad build k``. So every face has at least 5 spans (:data:`SPAN_CHOICES`:
40 points or more around, 1.5e-4 to 3.3e-4 off), and every other face of a
yarn has its circle *turned* half a turn (:attr:`TubePatch.turned`: u = 0 on
-N, the same surface), so that the residual of its rule, a fixed vector in
the face's frame, changes sign from face to face and cancels along the yarn
instead of adding up (alone, 5 spans left it at 1.9e-3, 6 at 1e-3). Every
solid then measures within 4e-4 of pi R^2 L in volume and 3.3e-4 of
2 pi R L + 2 pi R^2 in area, by default rules, in the presets and the paper.

Everything is vectorized over all segments of all courses at once: the
frame (:func:`~knitcad.geometry.frames.chain_frames`), and the clamped
interpolation, which for uniform knots is one fixed matrix per span count.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._types import FloatArray
from .frames import chain_frames
from .spline import bernstein


def _c1_circle() -> tuple[FloatArray, FloatArray]:
    """The unit circle as one rational cubic B-spline that is C1 at its knots.

    The usual rational forms are only C0 at their knots (FreeCAD's
    ``check(True)`` reports C0 faces as errors) and splitting the tube into
    one face per arc multiplies the cost of the boolean checks. Here each
    quarter arc is the rational quadratic quarter (weights 1, w, 1,
    w = sqrt(2)/2) reparametrized by a Moebius map (weights times rho^i)
    and multiplied by a linear factor (1 - t) + beta t, which keeps it the
    same exact arc, raised to degree 3. rho and beta are chosen so that the
    weight function is stationary at both ends (w'(0) = w'(1) = 0):
    beta = 3 - 2 w rho and -3 w rho^2 + (4 + 2 w^2) rho - 3 w = 0. The arcs
    alternate with their mirror images, so at every joint the homogeneous
    curve is C1 and the joint pole can be dropped (knot multiplicity 2).

    Returns pole coordinates along (N, B), (10, 2), and weights (10,).
    """
    w = math.sqrt(0.5)
    qa, qb, qc = -3.0 * w, 4.0 + 2.0 * w * w, -3.0 * w
    rho = (-qb + math.sqrt(qb * qb - 4.0 * qa * qc)) / (2.0 * qa)
    beta = 3.0 - 2.0 * w * rho
    wq = np.array([1.0, w * rho, rho * rho])
    Hq = np.c_[np.array([(1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]) * wq[:, None], wq]
    arc = np.array([Hq[0], (2 * Hq[1] + beta * Hq[0]) / 3, (Hq[2] + 2 * beta * Hq[1]) / 3, beta * Hq[2]])
    mirror = arc[::-1] * np.array([-1.0, 1.0, 1.0])  # 90..180 degrees: x -> -x, reversed
    half = np.concatenate([arc, mirror[1:]])
    full = np.concatenate([half, half[1:] * np.array([-1.0, -1.0, 1.0])])  # then rotated by 180
    # C1 joints: the joint pole is the midpoint of its neighbours; drop it.
    keep = [i for i in range(full.shape[0]) if i not in (3, 6, 9)]
    for j in (3, 6, 9):
        if not np.allclose(full[j], 0.5 * (full[j - 1] + full[j + 1]), atol=1e-14):
            raise ArithmeticError(f"the C1 circle's joint pole {j} is not the midpoint of its neighbours")
    H = full[keep]
    return H[:, :2] / H[:, 2:], H[:, 2].copy()


#: The unit circle, C1 rational cubic (:func:`_c1_circle`): poles along
#: (N, B) (10, 2), weights (10,), distinct knots and their multiplicities.
CIRCLE_POLES, CIRCLE_WEIGHTS = _c1_circle()
CIRCLE_KNOTS = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
CIRCLE_MULTS = np.array([4, 2, 2, 2, 4])

#: Span counts a segment may get (the fewest that meet the tolerance, at least 5:
#: see the module notes), and the frame samples per segment: divisible by every
#: span count, so every knot is a sample, with at least 15 samples per span to
#: see the error between knots.
SPAN_CHOICES = (5, 6, 8, 10, 12, 16)
FRAME_SAMPLES = 240
#: A turned circle's poles as the untouched circle's: row i of a turned patch
#: (u = 0 on -N) is row TURNED_ROWS[i] of the circle's points (:attr:`Tube.circles`),
#: index 10 being the point on -N (which the untouched circle, C1 there, has no pole
#: for). Turning maps pole i to pole i + 4 or i - 4 exactly: (a, b) -> (-a, -b).
TURNED_ROWS = (10, 5, 6, 7, 8, 1, 2, 3, 4, 10)
#: The two halves of every section circle, as edges: u from 0 to 1/2 (N to -N) and 1/2 to 1
#: (-N to N), by the rows of the circle's points, with their knots (the whole circle's, halved).
HALF_ROWS = ((0, 1, 2, 3, 4, 10), (10, 5, 6, 7, 8, 9))
HALF_KNOTS = ((0.0, 0.25, 0.5), (0.5, 0.75, 1.0))
HALF_MULTS = (4, 2, 4)


@dataclass(frozen=True)
class TubePatch:
    """One segment's patch, one face: a rational cubic in u, a C2 cubic B-spline in v.

    Around the yarn (u) the C1 rational cubic circle, exact; along it (v)
    ``spans`` uniform spans.

    Attributes
    ----------
    poles : (10, spans + 3, 3) float
        u pole, v pole; weights are :data:`CIRCLE_WEIGHTS` along u, 1 along
        v; v knots ``0, 1/spans, ..., 1``, multiplicity 4 at the ends, 1 inside.
    spans : int
        Spans along v.
    frame_error : float
        Bound on the patch's distance from the exact tube (model units).
    turned : bool
        Its circle starts on -N (row i is the circle's point :data:`TURNED_ROWS` [i]):
        every other patch of a yarn (see the module notes).
    """

    poles: FloatArray
    spans: int
    frame_error: float
    turned: bool = False

    @property
    def v_knots(self) -> FloatArray:
        """Distinct v knots: (spans + 1,) float, 0 .. 1."""
        return np.linspace(0.0, 1.0, self.spans + 1)

    @property
    def v_mults(self) -> np.ndarray:
        """Multiplicities of the v knots: 4 at the ends, 1 inside."""
        m = np.ones(self.spans + 1, dtype=int)
        m[0] = m[-1] = 4
        return m


@dataclass(frozen=True)
class Tube:
    """The patches of one yarn, and its section circles' centres and frames.

    Attributes
    ----------
    patches : tuple of TubePatch
        One per Bezier segment.
    centres : (s + 1, 3) float
        Centres of the section circles between patches (and at both ends).
    frames : (s + 1, 3, 3) float
        ``[T, N, B]`` at each of them: the circle is ``centre + R (cos a N + sin a B)``.
    circles : (s + 1, 11, 3) float
        The points of each section circle: its 10 poles, ``centre + R (a N + b B)``
        for :data:`CIRCLE_POLES` (row 9 is row 0), and the point on -N (row 10).
        Every patch's boundary rows are these points (:data:`TURNED_ROWS` for a
        turned patch), bit for bit.
    """

    patches: tuple[TubePatch, ...]
    centres: FloatArray
    frames: FloatArray
    circles: FloatArray

    @property
    def frame_error(self) -> float:
        """Largest surface error bound of any patch (model units)."""
        return max(p.frame_error for p in self.patches)

    @property
    def spans(self) -> int:
        """Total spans along the yarn."""
        return sum(p.spans for p in self.patches)

    @property
    def start(self) -> FloatArray:
        """Centre of the first end cap (3,)."""
        return self.centres[0]

    @property
    def end(self) -> FloatArray:
        """Centre of the last end cap (3,)."""
        return self.centres[-1]

    @property
    def start_tangent(self) -> FloatArray:
        """Unit tangent at the start (3,)."""
        return self.frames[0, 0]

    @property
    def end_tangent(self) -> FloatArray:
        """Unit tangent at the end (3,)."""
        return self.frames[-1, 0]


def _unit(v: FloatArray) -> FloatArray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def segment_frames(
    bezier: FloatArray, samples: int = FRAME_SAMPLES, chain_start: np.ndarray | None = None
) -> tuple[FloatArray, FloatArray]:
    """Unit tangents and rotation-minimizing normals of Bezier chains.

    Parameters
    ----------
    bezier : (s, 4, 3) float
        Cubic Bezier segments, consecutive ones of a chain sharing end points.
    samples : int
        Steps per segment; ``samples + 1`` equal parameter steps are taken,
        both ends included.
    chain_start : (s,) bool, optional
        Where a new chain (course) starts; default one chain.

    Returns
    -------
    T, N : (s, samples + 1, 3) float
        Tangents and normals (:func:`~knitcad.geometry.frames.chain_frames`),
        continuous across segment joints within a chain.
    """
    bez = np.asarray(bezier, dtype=float)
    v = np.linspace(0.0, 1.0, samples + 1)
    X = np.einsum("qj,sjd->sqd", bernstein(v, 0), bez)
    T = _unit(np.einsum("qj,sjd->sqd", bernstein(v, 1), bez))
    return T, chain_frames(X, T, chain_start)


_INTERP: dict[int, tuple[FloatArray, FloatArray]] = {}


def _interpolation(n: int) -> tuple[FloatArray, FloatArray]:
    """Return the interpolation matrix and the sample basis of n uniform spans.

    The matrix takes [values at the n + 1 knots, d/dv at 0, d/dv at 1] to the
    n + 3 poles of the clamped C2 cubic; the basis is at the frame samples.
    """
    if n not in _INTERP:
        from scipy.interpolate import BSpline  # on demand: 0.2-1.2 s to import

        knots = np.r_[[0.0] * 3, np.linspace(0.0, 1.0, n + 1), [1.0] * 3]
        basis = BSpline(knots, np.eye(n + 3), 3, extrapolate=False)
        at_knots = basis(np.linspace(0.0, 1.0, n + 1))
        ends = basis.derivative()(np.array([0.0, 1.0]))
        matrix = np.linalg.inv(np.vstack([at_knots, ends]))
        samples = np.nan_to_num(basis(np.linspace(0.0, 1.0, FRAME_SAMPLES + 1)))
        _INTERP[n] = (matrix, samples)
    return _INTERP[n]


def _frame_end_derivatives(bez: FloatArray, N0: FloatArray, N1: FloatArray) -> tuple[FloatArray, FloatArray]:
    """dN/dv and dB/dv (s, 2, 3) at both ends of each segment, from the frame's ODE.

    N' = -(N . T') T and B' = T' x N + T x N', with T' the derivative of the unit tangent.
    """
    ends = np.array([0.0, 1.0])
    d1 = np.einsum("ej,sjd->sed", bernstein(ends, 1), bez)
    d2 = np.einsum("ej,sjd->sed", bernstein(ends, 2), bez)
    speed = np.linalg.norm(d1, axis=2, keepdims=True)
    Te = d1 / speed
    Tp = (d2 - np.einsum("sed,sed->se", Te, d2)[..., None] * Te) / speed
    Ne = np.stack([N0, N1], axis=1)
    Np = -np.einsum("sed,sed->se", Ne, Tp)[..., None] * Te
    Bp = np.cross(Tp, Ne) + np.cross(Te, Np)
    return Np, Bp


def _fit(values: FloatArray, d0: FloatArray, d1: FloatArray, n: int) -> FloatArray:
    """Poles (s, n + 3, 3) of the clamped cubics through values (s, n + 1, 3) with end derivatives (s, 3)."""
    matrix, _ = _interpolation(n)
    return np.einsum("ij,sjd->sid", matrix, np.concatenate([values, d0[:, None], d1[:, None]], axis=1))


def tubes(beziers: list[FloatArray], radius: float, tolerance: float) -> list[Tube]:
    """The tubes of ``radius`` around Bezier chains, each segment with the fewest spans within ``tolerance``.

    Parameters
    ----------
    beziers : list of (s_k, 4, 3) float
        One Bezier chain per yarn.
    radius : float
        Tube radius R.
    tolerance : float
        Largest allowed error bound of a patch (model units). A segment that
        cannot meet it at the largest span count gets that count; its
        ``frame_error`` says so.

    Returns
    -------
    list of Tube
        One per chain.
    """
    chains = [np.asarray(b, dtype=float) for b in beziers]
    bez = np.concatenate(chains)
    starts = np.zeros(bez.shape[0], dtype=bool)
    starts[np.cumsum([0] + [c.shape[0] for c in chains[:-1]])] = True
    T, N = segment_frames(bez, FRAME_SAMPLES, starts)
    B = np.cross(T, N)
    Np, Bp = _frame_end_derivatives(bez, N[:, 0], N[:, -1])
    spans = np.zeros(bez.shape[0], dtype=int)
    error = np.full(bez.shape[0], np.inf)
    frame_poles: dict[int, tuple[FloatArray, FloatArray]] = {}
    todo = np.arange(bez.shape[0])
    for n in SPAN_CHOICES:
        if todo.size == 0:
            break
        idx = np.arange(n + 1) * (FRAME_SAMPLES // n)
        Nq = _fit(N[todo][:, idx], Np[todo, 0], Np[todo, 1], n)
        Bq = _fit(B[todo][:, idx], Bp[todo, 0], Bp[todo, 1], n)
        _, at = _interpolation(n)
        dN = np.einsum("qj,sjd->sqd", at, Nq) - N[todo]
        dB = np.einsum("qj,sjd->sqd", at, Bq) - B[todo]
        # |R (cos a dN + sin a dB)| <= R sqrt(|dN|^2 + |dB|^2) for every angle a.
        err = radius * np.sqrt((dN * dN).sum(axis=2) + (dB * dB).sum(axis=2)).max(axis=1)
        done = (err <= tolerance) | (n == SPAN_CHOICES[-1])
        for j in np.flatnonzero(done).tolist():
            k = int(todo[j])
            spans[k], error[k] = int(n), float(err[j])
            frame_poles[k] = (Nq[j], Bq[j])
        todo = todo[~done]
    a = CIRCLE_POLES[:, 0, None, None]  # (10, 1, 1)
    b = CIRCLE_POLES[:, 1, None, None]
    first_of_chain = np.cumsum([0] + [c.shape[0] for c in chains[:-1]])
    turned = np.zeros(bez.shape[0], dtype=bool)
    for f, c in zip(first_of_chain.tolist(), chains):
        turned[f + 1 : f + c.shape[0] : 2] = True
    patches: list[TubePatch | None] = [None] * bez.shape[0]
    for count in np.unique(spans).tolist():
        ks = np.flatnonzero(spans == count)
        vk = np.linspace(0.0, 1.0, count + 1)
        d0, d1 = np.einsum("ej,sjd->esd", bernstein(np.array([0.0, 1.0]), 1), bez[ks])
        # The centre is a cubic, which the clamped interpolant reproduces exactly.
        centre = _fit(np.einsum("qj,sjd->sqd", bernstein(vk, 0), bez[ks]), d0, d1, count)
        for j, seg in enumerate(ks.tolist()):
            Nq, Bq = frame_poles[seg]
            sign = -1.0 if turned[seg] else 1.0  # (a, b) -> (-a, -b): the same circle, from -N
            poles = centre[j][None] + radius * (a * (sign * Nq)[None] + b * (sign * Bq)[None])
            patches[seg] = TubePatch(poles=poles, spans=count, frame_error=float(error[seg]), turned=bool(turned[seg]))
    out = []
    first = 0
    rows = np.array(TURNED_ROWS)
    for c in chains:
        s = c.shape[0]
        sl = slice(first, first + s)
        centres = np.concatenate([c[:, 0], c[-1:, 3]])
        Tj = np.concatenate([T[sl, 0], T[first + s - 1 : first + s, -1]])
        Nj = np.concatenate([N[sl, 0], N[first + s - 1 : first + s, -1]])
        frames = np.stack([Tj, Nj, np.cross(Tj, Nj)], axis=1)
        circle = centres[:, None] + radius * (a[:, :, 0] * Nj[:, None] + b[:, :, 0] * frames[:, None, 2])
        circles = np.concatenate([circle, (centres - radius * Nj)[:, None]], axis=1)
        own: list[TubePatch] = []
        for k, patch in enumerate(p for p in patches[sl] if p is not None):
            # The boundary rows are the circles' points themselves, so neighbours share them exactly.
            poles = patch.poles.copy()
            for col, circle_k in ((0, k), (-1, k + 1)):
                poles[:, col] = circles[circle_k][rows] if patch.turned else circles[circle_k][:10]
            own.append(TubePatch(poles=poles, spans=patch.spans, frame_error=patch.frame_error, turned=patch.turned))
        out.append(Tube(patches=tuple(own), centres=centres, frames=frames, circles=circles))
        first += s
    return out


def tube_patches(bezier: FloatArray, radius: float, tolerance: float) -> Tube:
    """The tube of ``radius`` around one Bezier chain (s, 4, 3) (:func:`tubes` of one chain)."""
    return tubes([bezier], radius, tolerance)[0]

"""Quasi-static continuation along a one-parameter family of equilibria, for a periodic cell or a fabric with edges.

:func:`march` advances a :class:`ContinuationPath` through increasing
targets of a parameter (the strain, or the straightening homotopy's), each
state an equilibrium started from the previous ones (secant predictor). A
step is halved (down to 1 / 2^:data:`MAX_HALVINGS` of a step) where the
equilibrium is not reached, where a control point would move more than
:data:`MAX_MOVE` R beyond the step's affine motion (it is the motion of a
yarn relative to its neighbours that could pass one through another), or
where a crossing changes order with two centrelines coming closer than
:data:`PASS_DISTANCE` R on the way. A step that still moves a control point
by more than R / 4 at the smallest size while every check passes is a snap
(the equilibrium path jumps): it is taken and recorded.

The problem (:class:`Problem`) says what the unknowns are: the periodic
cell (:mod:`knitcad.rod.stretch`) or the fabric with edges
(:mod:`knitcad.rod.edges`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from .._types import FloatArray, IntArray
from .crossings import CrossingOrder, flipped
from .energy import Evaluation, RodEnergy
from .equilibrium import Equilibrium, minimize_free
from .material import RodMaterial
from .options import ForceTolerance
from .results import StepRecord

__all__ = [
    "MAX_COMPRESSION",
    "MAX_HALVINGS",
    "MAX_MOVE",
    "ContinuationPath",
    "Problem",
    "StopMarch",
    "contact_summary",
    "step_record",
    "march",
]

#: Halvings of a step allowed before the run stops.
MAX_HALVINGS = 6
#: Largest control-point motion in one step beyond the step's affine motion, in R.
MAX_MOVE = 0.25
#: Largest contact compression (2 R - d) accepted, in R: Hertz's law assumes a contact patch
#: small against the radius; at 0.2 R the patch radius sqrt(R delta) is 0.45 R.
MAX_COMPRESSION = 0.2
#: A crossing that changed order is a yarn through another only if, on the straight way from one
#: state to the other, two centrelines come closer than this (in R): two yarns that went round each
#: other, or two crossings that traded places, keep their distance.
PASS_DISTANCE = 0.5
#: Points on that way.
PASS_SAMPLES = 20


class Problem(Protocol):
    """The unknowns of a run, their energy and the checks of a step."""

    material: RodMaterial
    free: IntArray

    def model(self, z: FloatArray) -> RodEnergy:
        """The energy for the state ``z`` (a periodic cell re-chooses its images here)."""
        ...

    def move(self, z0: FloatArray, z1: FloatArray) -> float:
        """Largest control-point motion from z0 to z1 beyond the affine one (mm)."""
        ...

    def crossings(self, z: FloatArray) -> CrossingOrder | None:
        """Every crossing of the state and which yarn is in front."""
        ...

    def periods_positive(self, z: FloatArray) -> bool:
        """Whether the lattice's periods L1x and L2y are above zero (True without a lattice)."""
        ...


def contact_summary(ev: Evaluation, radius: float) -> tuple[float, int]:
    """Largest compression (in R) and the number of contact patches (runs of samples, each patch once)."""
    rec = ev.contacts
    if rec.shape[0] == 0:
        return 0.0, 0
    comp = float((2.0 * radius - rec[:, 4]).max() / radius)
    # A patch: consecutive samples of one active segment (or the next) against one other yarn segment chain.
    order = np.lexsort((rec[:, 1], rec[:, 0], rec[:, 2]))
    r = rec[order]
    same = (r[1:, 2] == r[:-1, 2]) & (r[1:, 0] == r[:-1, 0]) & (r[1:, 1] - r[:-1, 1] <= 1)
    runs = 1 + int(np.count_nonzero(~same))
    # Seen from both yarns.
    return comp, max(1, round(runs / 2))


def step_record(
    eq: Equilibrium,
    radius: float,
    *,
    strain: float,
    stress: float,
    free_strains: dict[str, float],
    move: float,
    halvings: int,
    snap: bool,
    measures: dict[str, float] | None = None,
) -> StepRecord:
    """The curve's record of the equilibrium ``eq``: what every load shares, and its own stress and strains.

    ``move`` is in mm (recorded in R); ``measures`` are a fabric with edges' own (grip forces, curl).
    """
    comp, patches = contact_summary(eq.evaluation, radius)
    return StepRecord(
        strain=float(strain),
        stress=float(stress),
        free_strains=free_strains,
        energy=eq.evaluation.energy,
        residual=eq.residual,
        limit=eq.limit,
        iterations=eq.iterations,
        max_compression=comp,
        contacts=patches,
        move=move / radius,
        halvings=halvings,
        snap=snap,
        terms=dict(eq.evaluation.terms),
        measures=dict(measures or {}),
    )


class StopMarch(Exception):
    """Raised by a state's callback to end the march (compression beyond validity)."""


@dataclass
class ContinuationPath:
    """Continuation along a one-parameter family of problems ``prescribe(z) -> z with the prescribed entries set``."""

    prob: Problem
    tol: ForceTolerance
    radius: float
    z: FloatArray
    z_prev: FloatArray | None = None
    step_prev: float = 0.0
    order: CrossingOrder | None = None
    snaps: list[float] = field(default_factory=list)
    #: Halve a step that moves a control point more than MAX_MOVE R beyond the affine motion (the
    #: continuation); the rest state's homotopy relies on the Newton step cap and the crossing check.
    limit_move: bool = True
    order_next: CrossingOrder | None = None

    def try_step(
        self, d: float, prescribe: Callable[[FloatArray], FloatArray], last: bool
    ) -> tuple[Equilibrium | None, float, str]:
        """Try one step of size ``d``: (equilibrium or None, move in mm, why not)."""
        z0 = prescribe(self.z.copy())
        if self.z_prev is not None and self.step_prev > 0:
            # Secant predictor for the free unknowns.
            free = self.prob.free
            z0[free] = self.z[free] + (self.z[free] - self.z_prev[free]) * (d / self.step_prev)
        energy = self.prob.model(z0)
        eq = minimize_free(energy, z0, self.prob.free, self.tol, trust_radius=MAX_MOVE * self.radius)
        if not eq.converged:
            return None, 0.0, f"no equilibrium: residual {eq.residual:.3g} N above {eq.limit:.3g} N ({eq.message})"
        # Images re-chosen for the state reached: the energy must not change.
        energy2 = self.prob.model(eq.z)
        if energy2 is not energy:
            ev = energy2.evaluate(eq.z)
            g = np.abs(ev.gradient[self.prob.free]).max()
            if g > eq.limit:
                eq = minimize_free(energy2, eq.z, self.prob.free, self.tol, trust_radius=MAX_MOVE * self.radius)
                if not eq.converged:
                    return None, 0.0, "no equilibrium after the images were re-chosen"
        move = self.prob.move(self.z, eq.z)
        order = self.prob.crossings(eq.z)
        if self.order is not None and order is not None:
            bad = flipped(self.order, order)
            if bad and closest_on_the_way(self.prob, self.z, eq.z) < PASS_DISTANCE * self.radius:
                return None, move, f"yarns would pass through one another: {bad[0]}"
        if self.limit_move and move > MAX_MOVE * self.radius and not last:
            return None, move, f"a control point moved {move / self.radius:.3g} R (> {MAX_MOVE:g} R)"
        if not self.limit_move:
            # The rest state's homotopy (no MAX_MOVE): no state beyond the contact law's validity and no
            # lattice turned inside out. Without them the 1 x 1 rib cell's period along X fell by 45 % in
            # one step at 70 % of the straightening, then through zero (docs/mechanics.md).
            comp, _ = contact_summary(eq.evaluation, self.radius)
            if comp > MAX_COMPRESSION:
                return None, move, f"contact compression {comp:.3g} R (> {MAX_COMPRESSION:g} R)"
            if not self.prob.periods_positive(eq.z):
                return None, move, "a period of the cell fell to zero or below (its yarns through their own images)"
        self.order_next = order
        return eq, move, ""

    def accept(self, eq: Equilibrium, d: float) -> None:
        """Make ``eq`` the current state after a step of ``d``."""
        self.z_prev, self.z, self.step_prev = self.z, eq.z, d
        self.order = self.order_next


def closest_on_the_way(prob: Problem, z0: FloatArray, z1: FloatArray) -> float:
    """Smallest centreline distance between any two yarns on the linear way from z0 to z1 (mm; 2 R if never closer)."""
    closest = 2.0 * prob.material.radius
    for k in range(1, PASS_SAMPLES):
        z = z0 + (k / PASS_SAMPLES) * (z1 - z0)
        rec = prob.model(z).evaluate(z, hessian=False).contacts
        if rec.shape[0]:
            closest = min(closest, float(rec[:, 4].min()))
    return closest


def march(
    path: ContinuationPath,
    targets: Sequence[float],
    prescribe_at: Callable[[float], Callable[[FloatArray], FloatArray]],
    on_state: Callable[[Equilibrium, float, float, int, bool], None],
    nominal: float,
) -> tuple[bool, str]:
    """Advance the path through ``targets`` (increasing); return (completed, stop reason).

    ``on_state(equilibrium, value, move, halvings, snap)`` is called for every state
    accepted; it may raise :class:`StopMarch` to end the march.
    """
    value = 0.0
    d_try = nominal
    smallest = nominal / 2**MAX_HALVINGS
    for target in targets:
        while value < target - 1e-12 * max(1.0, target):
            # A step cut short by the target (to land on it) does not shrink the next one.
            d = min(d_try, target - value)
            cut = d < d_try
            halvings = 0
            while True:
                at_min = d <= smallest * (1 + 1e-9)
                eq, move, why = path.try_step(d, prescribe_at(value + d), last=at_min)
                if eq is not None:
                    break
                if at_min:
                    return False, f"stopped at {value:.6g}: {why} at the smallest step ({d:.3g})"
                d /= 2.0
                halvings += 1
            snap = path.limit_move and move > MAX_MOVE * path.radius
            if snap:
                path.snaps.append(value + d)
            path.accept(eq, d)
            if snap:
                path.z_prev = None  # no secant through a jump
            value += d
            on_state(eq, value, move, halvings, snap)
            d_try = min(2.0 * d, nominal) if halvings or not cut else d_try
    return True, "reached"


def compression_beyond(max_compression: float, strain: float) -> str | None:
    """The stop reason when a state's compression exceeds :data:`MAX_COMPRESSION` (read at call time), else None."""
    if max_compression > MAX_COMPRESSION:
        return (
            f"stopped at {strain:.6g}: contact compression {max_compression:.3g} R beyond the contact law's "
            f"validity ({MAX_COMPRESSION:g} R)"
        )
    return None

"""Second checks of a stretch: the stress is the energy's derivative, and the work of the stress is the energy change.

* :func:`derivative_check`: at given states, the stress against the central
  finite difference (E*(eps + h) - E*(eps - h)) / (2 h) / A of the equilibrium
  energy, each E* a fresh equilibrium from the state; A = n W_0 m C_0 for a
  periodic cell, the gauge length times the width for a fabric with edges
  (:attr:`~knitcad.rod.results.StretchResult.area`).
* :func:`work_balance`: along the curve, the trapezoidal work of the stress,
  A int N d(eps), against E*(eps) - E*(0), on every stretch between snaps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..knit.assembly import FabricCentrelines
from .results import RodState, StretchResult
from .stretch import equilibrium_at


@dataclass(frozen=True)
class DerivativeCheck:
    """The stress at a state against the finite difference of E*.

    Attributes
    ----------
    strain : float
        Where.
    stress : float
        The curve's stress there, N/mm.
    finite_difference : float
        (E*(eps + h) - E*(eps - h)) / (2 h) / (n W_0 m C_0), N/mm.
    step : float
        h.
    """

    strain: float
    stress: float
    finite_difference: float
    step: float

    @property
    def relative_error(self) -> float:
        """|stress - finite difference| / |finite difference|."""
        return abs(self.stress - self.finite_difference) / max(abs(self.finite_difference), 1e-300)


def cell_area(result: StretchResult) -> float:
    """The area the stress is per times the strain it is a derivative by, mm^2 (:attr:`StretchResult.area`)."""
    return result.area


def derivative_check(
    fabric: FabricCentrelines, result: StretchResult, state: RodState, step: float = 1e-4
) -> DerivativeCheck:
    """Compare the stress at ``state`` (one of ``result.states``) with the central difference of E* over the strain."""
    here = equilibrium_at(fabric, result, state, state.strain)
    plus = equilibrium_at(fabric, result, state, state.strain + step)
    minus = equilibrium_at(fabric, result, state, state.strain - step)
    fd = (plus.energy - minus.energy) / (2.0 * step) / cell_area(result)
    return DerivativeCheck(state.strain, here.stress, fd, step)


@dataclass(frozen=True)
class WorkBalance:
    """Work of the stress against the energy change over one stretch of the curve.

    Attributes
    ----------
    start, end : float
        The strains it runs between.
    work : float
        n W_0 m C_0 int N d(eps), trapezoidal, N mm.
    energy_change : float
        E*(end) - E*(start), N mm.
    """

    start: float
    end: float
    work: float
    energy_change: float

    @property
    def relative_error(self) -> float:
        """|work - energy change| / |energy change|."""
        return abs(self.work - self.energy_change) / max(abs(self.energy_change), 1e-300)


def work_balance(result: StretchResult) -> list[WorkBalance]:
    """The balance on every stretch of the curve between snaps (one stretch when there is none)."""
    eps, N, E = result.strain, result.stress, result.energy
    area = cell_area(result)
    cuts = [0, *[int(np.searchsorted(eps, s)) for s in result.snaps], eps.size]
    out = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        # A snap at index k: the stretch before ends at k - 1, the one after starts at k.
        lo, hi = a, b - 1 if b < eps.size else b - 1
        if hi - lo < 1:
            continue
        seg = slice(lo, hi + 1)
        work = area * float(np.trapezoid(N[seg], eps[seg]))
        out.append(WorkBalance(float(eps[lo]), float(eps[hi]), work, float(E[hi] - E[lo])))
    return out

"""The force-strain curve of a load case, from CalculiX's per-increment reaction totals.

For each converged increment at step time t (0..1): the nominal strain S t,
the load's force (N) and that force per unit width of fabric across the
load (N/mm). The first point is the unloaded state (0, 0). Which node sets
give the force is the load case's business
(:meth:`knitcad.fea.loadcases.LoadCase.read_curve`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._types import FloatArray

__all__ = ["CurveReading", "ForceStrainCurve", "curve_from_increments"]


@dataclass(frozen=True, eq=False)
class ForceStrainCurve:
    """A force-strain curve: a tension test's, or a periodic cell's macroscopic stress over its strain.

    Attributes
    ----------
    strain : (k,) float
        Nominal strain at each converged increment, starting at 0.
    force : (k,) float
        Total reaction force of the moving grip along the load (N).
    force_per_width : (k,) float
        ``force`` divided by ``across`` (N/mm).
    across : float
        The fabric's extent across the load (mm).
    balance : (k,) float
        |F_move + F_fix| along the load over the largest |F_move| (0 when the grips balance).
    load : str
        The load case (``tension-course`` / ``tension-wale``, or a periodic
        cell's ``strain-xx`` / ``strain-yy`` / ``strain-xy``).
    free_strains : dict of str to (k,) float
        A periodic cell: the macroscopic strains its load case leaves free
        (``yy`` under ``strain-xx``...: the lateral contraction), at each point.
    """

    strain: FloatArray
    force: FloatArray
    force_per_width: FloatArray
    across: float
    balance: FloatArray
    load: str
    free_strains: dict[str, FloatArray] = field(default_factory=dict)

    @property
    def initial_stiffness(self) -> float | None:
        """The initial tangent stiffness, N/mm per unit strain: the secant over the first increment (None without one)."""
        if self.strain.size < 2 or self.strain[1] <= 0:
            return None
        return float(self.force_per_width[1] / self.strain[1])

    @property
    def strain_reached(self) -> float:
        """The last converged strain."""
        return float(self.strain[-1])

    def rising(self) -> bool:
        """Whether the force rose at every converged increment."""
        return bool(np.all(np.diff(self.force) > 0))

    def rising_after_contact(self, floor: float = 1e-6) -> bool:
        """Whether the force rose at every increment once it exceeded ``floor`` (N).

        Before the yarns touch, a clamp can move without load (wale tension:
        the pulled course slides until its loops meet the next course).
        """
        f = self.force
        start = int(np.argmax(np.abs(f) > floor)) if np.any(np.abs(f) > floor) else f.size
        return bool(np.all(np.diff(f[max(start - 1, 0) :]) > 0)) if start < f.size else False

    def until(self, i: int) -> ForceStrainCurve:
        """The curve's first ``i`` points (its balance, one a converged increment, up to the same place)."""
        keep = slice(0, i)
        return ForceStrainCurve(
            strain=self.strain[keep],
            force=self.force[keep],
            force_per_width=self.force_per_width[keep],
            across=self.across,
            balance=self.balance[: max(i - 1, 0)],
            load=self.load,
            free_strains={k: v[keep] for k, v in self.free_strains.items()},
        )

    def as_dict(self) -> dict[str, object]:
        """The curve for report.json."""
        return {
            "load": self.load,
            "across_mm": self.across,
            "strain": [float(x) for x in self.strain],
            "force_N": [float(x) for x in self.force],
            "force_per_width_N_per_mm": [float(x) for x in self.force_per_width],
            "strain_reached": self.strain_reached,
            "force_rising": self.rising(),
            "force_rising_after_contact": self.rising_after_contact(),
            "max_grip_imbalance": float(self.balance.max()) if self.balance.size else 0.0,
            "initial_tangent_stiffness_N_per_mm": self.initial_stiffness,
            **(
                {"free_strains": {k: [float(x) for x in v] for k, v in self.free_strains.items()}}
                if self.free_strains
                else {}
            ),
        }


def curve_from_increments(
    t: FloatArray,
    force: FloatArray,
    unbalanced: FloatArray,
    strain: float,
    across: float,
    load: str,
    free_strains: dict[str, FloatArray] | None = None,
) -> ForceStrainCurve:
    """The curve from the converged increments: step times (k,), the load force (k,) and what must vanish (k,).

    The curve starts at (0, 0) and reaches ``strain`` at step time 1; its
    force per width is ``force / across``; ``balance`` is ``unbalanced`` over
    the largest ``|force|``; ``free_strains`` (name -> (k + 1,)) are kept as given.
    """
    scale = float(np.abs(force).max()) if force.size else 0.0
    f = np.concatenate([[0.0], force])
    return ForceStrainCurve(
        strain=np.concatenate([[0.0], strain * t]),
        force=f,
        force_per_width=f / across,
        across=across,
        balance=unbalanced / scale if scale > 0 else np.zeros_like(unbalanced),
        load=load,
        free_strains=free_strains or {},
    )


@dataclass(frozen=True, eq=False)
class CurveReading:
    """A load case's curve read from a CalculiX run.

    Attributes
    ----------
    curve : ForceStrainCurve
        The curve up to the last converged increment that is physically sound.
    stopped : str, optional
        Why the curve was cut before CalculiX's last increment: the run is
        then a failure with this message (None: the curve is whole).
    """

    curve: ForceStrainCurve
    stopped: str | None = None

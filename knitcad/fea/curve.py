"""The force-strain curve of a tension test, from CalculiX's per-increment reaction totals.

For each converged increment at step time t (0..1): nominal strain S t, the
total reaction force of the moving grip along the load (N), and that force
divided by the fabric's extent across the load (N/mm; m C for course
tension, n W for wale tension). The first point is the unloaded state (0, 0).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._types import FloatArray
from ..geometry.periodic import Periods
from .abaqus import PeriodicStep, TensionStep
from .calculix import CalculixResult, parse_dat_displacements

__all__ = ["ForceStrainCurve", "periodic_curve", "tension_curve"]


@dataclass(frozen=True, eq=False)
class ForceStrainCurve:
    """A tension test's curve.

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


def tension_curve(result: CalculixResult, step: TensionStep) -> ForceStrainCurve:
    """Build the curve of ``step`` from ``result`` (the sets ``GRIP_MOVE`` and ``GRIP_FIX``).

    Parameters
    ----------
    result : CalculixResult
        Complete or stopped early; only its converged increments are used.
    step : TensionStep
        The step the deck held.

    Returns
    -------
    ForceStrainCurve
        (0, 0) and one point per converged increment.
    """
    axis = step.axis
    hist = result.history
    if "GRIP_MOVE" in hist:
        t, f = hist["GRIP_MOVE"]
        fx = hist.get("GRIP_FIX", (t, np.zeros_like(f)))[1]
        n = min(len(t), len(fx))
        t, fm, ff = t[:n], f[:n, axis], fx[:n, axis]
    else:
        t = fm = ff = np.zeros(0)
    return _from_increments(t, fm, np.abs(fm + ff), step.strain, step.across, step.load.value)


def _from_increments(
    t: FloatArray,
    force: FloatArray,
    unbalanced: FloatArray,
    strain: float,
    across: float,
    load: str,
    free_strains: dict[str, FloatArray] | None = None,
) -> ForceStrainCurve:
    """The curve from the converged increments: step times (k,), the load force (k,) and what must vanish (k,).

    The curve starts at (0, 0); ``balance`` is ``unbalanced`` over the largest ``|force|``.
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


def periodic_curve(result: CalculixResult, step: PeriodicStep, periods: Periods) -> ForceStrainCurve:
    """The macroscopic stress-strain curve of a periodic cell from its reference nodes.

    The stress is a reference node's reaction force over the cell's edge
    length across it (N/mm, per unit width of fabric), the reaction being
    the total constraint force of its equations
    (:attr:`~knitcad.fea.abaqus.PeriodicStep.stress_component`). ``balance``
    is the largest of the fixed node's reaction and the forces of the free
    reference directions over the largest stress force (0 in equilibrium, as
    it must be). The free
    macroscopic strains are read from the reference nodes' displacements
    (``*NODE PRINT`` U).

    Parameters
    ----------
    result : CalculixResult
        Complete or stopped early; only its converged increments are used.
    step : PeriodicStep
        The step the deck held.
    periods : Periods
        The cell's periods (its edge lengths).
    """
    ref, axis, across_name = step.stress_component
    across = periods.y if across_name == "y" else periods.x
    hist = result.history
    if ref in hist:
        t, f = hist[ref]
        # What must vanish: the fixed node's reaction and the forces of the free reference directions.
        rest = [np.linalg.norm(hist[k][1], axis=1) for k in ("PBC_FIX", "PBC_FOLLOW") if k in hist]
        rest += [np.abs(hist[name][1][:, a]) for name, a in step.free_components if name in hist]
        n = min([len(t), *(len(r) for r in rest)])
        # CalculiX may close a step with a vanishing increment (1e-6 of the step) at the same printed time:
        # keep the last point of each time.
        last = np.flatnonzero(np.r_[np.diff(t[:n]) > 1e-9 * max(1.0, float(t[:n].max(initial=0.0))), True])
        t, fm = t[last], f[last, axis]
        ff = np.max([r[last] for r in rest], axis=0) if rest else np.zeros(last.size)
    else:
        t = fm = ff = np.zeros(0)
        last = np.zeros(0, dtype=np.int64)
    free: dict[str, FloatArray] = {}
    disp = parse_dat_displacements(result.dat_path.read_text(errors="replace")) if result.dat_path.is_file() else {}
    wanted = {"strain-xx": (("REF_Y", 1, "yy", periods.y), ("REF_Y", 0, "xy", periods.y)),
              "strain-yy": (("REF_X", 0, "xx", periods.x), ("REF_Y", 0, "xy", periods.y))}.get(step.load.value, ())  # fmt: skip
    for name, comp, label, length in wanted:
        if name in disp and last.size and (disp[name][1].shape[0] > last.max()):
            u = disp[name][1][last, comp] / length
            free[label] = np.concatenate([[0.0], u])
    return _from_increments(t, fm, ff, step.strain, across, step.load.value, free)

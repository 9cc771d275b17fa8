"""The eight unit cells of a fabric's parameters: loaded from the cache, or optimized and stored."""

from __future__ import annotations

import time
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any

from ..io.cache import load_unit_cells, store_unit_cells
from ..knit.assembly import UnitCellSet
from ..params import DEFAULT_TOLERANCES, FabricParams, Tolerances
from ..solve.energy import DEFAULT_WEIGHTS, EnergyWeights
from ..solve.unit_cells import optimize_unit_cells

__all__ = ["UnitCellLibrary", "load_or_optimize_unit_cells"]


@dataclass(frozen=True)
class UnitCellLibrary:
    """The eight optimized unit cells and how they were obtained.

    Attributes
    ----------
    cells : UnitCellSet
        Control points of the eight unit cells.
    summaries : tuple of dict
        One summary per unit cell (:meth:`knitcad.solve.unit_cells.UnitCellResult.summary`).
    from_cache : bool
        Whether they were read from the unit-cell cache.
    seconds : float
        Time to load or optimize them.
    """

    cells: UnitCellSet
    summaries: tuple[dict[str, Any], ...]
    from_cache: bool
    seconds: float


def load_or_optimize_unit_cells(
    params: FabricParams,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
    *,
    use_cache: bool = True,
    workers: int = 1,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    executor: Executor | None = None,
) -> UnitCellLibrary:
    """Load the eight unit cells from the cache, or optimize them and store them.

    Parameters
    ----------
    params : FabricParams
        Stitch dimensions.
    weights : EnergyWeights
        Weights of the cost function (part of the cache key).
    use_cache : bool
        Read and write the unit-cell cache (``$KNITCAD_CACHE``).
    workers : int
        Processes for the optimization when no ``executor`` is given (1 = in this process).
    tolerances : Tolerances
        Requirements each optimized unit cell must meet.
    executor : Executor, optional
        Where the eight optimizations may run.

    Returns
    -------
    UnitCellLibrary
        The cells and how they were obtained.

    Raises
    ------
    OptimizationError
        A unit cell cannot meet its requirements.
    """
    t0 = time.perf_counter()
    if use_cache:
        hit = load_unit_cells(params, weights)
        if hit is not None:
            nodes, summaries = hit
            return UnitCellLibrary(
                UnitCellSet(params, nodes, optimized=True), tuple(summaries), True, time.perf_counter() - t0
            )
    results = optimize_unit_cells(params, weights, tolerances, workers=workers, executor=executor)
    cell_nodes = tuple(r.nodes for r in results)
    cell_summaries = [r.summary() for r in results]
    if use_cache:
        store_unit_cells(params, weights, cell_nodes, cell_summaries)
    return UnitCellLibrary(
        UnitCellSet(params, cell_nodes, optimized=True), tuple(cell_summaries), False, time.perf_counter() - t0
    )

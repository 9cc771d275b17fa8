"""``knitcad.build(pattern, params)``: the pipeline up to checked centrelines, as a :class:`FabricModel`.

parse -> load or optimize the eight unit cells -> assemble -> relax ->
measure. The CAD and FEA stages run on demand from the model.
"""

from __future__ import annotations

import time
from concurrent.futures import Executor

from .._types import Progress
from ..errors import GeometryError
from ..knit.assembly import assemble
from ..knit.pattern import Pattern, resolve_pattern
from ..params import DEFAULT_TOLERANCES, FabricParams, Tolerances
from ..sizing import Stage, check_size, estimate
from ..solve.centreline_checks import half_stitch_lengths, measure_centrelines
from ..solve.energy import DEFAULT_WEIGHTS, EnergyWeights
from ..solve.relax import relax_fabric
from .model import FabricModel
from .unit_cells import load_or_optimize_unit_cells

__all__ = ["DEFAULT_PATTERN", "build"]

#: The pattern built when none is given: the paper's 4 x 4 test.
DEFAULT_PATTERN = "paper"


def build(
    pattern: str | Pattern = DEFAULT_PATTERN,
    params: FabricParams | None = None,
    *,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
    use_cache: bool = True,
    relax: bool = True,
    require_valid: bool = True,
    progress: Progress | None = None,
    workers: int = 1,
    force_size: bool = False,
    executor: Executor | None = None,
    periodic: bool = False,
) -> FabricModel:
    """Build a fabric's centrelines: pattern -> cells -> assembly -> relaxation -> measurements.

    Parameters
    ----------
    pattern : str or Pattern
        A literal (``"kpkp;pkpk"``), a preset (``"jersey:8x6"``) or a Pattern.
    params : FabricParams, optional
        Stitch dimensions (default: the paper's).
    weights : EnergyWeights
        Weights of the cost function.
    tolerances : Tolerances
        Requirements the geometry is held to.
    use_cache : bool
        Read and write the unit-cell cache.
    relax : bool
        Relax the assembled fabric.
    require_valid : bool
        Raise when the centrelines fail a requirement.
    progress : callable, optional
        ``progress(stage, done, total)``.
    workers : int
        Processes for the unit-cell optimization when no ``executor`` is given.
    force_size : bool
        Build even when the size estimate (:mod:`knitcad.sizing`) of the
        relaxation and checks exceeds the limits.
    executor : Executor, optional
        Where the unit cells and the CAD stages may run their tasks
        (:func:`knitcad.parallel.executor`); the caller owns it. Default:
        this process.
    periodic : bool
        Build a periodic unit cell: the pattern is one repeat (n columns by
        m rows) of a fabric that tiles the plane with periods n W and m C;
        the unit cells' contexts wrap around and the relaxation sees the
        repeat's translates. Its solids are the pieces of yarn in the periodic cell
        box (:attr:`FabricModel.periodic_cell`).

    Returns
    -------
    FabricModel
        The built fabric.

    Raises
    ------
    PatternError, ParameterError
        Bad input.
    SizeError
        The fabric is estimated to take too long or too much memory.
    OptimizationError
        The cells cannot meet the requirements.
    GeometryError
        With ``require_valid``, the fabric's centrelines fail a requirement.
    """
    timings: dict[str, float] = {}
    pat = pattern if isinstance(pattern, Pattern) else resolve_pattern(pattern)
    params = params if params is not None else FabricParams()
    check_size(
        estimate(pat.n_cols * pat.n_rows, (Stage.RELAX, Stage.CENTRELINE_CHECKS)),
        what=f"pattern {pat.n_cols} x {pat.n_rows}",
        flag="force_size=True",
        force=force_size,
    )

    def tick(stage: str, k: int, n: int) -> None:
        if progress is not None:
            progress(stage, k, n)

    tick("cells", 0, 1)
    lib = load_or_optimize_unit_cells(
        params, weights, use_cache=use_cache, workers=workers, tolerances=tolerances, executor=executor
    )
    timings["cells"] = lib.seconds
    tick("cells", 1, 1)
    t0 = time.perf_counter()
    assembled = assemble(pat, lib.cells, periodic=periodic)
    timings["assembly"] = time.perf_counter() - t0
    relaxation = None
    if relax:
        tick("relax", 0, 1)
        relaxation = relax_fabric(assembled, weights, tolerances)
        timings["relax"] = relaxation.seconds
        tick("relax", 1, 1)
    t0 = time.perf_counter()
    final = relaxation.centrelines if relaxation is not None else assembled
    measurements = measure_centrelines(final, tolerances, length_targets=half_stitch_lengths(assembled))
    timings["geometry_checks"] = time.perf_counter() - t0
    if require_valid and not measurements.passed:
        raise GeometryError("the fabric's centrelines fail: " + "; ".join(measurements.failures))
    return FabricModel(
        pattern=pat,
        params=params,
        weights=weights,
        tolerances=tolerances,
        unit_cells=lib,
        assembled=assembled,
        relaxation=relaxation,
        measurements=measurements,
        timings=timings,
        progress=progress,
        executor=executor,
    )

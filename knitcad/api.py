"""The Python API: ``knitcad.build(pattern, params)`` and the :class:`FabricModel` it returns.

:func:`build` runs the pipeline eagerly up to checked centrelines -- parse,
load or optimize the eight cells, assemble, relax, measure -- and the model
runs the CAD and FEA stages on demand. The CAD and FEA packages are imported
inside the methods that need them, so ``build`` itself never loads the kernel.
"""

from __future__ import annotations

import time
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ._deprecation import deprecated_alias
from ._types import Progress
from .errors import GeometryError, ParameterError, UsageError
from .geometry.centreline import YarnPath
from .io.atomic import write_json
from .io.cache import load_unit_cells, store_unit_cells
from .io.report import build_report
from .io.yarns_json import write_yarns_json
from .knit.assembly import FabricCentrelines, UnitCellSet, assemble, tiling
from .knit.pattern import Pattern, resolve_pattern
from .params import DEFAULT_TOLERANCES, FabricParams, Tolerances
from .sizing import COSTS, Stage, check_size, estimate
from .solve.centreline_checks import CentrelineReport, half_stitch_lengths, measure_centrelines
from .solve.energy import DEFAULT_WEIGHTS, EnergyWeights
from .solve.periodic_box import BoxChoice, choose_box
from .solve.relax import RelaxResult, relax_fabric
from .solve.unit_cells import optimize_unit_cells

if TYPE_CHECKING:
    import cadquery

    from .cad import GlbExport, InterferenceReport, YarnSolid
    from .cad.periodic import PeriodicCell, TiledCheck
    from .fea.abaqus import Material, TransverselyIsotropic
    from .fea.pipeline import MeshRun
    from .rod.stretch import StretchResult

#: The pattern built when none is given: the paper's 4 x 4 test.
DEFAULT_PATTERN = "paper"


@dataclass(frozen=True)
class UnitCellLibrary:
    """The eight optimized cells and how they were obtained.

    Attributes
    ----------
    cells : UnitCellSet
        Control points of the eight cells.
    summaries : tuple of dict
        One summary per cell (:meth:`knitcad.solve.unit_cells.UnitCellResult.summary`).
    from_cache : bool
        Whether they were read from the cell cache.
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
    """Load the eight cells from the cache, or optimize them and store them.

    Parameters
    ----------
    params : FabricParams
        Stitch dimensions.
    weights : EnergyWeights
        Weights of the cost function (part of the cache key).
    use_cache : bool
        Read and write the cell cache (``$KNITCAD_CACHE``).
    workers : int
        Processes for the optimization when no ``executor`` is given (1 = in this process).
    tolerances : Tolerances
        Requirements each optimized cell must meet.
    executor : Executor, optional
        Where the eight optimizations may run.

    Returns
    -------
    UnitCellLibrary
        The cells and how they were obtained.

    Raises
    ------
    OptimizationError
        A cell cannot meet its requirements.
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


@dataclass
class FabricModel:
    """A built fabric: checked centrelines now, solids, files and meshes on demand.

    Attributes
    ----------
    pattern : Pattern
        The stitch pattern.
    params : FabricParams
        Its stitch dimensions.
    weights : EnergyWeights
        The cost function's weights.
    tolerances : Tolerances
        The requirements the geometry was held to.
    unit_cells : UnitCellLibrary
        The eight unit cells it was assembled from.
    assembled : FabricCentrelines
        The centrelines as assembled from the cells.
    relaxation : RelaxResult or None
        The fabric relaxation, if it ran.
    measurements : CentrelineReport
        Measured contacts, smallest gap, curvature and lengths of the final centrelines.
    timings : dict
        Seconds per stage, filled in as stages run.
    progress : callable, optional
        ``progress(stage, done, total)`` for the on-demand stages.
    executor : Executor, optional
        Where the CAD stages may run their tasks (:mod:`knitcad.parallel`;
        default: this process). The model does not own it.
    """

    pattern: Pattern
    params: FabricParams
    weights: EnergyWeights
    tolerances: Tolerances
    unit_cells: UnitCellLibrary
    assembled: FabricCentrelines
    relaxation: RelaxResult | None
    measurements: CentrelineReport
    timings: dict[str, float] = field(default_factory=dict)
    progress: Progress | None = None
    executor: Executor | None = field(default=None, repr=False)
    _solids: list[YarnSolid] | None = field(default=None, repr=False)
    _interference: InterferenceReport | None = field(default=None, repr=False)
    _glb: GlbExport | None = field(default=None, repr=False)
    _box: BoxChoice | None = field(default=None, repr=False)
    _cell: PeriodicCell | None = field(default=None, repr=False)
    _tiled: TiledCheck | None = field(default=None, repr=False)

    @property
    def yarns(self) -> FabricCentrelines:
        """The final centrelines: relaxed, or as assembled when relaxation did not run."""
        return self.relaxation.centrelines if self.relaxation is not None else self.assembled

    @property
    def centrelines(self) -> tuple[YarnPath, ...]:
        """One :class:`~knitcad.geometry.centreline.YarnPath` per course, bottom first."""
        return self.yarns.courses

    @property
    def periodic(self) -> bool:
        """Whether this is a periodic cell (``build(..., periodic=True)``)."""
        return self.yarns.periodic

    @property
    def box(self) -> BoxChoice:
        """The periodic cell's box and how clear its cuts are (:func:`knitcad.solve.periodic_box.choose_box`).

        Raises
        ------
        UsageError
            The fabric is not periodic.
        """
        if not self.periodic:
            raise UsageError("only a periodic cell has a cell box: build with periodic=True")
        if self._box is None:
            t0 = time.perf_counter()
            self._box = choose_box(self.yarns, np.array([c.point for c in self.measurements.contacts]))
            self.timings["box"] = time.perf_counter() - t0
        return self._box

    # -- CAD stages -------------------------------------------------------
    @property
    def periodic_cell(self) -> PeriodicCell:
        """The periodic cell's solids, cut at the box faces, with their paired cut faces (built on first use).

        The typed value a mesher of the cell consumes
        (:class:`knitcad.cad.periodic.PeriodicCell`): periods, box, each
        piece's solid and centreline (cut exactly at the faces it ends on),
        and every cut face with its partner on the opposite face.

        Raises
        ------
        UsageError
            The fabric is not periodic.
        """
        if self._cell is None:
            from .cad.periodic import periodic_cell as cut_periodic_cell

            box = self.box
            t0 = time.perf_counter()
            self._cell = cut_periodic_cell(self.yarns, box, self.params.yarn_radius, self.tolerances)
            self.timings["solids"] = time.perf_counter() - t0
        return self._cell

    @property
    def solids(self) -> list[YarnSolid]:
        """One checked :class:`knitcad.cad.YarnSolid` per course (built on first use).

        A periodic cell: one per piece of yarn in the cell box (:attr:`cell`).
        """
        if self.periodic:
            return self.periodic_cell.solids
        if self._solids is None:
            from .cad import sweep_fabric

            t0 = time.perf_counter()
            self._solids = sweep_fabric(
                list(self.centrelines),
                self.params.yarn_radius,
                progress=self.progress,
                tolerances=self.tolerances,
                executor=self.executor,
            )
            self.timings["solids"] = time.perf_counter() - t0
        return self._solids

    def interference(
        self, *, strict: bool = False, raise_on_failure: bool = False, executor: Executor | None = None
    ) -> InterferenceReport:
        """Show the written solids free of overlaps and folds (:func:`knitcad.cad.check_interference`).

        Parameters
        ----------
        strict : bool
            Booleans at every near pair and ``BOPAlgo_ArgumentAnalyzer`` on
            every solid, instead of only where the centreline distances prove
            nothing.
        raise_on_failure : bool
            Raise :class:`~knitcad.errors.InterferenceError` when something fails.
        executor : Executor, optional
            Where the booleans may run (default: the model's).

        Returns
        -------
        InterferenceReport
            Per course and per near pair: the proof and what it measured.
        """
        from .cad import check_interference

        if self.periodic:
            return self._tiled_interference(strict, raise_on_failure, executor)
        solids = self.solids
        t0 = time.perf_counter()
        rep = check_interference(
            solids,
            list(self.centrelines),
            self.tolerances,
            strict=strict,
            executor=executor if executor is not None else self.executor,
            progress=self.progress,
        )
        self.timings["interference"] = time.perf_counter() - t0
        self._interference = rep
        if raise_on_failure:
            rep.raise_if_failed()
        return rep

    def _tiled_interference(
        self, strict: bool, raise_on_failure: bool, executor: Executor | None
    ) -> InterferenceReport:
        """A periodic cell's interference check: its 3 x 3 tiling (:func:`knitcad.cad.periodic.tiled_check`)."""
        from .cad.periodic import tiled_check

        _ = self.periodic_cell  # the periodic cell's own checks (pieces, face pairs) first
        t0 = time.perf_counter()
        self._tiled = tiled_check(
            self.yarns, self.tolerances, executor=executor if executor is not None else self.executor, strict=strict
        )
        self.timings["interference"] = time.perf_counter() - t0
        rep = self._interference = self._tiled.interference
        if raise_on_failure:
            rep.raise_if_failed()
        return rep

    def export_step(self, path: str | Path) -> Path:
        """Write the solids to a STEP file (:func:`knitcad.cad.export_step`) and return its path.

        A periodic cell's pieces have planar cut faces, which the direct
        writer (tubes only) does not write: OpenCascade's writer writes them.
        """
        from .cad import StepWriter, export_step

        t0 = time.perf_counter()
        writer = StepWriter.OCCT if self.periodic else StepWriter.DIRECT
        out = export_step(self.solids, path, writer=writer)
        self.timings["export_step"] = time.perf_counter() - t0
        return out

    def export_iges(self, path: str | Path) -> Path:
        """Write the solids to an IGES file (:func:`knitcad.cad.export_iges`) and return its path."""
        from .cad import export_iges

        t0 = time.perf_counter()
        out = export_iges(self.solids, path)
        self.timings["export_iges"] = time.perf_counter() - t0
        return out

    def export_glb(self, path: str | Path, *, deflection: float | None = None) -> Path:
        """Write the solids as binary glTF (:func:`knitcad.cad.export_glb`) and return its path.

        One closed, named, coloured triangle mesh per course, tessellated from
        the solids by OpenCascade, in metres (model mm times 1e-3).

        Parameters
        ----------
        path : str or Path
            The ``.glb`` file.
        deflection : float, optional
            Chordal deflection of the tessellation in mm (default
            ``Tolerances.tessellation`` R).

        Returns
        -------
        Path
            The path written; :meth:`report` then has a ``glb`` section.
        """
        from .cad import export_glb

        solids = self.solids
        d = deflection if deflection is not None else self.tolerances.tessellation * self.params.yarn_radius
        stitches = self.pattern.n_cols * self.pattern.n_rows
        t0 = time.perf_counter()
        self._glb = export_glb(
            solids,
            path,
            deflection=d,
            executor=self.executor,
            seconds=stitches * COSTS[Stage.GLB].seconds,
            progress=self.progress,
        )
        self.timings["export_glb"] = time.perf_counter() - t0
        return self._glb.path

    def write_yarns_json(self, path: str | Path) -> Path:
        """Write ``yarns.json`` (:mod:`knitcad.io.yarns_json`) and return its path."""
        return write_yarns_json(path, self.yarns, box=self.box.box if self.periodic else None)

    def render_preview(self, path: str | Path) -> Path:
        """Render ``preview.png`` (:func:`knitcad.io.preview.render_preview`) and return its path."""
        from .io.preview import preview_title, render_preview

        t0 = time.perf_counter()
        rows = self.pattern.to_string().split(";")
        paths, title = list(self.centrelines), preview_title(self.pattern, self.params)
        if self.periodic:
            # A cell is best seen tiled: the 3 x 3 patch of the fabric it stands for.
            tiled = tiling(self.yarns)
            paths, rows = list(tiled.courses), tiled.pattern.to_string().split(";")
            label, numbers = title.split("\n", 1)
            title = f"{label}, periodic cell tiled 3 x 3\n{numbers}"
        render_preview(paths, self.params.yarn_radius, rows, path, title=title)
        self.timings["preview"] = time.perf_counter() - t0
        return Path(path)

    def to_assembly(self) -> cadquery.Assembly:
        """Return the yarns as a ``cadquery.Assembly``, one named, coloured part per course."""
        from .cad import to_assembly

        return to_assembly(self.solids)

    def mesh(
        self,
        out_dir: str | Path,
        *,
        elements: str = "hex",
        element_type: str | None = None,
        order: int = 1,
        around: int = 8,
        element_size: float | None = None,
        load: str | None = None,
        strain: float = 0.01,
        friction: float = 0.2,
        material: Material | TransverselyIsotropic | None = None,
        contact_stiffness: float | None = None,
        displacement: float | None = None,
        increment: tuple[float, float, float, float] | None = None,
        run_ccx: bool = False,
        ccx_timeout: float = 600.0,
        threads: int = 2,
        step_path: str | Path | None = None,
    ) -> MeshRun:
        """Mesh the yarns, write the ABAQUS/CalculiX deck ``fabric.inp`` and ``mesh.vtu``, optionally solve.

        By default the yarns are swept into structured C3D20R hexahedra
        straight from the centrelines (8 elements around, 2R long, one ring);
        ``elements="tet"`` meshes the exported STEP solids with gmsh
        tetrahedra instead (C3D4, or C3D10 with ``order=2``). See
        :class:`knitcad.fea.pipeline.MeshOptions` for every option and the
        README's mesh section for why the defaults are what they are.

        Parameters
        ----------
        out_dir : str or Path
            Folder for the files (created).
        elements, element_type, order, around, element_size
            The mesh: family ``hex``/``tet``, ABAQUS type, tet order,
            elements around the circle, element size (mm).
        load : str, optional
            ``small`` (today's small static step, the default), ``tension-course``,
            ``tension-wale`` (NLGEOM clamp-to-clamp tension) or ``none``; a
            periodic cell: ``strain-xx`` (default), ``strain-yy``, ``strain-xy``
            (a macroscopic strain through periodic boundary conditions, see
            :class:`knitcad.fea.abaqus.PeriodicStep`) or ``none``.
        strain : float
            Nominal strain the tension tests reach (a periodic cell: the macroscopic strain).
        friction : float
            Coulomb coefficient between the yarns.
        material : Material or TransverselyIsotropic, optional
            Default isotropic E = 1000 MPa, nu = 0.35.
        contact_stiffness, displacement, increment
            Penalty slope (MPa/mm), pull of the small step (mm), ``*STATIC`` controls.
        run_ccx : bool
            Run CalculiX; tension tests then write ``curve.csv`` and ``curve.png``.
        ccx_timeout : float
            Seconds CalculiX may run.
        threads : int
            CalculiX threads.
        step_path : str or Path, optional
            Tetrahedra: an existing STEP file of these solids (default: export ``fabric.step``).

        Returns
        -------
        MeshRun
            The mesh, the deck summary, the files, and the solver run and curve.

        Raises
        ------
        ParameterError
            A bad option (also ``run_ccx`` with ``load="none"``).
        MeshError
            A non-positive Jacobian (no deck is written), or gmsh failed.
        SolveStopped
            CalculiX stopped early; the curve up to there is written and ``exc.run`` holds it.
        """
        from .fea.abaqus import Material as IsotropicMaterial
        from .fea.pipeline import MeshOptions, SolveStopped, mesh_fabric

        if load is None:
            load = "strain-xx" if self.periodic else "small"
        periodic_load = load in ("strain-xx", "strain-yy", "strain-xy")
        if self.periodic and not (periodic_load or load == "none"):
            raise ParameterError(
                f"a periodic cell takes load strain-xx, strain-yy or strain-xy (or none), not {load!r}: "
                "the free-edge load cases do not combine with --periodic"
            )
        if periodic_load and not self.periodic:
            raise ParameterError(f"load {load!r} needs a periodic cell: build the fabric with periodic=True")
        options = MeshOptions(
            elements=elements,
            element_type=element_type,
            order=order,
            around=around,
            element_size=element_size,
            load=load,  # type: ignore[arg-type]
            strain=strain,
            friction=friction,
            material=material if material is not None else IsotropicMaterial(),
            contact_stiffness=contact_stiffness,
            displacement=displacement,
            increment=increment,
            run_ccx=run_ccx,
            ccx_timeout=ccx_timeout,
            threads=threads,
        )
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)

        def step_file() -> Path:
            return Path(step_path) if step_path else self.export_step(out / "fabric.step")

        cell = None
        if self.periodic:
            from .fea.periodic import CellInput

            points = np.array([c.point for c in self.geometry.contacts], dtype=float).reshape(-1, 3)
            cell = CellInput(fabric=self.yarns, box=self.box.box, contact_points=points)

        pairs = sorted({(min(c.course_a, c.course_b), max(c.course_a, c.course_b)) for c in self.geometry.contacts})

        def record(run: MeshRun) -> None:
            self.timings["mesh"] = run.mesh_seconds
            if run.calculix is not None:
                self.timings["calculix"] = run.calculix.wall_time

        t0 = time.perf_counter()
        try:
            run = mesh_fabric(
                out,
                list(self.centrelines),
                self.params,
                contact_pairs=pairs,
                n_wales=self.pattern.n_cols,
                n_courses=self.pattern.n_rows,
                options=options,
                step_file=step_file,
                title=self.pattern.label(),
                progress=self.progress,
                cell=cell,
            )
        except SolveStopped as exc:
            record(exc.run)
            raise
        finally:
            self.timings["mesh_total"] = time.perf_counter() - t0
        record(run)
        return run

    # -- report -------------------------------------------------------------
    def stretch(self, load: str, strain: float | None = None, **options: Any) -> StretchResult:
        """Stretch the periodic cell with the rod model (:func:`knitcad.rod.stretch.stretch`).

        ``options`` are the other fields of :class:`~knitcad.rod.stretch.StretchOptions`
        (``steps``, ``reference``, ``youngs_modulus``, ``poisson_ratio``, ``save_at``, ``refine``).
        Returns the curve, the saved states and the rest lattice; raises
        :class:`~knitcad.rod.stretch.StretchStopped` (its ``result`` the curve so far) if the run stops early.
        """
        from .rod.stretch import StretchOptions
        from .rod.stretch import stretch as rod_stretch

        if not self.periodic:
            raise ParameterError("stretch needs a periodic cell: build it with periodic=True")
        t0 = time.perf_counter()
        result = rod_stretch(self.yarns, StretchOptions(load=load, strain=strain, **options), progress=self.progress)
        self.timings["stretch"] = time.perf_counter() - t0
        return result

    def report(self, sections: dict[str, Any] | None = None) -> dict[str, Any]:
        """Return everything ``report.json`` holds (:func:`knitcad.io.report.build_report`).

        Parameters
        ----------
        sections : dict, optional
            Further top-level sections to include (``mesh``, ``calculix``).
        """
        extra: dict[str, Any] = {}
        if self._solids is not None:
            tubes = [x.tube for x in self._solids if x.tube is not None]
            extra["cad"] = {
                "tube_surface_tolerance": self.tolerances.tube_surface * self.params.yarn_radius,
                "max_surface_error": max((x.surface_error for x in self._solids), default=0.0),
                "spans": sum(t.spans for t in tubes),
            }
        if self._interference is not None:
            extra["interference"] = self._interference.as_dict()
        if self._glb is not None:
            extra["glb"] = self._glb.as_dict()
        if self.periodic:
            periodic: dict[str, Any] = {"periods": self.yarns.periods.as_dict()}  # type: ignore[union-attr]
            periodic.update({"box": self.box.box.as_dict(), "box_choice": self.box.as_dict()})
            if self._cell is not None:
                periodic.update(self._cell.as_dict())
            if self._tiled is not None:
                periodic["tiled_3x3"] = self._tiled.as_dict()
            extra["periodic"] = periodic
        extra.update(sections or {})
        return build_report(
            pattern=self.pattern,
            params=self.params,
            centrelines=self.centrelines,
            geometry=self.measurements,
            cells_from_cache=self.unit_cells.from_cache,
            cell_summaries=self.unit_cells.summaries,
            relaxation=self.relaxation,
            timings=self.timings,
            solid_volumes=[s.volume for s in self._solids] if self._solids is not None else None,
            sections=extra,
        )

    def write_report(self, path: str | Path, sections: dict[str, Any] | None = None) -> Path:
        """Write ``report.json`` atomically and return its path."""
        return write_json(path, self.report(sections))

    # -- deprecated names (CHANGELOG.md), kept for one release ------------------
    geometry = deprecated_alias("measurements", owner="FabricModel", prop=True)
    library = deprecated_alias("unit_cells", owner="FabricModel", prop=True)
    cell = deprecated_alias("periodic_cell", owner="FabricModel", prop=True)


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
        Read and write the cell cache.
    relax : bool
        Relax the assembled fabric.
    require_valid : bool
        Raise when the centrelines fail a requirement.
    progress : callable, optional
        ``progress(stage, done, total)``.
    workers : int
        Processes for the cell optimization when no ``executor`` is given.
    force_size : bool
        Build even when the size estimate (:mod:`knitcad.sizing`) of the
        relaxation and checks exceeds the limits.
    executor : Executor, optional
        Where the cells and the CAD stages may run their tasks
        (:func:`knitcad.parallel.executor`); the caller owns it. Default:
        this process.
    periodic : bool
        Build a periodic unit cell: the pattern is one repeat (n columns by
        m rows) of a fabric that tiles the plane with periods n W and m C;
        the cells' contexts wrap around and the relaxation sees the
        repeat's translates. Its solids are the pieces of yarn in the cell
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

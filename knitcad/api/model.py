"""The built fabric: :class:`FabricModel`, checked centrelines now, solids, files and meshes on demand.

What differs between a free-edge fabric and a periodic cell is asked of the
model's kind (:data:`FREE_EDGE` or :data:`PERIODIC`, below), chosen once from
the centrelines, instead of branching on "periodic" in every method. The CAD and FEA packages are
imported inside the methods that need them, so a model never loads the
kernel until a solid, a file or a mesh is asked for.
"""

from __future__ import annotations

import time
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NamedTuple, Protocol

import numpy as np

from .._deprecation import deprecated_alias
from .._types import Progress
from ..errors import UsageError
from ..geometry.centreline import YarnPath
from ..geometry.periodic import PeriodicBox
from ..io.atomic import write_json
from ..io.report import build_report
from ..io.yarns_json import write_yarns_json
from ..knit.assembly import FabricCentrelines, tiling
from ..knit.pattern import Pattern
from ..params import FabricParams, Tolerances
from ..sizing import COSTS, Stage
from ..solve.centreline_checks import CentrelineReport
from ..solve.energy import EnergyWeights
from ..solve.periodic_box import BoxChoice, choose_box
from ..solve.relax import RelaxResult
from .unit_cells import UnitCellLibrary

if TYPE_CHECKING:
    import cadquery

    from ..cad import GlbExport, InterferenceReport, StepWriter, YarnSolid
    from ..cad.periodic import PeriodicCell, TiledCheck
    from ..fea.options import MeshOptions
    from ..fea.pipeline import MeshRun
    from ..rod.stretch import StretchResult

__all__ = ["FREE_EDGE", "PERIODIC", "FabricKind", "FabricModel"]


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
        The centrelines as assembled from the unit cells.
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
    def kind(self) -> FabricKind:
        """What this fabric is, for the stages that differ: :data:`FREE_EDGE` or :data:`PERIODIC`."""
        return PERIODIC if self.periodic else FREE_EDGE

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

        The typed value a mesher of the periodic cell consumes
        (:class:`knitcad.cad.periodic.PeriodicCell`): periods, box, each
        piece's solid and centreline (cut exactly at the faces it ends on),
        and every cut face with its partner on the opposite face.

        Raises
        ------
        UsageError
            The fabric is not periodic.
        """
        if self._cell is None:
            load_cad_kernel(self.progress)
            from ..cad.periodic import periodic_cell as cut_periodic_cell

            box = self.box
            t0 = time.perf_counter()
            self._cell = cut_periodic_cell(self.yarns, box, self.params.yarn_radius, self.tolerances)
            self.timings["solids"] = time.perf_counter() - t0
        return self._cell

    @property
    def solids(self) -> list[YarnSolid]:
        """One checked :class:`knitcad.cad.YarnSolid` per course (built on first use).

        A periodic cell: one per piece of yarn in the cell box (:attr:`periodic_cell`).
        """
        load_cad_kernel(self.progress)
        return self.kind.solids(self)

    def interference(
        self, *, strict: bool = False, raise_on_failure: bool = False, executor: Executor | None = None
    ) -> InterferenceReport:
        """Show the written solids free of overlaps and folds (:func:`knitcad.cad.check_interference`).

        A periodic cell is checked tiled 3 x 3 (:func:`knitcad.cad.periodic.tiled_check`),
        as continuous yarns through every cell face.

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
        rep = self._interference = self.kind.interference(self, strict, executor)
        if raise_on_failure:
            rep.raise_if_failed()
        return rep

    # -- files (one verb: write_*; knitcad.api.formats.FORMATS names the method of each format) ------
    def write_step(self, path: str | Path) -> Path:
        """Write the solids to a STEP file (:func:`knitcad.cad.write_step`) and return its path.

        A periodic cell's pieces have planar cut faces, which the direct
        writer (tubes only) does not write: OpenCascade's writer writes them.
        """
        from ..cad import write_step

        t0 = time.perf_counter()
        out = write_step(self.solids, path, writer=self.kind.step_writer())
        self.timings["export_step"] = time.perf_counter() - t0
        return out

    def write_iges(self, path: str | Path) -> Path:
        """Write the solids to an IGES file (:func:`knitcad.cad.write_iges`) and return its path."""
        from ..cad import write_iges

        t0 = time.perf_counter()
        out = write_iges(self.solids, path)
        self.timings["export_iges"] = time.perf_counter() - t0
        return out

    def write_glb(self, path: str | Path, *, deflection: float | None = None) -> Path:
        """Write the solids as binary glTF (:func:`knitcad.cad.write_glb`) and return its path.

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
        from ..cad import write_glb

        solids = self.solids
        d = deflection if deflection is not None else self.tolerances.tessellation * self.params.yarn_radius
        stitches = self.pattern.n_cols * self.pattern.n_rows
        t0 = time.perf_counter()
        self._glb = write_glb(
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
        return write_yarns_json(path, self.yarns, box=self.kind.yarns_box(self))

    def write_html(self, path: str | Path) -> Path:
        """Write ``fabric.html``, the self-contained 3D page (:func:`knitcad.io.viewer.write_html`), and return its path."""
        from ..io.viewer import write_html

        t0 = time.perf_counter()
        out = write_html(path, self.yarns, box=self.kind.yarns_box(self), title=self.pattern.label())
        self.timings["html"] = time.perf_counter() - t0
        return out

    def write_preview(self, path: str | Path) -> Path:
        """Write ``preview.png`` (:func:`knitcad.io.preview.write_preview`) and return its path."""
        from ..io.preview import preview_title, write_preview

        t0 = time.perf_counter()
        paths, rows, title = self.kind.preview(self, preview_title(self.pattern, self.params))
        write_preview(paths, self.params.yarn_radius, rows, path, title=title)
        self.timings["preview"] = time.perf_counter() - t0
        return Path(path)

    def write_report(self, path: str | Path, sections: dict[str, Any] | None = None) -> Path:
        """Write ``report.json`` atomically and return its path."""
        return write_json(path, self.report(sections))

    def to_assembly(self) -> cadquery.Assembly:
        """Return the yarns as a ``cadquery.Assembly``, one named, coloured part per course."""
        from ..cad import to_assembly

        return to_assembly(self.solids)

    def mesh(self, out_dir: str | Path, options: MeshOptions | None = None, **overrides: Any) -> MeshRun:
        """Mesh the yarns, write the ABAQUS/CalculiX deck ``fabric.inp`` and ``mesh.vtu``, optionally solve.

        By default the yarns are extruded into structured C3D20R hexahedra
        straight from the centrelines (8 elements around, 2R long, one ring);
        ``elements="tet"`` meshes the exported STEP solids with gmsh
        tetrahedra instead (C3D4, or C3D10 with ``order=2``). See
        :class:`knitcad.fea.options.MeshOptions` for every option and the
        README's mesh section for why the defaults are what they are.

        Parameters
        ----------
        out_dir : str or Path
            Folder for the files (created).
        options : MeshOptions, optional
            Every choice of the mesh (default ``MeshOptions()``).
        **overrides
            Fields of :class:`~knitcad.fea.options.MeshOptions` to change
            (``elements="tet"``, ``load="tension-course"``, ``strain=0.05``,
            ``run_ccx=True``...), applied to ``options``. ``load`` (None:
            ``small``, or ``strain-xx`` for a periodic cell) is ``small``,
            ``tension-course``, ``tension-wale`` (NLGEOM clamp-to-clamp
            tension) or ``none``; a periodic cell: ``strain-xx``,
            ``strain-yy``, ``strain-xy`` (a macroscopic strain through
            periodic boundary conditions, see
            :class:`knitcad.fea.loadcases.strain.PeriodicStep`) or ``none``.
            ``run_ccx=True`` runs CalculiX; a load with a curve then writes
            ``curve.csv`` and ``curve.png``. ``step_path``: tetrahedra from an
            existing STEP file of these solids (default: write ``fabric.step``).

        Returns
        -------
        MeshRun
            The mesh, the deck summary, the files, and the solver run and curve.

        Raises
        ------
        TypeError
            An override that is no field of MeshOptions.
        ParameterError
            A bad option (also ``run_ccx`` with ``load="none"``), or a load of
            the other kind of fabric (a periodic cell or not); nothing is written.
        MeshError
            A non-positive Jacobian (no deck is written), or gmsh failed.
        SolveStopped
            CalculiX stopped early; the curve up to there is written and ``exc.run`` holds it.
        """
        from dataclasses import fields, replace

        from ..fea.options import MeshOptions
        from ..fea.periodic import PeriodicCellInput
        from ..fea.pipeline import SolveStopped, mesh_fabric
        from ..loads import check_load

        known = {f.name for f in fields(MeshOptions)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise TypeError(
                f"FabricModel.mesh() got unexpected keyword argument(s) {', '.join(map(repr, unknown))}; "
                f"the options are the fields of MeshOptions: {', '.join(sorted(known))}"
            )
        opts = replace(options if options is not None else MeshOptions(), **overrides)
        check_load(opts.load, self.periodic, flags=False)  # before anything is written
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)

        def step_file() -> Path:
            return Path(opts.step_path) if opts.step_path else self.write_step(out / "fabric.step")

        periodic_cell = None
        if self.periodic:
            points = np.array([c.point for c in self.measurements.contacts], dtype=float).reshape(-1, 3)
            periodic_cell = PeriodicCellInput(fabric=self.yarns, box=self.box.box, contact_points=points)

        pairs = sorted({(min(c.course_a, c.course_b), max(c.course_a, c.course_b)) for c in self.measurements.contacts})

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
                options=opts,
                step_file=step_file,
                title=self.pattern.label(),
                progress=self.progress,
                periodic_cell=periodic_cell,
            )
        except SolveStopped as exc:
            record(exc.run)
            raise
        finally:
            self.timings["mesh_total"] = time.perf_counter() - t0
        record(run)
        return run

    def stretch(self, load: str, strain: float | None = None, **options: Any) -> StretchResult:
        """Stretch the fabric with the rod model (:func:`knitcad.rod.stretch.stretch`).

        A periodic cell (``periodic=True``) takes ``free``, ``strain-xx``, ``strain-yy`` and
        ``strain-xy``; a fabric with free edges ``tension-course`` and ``tension-wale`` (the FE
        deck's grips). ``options`` are the other fields of :class:`~knitcad.rod.options.StretchOptions`
        (``steps``, ``reference``, ``youngs_modulus``, ``poisson_ratio``, ``save_at``, ``refine``,
        ``loop_length``). Returns the curve, the saved states and the rest state; raises
        :class:`~knitcad.rod.results.StretchStopped` (its ``result`` the curve so far) if the run stops
        early, :class:`~knitcad.errors.ParameterError` for a load the fabric's kind does not take.
        """
        from ..rod.stretch import StretchOptions
        from ..rod.stretch import stretch as rod_stretch

        t0 = time.perf_counter()
        result = rod_stretch(self.yarns, StretchOptions(load=load, strain=strain, **options), progress=self.progress)
        self.timings["stretch"] = time.perf_counter() - t0
        return result

    # -- report -------------------------------------------------------------
    def report(self, sections: dict[str, Any] | None = None) -> dict[str, Any]:
        """Return everything ``report.json`` holds (:func:`knitcad.io.report.build_report`).

        Parameters
        ----------
        sections : dict, optional
            Further top-level sections to include (``mesh``, ``calculix``, ``files``).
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
        extra.update(self.kind.report_sections(self))
        extra.update(sections or {})
        return build_report(
            pattern=self.pattern,
            params=self.params,
            centrelines=self.centrelines,
            measurements=self.measurements,
            unit_cells_from_cache=self.unit_cells.from_cache,
            unit_cell_summaries=self.unit_cells.summaries,
            relaxation=self.relaxation,
            timings=self.timings,
            solid_volumes=[s.volume for s in self._solids] if self._solids is not None else None,
            sections=extra,
        )

    # -- deprecated names (CHANGELOG.md), kept for one release ------------------
    geometry = deprecated_alias("measurements", owner="FabricModel", prop=True)
    library = deprecated_alias("unit_cells", owner="FabricModel", prop=True)
    cell = deprecated_alias("periodic_cell", owner="FabricModel", prop=True)
    export_step = deprecated_alias("write_step", owner="FabricModel")
    export_iges = deprecated_alias("write_iges", owner="FabricModel")
    export_glb = deprecated_alias("write_glb", owner="FabricModel")
    render_preview = deprecated_alias("write_preview", owner="FabricModel")


class PreviewScene(NamedTuple):
    """What ``preview.png`` draws."""

    #: The centrelines drawn.
    paths: list[YarnPath]
    #: The stitch chart's rows, bottom first.
    rows: list[str]
    #: The title (pattern and parameters).
    title: str


class FabricKind(Protocol):
    """The stages that differ between a free-edge fabric and a periodic cell."""

    #: Shown in messages and reports ("fabric", "periodic cell").
    name: str

    def solids(self, model: FabricModel) -> list[YarnSolid]:
        """The solids the files carry and the check examines (built on first use)."""

    def interference(self, model: FabricModel, strict: bool, executor: Executor | None) -> InterferenceReport:
        """The interference check of those solids (run now)."""

    def step_writer(self) -> StepWriter:
        """Which STEP writer writes these solids."""

    def yarns_box(self, model: FabricModel) -> PeriodicBox | None:
        """The cell box yarns.json records (None: a free fabric has none)."""

    def preview(self, model: FabricModel, title: str) -> PreviewScene:
        """What ``preview.png`` draws, titled ``title`` (the pattern and parameters)."""

    def report_sections(self, model: FabricModel) -> dict[str, Any]:
        """The kind's own sections of report.json."""


def load_cad_kernel(progress: Progress | None) -> None:
    """Import the CAD kernel (cadquery, OpenCascade) if it is not loaded yet, as a stage of its own.

    It takes seconds; reporting it (``cad kernel``) tells the user what the
    run is doing, and an interruption test a moment to aim at.
    """
    import sys

    if "knitcad.cad" in sys.modules:
        return
    tick = progress or (lambda stage, done, total: None)
    tick("cad kernel", 0, 1)
    import knitcad.cad  # noqa: F401 - the import is the work

    tick("cad kernel", 1, 1)


class _FreeEdge:
    """A fabric with free edges: one solid per course."""

    name = "fabric"

    def solids(self, model: FabricModel) -> list[YarnSolid]:
        if model._solids is None:
            from ..cad import make_yarn_solids

            t0 = time.perf_counter()
            model._solids = make_yarn_solids(
                list(model.centrelines),
                model.params.yarn_radius,
                progress=model.progress,
                tolerances=model.tolerances,
                executor=model.executor,
            )
            model.timings["solids"] = time.perf_counter() - t0
        return model._solids

    def interference(self, model: FabricModel, strict: bool, executor: Executor | None) -> InterferenceReport:
        from ..cad import check_interference

        solids = model.solids
        t0 = time.perf_counter()
        rep = check_interference(
            solids,
            list(model.centrelines),
            model.tolerances,
            strict=strict,
            executor=executor if executor is not None else model.executor,
            progress=model.progress,
        )
        model.timings["interference"] = time.perf_counter() - t0
        return rep

    def step_writer(self) -> StepWriter:
        from ..cad import StepWriter

        return StepWriter.DIRECT

    def yarns_box(self, model: FabricModel) -> PeriodicBox | None:
        return None

    def preview(self, model: FabricModel, title: str) -> PreviewScene:
        return PreviewScene(list(model.centrelines), model.pattern.to_string().split(";"), title)

    def report_sections(self, model: FabricModel) -> dict[str, Any]:
        return {}


class _Periodic:
    """A periodic cell: the pieces of yarn in the cell box; checked, drawn and reported tiled 3 x 3."""

    name = "periodic cell"

    def solids(self, model: FabricModel) -> list[YarnSolid]:
        return model.periodic_cell.solids

    def interference(self, model: FabricModel, strict: bool, executor: Executor | None) -> InterferenceReport:
        from ..cad.periodic import tiled_check

        _ = model.periodic_cell  # the periodic cell's own checks (pieces, face pairs) first
        t0 = time.perf_counter()
        model._tiled = tiled_check(
            model.yarns, model.tolerances, executor=executor if executor is not None else model.executor, strict=strict
        )
        model.timings["interference"] = time.perf_counter() - t0
        return model._tiled.interference

    def step_writer(self) -> StepWriter:
        # The pieces have planar cut faces, which the direct writer (tubes only) does not write.
        from ..cad import StepWriter

        return StepWriter.OCCT

    def yarns_box(self, model: FabricModel) -> PeriodicBox | None:
        return model.box.box

    def preview(self, model: FabricModel, title: str) -> PreviewScene:
        # A periodic cell is best seen tiled: the 3 x 3 patch of the fabric it stands for.
        tiled = tiling(model.yarns)
        label, numbers = title.split("\n", 1)
        rows = tiled.pattern.to_string().split(";")
        return PreviewScene(list(tiled.courses), rows, f"{label}, periodic cell tiled 3 x 3\n{numbers}")

    def report_sections(self, model: FabricModel) -> dict[str, Any]:
        periods = model.yarns.periods
        assert periods is not None  # a periodic fabric has periods
        periodic: dict[str, Any] = {"periods": periods.as_dict()}
        periodic.update({"box": model.box.box.as_dict(), "box_choice": model.box.as_dict()})
        if model._cell is not None:
            periodic.update(model._cell.as_dict())
        if model._tiled is not None:
            periodic["tiled_3x3"] = model._tiled.as_dict()
        return {"periodic": periodic}


#: The two kinds (stateless: what they build is held by the model).
FREE_EDGE: FabricKind = _FreeEdge()
PERIODIC: FabricKind = _Periodic()

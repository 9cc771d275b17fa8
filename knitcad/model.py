"""The Python API: ``knitcad.build(pattern, params)`` and the fabric it returns.

Runs the pipeline -- parse, optimize (or load) the eight cells, assemble, relax,
check the centrelines -- eagerly, and the CAD stages (solids, interference,
export) on demand. This module imports the CAD package only inside the methods
that need it, so the core stays usable without the kernel.
"""

from __future__ import annotations

import platform
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from . import __version__
from .cache import load_cells, store_cells
from .centreline import YarnPath
from .checks import GeometryReport, check_fabric, half_stitch_lengths
from .energy import DEFAULT_WEIGHTS, EnergyWeights
from .errors import GeometryError
from .fabric import CellSet, Fabric, assemble, write_json_atomic
from .optimize import CellResult, optimize_cells
from .params import DEFAULT_TOLERANCES, FabricParams, Tolerances
from .pattern import Pattern, resolve_pattern
from .relax import RelaxResult, relax_fabric

#: ``progress(stage, k, n)``: stage name, items done, items in total.
Progress = Callable[[str, int, int], None]

DEFAULT_PATTERN = "paper"


def cell_summary(r: CellResult, params: FabricParams) -> dict:
    return {
        "context": r.context.name,
        "index": r.context.index,
        "energy": {
            "total": r.energy.total,
            "distance": r.energy.distance,
            "bending": r.energy.bending,
            "curvature": r.energy.curvature,
            "length": r.energy.length,
        },
        "iterations": r.iterations,
        "evaluations": r.evaluations,
        "converged": r.converged,
        "seconds": r.seconds,
        "min_gap": r.min_gap,
        "contact_gaps": [float(g) for g in r.contact_gaps],
        "min_curvature_radius": r.min_curvature_radius,
        "lengths": [float(v) for v in r.lengths],
        "target_lengths": [float(v) for v in r.target_lengths],
    }


@dataclass(frozen=True)
class CellLibrary:
    """The eight optimized cells and how they were obtained."""

    cells: CellSet
    summaries: tuple[dict, ...]
    from_cache: bool
    seconds: float


def optimized_cells(
    params: FabricParams,
    weights: EnergyWeights = DEFAULT_WEIGHTS,
    *,
    use_cache: bool = True,
    workers: int = 1,
    tolerances: Tolerances = DEFAULT_TOLERANCES,
) -> CellLibrary:
    """Load the cells from the cache, or optimize them (and store them)."""
    t0 = time.perf_counter()
    if use_cache:
        hit = load_cells(params, weights)
        if hit is not None:
            nodes, summaries = hit
            return CellLibrary(CellSet(params, nodes, optimized=True), tuple(summaries), True, time.perf_counter() - t0)
    results = optimize_cells(params, weights, tolerances, workers=workers)
    nodes = tuple(r.nodes for r in results)
    summaries = [cell_summary(r, params) for r in results]
    if use_cache:
        store_cells(params, weights, nodes, summaries)
    return CellLibrary(CellSet(params, nodes, optimized=True), tuple(summaries), False, time.perf_counter() - t0)


@dataclass
class KnitFabric:
    """A built fabric: centrelines now, solids and files on demand."""

    pattern: Pattern
    params: FabricParams
    weights: EnergyWeights
    tolerances: Tolerances
    library: CellLibrary
    assembled: Fabric
    relaxation: RelaxResult | None
    geometry: GeometryReport
    timings: dict[str, float] = field(default_factory=dict)
    progress: Progress | None = None
    _solids: list | None = field(default=None, repr=False)
    _interference: object | None = field(default=None, repr=False)

    @property
    def fabric(self) -> Fabric:
        return self.relaxation.fabric if self.relaxation is not None else self.assembled

    @property
    def centrelines(self) -> tuple[YarnPath, ...]:
        """One :class:`YarnPath` per course (Catmull-Rom points, Bezier, B-spline forms)."""
        return self.fabric.courses

    # -- CAD stages -------------------------------------------------------
    @property
    def solids(self) -> list:
        """One checked :class:`knitcad.cad.YarnSolid` per course (swept on first use)."""
        if self._solids is None:
            from .cad import sweep_fabric

            t0 = time.perf_counter()
            self._solids = sweep_fabric(list(self.centrelines), self.params.yarn_radius, progress=self.progress, tolerances=self.tolerances)
            self.timings["solids"] = time.perf_counter() - t0
        return self._solids

    def check(self, workers: int | None = None, raise_on_failure: bool = False):
        """Boolean interference check per stitch piece (:func:`knitcad.cad.check_interference`)."""
        from .cad import check_interference

        t0 = time.perf_counter()
        rep = check_interference(list(self.centrelines), self.params.yarn_radius, self.tolerances, workers=workers, progress=self.progress)
        self.timings["interference"] = time.perf_counter() - t0
        self._interference = rep
        if raise_on_failure:
            rep.raise_if_failed()
        return rep

    def export_step(self, path: str | Path) -> Path:
        from .cad import export_step

        t0 = time.perf_counter()
        out = export_step(self.solids, path)
        self.timings["export_step"] = time.perf_counter() - t0
        return out

    def export_iges(self, path: str | Path) -> Path:
        from .cad import export_iges

        t0 = time.perf_counter()
        out = export_iges(self.solids, path)
        self.timings["export_iges"] = time.perf_counter() - t0
        return out

    def write_yarns_json(self, path: str | Path) -> Path:
        return self.fabric.write_yarns_json(path)

    def render_preview(self, path: str | Path) -> Path:
        from .preview import render_preview

        t0 = time.perf_counter()
        rows = [self.pattern.to_string().split(";")[j] for j in range(self.pattern.n_rows)]
        render_preview(list(self.centrelines), self.params.yarn_radius, rows, path, title=f"knitcad: {self.pattern.to_string()}")
        self.timings["preview"] = time.perf_counter() - t0
        return Path(path)

    def to_assembly(self):
        """The yarns as a ``cadquery.Assembly``, one named, coloured part per course."""
        from .cad import to_assembly

        return to_assembly(self.solids)

    def mesh(
        self,
        out_dir: str | Path,
        *,
        element_size: float | None = None,
        order: int = 1,
        step_path: str | Path | None = None,
        displacement: float | None = None,
    ):
        """Tetrahedral mesh (gmsh) and ABAQUS deck ``fabric.inp`` in ``out_dir``.

        Default element size R / 2, linear tets (C3D4). The deck's static step
        fixes the bottom course's end caps and pulls the top course's by
        ``displacement`` (default R / 4) in +Y. Contact: penalty stiffness
        10 E / h and, as the initial adjustment, the designed gap plus the two
        facets' chordal sag (h^2 / 8R each), so touching yarns start in
        contact although the tets' flat faces lie inside the true tubes.
        """
        from .fea.abaqus import ContactSettings, StaticStep, write_inp
        from .fea.mesh import mesh_step

        out = Path(out_dir)
        R = self.params.yarn_radius
        step = Path(step_path) if step_path else self.export_step(out / "fabric.step")
        h = element_size if element_size is not None else R / 2
        t0 = time.perf_counter()
        names = [c.name for c in self.centrelines]
        vm = mesh_step(step, element_size=h, order=order, course_names=names, yarn_radius=R)
        pairs = sorted({(c.course_a, c.course_b) for c in self.geometry.contacts})
        adjust = self.params.contact_gap + 2.0 * h * h / (8.0 * R)
        summary = write_inp(
            vm, out / "fabric.inp", contact_pairs=pairs or "auto", gap=self.params.contact_gap,
            contact=ContactSettings(adjust=adjust),
            step=StaticStep(displacement=displacement if displacement is not None else R / 4),
        )
        self.timings["mesh"] = time.perf_counter() - t0
        return vm, summary

    # -- report -------------------------------------------------------------
    def report(self) -> dict:
        """Everything ``report.json`` holds (see the README)."""
        p = self.params
        courses = []
        vols = [s.volume for s in self._solids] if self._solids is not None else [None] * len(self.centrelines)
        loops = []
        for c, v in zip(self.centrelines, vols):
            per = c.stitch_lengths()
            loops.extend(per.tolist())
            courses.append({
                "name": c.name, "course": c.course, "length": c.length,
                "loop_length_per_stitch": per.tolist(), "solid_volume": v,
                "expected_volume": float(np.pi * p.yarn_radius**2 * c.length),
            })
        l_mean = float(np.mean(loops))
        g = self.geometry
        rep: dict = {
            "knitcad_version": __version__,
            "python": platform.python_version(),
            "parameters": p.as_dict(),
            "pattern": self.pattern.to_string(),
            "pattern_size": {"columns": self.pattern.n_cols, "rows": self.pattern.n_rows},
            "courses": courses,
            "contacts": [c.as_dict() for c in g.contacts],
            "geometry_checks": {
                "passed": g.passed, "failures": list(g.failures),
                "min_gap": g.min_gap, "min_gap_at": g.min_gap_where,
                "max_contact_deviation": g.max_contact_deviation,
                "min_curvature_radius": g.min_curvature_radius,
                "max_length_deviation": g.max_length_deviation,
            },
            "loop_length": {
                "model_mean_per_stitch": l_mean,
                "peirce": p.peirce_loop_length,
                "munden": {"Kc": l_mean / p.course_spacing, "Kw": l_mean / p.wale_spacing,
                           "Ks": l_mean**2 / (p.course_spacing * p.wale_spacing),
                           "Kc_over_Kw": p.wale_spacing / p.course_spacing},
            },
            "cells": {"from_cache": self.library.from_cache, "summaries": list(self.library.summaries)},
            "relaxation": None if self.relaxation is None else {
                "iterations": self.relaxation.iterations, "evaluations": self.relaxation.evaluations,
                "converged": self.relaxation.converged, "message": self.relaxation.message,
                "free_variables": self.relaxation.n_free, "contacts": self.relaxation.n_contacts,
                "energy_before": self.relaxation.initial_energy.total, "energy_after": self.relaxation.energy.total,
            },
            "timings_seconds": dict(self.timings),
        }
        from .cad import kernel_versions

        versions = kernel_versions()
        rep["cadquery_version"] = versions["cadquery"]
        rep["opencascade_version"] = versions["opencascade"]
        if self._interference is not None:
            ir = self._interference
            rep["interference"] = {
                "passed": ir.passed, "failures": list(ir.failures), "pieces": ir.n_pieces,
                "pairs": [{"a": q.piece_a, "b": q.piece_b, "common_volume": q.common_volume,
                           "relative_common_volume": q.relative_common_volume,
                           "centreline_gap": q.centreline_gap, "passed": q.passed} for q in ir.pairs],
            }
        return rep

    def write_report(self, path: str | Path) -> Path:
        return write_json_atomic(path, self.report())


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
) -> KnitFabric:
    """Build a fabric's centrelines: pattern -> cells -> assembly -> relaxation -> checks.

    Raises :class:`~knitcad.errors.PatternError` / ``ParameterError`` for bad
    input, :class:`~knitcad.errors.OptimizationError` when the cells cannot meet
    the requirements and, with ``require_valid``,
    :class:`~knitcad.errors.GeometryError` when the assembled fabric does not.
    """
    timings: dict[str, float] = {}
    pat = pattern if isinstance(pattern, Pattern) else resolve_pattern(pattern)
    params = params if params is not None else FabricParams()

    def tick(stage: str, k: int, n: int) -> None:
        if progress is not None:
            progress(stage, k, n)

    tick("cells", 0, 1)
    lib = optimized_cells(params, weights, use_cache=use_cache, workers=workers, tolerances=tolerances)
    timings["cells"] = lib.seconds
    tick("cells", 1, 1)
    t0 = time.perf_counter()
    assembled = assemble(pat, lib.cells)
    timings["assembly"] = time.perf_counter() - t0
    relaxation = None
    if relax:
        tick("relax", 0, 1)
        relaxation = relax_fabric(assembled, weights, tolerances)
        timings["relax"] = relaxation.seconds
        tick("relax", 1, 1)
    t0 = time.perf_counter()
    final = relaxation.fabric if relaxation is not None else assembled
    geometry = check_fabric(final, tolerances, length_targets=half_stitch_lengths(assembled))
    timings["geometry_checks"] = time.perf_counter() - t0
    if require_valid and not geometry.passed:
        raise GeometryError("the fabric's centrelines fail: " + "; ".join(geometry.failures))
    return KnitFabric(pattern=pat, params=params, weights=weights, tolerances=tolerances, library=lib,
                      assembled=assembled, relaxation=relaxation, geometry=geometry, timings=timings, progress=progress)

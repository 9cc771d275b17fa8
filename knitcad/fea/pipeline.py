"""From centrelines to a solved load case: mesh, deck, VTU, CalculiX, curve.

:func:`mesh_fabric` runs the stages of one
:class:`~knitcad.fea.options.MeshOptions` into a folder and returns a
:class:`MeshRun`; what depends on the load is asked of its load case
(:mod:`knitcad.fea.loadcases`).

Files (in ``out_dir``): ``fabric.inp`` (the deck), ``mesh.vtu`` (always);
after a CalculiX run ``fabric.dat``/``.sta``/``.cvg``/``.frd``,
``result.vtu`` (displacement at the last converged increment) and, for a
load case with a curve (the tension tests, a periodic cell's strains),
``curve.csv`` and ``curve.png``. A run that stops early still
writes the curve up to its last converged increment, then raises
:class:`~knitcad.fea.calculix.CalculixError` naming where it stopped, with
the partial :class:`MeshRun` as its ``run`` attribute.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..geometry.centreline import YarnPath
from ..io.curve import write_curve_csv, write_curve_png
from ..loads import check_load
from ..params import FabricParams
from .calculix import CalculixError, CalculixResult, read_frd_displacements, run_calculix
from .contact import ContactSettings
from .curve import ForceStrainCurve
from .deck import DeckSummary, write_inp
from .hexmesh import HexMesh, mesh_centrelines
from .loadcases import FabricExtent, LoadCase, load_case
from .meshes import SolidMesh
from .options import MeshOptions
from .periodic import PeriodicCellInput, mesh_periodic_cell, periodic_cell_contact_pairs, piece_samples

__all__ = ["DECK_NAME", "MeshRun", "SolveStopped", "mesh_fabric"]

#: The deck's file name (its stem names CalculiX's output files).
DECK_NAME = "fabric.inp"


@dataclass(frozen=True, eq=False)
class MeshRun:
    """What :func:`mesh_fabric` made.

    Attributes
    ----------
    options : MeshOptions
    mesh : HexMesh or TetMesh
    deck : DeckSummary
    files : dict of str to Path
        Every file written, by name.
    mesh_seconds : float
        Time to mesh.
    calculix : CalculixResult, optional
        The solver run.
    curve : ForceStrainCurve, optional
        After a run, of a load case that has one (tension tests, periodic strains).
    """

    options: MeshOptions
    mesh: SolidMesh
    deck: DeckSummary
    files: dict[str, Path]
    mesh_seconds: float
    calculix: CalculixResult | None = None
    curve: ForceStrainCurve | None = None

    @property
    def completed(self) -> bool:
        """False when CalculiX stopped before the end of the step."""
        return self.calculix is None or self.calculix.completed

    def mesh_section(self) -> dict[str, Any]:
        """The ``mesh`` section of report.json."""
        m, d = self.mesh, self.deck
        courses = []
        for c in m.courses:
            row: dict[str, Any] = {
                "name": c.name,
                "elements": c.n_elements,
                "min_scaled_jacobian": c.min_scaled_jacobian,
            }
            if isinstance(m, HexMesh):
                row["max_aspect_ratio"] = c.max_aspect_ratio  # type: ignore[union-attr]
                row["min_jacobian_ratio"] = c.min_jacobian_ratio  # type: ignore[union-attr]
            else:
                row["min_sicn"] = c.min_sicn  # type: ignore[union-attr]
            courses.append(row)
        out: dict[str, Any] = {
            "elements": self.options.elements,
            "element_type": m.element_type,
            "element_size": m.element_size,
            "n_nodes": m.n_nodes,
            "n_elements": m.n_elements,
            "min_scaled_jacobian": m.min_scaled_jacobian,
            "seconds": self.mesh_seconds,
            "courses": courses,
            "contact_pairs": [list(p) for p in d.contact_pairs],
            "contact_surface_faces": dict(d.surface_faces),
            "load": d.load.value,
            "inp": DECK_NAME,
            "vtu": "mesh.vtu",
        }
        if isinstance(m, HexMesh):
            out["around"] = m.settings.around
            out["layers"] = m.section.layout.layers
            out["max_aspect_ratio"] = m.max_aspect_ratio
            out["section_sag"] = m.settings.section_sag(m.courses[0].radius)
            out["orientations"] = d.n_orientations
        else:
            out["order"] = m.order
            out["min_sicn"] = m.min_sicn
        if isinstance(m, HexMesh) and m.periodic is not None:
            out["periodic"] = {**m.periodic.as_dict(), "nodes": dict(d.periodic_nodes)}
            out["courses_are"] = "pieces of the periodic cell"
        out.update(d.load_report)
        return out

    def calculix_section(self) -> dict[str, Any]:
        """The ``calculix`` section of report.json (empty without a run)."""
        r = self.calculix
        if r is None:
            return {}
        out: dict[str, Any] = {
            "passed": r.completed,
            "wall_time": r.wall_time,
            "cpu_time": r.cpu_time,
            "final_time": r.final_time,
            "increments": len(r.increments),
            "iterations": int(sum(i[2] for i in r.increments)),
            "equations": r.equations,
            "reaction_forces": {k: [float(x) for x in v] for k, v in r.reaction_forces.items()},
        }
        if not r.completed:
            out["error"] = r.stop_reason
        if self.curve is not None:
            out["curve"] = self.curve.as_dict()
        return out


class SolveStopped(CalculixError):
    """CalculiX stopped before the end of the step; ``run`` holds what was written up to there."""

    def __init__(self, message: str, run: MeshRun) -> None:
        super().__init__(message)
        self.run = run


def _centreline_samples(path: YarnPath, per_segment: int = 32) -> np.ndarray:
    """(k, 3) points along a centreline for the contact-surface distance test."""
    return path.spline.evaluate(np.linspace(0.0, path.n_segments, path.n_segments * per_segment + 1))


def _stop_message(run: MeshRun) -> str:
    r = run.calculix
    assert r is not None
    target = r.target_time or 1.0
    where = f"step time {r.final_time:.4g} of {target:g} after {len(r.increments)} converged increments"
    if run.curve is not None:
        where += (
            f" (strain {run.curve.strain_reached:.4g} of {run.options.strain:g}; curve.csv holds the "
            f"{run.curve.strain.size - 1} increments written to the .dat file)"
        )
    verb = "timed out" if "timed out" in r.stop_reason else "stopped early"
    return f"CalculiX {verb} on {DECK_NAME} at {where}: {r.stop_reason}"


def mesh_fabric(
    out_dir: str | Path,
    centrelines: Sequence[YarnPath],
    params: FabricParams,
    *,
    contact_pairs: Sequence[tuple[int, int]],
    n_wales: int,
    n_courses: int,
    options: MeshOptions | None = None,
    step_file: Callable[[], Path] | None = None,
    title: str = "",
    progress: Callable[[str, int, int], None] | None = None,
    periodic_cell: PeriodicCellInput | None = None,
) -> MeshRun:
    """Mesh the yarns, write the deck and ``mesh.vtu``, and optionally solve.

    Parameters
    ----------
    out_dir : path
        Output folder (created).
    centrelines : sequence of YarnPath
        One per course, bottom first.
    params : FabricParams
        W, C, R and the designed gap.
    contact_pairs : sequence of (int, int)
        The designed touching course pairs.
    n_wales, n_courses : int
        The fabric's size in stitches (n, m): width n W, height m C.
    options : MeshOptions, optional
        Default ``MeshOptions()``.
    step_file : callable, optional
        Returns the STEP file of the solids (tetrahedra only; called once).
    title : str
        Names the fabric in the deck heading and the plot.
    progress : callable, optional
        ``progress(stage, done, total)`` for ``mesh`` and ``calculix``.
    periodic_cell : PeriodicCellInput, optional
        A periodic cell: its yarns are meshed piece by piece with conformal cut
        faces (:func:`~knitcad.fea.periodic.mesh_periodic_cell`), the contact
        pairs are those of its designed contacts (``contact_pairs`` is not
        used), and the load is a macroscopic strain
        (:class:`~knitcad.fea.loadcases.strain.PeriodicStep`).

    Returns
    -------
    MeshRun

    Raises
    ------
    ParameterError
        The load needs the other kind of fabric (:func:`knitcad.loads.check_load`).
    MeshError
        A non-positive Jacobian (nothing written), gmsh failure, empty contact surface.
    SolveStopped
        The solver failed or stopped early (a :class:`CalculixError`; the
        partial run is ``exc.run``; the curve up to the last converged
        increment is written first).
    """
    options = options if options is not None else MeshOptions()
    load = check_load(options.load, periodic_cell is not None, flags=False)
    case = load_case(load, options, FabricExtent(params, n_wales, n_courses))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tick = progress or (lambda stage, k, n: None)
    R = params.yarn_radius
    mat = options.material
    tick("mesh", 0, 1)
    t0 = time.perf_counter()
    mesh: SolidMesh
    samples = [_centreline_samples(c) for c in centrelines]
    if periodic_cell is not None:
        mesh = mesh_periodic_cell(periodic_cell.fabric, periodic_cell.box, R, options.hex_settings())
        contact_pairs = periodic_cell_contact_pairs(periodic_cell, R)
        samples = piece_samples(periodic_cell)
        adjust = None  # as for any hexahedral mesh: quadratic faces keep the designed gap
    elif options.elements == "hex":
        mesh = mesh_centrelines(centrelines, R, options.hex_settings())
        adjust = None  # quadratic faces keep the designed gap; see the README
    else:
        from .tetmesh import tet_mesh_step

        if step_file is None:
            raise ParameterError("tetrahedra are meshed from the STEP solids: a step_file is needed")
        h = options.element_size if options.element_size is not None else R / 2
        order = 2 if options.resolved_element_type == "C3D10" else 1
        mesh = tet_mesh_step(
            step_file(), element_size=h, order=order, course_names=[c.name for c in centrelines], yarn_radius=R
        )
        # Flat tet faces lie inside the tube by up to h^2 / 8R: close the gap plus both sags at the start.
        adjust = params.contact_gap + 2.0 * h * h / (8.0 * R) if order == 1 else None
    mesh_seconds = time.perf_counter() - t0
    tick("mesh", 1, 1)

    E = mat.youngs_modulus
    contact = ContactSettings(
        friction=options.friction,
        stiffness=options.contact_stiffness if options.contact_stiffness is not None else 7.5 * E / R,
        adjust=adjust,
    )
    deck = write_inp(
        mesh,
        out / DECK_NAME,
        contact_pairs=list(contact_pairs),
        material=mat,
        contact=contact,
        load_case=case,
        gap=params.contact_gap,
        heading=f"knitcad {title}: {len(mesh.courses)} {'pieces' if periodic_cell else 'courses'}, {mesh.element_type}, "
        f"load {load.value}",
        centrelines=samples,
    )
    from .vtu import write_vtu

    files = {DECK_NAME: deck.path, "mesh.vtu": write_vtu(mesh, out / "mesh.vtu")}
    run = MeshRun(options=options, mesh=mesh, deck=deck, files=files, mesh_seconds=mesh_seconds)
    if not options.run_ccx:
        return run
    tick("calculix", 0, 1)
    res = run_calculix(
        out / DECK_NAME, out, timeout=options.ccx_timeout, threads=options.threads, require_complete=False
    )
    for ext in (".dat", ".sta", ".cvg", ".frd"):
        p = out / f"{res.jobname}{ext}"
        if p.is_file():
            files[p.name] = p
    frd = read_frd_displacements(res.frd_path)
    if frd is not None and frd.node_ids.size:
        disp = np.full((mesh.n_nodes, 3), np.nan)
        ok = (frd.node_ids >= 1) & (frd.node_ids <= mesh.n_nodes)
        disp[frd.node_ids[ok] - 1] = frd.values[ok]
        files["result.vtu"] = write_vtu(mesh, out / "result.vtu", displacement=disp)
    reading = case.read_curve(res, mesh)
    curve = reading.curve if reading is not None else None
    if curve is not None:
        files.update(_curve_files(out, curve, case, f"knitcad {title}", mesh.element_type))
    run = MeshRun(
        options=options, mesh=mesh, deck=deck, files=files, mesh_seconds=mesh_seconds, calculix=res, curve=curve
    )
    tick("calculix", 1, 1)
    if reading is not None and reading.stopped is not None:
        raise SolveStopped(f"CalculiX on {DECK_NAME}: {reading.stopped}", run)
    if not res.completed:
        raise SolveStopped(_stop_message(run), run)
    return run


def _curve_files(out: Path, curve: ForceStrainCurve, case: LoadCase, title: str, element_type: str) -> dict[str, Path]:
    """``curve.csv`` and ``curve.png`` of a load case's curve, headed and labelled as the load case says."""
    extra = {f"strain_{k}": v for k, v in curve.free_strains.items()}
    csv = write_curve_csv(
        out / "curve.csv", curve.strain, curve.force, curve.force_per_width, header=case.csv_header, extra=extra
    )
    png = write_curve_png(
        out / "curve.png",
        curve.strain,
        curve.force,
        across=curve.across,
        title=case.plot_title(title, element_type),
        labels=case.plot_labels,
    )
    return {"curve.csv": csv, "curve.png": png}

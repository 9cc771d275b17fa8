"""From centrelines to a solved tension test: mesh, deck, VTU, CalculiX, curve.

:class:`MeshOptions` holds every choice of ``knitcad mesh`` (validated on
construction: a bad value raises :class:`~knitcad.errors.ParameterError`,
which the CLI turns into exit 2); :func:`mesh_fabric` runs the stages into a
folder and returns a :class:`MeshRun`.

Files (in ``out_dir``): ``fabric.inp`` (the deck), ``mesh.vtu`` (always);
after a CalculiX run ``fabric.dat``/``.sta``/``.cvg``/``.frd``,
``result.vtu`` (displacement at the last converged increment) and, for the
tension tests, ``curve.csv`` and ``curve.png``. A run that stops early still
writes the curve up to its last converged increment, then raises
:class:`~knitcad.fea.calculix.CalculixError` naming where it stopped, with
the partial :class:`MeshRun` as its ``run`` attribute.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..geometry.centreline import YarnPath
from ..io.curve import CSV_HEADER, PERIODIC_CSV_HEADER, TENSION_LABELS, plot_curve, write_curve_csv
from ..params import FabricParams
from .abaqus import (
    LOST_CONTACT_STRAIN,
    ContactSettings,
    DeckSummary,
    LoadCase,
    Material,
    PeriodicStep,
    SolidMesh,
    StaticStep,
    TensionStep,
    TransverselyIsotropic,
    write_inp,
)
from .calculix import CalculixError, CalculixResult, read_frd_displacements, run_calculix
from .curve import ForceStrainCurve, periodic_curve, tension_curve
from .hexmesh import HEX_ELEMENT_TYPES, HexMesh, SweepSettings, mesh_centrelines
from .periodic import CellInput, cell_contact_pairs, mesh_periodic_cell, piece_samples
from .section import MIN_AROUND

__all__ = ["ElementFamily", "MeshOptions", "MeshRun", "SolveStopped", "mesh_fabric", "DECK_NAME"]

#: The deck's file name (its stem names CalculiX's output files).
DECK_NAME = "fabric.inp"
ElementFamily = str  # "hex" or "tet"
_TET_TYPES = {"C3D4": 1, "C3D10": 2}


def _positive(name: str, value: float | None) -> None:
    if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise ParameterError(f"{name} must be a positive number, got {value!r}")


@dataclass(frozen=True)
class MeshOptions:
    """Every choice of the mesh stage (defaults are the measured ones, see the README's mesh section).

    Attributes
    ----------
    elements : str
        ``"hex"`` (swept hexahedra, default) or ``"tet"`` (gmsh tetrahedra of the STEP solids).
    element_type : str, optional
        ABAQUS type within the family: C3D20R (default), C3D20, C3D8I, C3D8, C3D8R;
        C3D4 or C3D10 for tets (default from ``order``).
    order : int
        Tetrahedra only: 1 = C3D4, 2 = C3D10.
    around : int
        Hexahedra: element edges on the circle (multiple of 4, >= 8; default 8).
    element_size : float, optional
        Hexahedra: station spacing (default 2R for C3D20/C3D20R, R for 8-node);
        tetrahedra: maximum size (default R / 2). mm.
    load : LoadCase
        ``small`` (default), ``tension-course``, ``tension-wale`` or ``none``;
        a periodic cell: ``strain-xx``, ``strain-yy``, ``strain-xy`` (or ``none``).
    strain : float
        Tension tests and periodic cells: nominal (macroscopic) strain at the end of the step (default 0.01).
    friction : float
        Coulomb coefficient (default 0.2; 0 = frictionless).
    material : Material or TransverselyIsotropic
        Yarn material (default isotropic E = 1000 MPa, nu = 0.35).
    contact_stiffness : float, optional
        Penalty slope, MPa/mm (default 7.5 E / R: 1e4 for the paper's yarn).
    displacement : float, optional
        ``small``: pull of the top course (default R / 4), mm.
    increment : (4,) float, optional
        Tension tests: ``*STATIC`` initial, period, minimum, maximum (default
        :meth:`~knitcad.fea.abaqus.TensionStep.default_increment`).
    run_ccx : bool
        Run CalculiX on the deck.
    ccx_timeout : float
        Seconds CalculiX may run (the curve up to there is kept).
    threads : int
        CalculiX threads.
    """

    elements: ElementFamily = "hex"
    element_type: str | None = None
    order: int = 1
    around: int = 8
    element_size: float | None = None
    load: LoadCase = LoadCase.SMALL
    strain: float = 0.01
    friction: float = 0.2
    material: Material | TransverselyIsotropic = field(default_factory=Material)
    contact_stiffness: float | None = None
    displacement: float | None = None
    increment: tuple[float, float, float, float] | None = None
    run_ccx: bool = False
    ccx_timeout: float = 600.0
    threads: int = 2

    def __post_init__(self) -> None:
        if self.elements not in ("hex", "tet"):
            raise ParameterError(f"elements must be 'hex' or 'tet', got {self.elements!r}")
        if not isinstance(self.load, LoadCase):
            try:
                object.__setattr__(self, "load", LoadCase(self.load))
            except ValueError:
                raise ParameterError(
                    f"load must be one of {', '.join(c.value for c in LoadCase)}, got {self.load!r}"
                ) from None
        if self.order not in (1, 2):
            raise ParameterError(f"order must be 1 or 2, got {self.order!r}")
        et = self.element_type.upper() if self.element_type else None
        if self.elements == "hex":
            if self.order != 1:
                raise ParameterError(
                    "--order applies to tetrahedra (--elements tet); hexahedra take --element-type "
                    "(C3D20R is quadratic)"
                )
            if et is not None and et not in HEX_ELEMENT_TYPES:
                raise ParameterError(
                    f"element type {self.element_type} is not a hexahedron; use one of {', '.join(HEX_ELEMENT_TYPES)} "
                    "or --elements tet"
                )
        else:
            if et is not None and et not in _TET_TYPES:
                raise ParameterError(
                    f"element type {self.element_type} is not a tetrahedron; use C3D4 or C3D10 or --elements hex"
                )
            if et is not None and self.order != 1 and _TET_TYPES[et] != self.order:
                raise ParameterError(f"element type {et} contradicts order {self.order}")
        object.__setattr__(self, "element_type", et)
        if isinstance(self.around, bool) or not isinstance(self.around, (int, np.integer)):
            raise ParameterError(f"around must be an integer, got {self.around!r}")
        if self.around < MIN_AROUND or self.around % 4:
            raise ParameterError(f"around must be a multiple of 4 and at least {MIN_AROUND}, got {self.around}")
        _positive("element size", self.element_size)
        _positive("strain", self.strain)
        _positive("contact stiffness", self.contact_stiffness)
        _positive("displacement", self.displacement)
        _positive("CalculiX timeout", self.ccx_timeout)
        if not self.strain < 1.0:
            raise ParameterError(f"strain is a fraction (0.05 = 5 %), must be below 1, got {self.strain!r}")
        if not (isinstance(self.friction, (int, float)) and math.isfinite(self.friction) and self.friction >= 0):
            raise ParameterError(f"friction must be a number >= 0, got {self.friction!r}")
        if self.load.is_periodic and self.elements != "hex":
            raise ParameterError("a periodic cell is meshed with hexahedra only (--elements hex)")
        if self.run_ccx and self.load is LoadCase.NONE:
            raise ParameterError("--run-ccx with --load none: the deck has no step, so there is nothing to solve")
        if isinstance(self.material, TransverselyIsotropic) and self.elements != "hex":
            raise ParameterError("a transversely isotropic material needs --elements hex (the yarn frame)")

    @property
    def resolved_element_type(self) -> str:
        """The ABAQUS element type written."""
        if self.element_type:
            return self.element_type
        if self.elements == "hex":
            return "C3D20R"
        return "C3D10" if self.order == 2 else "C3D4"

    def sweep_settings(self) -> SweepSettings:
        """The hexahedral sweep's settings."""
        return SweepSettings(
            element_type=self.resolved_element_type, around=self.around, element_size=self.element_size
        )


@dataclass(frozen=True, eq=False)
class MeshRun:
    """What :func:`mesh_fabric` made.

    Attributes
    ----------
    options : MeshOptions
    mesh : HexMesh or VolumeMesh
    deck : DeckSummary
    files : dict of str to Path
        Every file written, by name.
    mesh_seconds : float
        Time to mesh.
    calculix : CalculixResult, optional
        The solver run.
    curve : ForceStrainCurve, optional
        Tension tests after a run.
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
        if isinstance(d.step, TensionStep):
            out["strain"] = d.step.strain
            out["grip_nodes"] = list(d.grip_nodes)
        if isinstance(m, HexMesh) and m.periodic is not None:
            out["periodic"] = {**m.periodic.as_dict(), "nodes": dict(d.periodic_nodes)}
            out["courses_are"] = "pieces of the periodic cell"
        if isinstance(d.step, PeriodicStep):
            out["strain"] = d.step.strain
            out["prescribed"] = {f"{k[0]}.u{k[1]}": v for k, v in d.step.prescribed(m.periodic.periods).items()}  # type: ignore[union-attr]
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
    options: MeshOptions = MeshOptions(),
    step_file: Callable[[], Path] | None = None,
    title: str = "",
    progress: Callable[[str, int, int], None] | None = None,
    cell: CellInput | None = None,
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
    options : MeshOptions
    step_file : callable, optional
        Returns the STEP file of the solids (tetrahedra only; called once).
    title : str
        Names the fabric in the deck heading and the plot.
    progress : callable, optional
        ``progress(stage, done, total)`` for ``mesh`` and ``calculix``.
    cell : CellInput, optional
        A periodic cell: its yarns are meshed piece by piece with conformal cut
        faces (:func:`~knitcad.fea.periodic.mesh_periodic_cell`), the contact
        pairs are those of its designed contacts (``contact_pairs`` is not
        used), and the load is a macroscopic strain (:class:`~knitcad.fea.abaqus.PeriodicStep`).

    Returns
    -------
    MeshRun

    Raises
    ------
    MeshError
        A non-positive Jacobian (nothing written), gmsh failure, empty contact surface.
    SolveStopped
        The solver failed or stopped early (a :class:`CalculixError`; the
        partial run is ``exc.run``; the curve up to the last converged
        increment is written first).
    """
    from .mesh import mesh_step

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    tick = progress or (lambda stage, k, n: None)
    R = params.yarn_radius
    mat = options.material
    tick("mesh", 0, 1)
    t0 = time.perf_counter()
    mesh: SolidMesh
    if cell is not None and not (options.load.is_periodic or options.load is LoadCase.NONE):
        raise ParameterError(
            f"a periodic cell takes --load strain-xx, strain-yy or strain-xy (or none), not {options.load.value}: "
            "the free-edge load cases do not combine with --periodic"
        )
    if cell is None and options.load.is_periodic:
        raise ParameterError(f"--load {options.load.value} needs a periodic cell: build the fabric with --periodic")
    samples = [_centreline_samples(c) for c in centrelines]
    if cell is not None:
        mesh = mesh_periodic_cell(cell.fabric, cell.box, R, options.sweep_settings())
        contact_pairs = cell_contact_pairs(cell, R)
        samples = piece_samples(cell)
        adjust = None  # as for any hexahedral mesh: quadratic faces keep the designed gap
    elif options.elements == "hex":
        mesh = mesh_centrelines(centrelines, R, options.sweep_settings())
        adjust = None  # quadratic faces keep the designed gap; see the README
    else:
        if step_file is None:
            raise ParameterError("tetrahedra are meshed from the STEP solids: a step_file is needed")
        h = options.element_size if options.element_size is not None else R / 2
        order = 2 if options.resolved_element_type == "C3D10" else 1
        mesh = mesh_step(
            step_file(), element_size=h, order=order, course_names=[c.name for c in centrelines], yarn_radius=R
        )
        # Flat tet faces lie inside the tube by up to h^2 / 8R: close the gap plus both sags at the start.
        adjust = params.contact_gap + 2.0 * h * h / (8.0 * R) if order == 1 else None
    mesh_seconds = time.perf_counter() - t0
    tick("mesh", 1, 1)

    step: StaticStep | TensionStep | PeriodicStep | None
    if options.load.is_periodic:
        step = PeriodicStep(load=options.load, strain=options.strain, increment=options.increment)
    elif options.load is LoadCase.SMALL:
        step = StaticStep(displacement=options.displacement if options.displacement is not None else R / 4)
    elif options.load.is_tension:
        step = TensionStep(
            load=options.load,
            strain=options.strain,
            width=n_wales * params.wale_spacing,
            height=n_courses * params.course_spacing,
            grip=params.wale_spacing / 2,
            increment=options.increment,
        )
    else:
        step = None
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
        step=step,
        gap=params.contact_gap,
        heading=f"knitcad {title}: {len(mesh.courses)} {'pieces' if cell else 'courses'}, {mesh.element_type}, "
        f"load {options.load.value}",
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
    curve = None
    lost: tuple[str, float, float] | None = None
    if isinstance(step, TensionStep):
        curve = tension_curve(res, step)
    elif isinstance(step, PeriodicStep):
        assert cell is not None
        curve, lost = _sane_part(periodic_curve(res, step, cell.box.periods), step.strain)
    if curve is not None:
        files.update(_curve_files(out, curve, f"knitcad {title}", mesh.element_type, isinstance(step, PeriodicStep)))
    run = MeshRun(
        options=options, mesh=mesh, deck=deck, files=files, mesh_seconds=mesh_seconds, calculix=res, curve=curve
    )
    tick("calculix", 1, 1)
    if isinstance(step, PeriodicStep) and lost is not None:
        raise SolveStopped(
            f"CalculiX on {DECK_NAME}: the free macroscopic strain {lost[0]} reached {lost[1]:.3g} at strain "
            f"{lost[2]:.4g} (more than {LOST_CONTACT_STRAIN:g} times the applied one): the yarns passed through one "
            "another, contact was lost; curve.csv holds the increments before; try smaller increments",
            run,
        )
    if not res.completed:
        raise SolveStopped(_stop_message(run), run)
    return run


def _curve_files(out: Path, curve: ForceStrainCurve, title: str, element_type: str, periodic: bool) -> dict[str, Path]:
    """``curve.csv`` and ``curve.png`` of a tension test, or of a periodic cell's strain case (``periodic``)."""
    header, labels, kind = CSV_HEADER, TENSION_LABELS, ""
    if periodic:
        c = curve.load.split("-")[1]
        header, kind = PERIODIC_CSV_HEADER, ", periodic cell"
        labels = (f"macroscopic strain {c} (%)", "reference-node reaction (N)", f"macroscopic stress N_{c} (N/mm)")
    extra = {f"strain_{k}": v for k, v in curve.free_strains.items()}
    csv = write_curve_csv(
        out / "curve.csv", curve.strain, curve.force, curve.force_per_width, header=header, extra=extra
    )
    png = plot_curve(
        out / "curve.png",
        curve.strain,
        curve.force,
        across=curve.across,
        title=f"{title}{kind}: {curve.load}, {element_type}",
        labels=labels,
    )
    return {"curve.csv": csv, "curve.png": png}


def _sane_part(curve: ForceStrainCurve, strain: float) -> tuple[ForceStrainCurve, tuple[str, float, float] | None]:
    """The curve up to the first point whose free strain exceeds LOST_CONTACT_STRAIN times ``strain``, and that point."""
    bad = [
        (int(np.argmax(np.abs(v) > LOST_CONTACT_STRAIN * strain)), k, v)
        for k, v in curve.free_strains.items()
        if np.any(np.abs(v) > LOST_CONTACT_STRAIN * strain)
    ]
    if not bad:
        return curve, None
    i, name, values = min(bad, key=lambda b: b[0])
    keep = slice(0, i)
    cut = ForceStrainCurve(
        strain=curve.strain[keep],
        force=curve.force[keep],
        force_per_width=curve.force_per_width[keep],
        across=curve.across,
        balance=curve.balance[: max(i - 1, 0)],
        load=curve.load,
        free_strains={k: v[keep] for k, v in curve.free_strains.items()},
    )
    return cut, (name, float(values[i]), float(curve.strain[i]))

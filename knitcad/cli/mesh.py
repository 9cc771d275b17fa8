"""``knitcad mesh``: the fabric meshed into an ABAQUS/CalculiX deck, and optionally solved."""

from __future__ import annotations

import argparse
import math
import shutil
import time
from typing import TYPE_CHECKING, Any, TextIO

from ..errors import KnitcadError, ParameterError, UsageError
from ..loads import FE_LOADS, check_load
from ..sizing import Stage
from .common import build_from, check_workers, executor_from, failed_report, params_from, pattern_from, refuse_oversize
from .progress import ProgressPrinter
from .staging import StagedOutput, keep_failure

if TYPE_CHECKING:
    from ..api import FabricModel
    from ..fea.materials import Material, TransverselyIsotropic
    from ..fea.options import MeshOptions
    from ..fea.pipeline import MeshRun
    from .options import SharedOptions


def register(sub: Any, shared: SharedOptions) -> None:
    """Add the ``mesh`` command to the sub-command parsers."""
    m = shared.subparser(
        sub,
        "mesh",
        [shared.pattern, shared.params, shared.compute, shared.general],
        help="mesh the yarns into an ABAQUS/CalculiX deck (hexahedra by default), optionally solve a tension test",
        description="Build the fabric and mesh its yarns: by default structured C3D20R hexahedra swept from the "
        "centrelines (8 around, 2R long), or with --elements tet gmsh tetrahedra of the exported fabric.step. "
        "Writes fabric.inp (ABAQUS/CalculiX), mesh.vtu and report.json (with a 'mesh' key) into DIR. "
        "--load chooses the step: small (a small static pull), tension-course / tension-wale (an NLGEOM tension "
        "test between two clamps to --strain) or none (the model only). With --periodic, PATTERN is one repeat "
        "of an infinite fabric: its periodic cell is meshed with conformal cut faces and periodic boundary "
        "conditions (*EQUATION to two reference nodes), and --load is strain-xx (default), strain-yy or "
        "strain-xy, a macroscopic strain --strain. With --run-ccx, run CalculiX; a tension test or a periodic "
        "cell then writes curve.csv and curve.png and result.vtu. A run that fails or stops early keeps "
        "report.json, the deck, CalculiX's output and the curve up to the last converged increment, and exits 1; "
        "an interrupted run writes nothing.",
        epilog=shared.epilog,
    )
    m.add_argument("--out", "-o", required=True, metavar="DIR", help="output directory (created if missing)")
    g = m.add_argument_group("mesh")
    g.add_argument(
        "--elements", choices=("hex", "tet"), default="hex", help="hex: swept hexahedra (default); tet: gmsh tetrahedra"
    )
    g.add_argument(
        "--element-type",
        default=None,
        metavar="TYPE",
        help="ABAQUS element type within the family: C3D20R (default), C3D20, C3D8I, C3D8, C3D8R; "
        "C3D4 or C3D10 for tets",
    )
    g.add_argument("--order", type=int, choices=(1, 2), default=1, help="tetrahedra: 1 = C3D4, 2 = C3D10 (default 1)")
    g.add_argument(
        "--around",
        type=int,
        default=8,
        metavar="N",
        help="hexahedra: elements around the yarn, a multiple of 4 >= 8 (default 8)",
    )
    g.add_argument(
        "--element-size",
        type=float,
        default=None,
        metavar="H",
        help="element length along the yarn (hex; default 2R for C3D20R, R for 8-node types) or maximum size "
        "(tet; default R / 2), mm",
    )
    g.add_argument(
        "--periodic",
        action="store_true",
        help="mesh the periodic cell of which PATTERN is one repeat, with periodic boundary conditions "
        "(hexahedra only; loads strain-xx, strain-yy, strain-xy)",
    )
    g = m.add_argument_group("load and material")
    g.add_argument(
        "--load",
        choices=[n.value for n in FE_LOADS],
        default=None,
        help="small (default), tension-course, tension-wale or none; with --periodic strain-xx (default: "
        "uniaxial stress along X), strain-yy (along Y) or strain-xy (simple shear), or none",
    )
    g.add_argument(
        "--strain",
        type=float,
        default=0.01,
        metavar="S",
        help="tension tests: nominal strain to reach; --periodic: the macroscopic strain (default 0.01)",
    )
    g.add_argument(
        "--friction", type=float, default=0.2, metavar="MU", help="yarn-yarn friction coefficient (default 0.2)"
    )
    g.add_argument(
        "--contact-stiffness", type=float, default=None, metavar="K", help="penalty slope, MPa/mm (default 7.5 E / R)"
    )
    g.add_argument(
        "--youngs-modulus", type=float, default=None, metavar="E", help="isotropic yarn modulus, MPa (default 1000)"
    )
    g.add_argument(
        "--poisson-ratio", type=float, default=None, metavar="NU", help="isotropic Poisson ratio (default 0.35)"
    )
    for flag, field, meta, text in _TRANSVERSE:
        g.add_argument(flag, type=float, default=None, dest=field, metavar=meta, help=text)
    g = m.add_argument_group("solver")
    g.add_argument(
        "--run-ccx",
        action="store_true",
        help="run CalculiX (ccx) on the deck; if it fails or stops early, report.json, the deck, CalculiX's "
        "output and the curve so far are kept in DIR and the exit code is 1",
    )
    g.add_argument(
        "--ccx-timeout", type=float, default=600.0, metavar="S", help="seconds CalculiX may run (default 600)"
    )
    m.set_defaults(func=run)


#: Transversely isotropic options: flag, TransverselyIsotropic field, metavar, help.
_TRANSVERSE = (
    ("--axial-modulus", "axial_modulus", "E1", "transversely isotropic: modulus along the yarn, MPa (default 1000)"),
    (
        "--transverse-modulus",
        "transverse_modulus",
        "E2",
        "transversely isotropic: modulus across the yarn, MPa (default 100)",
    ),
    (
        "--shear-modulus",
        "shear_modulus",
        "G12",
        "transversely isotropic: axial shear modulus G12 = G13, MPa (default 50)",
    ),
    ("--axial-poisson", "axial_poisson", "NU12", "transversely isotropic: Poisson ratio nu12 = nu13 (default 0.35)"),
    ("--transverse-poisson", "transverse_poisson", "NU23", "transversely isotropic: Poisson ratio nu23 (default 0.4)"),
)


def _check(flag: str, value: float | None, *, zero_ok: bool = False) -> None:
    if value is None:
        return
    if not math.isfinite(value) or value < 0 or (value == 0 and not zero_ok):
        what = "a number >= 0" if zero_ok else "a positive number"
        raise UsageError(f"{flag} must be {what}, got {value:g}")


def _material(args: argparse.Namespace) -> Material | TransverselyIsotropic:
    from ..fea.materials import Material, TransverselyIsotropic

    given = {field: getattr(args, field) for _, field, _, _ in _TRANSVERSE if getattr(args, field) is not None}
    for flag, field, _, _ in _TRANSVERSE:
        if "poisson" not in field:
            _check(flag, getattr(args, field))
    _check("--youngs-modulus", args.youngs_modulus)
    try:
        if given:
            if args.youngs_modulus is not None or args.poisson_ratio is not None:
                raise UsageError(
                    "give --youngs-modulus/--poisson-ratio (isotropic) or the transversely isotropic options, not both"
                )
            return TransverselyIsotropic(**given)
        base = Material()
        return Material(
            youngs_modulus=args.youngs_modulus if args.youngs_modulus is not None else base.youngs_modulus,
            poisson_ratio=args.poisson_ratio if args.poisson_ratio is not None else base.poisson_ratio,
        )
    except ParameterError as exc:
        raise UsageError(str(exc).replace("poisson_ratio", "--poisson-ratio")) from None


def _options(args: argparse.Namespace) -> MeshOptions:
    """The validated options of the mesh stage; bad values raise UsageError (exit 2)."""
    _check("--element-size", args.element_size)
    _check("--strain", args.strain)
    _check("--friction", args.friction, zero_ok=True)
    _check("--contact-stiffness", args.contact_stiffness)
    _check("--ccx-timeout", args.ccx_timeout)
    if args.around < 8 or args.around % 4:
        raise UsageError(f"--around must be a multiple of 4 and at least 8, got {args.around}")
    if args.strain >= 1:
        raise UsageError(f"--strain is a fraction (0.05 = 5 %), must be below 1, got {args.strain:g}")
    periodic = getattr(args, "periodic", False)
    try:
        load = check_load(args.load, periodic)
    except ParameterError as exc:
        raise UsageError(str(exc)) from None
    if periodic and args.elements != "hex":
        raise UsageError("--periodic meshes hexahedra only: drop --elements tet")
    from ..fea.options import MeshOptions

    try:
        # The remaining checks: element type within the family, material vs family, --run-ccx with no step.
        return MeshOptions(
            elements=args.elements,
            element_type=args.element_type,
            order=args.order,
            around=args.around,
            element_size=args.element_size,
            load=load,
            strain=args.strain,
            friction=args.friction,
            contact_stiffness=args.contact_stiffness,
            material=_material(args),
            run_ccx=args.run_ccx,
            ccx_timeout=args.ccx_timeout,
        )
    except ParameterError as exc:
        raise UsageError(str(exc)) from None


def _summary(run: MeshRun, pattern: str) -> list[str]:
    m, d = run.mesh, run.deck
    lines = [
        f"knitcad mesh: pattern {pattern}, {m.n_nodes} nodes, {m.n_elements} {m.element_type} elements "
        f"(size {m.element_size:g}), load {d.load.value}"
    ]
    for c in run.mesh_section()["courses"]:
        q = f"    {c['name']}: {c['elements']} elements, min scaled Jacobian {c['min_scaled_jacobian']:.4g}"
        q += (
            f", max aspect ratio {c['max_aspect_ratio']:.4g}"
            if "max_aspect_ratio" in c
            else f", min SICN {c['min_sicn']:.4g}"
        )
        lines.append(q)
    lines.append(f"  contact pairs: {', '.join(f'{a}-{b}' for a, b in d.contact_pairs) or 'none'}")
    r = run.calculix
    if r is not None and run.deck.load_case is not None:
        lines += run.deck.load_case.run_lines(r, run.curve)
    return lines


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``knitcad mesh``; return the exit code."""
    quiet = getattr(args, "quiet", False)
    params = params_from(args)
    pattern = pattern_from(args)
    opts = _options(args)
    if args.run_ccx and shutil.which("ccx") is None:
        raise UsageError("--run-ccx: the CalculiX executable 'ccx' is not on PATH")
    check_workers(args)
    stages = (Stage.RELAX, Stage.CENTRELINE_CHECKS) + (
        (Stage.SOLIDS, Stage.STEP, Stage.MESH) if args.elements == "tet" else ()
    )
    refuse_oversize(args, pattern, stages)
    progress = ProgressPrinter(err, quiet=quiet)
    t_start = time.perf_counter()
    from ..fea.pipeline import SolveStopped

    with executor_from(args) as pool, StagedOutput(args.out) as staged:
        model: FabricModel | None = None
        sections: dict[str, Any] = {}
        try:
            model = build_from(args, pattern, params, progress, pool)
            step = staged.path("fabric.step") if args.elements == "tet" else None
            if step is not None:
                progress("export", 0, 1)
                model.write_step(step)
                progress("export", 1, 1)
            try:
                result = model.mesh(staged.folder, opts, step_path=step)
            except SolveStopped as exc:
                sections["mesh"] = exc.run.mesh_section()
                sections["calculix"] = exc.run.calculix_section()
                raise
            sections["mesh"] = result.mesh_section()
            if result.calculix is not None:
                sections["calculix"] = result.calculix_section()
            names = (["fabric.step"] if step is not None else []) + sorted(result.files) + ["report.json"]
            model.timings["total"] = time.perf_counter() - t_start
            model.write_report(staged.path("report.json"), {**sections, "files": list(names)})
            written = staged.commit(names)
        except KnitcadError as exc:
            if isinstance(exc, UsageError):
                raise
            keep_failure(staged, exc, failed_report(model, pattern, params, progress.stage, exc, sections))
            raise
    if not quiet:
        for line in _summary(result, pattern.to_string()):
            print(line, file=out)
        print("  files: " + ", ".join(str(p) for p in written), file=out)
    return 0

"""``knitcad report``: a human-readable summary of a report.json."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any, TextIO

from ..io.report import read_report
from .common import fmt, gap_summary, minimization_lines, table

if TYPE_CHECKING:
    from .options import SharedOptions


def register(sub: Any, shared: SharedOptions) -> None:
    """Add the ``report`` command to the sub-command parsers."""
    r = shared.subparser(
        sub,
        "report",
        [shared.general],
        help="print a human-readable summary of a report.json",
        description="Print a human-readable summary of a report.json written by 'knitcad build'.",
    )
    r.add_argument("report", metavar="REPORT.json", help="the report to summarize")
    r.set_defaults(func=run)


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``knitcad report``; return the exit code."""
    rep = read_report(args.report)

    def w(s: str = "") -> None:
        print(s, file=out)

    size = rep.get("pattern_size") or {}
    w(f"pattern: {rep.get('pattern')}" + (f" ({size.get('columns')} x {size.get('rows')})" if size else ""))
    w(
        f"knitcad {rep.get('knitcad_version', '?')}, cadquery {rep.get('cadquery_version', '?')}, "
        f"OpenCascade {rep.get('opencascade_version', '?')}, python {rep.get('python', '?')}"
    )
    params = rep.get("parameters") or {}
    w("parameters: " + ", ".join(f"{k} {fmt(v)}" for k, v in params.items()))
    w()
    rows = []
    for c in rep.get("courses", []):
        per = c.get("loop_length_per_stitch") or []
        vol, exp = c.get("solid_volume"), c.get("expected_volume")
        dev = (vol / exp - 1.0) if (vol is not None and exp) else None
        rows.append(
            (
                str(c.get("name")),
                fmt(c.get("length"), ".5g"),
                fmt(sum(per) / len(per) if per else None, ".5g"),
                fmt(vol, ".6g"),
                fmt(dev, "+.2e"),
            )
        )
    table(
        rows,
        ("course", "length", "loop/stitch", "solid volume", "vs pi R^2 L"),
        out,
        right=(False, True, True, True, True),
    )
    w()
    w(gap_summary(rep))
    for line in minimization_lines(rep):
        w(line)
    gc = rep.get("geometry_checks") or {}
    if gc:
        w(
            f"geometry checks: {'passed' if gc.get('passed') else 'FAILED'}; min gap {fmt(gc.get('min_gap'))} "
            f"at {gc.get('min_gap_at')}, min radius of curvature {fmt(gc.get('min_curvature_radius'))}, "
            f"max length deviation {fmt(gc.get('max_length_deviation'))}"
        )
        for f in gc.get("failures") or []:
            w(f"  - {f}")
    ll = rep.get("loop_length") or {}
    if ll:
        m = ll.get("munden") or {}
        w(
            f"loop length per stitch: model {fmt(ll.get('model_mean_per_stitch'), '.5g')}, "
            f"Peirce {fmt(ll.get('peirce'), '.5g')}"
        )
        w(
            f"Munden constants: Kc {fmt(m.get('Kc'))}, Kw {fmt(m.get('Kw'))}, Ks {fmt(m.get('Ks'))}, "
            f"Kc/Kw {fmt(m.get('Kc_over_Kw'))}"
        )
    inter = rep.get("interference")
    if inter is None:
        w("interference: not checked")
    else:
        pairs = inter.get("pairs") or []
        rel = [p.get("relative_common_volume") for p in pairs if p.get("relative_common_volume") is not None]
        proved = sum(p.get("proof") == "centreline" for p in pairs)
        w(
            f"interference: {'passed' if inter.get('passed') else 'FAILED'}{' (strict)' if inter.get('strict') else ''}"
            f" ({len(pairs)} near pairs: {proved} proved apart by the centreline distance, "
            f"{inter.get('booleans')} booleans, max relative common volume {fmt(max(rel) if rel else 0.0, '.3g')}; "
            f"surface tolerance {fmt(inter.get('surface_tolerance'), '.3g')})"
        )
        for f in inter.get("failures") or []:
            w(f"  - {f}")
    mesh = rep.get("mesh")
    if mesh:
        shape = (
            f"max aspect ratio {fmt(mesh.get('max_aspect_ratio'))}"
            if "max_aspect_ratio" in mesh
            else f"min SICN {fmt(mesh.get('min_sicn'))}"
        )
        w(
            f"mesh: {mesh.get('element_type')}, {mesh.get('n_nodes')} nodes, {mesh.get('n_elements')} elements, "
            f"element size {fmt(mesh.get('element_size'))}, min scaled Jacobian "
            f"{fmt(mesh.get('min_scaled_jacobian'))}, {shape}" + (f", load {mesh['load']}" if "load" in mesh else "")
        )
    glb = rep.get("glb")
    if glb:
        w(
            f"glb: {glb.get('file')}, {glb.get('meshes')} meshes, {glb.get('triangles')} triangles, in "
            f"{glb.get('units')} (x {fmt(glb.get('scale'))}); chordal deflection "
            f"{fmt(glb.get('chordal_deflection'), '.3g')} mm, volume within {fmt(glb.get('max_volume_deviation'), '.3g')}"
            f" of the solids' (bound {fmt(glb.get('volume_bound'), '.3g')})"
        )
    if rep.get("files"):
        w("files: " + ", ".join(rep["files"]))
    ccx = rep.get("calculix")
    if ccx:
        curve = ccx.get("curve")
        if curve:
            w(
                f"calculix: {curve.get('load')} to strain {fmt(curve.get('strain_reached'))}, "
                f"force {fmt((curve.get('force_N') or [None])[-1])} N, passed {ccx.get('passed')}"
            )
        for k, v in (ccx.get("reaction_forces") or {}).items():
            w(f"calculix reaction {k}: " + ", ".join(fmt(x) for x in v))
    t = rep.get("timings_seconds") or {}
    if t:
        w("timings (s): " + ", ".join(f"{k} {v:.2f}" for k, v in t.items() if isinstance(v, (int, float))))
    return 0

"""Benchmarks of the FEA stage (issue 14): element accuracy, cost, mesh time, tension tests.

Run each row by hand in a fresh process (never two CalculiX runs at once);
each prints one JSON line. The docs' benchmarks page (docs/benchmarks.md)
holds the figures.

    python scripts/bench_fea.py cantilever                  # hex default vs C3D4/C3D10 at R/2 (and C3D10 sizes)
    python scripts/bench_fea.py mesh paper                  # default hex mesh time, Jacobians
    python scripts/bench_fea.py gaps jersey:2x2             # the meshes' surface gap at the designed contacts
    python scripts/bench_fea.py tension jersey:2x2 --load tension-course --strain 0.01
    python scripts/bench_fea.py tension jersey:2x2 --strain 0.01 --elements tet --order 2 --element-size 0.5625
    python scripts/bench_fea.py tension jersey:2x2 --strain 0.01 --element-size 0.75      # h = R (half the default)
    python scripts/bench_fea.py tension jersey:2x2 --strain 0.05 --keep docs/figures/curve_jersey_2x2_course.png

Options of ``tension``: ``--load``, ``--strain``, ``--elements``, ``--order``,
``--element-size``, ``--around``, ``--timeout``, ``--keep PNG`` (copy curve.png there, and
curve.csv to ``--keep-csv``, default ``docs/data/<the PNG's name>.csv``).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "2")


import numpy as np  # noqa: E402

import knitcad  # noqa: E402
from knitcad.fea.cantilever import hex_cantilever_mesh, run_cantilever, straight_yarn  # noqa: E402


def _load() -> float:
    return os.getloadavg()[0]


def cantilever(_: argparse.Namespace) -> None:
    from knitcad.cad import make_yarn_solids, write_step
    from knitcad.fea.tetmesh import tet_mesh_step

    R = knitcad.FabricParams().yarn_radius
    L = 40 * R
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        m = hex_cantilever_mesh(R, L)
        rows.append(("C3D20R 8 around, h = 2R (default)", m, run_cantilever(m, Path(tmp) / "hex", length=L, radius=R)))
        path = straight_yarn(L)
        step = write_step(make_yarn_solids([path], R, check_curvature=False), Path(tmp) / "tube.step")
        for order, size in ((1, 0.5), (2, 0.5), (2, 0.75), (2, 1.0)):
            vm = tet_mesh_step(step, element_size=size * R, order=order, course_names=["course_00"])
            r = run_cantilever(vm, Path(tmp) / f"tet{order}_{size}", length=L, radius=R)
            rows.append((f"{vm.element_type} size {size:g}R", vm, r))
        for label, mesh, r in rows:
            print(
                json.dumps(
                    {
                        "row": "cantilever",
                        "mesh": label,
                        "nodes": mesh.n_nodes,
                        "equations": r.equations,
                        "error_pct": round(100 * r.error, 3),
                        "ccx_s": round(r.wall_time, 2),
                    }
                ),
                flush=True,
            )


def mesh(args: argparse.Namespace) -> None:
    from knitcad.fea.hexmesh import mesh_centrelines

    f = knitcad.build(args.pattern)
    t0 = time.perf_counter()
    m = mesh_centrelines(f.centrelines, f.params.yarn_radius)
    dt = time.perf_counter() - t0
    print(
        json.dumps(
            {
                "row": "hex mesh",
                "pattern": args.pattern,
                "seconds": round(dt, 3),
                "nodes": m.n_nodes,
                "elements": m.n_elements,
                "min_scaled_jacobian": round(m.min_scaled_jacobian, 4),
                "min_jacobian_ratio": round(min(c.min_jacobian_ratio for c in m.courses), 4),
                "max_aspect_ratio": round(m.max_aspect_ratio, 3),
            }
        )
    )


def _face_point(x: np.ndarray, a: float, b: float) -> np.ndarray:
    from knitcad.fea.section import quad8_shape

    n, _ = quad8_shape(a, b)
    return n @ x


def gaps(args: argparse.Namespace) -> None:
    """The discrete gap at each designed contact: the distance between the two meshes' curved faces.

    Each yarn's lateral faces near the contact are sampled 9 x 9 with the
    20-node element's own (serendipity) face shape functions; from the closest
    pair of samples the two face points are refined by minimizing their
    distance over both faces' parameters (Nelder-Mead in [-1, 1]^4), so the
    figure is the surfaces' distance, not the sampling's.
    """
    from scipy.optimize import minimize
    from scipy.spatial import cKDTree

    from knitcad.fea.hexmesh import mesh_centrelines
    from knitcad.fea.hexquality import HEX20_FACES
    from knitcad.fea.hexsettings import HexSettings

    f = knitcad.build(args.pattern)
    R = f.params.yarn_radius
    m = mesh_centrelines(f.centrelines, R, HexSettings(element_size=args.element_size))
    g = np.linspace(-1, 1, 9)
    grid = [(a, b) for a in g for b in g]
    out: list[float] = []
    true: list[float] = []
    for c in f.measurements.contacts:
        sides = []
        for k in (c.course_a, c.course_b):
            course = m.courses[k]
            bf = course.boundary_faces
            x = m.nodes[course.elements[bf[:, 0][:, None], HEX20_FACES[bf[:, 1] - 1]]]  # (f, 8, 3)
            near = np.linalg.norm(x.mean(axis=1) - np.asarray(c.point), axis=1) < 3 * R
            x = x[near]
            pts = np.array([[_face_point(xf, a, b) for a, b in grid] for xf in x])  # (f, 81, 3)
            sides.append((x, pts))
        (xa, pa), (xb, pb) = sides
        tree = cKDTree(pb.reshape(-1, 3))
        d, j = tree.query(pa.reshape(-1, 3))
        best = np.inf
        for i in np.argsort(d)[:6]:
            fa, qa = divmod(int(i), 81)
            fb, qb = divmod(int(j[i]), 81)
            x0 = np.array([*grid[qa], *grid[qb]])

            def dist(p: np.ndarray, ea: np.ndarray = xa[fa], eb: np.ndarray = xb[fb]) -> float:
                p = np.clip(p, -1, 1)
                return float(np.linalg.norm(_face_point(ea, p[0], p[1]) - _face_point(eb, p[2], p[3])))

            r = minimize(dist, x0, method="Nelder-Mead", options={"xatol": 1e-7, "fatol": 1e-10, "maxiter": 4000})
            best = min(best, float(r.fun))
        out.append(round(best, 5))
        # The true tubes' gap in the same neighbourhood: the centrelines' distance minus 2R (dense samples).
        lines = []
        for k in (c.course_a, c.course_b):
            path = f.centrelines[k]
            xs = path.spline.evaluate(np.linspace(0, path.n_segments, path.n_segments * 2000 + 1))
            lines.append(xs[np.linalg.norm(xs - np.asarray(c.point), axis=1) < 3 * R])
        true.append(round(float(cKDTree(lines[1]).query(lines[0])[0].min()) - 2 * R, 5))
    print(
        json.dumps(
            {
                "row": "discrete gap",
                "pattern": args.pattern,
                "element_size": m.element_size,
                "designed_gap": f.params.contact_gap,
                "tube_gaps": true,
                "mesh_gaps": out,
            }
        )
    )


def tension(args: argparse.Namespace) -> None:
    from knitcad.fea.pipeline import SolveStopped

    f = knitcad.build(args.pattern)
    load0 = _load()
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        try:
            run = f.mesh(
                tmp,
                elements=args.elements,
                order=args.order,
                around=args.around,
                element_size=args.element_size,
                load=args.load,
                strain=args.strain,
                run_ccx=True,
                ccx_timeout=args.timeout,
            )
        except SolveStopped as exc:
            run = exc.run
        total = time.perf_counter() - t0
        res, curve = run.calculix, run.curve
        assert res is not None and curve is not None
        if args.keep:
            Path(args.keep).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(Path(tmp) / "curve.png", args.keep)
            csv_path = Path(args.keep_csv or Path("docs/data") / Path(args.keep).with_suffix(".csv").name)
            csv_path.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(Path(tmp) / "curve.csv", csv_path)
        force = curve.force
        row = {
            "row": "tension",
            "pattern": args.pattern,
            "load": args.load,
            "strain": args.strain,
            "element_type": run.mesh.element_type,
            "element_size": run.mesh.element_size,
            "nodes": run.mesh.n_nodes,
            "elements": run.mesh.n_elements,
            "equations": res.equations,
            "increments": len(res.increments),
            "iterations": int(sum(i[2] for i in res.increments)),
            "ccx_wall_s": round(res.wall_time, 1),
            "ccx_cpu_s": round(res.cpu_time or 0.0, 1),
            "total_s": round(total, 1),
            "completed": res.completed,
            "strain_reached": curve.strain_reached,
            "force_end_N": float(force[-1]),
            "force_at": {f"{s:.5f}": round(float(v), 5) for s, v in zip(curve.strain, force)},
            "rising": curve.rising(),
            "rising_after_contact": curve.rising_after_contact(),
            "max_grip_imbalance": float(curve.balance.max()) if curve.balance.size else 0.0,
            "load_avg_start_end": [round(load0, 2), round(_load(), 2)],
        }
        print(json.dumps(row), flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("cantilever").set_defaults(func=cantilever)
    m = sub.add_parser("mesh")
    m.add_argument("pattern", nargs="?", default="paper")
    m.set_defaults(func=mesh)
    gp = sub.add_parser("gaps")
    gp.add_argument("pattern", nargs="?", default="jersey:2x2")
    gp.add_argument("--element-size", type=float, default=None)
    gp.set_defaults(func=gaps)
    t = sub.add_parser("tension")
    t.add_argument("pattern", nargs="?", default="jersey:2x2")
    t.add_argument("--load", default="tension-course")
    t.add_argument("--strain", type=float, default=0.01)
    t.add_argument("--elements", default="hex")
    t.add_argument("--order", type=int, default=1)
    t.add_argument("--around", type=int, default=8)
    t.add_argument("--element-size", type=float, default=None)
    t.add_argument("--timeout", type=float, default=3600.0)
    t.add_argument("--keep", default=None, help="copy curve.png there")
    t.add_argument("--keep-csv", default=None, help="copy curve.csv there (default docs/data/<the PNG's name>.csv)")
    t.set_defaults(func=tension)
    args = ap.parse_args(argv)
    args.func(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())

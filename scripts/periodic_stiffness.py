#!/usr/bin/env python3
"""Effective in-plane stiffness of periodic cells through CalculiX: the stiffness table of the docs (docs/periodic-cells.md).

    python scripts/periodic_stiffness.py [--out periodic-stiffness] [--only NAME ...] [--loads strain-xx strain-yy]
                                         [--strain 0.01] [--timeout 600] [--threads 2] [--append]
                                         [--increment INIT PERIOD MIN MAX]

Each cell (jersey 1 x 1 and 2 x 2, 1x1 rib 2 x 1, seed 2 x 2 at the paper's
parameters) is built with ``periodic=True`` and meshed with the default
C3D20R sweep and periodic boundary conditions (``FabricModel.mesh(...,
load=strain-xx|strain-yy|strain-xy, run_ccx=True)``), one CalculiX run per
load case, each in its own folder (deck, curve.csv, curve.png, report.json
section). Per run: the macroscopic stress N (N/mm) at S, the initial tangent
stiffness (secant over the first increment, S / 20), the tangent stiffness at S
(slope of the last increment), the secant N(S) / S, the free strains at S
(lateral contraction, shear), the wall time. The 2 x 2 jersey cell against
the 1 x 1 (the same infinite fabric) is the consistency check of the
boundary conditions. Writes summary.json, summary.csv and stiffness.png
(every curve, one panel per load case).
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from pathlib import Path

import numpy as np

import knitcad
from knitcad.io.atomic import write_json, write_text

CELLS = {
    "jersey_1x1": "jersey:1x1",
    "jersey_2x2": "jersey:2x2",
    "rib_2x1": "rib1x1:2x1",
    "seed_2x2": "seed:2x2",
}
LOADS = ("strain-xx", "strain-yy", "strain-xy")


def run_case(
    name: str,
    pattern: str,
    load: str,
    strain: float,
    out: Path,
    timeout: float,
    threads: int = 2,
    increment: tuple[float, float, float, float] | None = None,
) -> dict:
    """Build, mesh and solve one cell under one load case; return its row."""
    t0 = time.perf_counter()
    cell = knitcad.build(pattern, periodic=True)
    build_s = time.perf_counter() - t0
    folder = out / f"{name}_{load}"
    row: dict = {"cell": name, "pattern": pattern, "load": load, "strain": strain, "build_s": build_s}
    row["increment"] = list(increment) if increment else "default"
    try:
        run = cell.mesh(
            folder, load=load, strain=strain, run_ccx=True, ccx_timeout=timeout, threads=threads, increment=increment
        )
    except knitcad.KnitcadError as exc:
        run = getattr(exc, "run", None)
        row["error"] = str(exc)
        if run is None:
            return row
    curve = run.curve
    res = run.calculix
    assert curve is not None and res is not None
    e, n = curve.strain, curve.force_per_width
    row.update(
        {
            "nodes": run.mesh.n_nodes,
            "elements": run.mesh.n_elements,
            "equations": res.equations,
            "increments": len(res.increments),
            "wall_s": res.wall_time,
            "strain_reached": curve.strain_reached,
            "stress_N_per_mm": float(n[-1]),
            "initial_tangent_N_per_mm": curve.initial_stiffness,
            "tangent_at_S_N_per_mm": float((n[-1] - n[-2]) / (e[-1] - e[-2])) if e.size > 2 else None,
            "secant_N_per_mm": float(n[-1] / e[-1]) if e[-1] > 0 else None,
            "max_imbalance": float(curve.balance.max()) if curve.balance.size else None,
            "free_strains_at_S": {k: float(v[-1]) for k, v in curve.free_strains.items()},
            "curve": {"strain": [float(x) for x in e], "stress_N_per_mm": [float(x) for x in n]},
        }
    )
    return row


def plot(rows: list[dict], path: Path) -> None:
    """Every curve, one panel per load case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    loads = [ld for ld in LOADS if any(r["load"] == ld and "curve" in r for r in rows)]
    fig, axes = plt.subplots(1, len(loads), figsize=(4.6 * len(loads), 4.0), dpi=120, squeeze=False)
    for ax, load in zip(axes[0], loads):
        comp = load.split("-")[1]
        for r in rows:
            if r["load"] == load and "curve" in r:
                c = r["curve"]
                ax.plot(100 * np.array(c["strain"]), c["stress_N_per_mm"], "o-", ms=2.5, label=r["cell"])
        ax.set_xlabel(f"macroscopic strain {comp} (%)")
        ax.set_ylabel(f"macroscopic stress N_{comp} (N/mm)")
        ax.set_title(f"periodic cells, {load}", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="periodic-stiffness")
    ap.add_argument("--only", nargs="*", choices=sorted(CELLS))
    ap.add_argument("--loads", nargs="*", choices=LOADS, default=["strain-xx", "strain-yy"])
    ap.add_argument("--strain", type=float, default=0.01)
    ap.add_argument("--timeout", type=float, default=600.0)
    ap.add_argument("--threads", type=int, default=2, help="CalculiX threads per run")
    ap.add_argument(
        "--increment",
        type=float,
        nargs=4,
        default=None,
        metavar=("INIT", "PERIOD", "MIN", "MAX"),
        help="*STATIC increment control (default: PeriodicStep.default_increment)",
    )
    ap.add_argument(
        "--append", action="store_true", help="keep the other runs of an existing summary.json in --out (same strain)"
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    if args.append and (out / "summary.json").is_file():
        import json

        old = json.loads((out / "summary.json").read_text())
        if old.get("strain") == args.strain:
            rows = [r for r in old["runs"] if not (r["cell"] in (args.only or CELLS) and r["load"] in args.loads)]
    for name in args.only or CELLS:
        for load in args.loads:
            row = run_case(
                name,
                CELLS[name],
                load,
                args.strain,
                out,
                args.timeout,
                args.threads,
                tuple(args.increment) if args.increment else None,
            )
            rows.append(row)
            print(
                f"{name:11s} {load:9s} N {row.get('stress_N_per_mm', float('nan')):.5g} N/mm, "
                f"K0 {row.get('initial_tangent_N_per_mm') or float('nan'):.5g}, "
                f"K(S) {row.get('tangent_at_S_N_per_mm') or float('nan'):.5g}, "
                f"free {row.get('free_strains_at_S', {})}, {row.get('wall_s', float('nan')):.1f} s"
                + (f"  ERROR {row['error']}" if "error" in row else ""),
                flush=True,
            )
    write_json(out / "summary.json", {"strain": args.strain, "runs": rows})
    buf = io.StringIO()
    fields = ["cell", "load", "strain_reached", "stress_N_per_mm", "initial_tangent_N_per_mm",
              "tangent_at_S_N_per_mm", "secant_N_per_mm", "max_imbalance", "nodes", "equations", "wall_s"]  # fmt: skip
    w = csv.DictWriter(buf, fieldnames=fields, extrasaction="ignore")
    w.writeheader()
    for r in rows:
        w.writerow(r)
    write_text(out / "summary.csv", buf.getvalue())
    plot(rows, out / "stiffness.png")
    return 1 if any("error" in r for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())

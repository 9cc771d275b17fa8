"""The rod model against the solid FE at small strain (issue 23): jersey 1 x 1 and rib 2 x 1 cells.

For each cell and load (strain-xx, strain-yy to 1 %, E 1000 MPa, nu 0.35) the FE curve is
``knitcad mesh CELL --periodic --load L --strain 0.01 --friction 0 --run-ccx`` (read from
``--fe DIR/<name>_<load>/curve.csv``, or run with ``--run-fe``), the rod curve ``knitcad
stretch CELL --periodic --load L --strain 0.01 --reference as-built`` (run here, in
process). Written: ``--out/rod_fe_crosscheck.json`` (both curves and the table) and
``--figure`` (both curves on one plot per case).

    python scripts/rod_fe_crosscheck.py --fe .fe --out docs/data --figure docs/figures/rod_fe_crosscheck.png
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import knitcad
from knitcad.rod.stretch import StretchOptions, stretch

CELLS = {"jersey": "k", "rib": "kp"}
LOADS = ("strain-xx", "strain-yy")


def read_fe(path: Path) -> dict[str, np.ndarray]:
    rows = list(csv.DictReader(path.open()))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def onset(strain: np.ndarray, stress: np.ndarray, floor: float = 1e-9) -> float | None:
    """Where the stress starts to rise: the first two points above ``floor`` extrapolated back to zero stress."""
    above = np.flatnonzero(stress > floor)
    if above.size < 2:
        return None
    i = int(above[0])
    s0, s1, n0, n1 = strain[i], strain[i + 1], stress[i], stress[i + 1]
    return float(s0 - n0 * (s1 - s0) / (n1 - n0))


def metrics(strain: np.ndarray, stress: np.ndarray, load: str) -> dict[str, float | None]:
    at1 = float(np.interp(0.01, strain, stress))
    out: dict[str, float | None] = {"stress_at_1pct_N_per_mm": at1}
    if load == "strain-xx":
        out["initial_tangent_N_per_mm"] = float(stress[1] / strain[1])
    else:
        out["onset_strain"] = onset(strain, stress)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fe", type=Path, default=Path(".fe"), help="folder of the FE runs (<name>_<load>/curve.csv)")
    ap.add_argument("--run-fe", action="store_true", help="run the FE (knitcad mesh ... --run-ccx) where missing")
    ap.add_argument("--out", type=Path, default=Path("docs/data"))
    ap.add_argument("--figure", type=Path, default=Path("docs/figures/rod_fe_crosscheck.png"))
    ap.add_argument("--steps", type=int, default=50)
    args = ap.parse_args()
    results: dict[str, dict] = {}
    for name, pattern in CELLS.items():
        fabric = knitcad.build(pattern, periodic=True).yarns
        for load in LOADS:
            key = f"{name}_{load}"
            fe_csv = args.fe / key / "curve.csv"
            if not fe_csv.is_file() and args.run_fe:
                subprocess.run(
                    [sys.executable, "-m", "knitcad", "mesh", pattern, "--periodic", "--load", load, "--strain", "0.01",
                     "--friction", "0", "--run-ccx", "--ccx-timeout", "7200", "--out", str(args.fe / key)],
                    check=False,
                )  # fmt: skip
            t0 = time.perf_counter()
            rod = stretch(fabric, StretchOptions(load=load, strain=0.01, steps=args.steps, reference="as-built"))
            seconds = time.perf_counter() - t0
            entry: dict = {
                "pattern": pattern,
                "rod": {"strain": rod.strain.tolist(), "stress_N_per_mm": rod.stress.tolist(), "seconds": seconds,
                        **metrics(rod.strain, rod.stress, load)},
            }  # fmt: skip
            if fe_csv.is_file():
                fe = read_fe(fe_csv)
                entry["fe"] = {"strain": fe["strain"].tolist(), "stress_N_per_mm": fe["stress_N_per_mm"].tolist(),
                               **metrics(fe["strain"], fe["stress_N_per_mm"], load)}  # fmt: skip
                entry["ratio"] = {
                    k: (entry["rod"][k] / entry["fe"][k] if entry["fe"].get(k) else None)
                    for k in entry["rod"]
                    if k not in ("strain", "stress_N_per_mm", "seconds")
                }
            results[key] = entry
            print(key, json.dumps({k: v for k, v in entry.items() if k in ("ratio",)}), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "rod_fe_crosscheck.json").write_text(json.dumps(results, indent=1))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 7.5), dpi=120)
    for ax, (key, e) in zip(axes.ravel(), results.items()):
        ax.plot(100 * np.array(e["rod"]["strain"]), e["rod"]["stress_N_per_mm"], "-", lw=2, label="rod model")
        if "fe" in e:
            ax.plot(100 * np.array(e["fe"]["strain"]), e["fe"]["stress_N_per_mm"], "o--", ms=4,
                    label="solid FE (CalculiX, C3D20R, friction 0)")  # fmt: skip
        ax.set_title(f"{key.replace('_', ' ')} ({e['pattern']}), as-built", fontsize=9)
        ax.set_xlabel("nominal strain (%)")
        ax.set_ylabel("stress (N/mm)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("periodic cells at small strain: rod model against the solid FE (E 1000 MPa, nu 0.35)", fontsize=10)
    fig.tight_layout()
    args.figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.figure)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

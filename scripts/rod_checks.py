"""Second checks of the rod model (issue 23): discretization, derivative of the energy, work balance.

* discretization: the jersey 1 x 1 cell (straight yarn) to 20 % with ``--refine`` K and 2 K
  (16 K and 32 K control points per stitch, each polygon interpolating the built curve): the
  stress at 20 %;
* derivative: the stress against the central difference of E* at three saved states;
* work: the trapezoidal work of the stress against the energy change on every stretch between snaps.

    python scripts/rod_checks.py --out docs/data/rod_checks.json [--loads strain-yy strain-xx]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import knitcad
from knitcad.rod.checks import derivative_check, work_balance
from knitcad.rod.stretch import StretchOptions, StretchStopped, refine_polygons, refinement_deviation, stretch


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("docs/data/rod_checks.json"))
    ap.add_argument("--loads", nargs="+", default=["strain-yy", "strain-xx"])
    ap.add_argument("--strain", type=float, default=0.2)
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--refine", type=int, default=2, help="the refinement checked against twice it (default 2)")
    args = ap.parse_args()
    fabric = knitcad.build("k", periodic=True).yarns
    fine = refine_polygons(fabric.polygons, 2)
    out: dict = {"refinement_deviation_mm": refinement_deviation(fabric.polygons, fine, 2), "loads": {}}
    base = args.refine
    for load in args.loads:
        entry: dict = {}
        runs = {}
        for refine in (base, 2 * base):
            t0 = time.perf_counter()
            opts = StretchOptions(load=load, strain=args.strain, steps=args.steps, refine=refine,
                                  save_at=(0.05, 0.1, 0.15))  # fmt: skip
            try:
                res = stretch(fabric, opts)
            except StretchStopped as exc:
                res = exc.result
            runs[refine] = res
            entry[f"refine_{refine}"] = {
                "control_points_per_stitch": 16 * refine,
                "stress_at_end_N_per_mm": float(res.stress[-1]),
                "strain_reached": float(res.strain[-1]),
                "stop_reason": res.stop_reason,
                "seconds": time.perf_counter() - t0,
                "rest_lattice": res.rest.lattice.tolist(),
                "snaps": list(res.snaps),
            }
            print(load, refine, entry[f"refine_{refine}"], flush=True)
        a, b = entry[f"refine_{base}"]["stress_at_end_N_per_mm"], entry[f"refine_{2 * base}"]["stress_at_end_N_per_mm"]
        entry["relative_change"] = abs(b - a) / abs(b)
        res = runs[base]
        entry["derivative"] = []
        for state in res.states[:3]:
            c = derivative_check(fabric, res, state)
            entry["derivative"].append(
                {
                    "strain": c.strain,
                    "stress": c.stress,
                    "finite_difference": c.finite_difference,
                    "relative_error": c.relative_error,
                }  # fmt: skip
            )
            print(load, "derivative", entry["derivative"][-1], flush=True)
        entry["work"] = [
            {
                "from": w.start,
                "to": w.end,
                "work_N_mm": w.work,
                "energy_change_N_mm": w.energy_change,
                "relative_error": w.relative_error,
            }  # fmt: skip
            for w in work_balance(res)
        ]
        print(load, "work", entry["work"], flush=True)
        out["loads"][load] = entry
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Speed of ``knitcad stretch``: the jersey 1 x 1 cell to 50 % (issue 23's target: under 60 s), fresh processes.

Each run is ``knitcad stretch k --periodic --load L --strain 0.5 --no-preview --out TMP`` in a
new process (the compiled kernels loaded from their cache; the cells from the cell cache),
timed from outside; ``uptime``'s load is noted beside each figure (the machine is shared).

    python scripts/bench_stretch.py --out docs/data/bench_stretch.json [--loads strain-xx strain-yy] [--refine 1 2]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def load_average() -> float:
    return float(os.getloadavg()[0])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("docs/data/bench_stretch.json"))
    ap.add_argument("--pattern", default="k")
    ap.add_argument("--strain", type=float, default=0.5)
    ap.add_argument("--loads", nargs="+", default=["strain-xx", "strain-yy"])
    ap.add_argument("--refine", nargs="+", type=int, default=[0], help="refinements (0: the default)")
    ap.add_argument(
        "--keep", type=Path, default=None, help="copy each run's curve.csv/png here as rod_<pattern>_<load>.*"
    )
    args = ap.parse_args()
    rows = []
    for refine in args.refine:
        for load in args.loads:
            with tempfile.TemporaryDirectory() as tmp:
                out = Path(tmp) / "run"
                cmd = [sys.executable, "-m", "knitcad", "stretch", args.pattern, "--periodic", "--load", load,
                       "--strain", str(args.strain), "--no-preview", "--out", str(out), "--quiet"]  # fmt: skip
                if refine:
                    cmd[-1:-1] = ["--refine", str(refine)]
                before = load_average()
                t0 = time.perf_counter()
                proc = subprocess.run(cmd, capture_output=True, text=True)
                wall = time.perf_counter() - t0
                after = load_average()
                rep = json.loads((out / "report.json").read_text()) if (out / "report.json").is_file() else {}
                if args.keep is not None:
                    args.keep.mkdir(parents=True, exist_ok=True)
                    stem = f"rod_{'jersey' if args.pattern == 'k' else args.pattern}_{load}_{args.strain:g}"
                    for name in ("curve.csv", "curve.png"):
                        if (out / name).is_file():
                            shutil.copy(out / name, args.keep / f"{stem}.{name.split('.')[1]}")
            row = {
                "command": " ".join(["knitcad", *cmd[3:]]),
                "exit_code": proc.returncode,
                "wall_s": wall,
                "stretch_s": rep.get("timings_s", {}),
                "strain_reached": rep.get("strain_reached"),
                "stop_reason": rep.get("stop_reason"),
                "states": len(rep.get("curve", [])),
                "load_average_before_after": [before, after],
            }
            rows.append(row)
            print(json.dumps(row), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Speed of ``knitcad stretch`` on fabrics with free edges: jersey N x N, tension-course, fresh processes.

Two measurements (each run ``knitcad stretch jersey:NxN --load tension-course --strain S --steps K
--no-preview --no-html --workers 1 --out TMP`` in a new process, timed from outside, ``uptime``'s
load beside each figure: the machine is shared):

* ``--target``: jersey 16 x 16 to 30 % with every default (issue target: under 30 min);
* ``--scaling``: the cost of one equilibrium per stitch, 4 x 4 to 16 x 16 (issue target: flat within
  2x): each size pulled to ``--scaling-strain`` in ``--scaling-steps`` steps; the stretch's time (the
  report's ``timings_s.stretch``, the build and the strain-0 equilibrium left out) over the Newton
  iterations of every state, over the stitches.

    python scripts/bench_stretch_edges.py --out docs/data/bench_stretch_edges.json --plot docs/figures/bench_stretch_edges.png \
        [--target] [--scaling --sizes 4 8 16]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def run(size: int, strain: float, steps: int | None) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        cmd = [sys.executable, "-m", "knitcad", "stretch", f"jersey:{size}x{size}", "--load", "tension-course",
               "--strain", str(strain), "--no-preview", "--no-html", "--workers", "1", "--force-size",
               "--out", str(out), "--quiet"]  # fmt: skip
        if steps is not None:
            cmd[-1:-1] = ["--steps", str(steps)]
        before = os.getloadavg()[0]
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        after = os.getloadavg()[0]
        rep = json.loads((out / "report.json").read_text()) if (out / "report.json").is_file() else {}
    curve = rep.get("curve", [])
    iterations = sum(int(s["iterations"]) for s in curve[1:])
    stretch_s = float(rep.get("timings_s", {}).get("stretch", float("nan")))
    return {
        "command": " ".join(["knitcad", *cmd[3:]]),
        "size": size,
        "stitches": size * size,
        "exit_code": proc.returncode,
        "stderr_tail": proc.stderr.strip().splitlines()[-1:] if proc.returncode else [],
        "wall_s": wall,
        "timings_s": rep.get("timings_s", {}),
        "strain_reached": rep.get("strain_reached"),
        "stop_reason": rep.get("stop_reason"),
        "states": len(curve),
        "newton_iterations": iterations,
        "s_per_iteration_per_stitch": stretch_s / iterations / (size * size) if iterations else None,
        "load_average_before_after": [before, after],
    }


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scal = [r for r in rows if r["kind"] == "scaling" and r["s_per_iteration_per_stitch"]]
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=110)
    ax.plot([r["stitches"] for r in scal], [1e3 * r["s_per_iteration_per_stitch"] for r in scal], "o-")
    for r in scal:
        ax.annotate(f"{r['size']} x {r['size']}", (r["stitches"], 1e3 * r["s_per_iteration_per_stitch"]), fontsize=8)
    ax.set_xscale("log")
    ax.set_ylim(bottom=0)
    ax.set_xlabel("stitches (jersey N x N, free edges)")
    ax.set_ylabel("stretch time per Newton iteration per stitch (ms)")
    ax.set_title("knitcad stretch --load tension-course: cost of an equilibrium per stitch\n(fresh processes; "
                 "shared 2-core machine, load in the JSON)", fontsize=9)  # fmt: skip
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("docs/data/bench_stretch_edges.json"))
    ap.add_argument("--plot", type=Path, default=None, help="the scaling figure (PNG)")
    ap.add_argument("--target", action="store_true", help="jersey 16 x 16 to 30 %% with the defaults")
    ap.add_argument("--scaling", action="store_true", help="the cost of an equilibrium per stitch")
    ap.add_argument("--sizes", nargs="+", type=int, default=[4, 8, 16])
    ap.add_argument("--scaling-strain", type=float, default=0.02)
    ap.add_argument("--scaling-steps", type=int, default=4)
    args = ap.parse_args()
    rows = json.loads(args.out.read_text()) if args.out.is_file() else []
    if args.scaling:
        rows = [r for r in rows if r.get("kind") != "scaling"]
        for size in args.sizes:
            row = {"kind": "scaling", **run(size, args.scaling_strain, args.scaling_steps)}
            rows.append(row)
            print(json.dumps(row), flush=True)
    if args.target:
        rows = [r for r in rows if r.get("kind") != "target"]
        row = {"kind": "target", **run(16, 0.3, None)}
        rows.append(row)
        print(json.dumps(row), flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=1))
    if args.plot is not None and any(r.get("kind") == "scaling" for r in rows):
        plot(rows, args.plot)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

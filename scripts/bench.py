#!/usr/bin/env python3
"""End-to-end benchmark: time and peak memory per stage, by fabric size, each size in a fresh process.

    python scripts/bench.py [--sizes 4 8 16 32 64] [--kinds jersey random] [--workers N]
                            [--paper-runs 3] [--periodic] [--json docs/data/bench.json]
                            [--plot docs/figures/bench.png]

Two measurements:

1. ``knitcad build`` on the built-in default (the paper's 4 x 4, all five
   files, check on, cells cached): the wall time of the whole process, from
   launch to exit, median of ``--paper-runs``.
2. For square jersey and random knit/purl patterns of N stitches a side: the
   API's stages in a fresh process -- start-up (interpreter, imports, kernels
   loaded), cells (from the cache), relaxation, centreline checks, solids,
   interference check, STEP, IGES -- the process's wall time from launch to
   exit, its peak resident memory and that of the whole process tree with
   its workers (sampled from /proc every 50 ms), the files' sizes, and the
   per-stitch cost: (process wall time - null process) / stitches, where the
   null process is the same child doing only its start-up and exit.

With ``--periodic`` the patterns are repeats of periodic cells (``build(...,
periodic=True)``): solids are the cell's pieces (the box chosen, the tubes
split, the cut faces paired), interference the 3 x 3 tiling's check, and
the preview (the tiling) is timed too; the per-stitch costs of
``knitcad.sizing.PERIODIC_COSTS`` come from here.

Prints a markdown table; writes ``--json`` (every row) and ``--plot``
(log-log: per-stitch cost and total time against stitches). The defaults are
the docs' files: ``docs/data/bench.json`` and ``docs/figures/bench.png``, or
``bench_periodic.*`` with ``--periodic``.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STAGES = (
    "startup",
    "cells",
    "relax",
    "geometry_checks",
    "box",
    "solids",
    "interference",
    "export_step",
    "export_iges",
    "preview",
)


def pattern_for(kind: str, n: int, seed: int = 1) -> str:
    """The benchmark pattern of ``kind`` ('jersey' or 'random'), n x n."""
    if kind == "jersey":
        return f"jersey:{n}x{n}"
    from knitcad.knit.pattern import random_pattern

    return random_pattern(n, n, seed=seed + n).to_string()


def child(kind: str, n: int, workers: int | None, periodic: bool = False) -> dict:
    """One fabric (a periodic cell's repeat if ``periodic``), in this (fresh) process: stages, memory, sizes.

    n = 0: start-up only.
    """
    import resource

    t0 = time.perf_counter()
    import knitcad
    from knitcad import parallel
    from knitcad.cad import _occ  # noqa: F401  (load the CAD kernel inside start-up)

    # Every library a build imports on first use, so that start-up (and the
    # null process) holds the one-time costs and the rest grows with stitches.
    for name in ("scipy.interpolate", "scipy.optimize", "scipy.sparse", "scipy.spatial"):
        importlib.import_module(name)
    from knitcad.solve.kernels import warm_up

    warm_up()
    row: dict = {"kind": kind, "n": n, "stitches": n * n, "periodic": periodic}
    row["t_startup"] = time.perf_counter() - t0
    if n == 0:
        row["mem_main_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        return row
    pool = parallel.executor(workers)
    row["workers"] = getattr(pool, "workers", 1)
    try:
        with pool, tempfile.TemporaryDirectory() as tmp:
            f = knitcad.build(pattern_for(kind, n), executor=pool, force_size=True, periodic=periodic)
            solids = f.solids
            rep = f.interference()
            row["passed"] = rep.passed
            step = f.write_step(Path(tmp) / "f.step")
            iges = f.write_iges(Path(tmp) / "f.iges")
            if periodic:  # the tiled preview is a stage of the cell's job (sizing counts it)
                f.write_preview(Path(tmp) / "preview.png")
            row["step_mb"] = step.stat().st_size / 1e6
            row["iges_mb"] = iges.stat().st_size / 1e6
            row["spans"] = sum(s.tube.spans for s in solids if s.tube is not None)
            row["segments"] = sum(len(s.tube.patches) for s in solids if s.tube is not None)
            row["near_pairs"] = len(rep.pairs)
            row["booleans"] = rep.booleans
            row["min_gap"] = rep.min_gap
            row["max_volume_error"] = max(abs(s.volume_error) for s in solids)
            row["min_curvature_radius"] = min(c.min_curvature_radius for c in rep.courses)
            row["pool_started"] = bool(getattr(pool, "started", False))
        row.update({f"t_{k}": v for k, v in f.timings.items()})
    except knitcad.KnitcadError as exc:
        row["error"] = f"{type(exc).__name__}: {exc}"
    row["mem_main_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return row


def _tree_rss_mb(root: int) -> float:
    """Resident memory of ``root`` and all its descendants now, in MB (Linux /proc)."""
    parent: dict[int, int] = {}
    rss: dict[int, float] = {}
    page = os.sysconf("SC_PAGE_SIZE") / 2**20
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            stat = Path(f"/proc/{entry}/stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        parent[int(entry)] = int(fields[1])
        rss[int(entry)] = int(fields[21]) * page
    tree, frontier = {root}, [root]
    while frontier:
        kids = [p for p, pp in parent.items() if pp in frontier and p not in tree]
        tree.update(kids)
        frontier = kids
    return sum(rss.get(p, 0.0) for p in tree)


def run_child(kind: str, n: int, workers: int | None, periodic: bool = False) -> dict:
    """Run :func:`child` in a fresh interpreter; add its wall time and the tree's peak memory."""
    cmd = [sys.executable, __file__, "--child", kind, str(n)]
    if workers is not None:
        cmd += ["--workers", str(workers)]
    if periodic:
        cmd += ["--periodic"]
    t0 = time.perf_counter()
    with tempfile.TemporaryFile("w+") as out, tempfile.TemporaryFile("w+") as err:
        proc = subprocess.Popen(cmd, stdout=out, stderr=err, text=True)
        peak = 0.0
        while proc.poll() is None:
            peak = max(peak, _tree_rss_mb(proc.pid))
            time.sleep(0.05)
        wall = time.perf_counter() - t0
        out.seek(0)
        err.seek(0)
        stdout, stderr = out.read(), err.read()
    lines = [ln for ln in stdout.splitlines() if ln.startswith("BENCH ")]
    if proc.returncode != 0 or not lines:
        return {"kind": kind, "n": n, "stitches": n * n, "error": (stderr or stdout)[-400:], "t_process": wall}
    row = json.loads(lines[-1][6:])
    row["t_process"] = wall
    row["mem_tree_mb"] = max(peak, row["mem_main_mb"])
    return row


def paper_build(runs: int) -> dict:
    """``python -m knitcad build`` on the default, whole-process wall time (cells cached by a first run)."""
    times = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(runs + 1):
            out = Path(tmp) / f"o{k}"
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "knitcad", "build", "--out", str(out), "--quiet"], check=True)
            if k:  # the first run fills the cell cache
                times.append(time.perf_counter() - t0)
        report = json.loads((Path(tmp) / f"o{runs}" / "report.json").read_text())
    return {"median": statistics.median(times), "all": times, "timings": report["timings_seconds"]}


def stages_timed(rows: list[dict]) -> list[str]:
    """The stages of :data:`STAGES` that some row timed (a free fabric has no box and no preview here)."""
    return [s for s in STAGES if any("t_" + s in r for r in rows)]


def table(rows: list[dict]) -> str:
    stages = stages_timed(rows)
    head = [
        "kind",
        "N",
        "stitches",
        *stages,
        "process",
        "per stitch",
        "peak MB (main / with workers)",
        "STEP MB",
        "IGES MB",
    ]
    out = ["| " + " | ".join(h.replace("_", " ") for h in head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        if "error" in r:
            out.append(f"| {r['kind']} | {r['n']} | {r['stitches']} | failed: {r['error'][:200]} |")
            continue
        cells = [f"{r.get('t_' + s, float('nan')):.2f}" for s in stages]
        mem = f"{r['mem_main_mb']:.0f} / {r['mem_tree_mb']:.0f}"
        out.append(
            f"| {r['kind']} | {r['n']} | {r['stitches']} | " + " | ".join(cells) + f" | {r['t_process']:.1f} | "
            f"{1e3 * r['per_stitch']:.1f} ms | {mem} | {r['step_mb']:.1f} | {r['iges_mb']:.1f} |"
        )
    return "\n".join(out)


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.5))
    for kind, marker in (("jersey", "o"), ("random", "s")):
        rs = [r for r in rows if r["kind"] == kind and "error" not in r]
        if not rs:
            continue
        x = [r["stitches"] for r in rs]
        ax1.loglog(x, [r["t_process"] for r in rs], marker + "-", label=f"{kind}: whole process")
        for stage in (s for s in stages_timed(rs) if s not in ("startup", "cells", "geometry_checks")):
            ax1.loglog(x, [r.get("t_" + stage, float("nan")) for r in rs], marker + ":", lw=1, ms=3,
                       label=f"{kind}: {stage.replace('_', ' ')}")  # fmt: skip
        ax2.semilogx(x, [1e3 * r["per_stitch"] for r in rs], marker + "-", label=kind)
    ax1.set(xlabel="stitches", ylabel="seconds", title="time against fabric size (log-log)")
    ax1.grid(True, which="both", alpha=0.3)
    ax1.legend(fontsize=6, ncol=2)
    ax2.set(xlabel="stitches", ylabel="ms per stitch", title="(process time - null process) / stitches")
    ax2.set_ylim(bottom=0)
    ax2.grid(True, which="both", alpha=0.3)
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[4, 8, 16, 32, 64])
    ap.add_argument("--kinds", nargs="*", default=["jersey", "random"])
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: all CPUs, as the CLI)")
    ap.add_argument("--paper-runs", type=int, default=3, help="runs of `knitcad build` on the default (0: skip)")
    ap.add_argument("--json", default=None, help="every row (default docs/data/bench[_periodic].json)")
    ap.add_argument("--plot", default=None, help="the PNG plot (default docs/figures/bench[_periodic].png)")
    ap.add_argument("--periodic", action="store_true", help="periodic cells of N x N repeats (see above)")
    ap.add_argument("--child", nargs=2, metavar=("KIND", "N"), help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.child:
        print("BENCH " + json.dumps(child(a.child[0], int(a.child[1]), a.workers, a.periodic)), flush=True)
        return 0
    result: dict = {"machine": {"cpus": os.cpu_count(), "load_before": os.getloadavg()}, "rows": []}
    if a.paper_runs:
        result["paper_build"] = paper_build(a.paper_runs)
        pb = result["paper_build"]
        print(f"knitcad build (paper 4 x 4, cells cached): median {pb['median']:.2f} s of {pb['all']}", flush=True)
    null = statistics.median(run_child("jersey", 0, a.workers)["t_process"] for _ in range(3))
    result["null_process_seconds"] = null
    print(f"null process (start-up and exit): {null:.2f} s", flush=True)
    for kind in a.kinds:
        for n in a.sizes:
            row = run_child(kind, n, a.workers, a.periodic)
            if "error" not in row:
                row["per_stitch"] = (row["t_process"] - null) / row["stitches"]
            result["rows"].append(row)
            print(json.dumps({k: (round(v, 4) if isinstance(v, float) else v) for k, v in row.items()}), flush=True)
    result["machine"]["load_after"] = os.getloadavg()
    stem = "bench_periodic" if a.periodic else "bench"
    json_path = Path(a.json or f"docs/data/{stem}.json")
    plot_path = Path(a.plot or f"docs/figures/{stem}.png")
    for path in (json_path, plot_path):
        path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(result, indent=1))
    plot(result["rows"], plot_path)
    print()
    print(table(result["rows"]))
    return 1 if any("error" in r for r in result["rows"]) else 0


if __name__ == "__main__":
    sys.exit(main())

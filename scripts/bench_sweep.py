#!/usr/bin/env python3
"""Benchmark: a 36-case study on a LocalCluster of 1 and 2 workers, against the same cases in one process.

The study: jersey, 1x1 rib, seed and the paper's pattern (4 x 4 each) x
W = 21.2 (-25 %, 0, +25 %) x R = 0.6, 0.75, 0.9 (C = 12.8); each case writes
yarns.json and a checked fabric.step (no preview). The cells of the nine
parameter sets are optimized once before the timed runs (a shared cell
cache), so every run does the same work:

- serial: one fresh Python process running every case in turn, through the
  same ``run_case`` the workers run (wall time from its start to its end,
  imports included);
- LocalCluster of 1 and of 2 worker processes: ``run_study`` wall time,
  starting the cluster and the workers' imports included.

From the serial per-case times (``seconds_total`` of results.csv) it also
schedules the cases on N workers (longest first, each to the least loaded
worker) plus the measured start-up of a cluster run: what a cluster of N
one-core machines would give by the same measure. Writes JSON and a PNG;
prints the table and the load average before and after.

    python scripts/bench_sweep.py [--json docs/data/bench_sweep.json] [--plot docs/figures/bench_sweep.png] [--workers 1 2]
"""

from __future__ import annotations

import argparse
import heapq
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import uuid
from pathlib import Path

import knitcad
from knitcad.studies.driver import run_study
from knitcad.studies.study import load_study

W0 = 21.2
STUDY = {
    "course-spacing": 12.8,
    "grid": {
        "pattern": ["jersey:4x4", "rib1x1:4x4", "seed:4x4", "paper"],
        "wale-spacing": [round(W0 * 0.75, 4), W0, round(W0 * 1.25, 4)],
        "yarn-radius": [0.6, 0.75, 0.9],
    },
    "outputs": {"formats": ["json", "step"], "check": True, "preview": False},
}
#: Cluster sizes of the projection.
PROJECTED = (1, 2, 4, 8, 16, 36)
#: The columns of results.csv kept in the JSON.
ROW_COLUMNS = (
    "case",
    "pattern",
    "wale_spacing",
    "yarn_radius",
    "status",
    "loop_length",
    "seconds_total",
    "worker",
    "error",
)


def lpt_makespan(times: list[float], workers: int) -> float:
    """Longest-processing-time-first schedule of ``times`` on ``workers``: the finish of the last."""
    loads = [0.0] * workers
    heapq.heapify(loads)
    for t in sorted(times, reverse=True):
        heapq.heappush(loads, heapq.heappop(loads) + t)
    return max(loads)


def stats(times: list[float]) -> dict[str, float]:
    return {"sum": sum(times), "mean": sum(times) / len(times), "min": min(times), "max": max(times)}


def serial_child(study_json: str, out: Path) -> None:
    """The serial run, in its own process: every case in turn; rows to ``out/rows.json``."""
    from knitcad.studies.case import CaseTask, run_case
    from knitcad.studies.case_id import case_id, case_key

    study = load_study(json.loads(study_json))
    token = uuid.uuid4().hex
    rows = []
    for c in study.cases:
        o = study.outputs
        task = CaseTask(c, o, case_id(c, o), case_key(c, o), str(out / "cases"), token)
        rows.append(run_case(task).row)
    (out / "rows.json").write_text(json.dumps(rows, default=str))


def serial(out: Path) -> tuple[float, list[dict]]:
    out.mkdir(parents=True)
    t0 = time.perf_counter()
    # This script again, in a fresh process (knitcad from the installed package, nothing put on sys.path).
    subprocess.run([sys.executable, __file__, "--serial-child", json.dumps(STUDY), str(out)], check=True)
    wall = time.perf_counter() - t0
    return wall, json.loads((out / "rows.json").read_text())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default="docs/data/bench_sweep.json")
    ap.add_argument("--plot", default="docs/figures/bench_sweep.png")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--patterns", nargs="+", default=STUDY["grid"]["pattern"], help="(a quicker check: fewer patterns)")
    a = ap.parse_args()
    STUDY["grid"]["pattern"] = a.patterns
    study = load_study(STUDY)
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as d:
        root = Path(d)
        os.environ["KNITCAD_CACHE"] = str(root / "cache")  # the serial process and the workers inherit it
        t0 = time.perf_counter()
        for params in dict.fromkeys(c.params for c in study.cases):  # each set's cells once, before the clock
            knitcad.load_or_optimize_unit_cells(params)
        cells = time.perf_counter() - t0
        print(f"cells of {len({c.params for c in study.cases})} parameter sets: {cells:.1f} s", flush=True)
        runs = {}
        wall, rows = serial(root / "serial")
        runs["serial"] = {"wall": wall, "rows": rows}
        print(f"serial: {wall:.1f} s", flush=True)
        for n in a.workers:
            t0 = time.perf_counter()
            table = run_study(study, out=root / f"cluster{n}", workers=n).table
            runs[f"cluster{n}"] = {"wall": time.perf_counter() - t0, "rows": table.to_dict("records")}
            print(f"LocalCluster {n}: {runs[f'cluster{n}']['wall']:.1f} s", flush=True)
    load_after = os.getloadavg()
    per_case = [float(r["seconds_total"]) for r in runs["serial"]["rows"]]
    failed = [
        {"case": r["case"], "pattern": r["pattern"], "W": r["wale_spacing"], "R": r["yarn_radius"], "error": r["error"]}
        for r in runs["serial"]["rows"]
        if r["status"] != "ok"
    ]
    # Start-up of a run: its wall time beyond the LPT schedule of its own per-case times.
    overhead = {}
    for k, v in runs.items():
        n = 1 if k == "serial" else int(k.removeprefix("cluster"))
        overhead[k] = v["wall"] - lpt_makespan([float(r["seconds_total"]) for r in v["rows"]], n)
    fixed = min(overhead[k] for k in runs if k != "serial")
    projected = {n: lpt_makespan(per_case, n) + fixed for n in PROJECTED}
    serial_wall = runs["serial"]["wall"]
    summary = {
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "knitcad": knitcad.__version__,
            "load_average_before": load_before,
            "load_average_after": load_after,
        },
        "study": STUDY,
        "cases": len(study.cases),
        "failed": failed,
        "cells_seconds": cells,
        "wall_seconds": {k: v["wall"] for k, v in runs.items()},
        "speedup_vs_serial": {k: serial_wall / v["wall"] for k, v in runs.items()},
        "per_case_seconds": {k: stats([float(r["seconds_total"]) for r in v["rows"]]) for k, v in runs.items()},
        "startup_seconds": overhead,
        "projected_wall_seconds": projected,
        "projected_speedup": {n: serial_wall / t for n, t in projected.items()},
        "rows": {k: [{c: r.get(c) for c in ROW_COLUMNS} for r in v["rows"]] for k, v in runs.items()},
    }
    Path(a.json).write_text(json.dumps(summary, indent=1, default=str) + "\n")
    print(f"{'run':<12}{'wall s':>9}{'x serial':>10}{'sum of cases s':>16}{'start-up s':>12}")
    for k, v in runs.items():
        pc = summary["per_case_seconds"][k]
        print(f"{k:<12}{v['wall']:>9.1f}{serial_wall / v['wall']:>10.2f}{pc['sum']:>16.1f}{overhead[k]:>12.1f}")
    pc = summary["per_case_seconds"]["serial"]
    print(f"per case (serial): mean {pc['mean']:.2f} s, min {pc['min']:.2f} s, max {pc['max']:.2f} s")
    for n, t in projected.items():
        print(f"  N = {n:>2} workers (projected): {t:7.1f} s, {serial_wall / t:5.2f} x serial")
    print(f"failed cases: {len(failed)}; load average before {load_before}, after {load_after}")
    plot(summary, Path(a.plot))
    return 0


def plot(summary: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    measured = summary["wall_seconds"]
    proj = summary["projected_wall_seconds"]
    labels = ["serial\n(1 process)"] + [
        f"LocalCluster\n{k.removeprefix('cluster')} worker(s)" for k in measured if k != "serial"
    ]
    labels += [f"N = {n}\n(projected)" for n in proj]
    values = list(measured.values()) + list(proj.values())
    colors = ["tab:blue"] * len(measured) + ["tab:gray"] * len(proj)
    bars = ax.bar(range(len(values)), values, color=colors)
    for b, v in zip(bars, values):
        ax.annotate(f"{v:.0f}", (b.get_x() + b.get_width() / 2, v), ha="center", va="bottom", fontsize=8)
    ax.set_xticks(range(len(labels)), labels, fontsize=7)
    ax.set_ylabel(f"wall time of the {summary['cases']}-case study (s)")
    ax.set_xlabel("measured on this machine (blue); N one-core workers, from the per-case times (grey)")
    la = summary["machine"]["load_average_before"]
    ax.set_title(
        f"knitcad sweep: {summary['cases']} cases (JSON + checked STEP), {summary['machine']['cpus']}-core VM, "
        f"load average {la[0]:.1f} at the start",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--serial-child"]:
        serial_child(sys.argv[2], Path(sys.argv[3]))
        raise SystemExit(0)
    raise SystemExit(main())

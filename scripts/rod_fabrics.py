"""The docs' figures and tables of the rod model from ``knitcad stretch`` run folders (docs/mechanics.md).

Each figure is drawn from the runs' own ``report.json`` (their curve and summary, no re-computation):

* ``four``: jersey, garter, 1 x 1 rib and seed periodic cells (``--reference straight``), strain-xx and
  strain-yy: ``rod_four_fabrics_stress.png`` (the eight curves), ``rod_four_fabrics_lateral.png`` (their
  lateral strains), ``rod_four_fabrics.json`` (each run's summary, rest state and stop);
* ``rest``: the rest states (``--load free`` runs): ``rod_rest_states.json``;
* ``edges``: a fabric with free edges against the periodic cell at the same reference:
  ``rod_jersey_8x8_edges.png`` and ``rod_jersey_8x8_edges.json``.

    python scripts/rod_fabrics.py four --runs RUNS --figures docs/figures --data docs/data
    python scripts/rod_fabrics.py rest --runs RUNS --data docs/data
    python scripts/rod_fabrics.py edges --runs RUNS --figures docs/figures --data docs/data

``RUNS`` holds ``four_<name>_<load>/`` (``knitcad stretch PATTERN --periodic --load L --strain 0.5
--no-preview --no-html``), ``free_<name>/`` (``--load free``), ``j8_tension-course/``,
``j8_tension-wale/`` (``knitcad stretch jersey:8x8 --load L --strain 0.3``) and
``cell_asbuilt_<load>/`` (``knitcad stretch k --periodic --load L --strain 0.3 --reference as-built``);
``<name>`` is the pattern with ``;`` as ``_``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

FABRICS = {"k": "jersey", "k;p": "garter", "kp": "1x1 rib", "kp;pk": "seed"}
COLOURS = {"k": "tab:blue", "k;p": "tab:orange", "kp": "tab:green", "kp;pk": "tab:red"}


def _name(pattern: str) -> str:
    return pattern.replace(";", "_")


def _report(folder: Path) -> dict | None:
    path = folder / "report.json"
    return json.loads(path.read_text()) if path.is_file() else None


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def four(runs: Path, figures: Path, data: Path) -> None:
    plt = _plt()
    table = []
    fig, ax = plt.subplots(figsize=(7.2, 5.0), dpi=110)
    fig2, ax2 = plt.subplots(figsize=(7.2, 5.0), dpi=110)
    for pattern, label in FABRICS.items():
        for load, ls in (("strain-xx", "-"), ("strain-yy", "--")):
            rep = _report(runs / f"four_{_name(pattern)}_{load}")
            if rep is None:
                continue
            curve = rep["curve"]
            eps = [100 * s["strain"] for s in curve]
            lateral = "yy" if load == "strain-xx" else "xx"
            what = f"{label}, {load}"
            ax.plot(eps, [s["stress_N_per_mm"] for s in curve], ls, color=COLOURS[pattern], label=what)
            ax2.plot(eps, [100 * s["free_strains"][lateral] for s in curve], ls, color=COLOURS[pattern],
                     label=f"{what} (strain {lateral})")  # fmt: skip
            table.append({"pattern": pattern, "fabric": label, "load": load, **rep["summary"],
                          "states": len(curve), "snaps": rep["snaps"],
                          "largest_residual_N": max(s["residual_N"] for s in curve),
                          "largest_compression_R": max(s["max_compression_R"] for s in curve),
                          "seconds": rep["timings_s"], "rest": rep["rest"]})  # fmt: skip
    ax.set_xlabel("nominal strain (%)")
    ax.set_ylabel("stress N (N/mm, per unit width)")
    ax.set_title("Rod model, periodic cells, naturally straight yarn (E 1000 MPa, R 0.75 mm, frictionless)\n"
                 "solid: strain-xx (along the courses), dashed: strain-yy (along the wales)", fontsize=8)  # fmt: skip
    ax.set_yscale("log")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax2.set_xlabel("nominal strain (%)")
    ax2.set_ylabel("lateral (free) strain (%)")
    ax2.set_title("Lateral strains of the same runs (the free normal strain across the pull)", fontsize=8)
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=7)
    for f, name in ((fig, "rod_four_fabrics_stress.png"), (fig2, "rod_four_fabrics_lateral.png")):
        f.tight_layout()
        f.savefig(figures / name)
        plt.close(f)
    (data / "rod_four_fabrics.json").write_text(json.dumps(table, indent=1))


def rest(runs: Path, data: Path) -> None:
    rows = []
    for pattern, label in FABRICS.items():
        rep = _report(runs / f"free_{_name(pattern)}")
        if rep is None:
            continue
        rows.append({"pattern": pattern, "fabric": label, "stop_reason": rep["stop_reason"],
                     "residual_N": rep["curve"][0]["residual_N"], "tolerance_N": rep["curve"][0]["tolerance_N"],
                     "seconds": rep["timings_s"], **rep["rest"]})  # fmt: skip
    (data / "rod_rest_states.json").write_text(json.dumps(rows, indent=1))


def edges(runs: Path, figures: Path, data: Path) -> None:
    plt = _plt()
    fig, (ax, ax2, ax3) = plt.subplots(3, 1, figsize=(6.4, 8.6), dpi=110, sharex=True, height_ratios=[3, 2, 2])
    out = []
    for load, cell_load, colour in (
        ("tension-course", "strain-xx", "tab:blue"),
        ("tension-wale", "strain-yy", "tab:red"),
    ):
        rep = _report(runs / f"j8_{load}")
        cell = _report(runs / f"cell_asbuilt_{cell_load}")
        lateral = "yy" if load == "tension-course" else "xx"
        where = "mid-width" if lateral == "yy" else "mid-height"
        if rep is not None:
            c = rep["curve"]
            eps = [100 * s["strain"] for s in c]
            ax.plot(eps, [s["stress_N_per_mm"] for s in c], "-", color=colour, label=f"8 x 8, free edges, {load}")
            ax2.plot(eps, [100 * s["free_strains"][lateral] for s in c], "-", color=colour,
                     label=f"8 x 8 {load}: strain {lateral} at {where}")  # fmt: skip
            ax3.plot(eps, [s["curl_mm"] for s in c], "-", color=colour, label=f"8 x 8 {load}: edge lift (curl)")
            ax3.plot(eps, [s["z_range_mm"] for s in c], ":", color=colour, label=f"8 x 8 {load}: Z extent")
            out.append({"run": f"jersey 8 x 8 {load}", **rep["summary"], "states": len(c),
                        "largest_residual_N": max(s["residual_N"] for s in c),
                        "grip_balance_N": max(abs(s["force_N"] + s["fixed_grip_N"]) for s in c),
                        "curl_mm_end": c[-1]["curl_mm"], "z_range_mm_end": c[-1]["z_range_mm"],
                        "z_range_mm_start": c[0]["z_range_mm"], "seconds": rep["timings_s"]})  # fmt: skip
        if cell is not None:
            c = cell["curve"]
            eps = [100 * s["strain"] for s in c]
            ax.plot(eps, [s["stress_N_per_mm"] for s in c], "--", color=colour, label=f"periodic cell, {cell_load}")
            ax2.plot(eps, [100 * s["free_strains"][lateral] for s in c], "--", color=colour,
                     label=f"periodic cell {cell_load}: free strain {lateral}")  # fmt: skip
            out.append({"run": f"jersey cell {cell_load} as-built", **cell["summary"], "states": len(c),
                        "largest_residual_N": max(s["residual_N"] for s in c), "seconds": cell["timings_s"]})  # fmt: skip
    ax.set_ylabel("stress (N/mm per unit width)")
    ax.set_yscale("log")
    ax.set_title("Jersey, reference as-built (E 1000 MPa, R 0.75 mm, frictionless): 8 x 8 with free edges\n"
                 "between the FE deck's grips (solid) against the periodic cell (dashed)", fontsize=8)  # fmt: skip
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax2.set_ylabel("lateral strain (%)")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=7)
    ax3.set_ylabel("mm")
    ax3.set_xlabel("nominal strain (%)")
    ax3.grid(True, alpha=0.3)
    ax3.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figures / "rod_jersey_8x8_edges.png")
    plt.close(fig)
    (data / "rod_jersey_8x8_edges.json").write_text(json.dumps(out, indent=1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["four", "rest", "edges"])
    ap.add_argument("--runs", type=Path, required=True)
    ap.add_argument("--figures", type=Path, default=Path("docs/figures"))
    ap.add_argument("--data", type=Path, default=Path("docs/data"))
    args = ap.parse_args()
    if args.what == "four":
        four(args.runs, args.figures, args.data)
    elif args.what == "rest":
        rest(args.runs, args.data)
    else:
        edges(args.runs, args.figures, args.data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

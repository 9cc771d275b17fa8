"""The docs' figures and tables of the rod model from ``knitcad stretch`` run folders (docs/mechanics.md).

Each figure is drawn from the runs' own ``report.json`` (their curve and summary, no re-computation):

* ``four``: jersey, garter, 1 x 1 rib and seed periodic cells, strain-xx and strain-yy, with the as-built
  reference (``asb_<name>_<load>/``) and the straight yarn (``four_<name>_<load>/``):
  ``rod_four_fabrics_stress.png`` (the curves), ``rod_four_fabrics_lateral.png`` (their lateral strains),
  ``rod_four_fabrics.json`` (each run's summary, rest state and stop);
* ``rest``: the rest states (``--load free`` runs): ``rod_rest_states.json``;
* ``pairs``: each fabric's built cell above its rest state: ``rod_rest_<name>.png``;
* ``edges``: a fabric with free edges against the periodic cell at the same reference:
  ``rod_jersey_8x8_edges.png`` and ``rod_jersey_8x8_edges.json``.

    python scripts/rod_fabrics.py four --runs RUNS --figures docs/figures --data docs/data
    python scripts/rod_fabrics.py rest --runs RUNS --data docs/data
    python scripts/rod_fabrics.py edges --runs RUNS --figures docs/figures --data docs/data

``RUNS`` holds ``four_<name>_<load>/`` (``knitcad stretch PATTERN --periodic --load L --strain 0.5
--no-preview --no-html``), ``asb_<name>_<load>/`` (the same with ``--reference as-built``), ``free_<name>/`` (``--load free``), ``j8_tension-course/``,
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


def summary(curve: list[dict], load: str) -> dict:
    """The summary of :func:`knitcad.rod.outputs.curve_summary` from a report's curve (for reports made before it)."""
    import numpy as np

    eps = np.array([s["strain"] for s in curve])
    N = np.array([s["stress_N_per_mm"] for s in curve])
    lateral = "yy" if load in ("strain-xx", "tension-course") else "xx"
    lat = np.array([s["free_strains"][lateral] for s in curve])
    out = {"initial_modulus_N_per_mm": float(N[1] / eps[1])}
    for p in (10, 30, 50):
        out[f"stress_{p}_N_per_mm"] = float(np.interp(p / 100, eps, N)) if eps[-1] >= p / 100 - 1e-9 else None
    out["lateral_ratio_10"] = float(-np.interp(0.1, eps, lat) / 0.1)
    out["strain_reached"] = float(eps[-1])
    return out


def work_error(curve: list[dict], snaps: list[float], area: float) -> float | None:
    """Largest |W - dE| / |dE| over the stretches between snaps: W = area int N d(eps) (trapezoid), dE = E*(b) - E*(a).

    The energy balance of :func:`knitcad.rod.checks.work_balance`, from a report's curve.
    """
    import numpy as np

    eps = np.array([s["strain"] for s in curve])
    N = np.array([s["stress_N_per_mm"] for s in curve])
    E = np.array([s["energy_N_mm"] for s in curve])
    cuts = [0, *[int(np.searchsorted(eps, x)) for x in snaps], eps.size]
    worst = None
    for a, b in zip(cuts[:-1], cuts[1:]):
        hi = b - 1
        if hi - a < 1:
            continue
        dE = float(E[hi] - E[a])
        W = area * float(np.trapezoid(N[a : hi + 1], eps[a : hi + 1]))
        err = abs(W - dE) / max(abs(dE), 1e-300)
        worst = err if worst is None else max(worst, err)
    return worst


def _area(rep: dict) -> float:
    rest = rep["rest"]
    if "periods_mm" in rest:
        return float(rest["periods_mm"]["x"] * rest["periods_mm"]["y"])
    return float(rest["gauge_length_mm"] * rest["width_mm"])


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


#: The two sets of runs: folder prefix -> the reference they were run with.
SETS = {"asb": "as-built", "four": "straight"}


def four(runs: Path, figures: Path, data: Path) -> None:
    """Two panels a figure: the as-built reference (``asb_*``), the straight yarn (``four_*``)."""
    plt = _plt()
    table = []
    fig, axes = plt.subplots(1, 2, figsize=(12.8, 5.0), dpi=100)
    fig2, axes2 = plt.subplots(1, 2, figsize=(12.8, 5.0), dpi=100)
    for (prefix, reference), ax, ax2 in zip(SETS.items(), axes, axes2):
        for pattern, label in FABRICS.items():
            for load, ls in (("strain-xx", "-"), ("strain-yy", "--")):
                rep = _report(runs / f"{prefix}_{_name(pattern)}_{load}")
                if rep is None:
                    continue
                curve = rep["curve"]
                row = {"pattern": pattern, "fabric": label, "load": load, "reference": reference,
                       "status": rep["status"], **rep["summary"], "states": len(curve), "snaps": rep["snaps"],
                       "seconds": rep["timings_s"], "rest": rep.get("rest")}  # fmt: skip
                if curve:
                    row["work_balance_error"] = work_error(curve, rep["snaps"], _area(rep))
                    row["largest_residual_N"] = max(s["residual_N"] for s in curve)
                    row["largest_compression_R"] = max(s["max_compression_R"] for s in curve)
                table.append(row)
                if len(curve) < 2:
                    continue
                eps = [100 * s["strain"] for s in curve]
                lateral = "yy" if load == "strain-xx" else "xx"
                what = f"{label}, {load}"
                ax.plot(eps, [s["stress_N_per_mm"] for s in curve], ls, color=COLOURS[pattern], label=what)
                ax2.plot(eps, [100 * s["free_strains"][lateral] for s in curve], ls, color=COLOURS[pattern],
                         label=f"{what} (strain {lateral})")  # fmt: skip
        ax.set_title(f"reference {reference}: solid strain-xx (along the courses), dashed strain-yy", fontsize=9)
        ax.set_xlabel("nominal strain (%)")
        ax.set_ylabel("stress N (N/mm, per unit width)")
        ax.set_yscale("symlog", linthresh=1e-4)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        ax2.set_title(f"reference {reference}: the free normal strain across the pull", fontsize=9)
        ax2.set_xlabel("nominal strain (%)")
        ax2.set_ylabel("lateral strain (%)")
        ax2.grid(True, alpha=0.3)
        ax2.legend(fontsize=7)
    fig.suptitle("Rod model, periodic cells of the paper's geometry (E 1000 MPa, R 0.75 mm, frictionless)", fontsize=10)
    fig2.suptitle("Lateral strains of the same runs", fontsize=10)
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
        first = rep["curve"][0] if rep["curve"] else {}  # a run that stopped in the relaxation has none
        rows.append({"pattern": pattern, "fabric": label, "status": rep["status"], "stop_reason": rep["stop_reason"],
                     "residual_N": first.get("residual_N"), "tolerance_N": first.get("tolerance_N"),
                     "seconds": rep["timings_s"], **(rep["rest"] if first else {})})  # fmt: skip
    (data / "rod_rest_states.json").write_text(json.dumps(rows, indent=1))


def saved_curls(run: Path, load: str) -> list[dict]:
    """The curl (:func:`knitcad.rod.edges.curl`) of every saved state of a jersey 8 x 8 run, against the built fabric.

    Recomputed from the states' yarns.json with the built fabric's lifts (runs made before the measure was
    taken per edge have a curl column that switches edges).
    """
    import numpy as np

    import knitcad
    from knitcad.rod.edges import curl, edge_lifts, grips
    from knitcad.rod.loads import grip_load

    fab = knitcad.build("jersey:8x8").yarns
    polys = list(fab.polygons)
    g = grips(grip_load(load), polys, 8, fab.params.wale_spacing, fab.params.course_spacing)
    z0 = np.concatenate([p.reshape(-1) for p in polys])
    lifts0 = edge_lifts(z0, g)
    out = []
    for path in sorted(run.glob("yarns*.json")):
        doc = json.loads(path.read_text())
        z = np.concatenate([np.array(c["catmull_rom_points"]).reshape(-1) for c in doc["courses"]])
        lifts = edge_lifts(z, g) - lifts0
        out.append({"strain": doc["rod"]["strain"], "curl_mm": curl(z, g, lifts0),
                    "edge_lifts_mm": [float(v) for v in lifts],
                    "z_range_mm": float(np.ptp(z.reshape(-1, 3)[:, 2]))})  # fmt: skip
    return sorted(out, key=lambda r: r["strain"])


def pairs(runs: Path, figures: Path) -> None:
    """Each fabric's built cell (preview_built.png) above its rest state (preview.png): rod_rest_<name>.png."""
    plt = _plt()
    import matplotlib.image as mpimg

    for pattern, label in FABRICS.items():
        folder = runs / f"free_{_name(pattern)}"
        if not (folder / "preview.png").is_file() or not (folder / "preview_built.png").is_file():
            continue
        fig, axes = plt.subplots(2, 1, figsize=(11.0, 8.4), dpi=90)
        for ax, name, what in zip(axes, ("preview_built.png", "preview.png"), ("as built", "at rest")):
            ax.imshow(mpimg.imread(folder / name))
            ax.set_axis_off()
            ax.set_title(f"{label} ({pattern}) periodic cell {what}", fontsize=9)
        fig.tight_layout()
        fig.savefig(figures / f"rod_rest_{_name(pattern)}.png")
        plt.close(fig)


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
            curls = saved_curls(runs / f"j8_{load}", load)
            for k, edge in enumerate(("bottom", "top") if load == "tension-course" else ("left", "right")):
                if not curls:  # a run that stopped keeps no saved state
                    break
                ax3.plot([0.0] + [100 * r["strain"] for r in curls], [0.0] + [r["edge_lifts_mm"][k] for r in curls],
                         "o-" if k == 0 else "s--", color=colour, label=f"8 x 8 {load}: {edge} edge's lift")  # fmt: skip
            out.append({"run": f"jersey 8 x 8 {load}", **summary(c, load), "states": len(c),
                        "largest_residual_N": max(s["residual_N"] for s in c),
                        "grip_balance_N": max(abs(s["force_N"] + s["fixed_grip_N"]) for s in c),
                        "work_balance_error": work_error(c, rep["snaps"], _area(rep)),
                        "saved_states": curls, "seconds": rep["timings_s"]})  # fmt: skip
        if cell is not None:
            c = cell["curve"]
            eps = [100 * s["strain"] for s in c]
            ax.plot(eps, [s["stress_N_per_mm"] for s in c], "--", color=colour, label=f"periodic cell, {cell_load}")
            ax2.plot(eps, [100 * s["free_strains"][lateral] for s in c], "--", color=colour,
                     label=f"periodic cell {cell_load}: free strain {lateral}")  # fmt: skip
            out.append({"run": f"jersey cell {cell_load} as-built", **cell["summary"], "states": len(c),
                        "work_balance_error": work_error(c, cell["snaps"], _area(cell)),
                        "largest_residual_N": max(s["residual_N"] for s in c), "seconds": cell["timings_s"]})  # fmt: skip
    ax.set_ylabel("stress (N/mm per unit width)")
    ax.set_yscale("symlog", linthresh=1e-4)
    ax.set_title("Jersey, reference as-built (E 1000 MPa, R 0.75 mm, frictionless): 8 x 8 with free edges\n"
                 "between the FE deck's grips (solid) against the periodic cell (dashed)", fontsize=8)  # fmt: skip
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax2.set_ylabel("lateral strain (%)")
    ax2.grid(True, alpha=0.3)
    ax2.legend(fontsize=7)
    ax3.set_ylabel("edge lift vs built (mm)")
    ax3.set_xlabel("nominal strain (%)")
    ax3.grid(True, alpha=0.3)
    ax3.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(figures / "rod_jersey_8x8_edges.png")
    plt.close(fig)
    (data / "rod_jersey_8x8_edges.json").write_text(json.dumps(out, indent=1))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["four", "rest", "edges", "pairs"])
    ap.add_argument("--runs", type=Path, required=True)
    ap.add_argument("--figures", type=Path, default=Path("docs/figures"))
    ap.add_argument("--data", type=Path, default=Path("docs/data"))
    args = ap.parse_args()
    if args.what == "four":
        four(args.runs, args.figures, args.data)
    elif args.what == "rest":
        rest(args.runs, args.data)
    elif args.what == "pairs":
        pairs(args.runs, args.figures)
    else:
        edges(args.runs, args.figures, args.data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

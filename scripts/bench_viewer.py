"""Benchmark of fabric.html in headless Chromium with software WebGL: page size, load, triangles, frame rate.

For each fabric (default: the paper's 4 x 4, jersey 16 x 16, jersey 64 x 64)
it writes fabric.html, opens it from file:// in Debian's Chromium (Playwright,
the tests' flags: SwiftShader), and measures

* the page's size and the time until its hook says it has drawn;
* the triangles and the level of detail it draws at rest, fitted in the face view;
* the frame rate while orbiting: the camera turned 2 degrees a frame for
  ``--seconds``, frames timed by requestAnimationFrame (the page's
  ``orbitBenchmark``), fitted and zoomed in 6 times;
* one full-quality frame at rest (rendered and read back, ``timeRender``).

The machine's load average (``/proc/loadavg``) is recorded beside each
figure: on the shared 2-core machine the frame rate depends on it.

    python scripts/bench_viewer.py                       # builds the fabrics (64 x 64: minutes)
    python scripts/bench_viewer.py --yarns jersey_64x64=DIR   # DIR/yarns.json of a built fabric
    python scripts/bench_viewer.py --figure docs/figures/viewer_paper_4x4.png

Writes ``--out`` (JSON, default docs/data/viewer_bench.json) and ``--plot`` (PNG, default docs/figures/viewer_bench.png).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path

import knitcad
from knitcad.io.viewer import HEADLESS_CHROMIUM_ARGS, write_html
from knitcad.io.yarns_read import read_yarns_json

CASES = {"paper_4x4": "paper", "jersey_16x16": "jersey:16x16", "jersey_64x64": "jersey:64x64"}
VIEWPORT = {"width": 1280, "height": 800}


def load() -> float:
    return float(Path("/proc/loadavg").read_text().split()[0])


def fabric_of(name: str, spec: str, yarns: dict[str, Path]):
    """(centrelines, box, title): from DIR/yarns.json when given, else built."""
    if name in yarns:
        got = read_yarns_json(yarns[name] / "yarns.json")
        return got.centrelines, got.box, knitcad.resolve_pattern(spec).label()
    model = knitcad.build(spec, force_size=True)
    return model.yarns, None, model.pattern.label()


def measure(browser, page_path: Path, seconds: float) -> dict:
    page = browser.new_page(viewport=VIEWPORT)
    try:
        t0 = time.perf_counter()
        page.goto(page_path.resolve().as_uri())
        page.wait_for_function("() => window.knitcad && window.knitcad.ready", timeout=600_000)
        ready_s = time.perf_counter() - t0
        errors = page.evaluate("() => window.knitcad.errors")
        if errors:
            raise RuntimeError(f"{page_path}: {errors}")
        rest = {
            "triangles": page.evaluate("() => knitcad.triangles"),
            "level": page.evaluate("() => knitcad.level"),
            "tubes": page.evaluate("() => knitcad.tubes"),
        }
        load_a = load()
        frame_ms = page.evaluate("() => knitcad.timeRender(3)")
        orbit_fit = page.evaluate(f"() => knitcad.orbitBenchmark({seconds}, 2)")
        load_b = load()
        page.evaluate("() => knitcad.viewFrom('face')")
        page.evaluate("() => knitcad.zoom(6)")
        page.wait_for_timeout(500)
        orbit_zoom = page.evaluate(f"() => knitcad.orbitBenchmark({seconds}, 2)")
        load_c = load()
        return {
            "ready_seconds": ready_s,
            "rest": rest,
            "rest_frame_ms": frame_ms,
            "orbit_fitted": orbit_fit,
            "orbit_zoomed_6x": orbit_zoom,
            "load_average": [load_a, load_b, load_c],
        }
    finally:
        page.close()


def screenshot(browser, page_path: Path, out: Path) -> None:
    page = browser.new_page(viewport=VIEWPORT)
    try:
        page.goto(page_path.resolve().as_uri())
        page.wait_for_function("() => window.knitcad && window.knitcad.ready", timeout=600_000)
        out.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(out))
    finally:
        page.close()


def plot(results: dict, out: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = list(results)
    fig = Figure(figsize=(7.5, 4.0), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    x = range(len(names))
    fit = [results[n]["orbit_fitted"]["fps"] for n in names]
    zoom = [results[n]["orbit_zoomed_6x"]["fps"] for n in names]
    ax.bar([i - 0.2 for i in x], fit, 0.4, label="orbit, fitted")
    ax.bar([i + 0.2 for i in x], zoom, 0.4, label="orbit, zoomed in 6x")
    ax.axhline(10, color="0.3", linestyle="--", linewidth=1, label="10 frames a second")
    labels = [f"{n}\n{results[n]['page_mb']:.2f} MB, {results[n]['rest']['triangles']:,} tri at rest" for n in names]
    ax.set_xticks(list(x), labels, fontsize=8)
    ax.set_ylabel("frames a second (requestAnimationFrame)")
    loads = [la for n in names for la in results[n]["load_average"]]
    ax.set_title(
        f"fabric.html in headless Chromium, SwiftShader; load average {min(loads):.1f}-{max(loads):.1f} on 2 cores",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    fig.savefig(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated subset of " + ",".join(CASES))
    ap.add_argument("--yarns", action="append", default=[], metavar="NAME=DIR", help="take NAME's yarns.json from DIR")
    ap.add_argument("--seconds", type=float, default=4.0, help="seconds of each orbit (default 4)")
    ap.add_argument("--out", type=Path, default=Path("docs/data/viewer_bench.json"))
    ap.add_argument("--plot", type=Path, default=Path("docs/figures/viewer_bench.png"))
    ap.add_argument("--figure", type=Path, default=None, help="also save the paper 4 x 4 page's screenshot here")
    ap.add_argument("--chromium", default=os.environ.get("KNITCAD_CHROMIUM") or shutil.which("chromium"))
    args = ap.parse_args()
    from playwright.sync_api import sync_playwright

    yarns = dict((k, Path(v)) for k, v in (item.split("=", 1) for item in args.yarns))
    results = {}
    with tempfile.TemporaryDirectory() as tmp, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=args.chromium, args=list(HEADLESS_CHROMIUM_ARGS))
        for name in args.cases.split(","):
            centrelines, box, title = fabric_of(name, CASES[name], yarns)
            t0 = time.perf_counter()
            page = write_html(Path(tmp) / f"{name}.html", centrelines, box=box, title=title)
            write_s = time.perf_counter() - t0
            got = measure(browser, page, args.seconds)
            got.update(
                page_mb=page.stat().st_size / 1e6,
                write_seconds=write_s,
                segments=sum(c.n_segments for c in centrelines.courses),
            )
            results[name] = got
            f, z = got["orbit_fitted"], got["orbit_zoomed_6x"]
            print(
                f"{name}: {got['page_mb']:.2f} MB, ready {got['ready_seconds']:.1f} s, "
                f"{got['rest']['triangles']:,} triangles at rest, rest frame {got['rest_frame_ms']:.0f} ms; "
                f"orbit fitted {f['fps']:.1f} fps ({f['triangles']:,} tri, ratio {f['pixel_ratio']:.2f}), "
                f"zoomed {z['fps']:.1f} fps ({z['triangles']:,} tri, ratio {z['pixel_ratio']:.2f}); "
                f"load {got['load_average']}",
                flush=True,
            )
            if args.figure is not None and name == "paper_4x4":
                screenshot(browser, page, args.figure)
        browser.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    doc = {"chromium": args.chromium, "viewport": VIEWPORT, "seconds": args.seconds, "cases": results}
    args.out.write_text(json.dumps(doc, indent=1) + "\n")
    plot(results, args.plot)
    print(f"wrote {args.out} and {args.plot}")


if __name__ == "__main__":
    main()

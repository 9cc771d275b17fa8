"""What clients measure with their default settings: every solid's volume and area against the exact tube.

For each fabric, its STEP and IGES files are written and read back by
FreeCAD (``Part.read(...).Solids[i].Volume`` and ``.Area``, when
``freecadcmd`` is on PATH) and by OpenCascade's default ``BRepGProp`` rule (no
accuracy given), and compared with pi R^2 L and 2 pi R L + 2 pi R^2 (L the
course's centreline length). Prints the smallest and largest relative
deviation per fabric, file and client; the figures of docs/reliability.md.

    python scripts/client_measures.py                 # k, kp;pk, paper
    python scripts/client_measures.py jersey:16x16 --no-freecad
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

FREECAD_SCRIPT = """
import json, os, Part
out = {}
for p in os.environ["KNITCAD_FILES"].split(os.pathsep):
    out[p] = [(s.Volume, s.Area) for s in Part.read(p).Solids]
print("FREECAD_JSON " + json.dumps(out))
"""


def freecad_measures(files: list[Path], work: Path) -> dict[str, list[tuple[float, float]]]:
    """(volume, area) of every solid of each file, as FreeCAD's ``Shape.Volume`` and ``Shape.Area`` give them."""
    script = work / "fc_measure.py"
    script.write_text(FREECAD_SCRIPT)
    (work / "home").mkdir(exist_ok=True)
    env = dict(os.environ, HOME=str(work / "home"), KNITCAD_FILES=os.pathsep.join(map(str, files)))
    proc = subprocess.run(["freecadcmd", str(script)], capture_output=True, text=True, env=env, timeout=1800)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("FREECAD_JSON ")]
    if not lines:
        raise RuntimeError(f"FreeCAD did not finish: {proc.stdout[-1000:]} {proc.stderr[-1000:]}")
    return json.loads(lines[-1][len("FREECAD_JSON ") :])


def default_rule_measures(path: Path) -> list[tuple[float, float]]:
    """(volume, area) of every solid of a STEP or IGES file by OpenCascade's default ``BRepGProp`` rule."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    from knitcad.cad import read_iges, read_step

    shapes = [s for _, s in read_step(path)] if path.suffix == ".step" else list(read_iges(path))
    out = []
    for shape in shapes:
        v, a = GProp_GProps(), GProp_GProps()
        BRepGProp.VolumeProperties_s(shape, v)
        BRepGProp.SurfaceProperties_s(shape, a)
        out.append((v.Mass(), a.Mass()))
    return out


def main(argv: list[str] | None = None) -> int:
    """Measure the fabrics given (default k, kp;pk, paper); print the deviations."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("specs", nargs="*", default=["k", "kp;pk", "paper"], help="patterns or presets")
    ap.add_argument("--no-freecad", action="store_true", help="only OpenCascade's default rule")
    args = ap.parse_args(argv)
    import knitcad

    use_freecad = not args.no_freecad and shutil.which("freecadcmd") is not None
    print(f"{'fabric':<14} {'file':<5} {'client':<20} {'volume':<22} {'area':<22}")
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for spec in args.specs:
            fabric = knitcad.build(spec)
            R = fabric.params.yarn_radius
            tag = "".join(c if c.isalnum() else "_" for c in spec)
            files = [fabric.write_step(work / f"{tag}.step"), fabric.write_iges(work / f"{tag}.iges")]
            clients = {str(f): {"OpenCascade default": default_rule_measures(f)} for f in files}
            if use_freecad:
                for f, vals in freecad_measures(files, work).items():
                    clients[f]["FreeCAD"] = vals
            for f in files:
                for client, vals in clients[str(f)].items():
                    dv, da = [], []
                    for (v, a), s in zip(vals, fabric.solids, strict=True):
                        L = s.centreline_length
                        dv.append(v / (math.pi * R * R * L) - 1.0)
                        da.append(a / (2 * math.pi * R * L + 2 * math.pi * R * R) - 1.0)
                    print(
                        f"{spec:<14} {f.suffix[1:]:<5} {client:<20} {min(dv):+.2e} to {max(dv):+.2e}"
                        f" {min(da):+.2e} to {max(da):+.2e}"
                    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

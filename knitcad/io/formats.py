"""The output formats of a built fabric: the one table ``--formats`` and study files read.

Each entry names the file written and the :class:`~knitcad.api.FabricModel`
method that writes it; ``knitcad build`` and ``knitcad sweep`` both write
through it. Imports nothing heavy (the model's methods load the CAD kernel
when they run).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..sizing import Stage

if TYPE_CHECKING:
    from ..api import FabricModel

__all__ = ["DEFAULT_FORMATS", "FORMATS", "FORMAT_STAGES", "FORMAT_WRITERS", "SOLID_FORMATS"]

#: Format name -> (file written, writer). The one table of output formats.
FORMAT_WRITERS: dict[str, tuple[str, Callable[[FabricModel, Path], Any]]] = {
    "step": ("fabric.step", lambda model, path: model.export_step(path)),
    "iges": ("fabric.iges", lambda model, path: model.export_iges(path)),
    "json": ("yarns.json", lambda model, path: model.write_yarns_json(path)),
    "glb": ("fabric.glb", lambda model, path: model.export_glb(path)),
    "html": ("fabric.html", lambda model, path: model.write_html(path)),
}
#: Every format, in the order the files are written.
FORMATS = tuple(FORMAT_WRITERS)
#: What ``--formats`` is when not given: glb is asked for by name.
DEFAULT_FORMATS = ("step", "iges", "json")
#: The size estimate's stage of each format that costs per stitch.
FORMAT_STAGES = {"step": Stage.STEP, "iges": Stage.IGES, "glb": Stage.GLB}
#: The formats written from the solids (they need the CAD stage).
SOLID_FORMATS = frozenset(FORMAT_STAGES)

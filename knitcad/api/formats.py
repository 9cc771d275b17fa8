"""The output formats of a built fabric: the one table ``--formats``, studies and the API read.

Each row names the file written, the size estimate's stage, whether the
format is written from the solids (so needs the CAD stage first), the
:class:`~knitcad.api.model.FabricModel` method that writes it and the
writer in :mod:`knitcad.cad` or :mod:`knitcad.io` that method hands the
solids or centrelines to. A new format is one row here, its writer there
and the method between. Reading the table imports nothing heavy
(``knitcad build --help`` and the study validation read it).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import UsageError
from ..sizing import Stage

__all__ = ["DEFAULT_FORMATS", "FORMATS", "FORMAT_NAMES", "OutputFormat", "parse_formats"]


@dataclass(frozen=True)
class OutputFormat:
    """One output format of ``knitcad build``.

    Attributes
    ----------
    name : str
        As ``--formats`` spells it.
    filename : str
        The file written into the output folder.
    stage : Stage or None
        The size estimate's stage of its writer (None: negligible per stitch).
    needs_solids : bool
        Written from the solids (the CAD stage runs first).
    method : str
        The :class:`~knitcad.api.model.FabricModel` method that writes it, ``method(path) -> Path``.
    writer : str
        The writer function that method calls, for the documentation.
    """

    name: str
    filename: str
    stage: Stage | None
    needs_solids: bool
    method: str
    writer: str


#: Format name -> its row; the order is the order files are written.
FORMATS: dict[str, OutputFormat] = {
    f.name: f
    for f in (
        OutputFormat("step", "fabric.step", Stage.STEP, True, "write_step", "knitcad.cad.write_step"),
        OutputFormat("iges", "fabric.iges", Stage.IGES, True, "write_iges", "knitcad.cad.write_iges"),
        OutputFormat("json", "yarns.json", None, False, "write_yarns_json", "knitcad.io.yarns_json.write_yarns_json"),
        OutputFormat("glb", "fabric.glb", Stage.GLB, True, "write_glb", "knitcad.cad.write_glb"),
        OutputFormat("html", "fabric.html", None, False, "write_html", "knitcad.io.viewer.write_html"),
    )
}
#: Every format name, in the order the files are written.
FORMAT_NAMES = tuple(FORMATS)
#: What ``--formats`` is when not given: glb is asked for by name.
DEFAULT_FORMATS = ("step", "iges", "json")


def parse_formats(text: str, *, option: str = "--formats") -> tuple[str, ...]:
    """The formats of a comma-separated list, in the table's order, without duplicates.

    Raises
    ------
    UsageError
        The list is empty or names a format the table does not have (the message names ``option``).
    """
    items = [t.strip().lower() for t in text.split(",") if t.strip()]
    if not items:
        raise UsageError(f"{option} is empty: give at least one of {','.join(FORMAT_NAMES)}")
    bad = [t for t in items if t not in FORMATS]
    if bad:
        raise UsageError(f"unknown format(s) {', '.join(bad)} in {option}; choose from {','.join(FORMAT_NAMES)}")
    return tuple(f for f in FORMAT_NAMES if f in items)

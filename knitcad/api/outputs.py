"""The one writer of a build's outputs: solids, interference check, formats, preview, report.

``knitcad build``, a study's cases and :meth:`FabricModel.write_outputs`
all write through :func:`write_build_outputs`, so the files, their order
and the checks before them are the same everywhere. What to write is a
:class:`BuildOutputs`; the caller owns the folder (the CLI's staging folder,
a study case's folder).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._types import Progress
from ..io.atomic import write_json
from ..sizing import Stage
from .formats import DEFAULT_FORMATS, FORMAT_NAMES, FORMATS

if TYPE_CHECKING:
    from ..cad import InterferenceReport
    from .model import FabricModel

__all__ = ["BuildOutputs", "WrittenOutputs", "write_build_outputs"]

#: The preview's and the report's file names (written by every build).
PREVIEW_FILE = "preview.png"
REPORT_FILE = "report.json"


@dataclass(frozen=True)
class BuildOutputs:
    """What a build writes (the options of ``knitcad build``, the ``[outputs]`` of a study).

    Attributes
    ----------
    formats : tuple of str
        Rows of :data:`knitcad.api.formats.FORMATS`, in any order (written in the table's).
    check : bool
        Run the interference check (``--no-check`` turns it off).
    strict_cad : bool
        Booleans everywhere (``--strict-cad``).
    preview : bool
        Write ``preview.png``.
    solids : bool
        Build the solids even where nothing above needs them (a mesh of the STEP solids).
    """

    formats: tuple[str, ...] = DEFAULT_FORMATS
    check: bool = True
    strict_cad: bool = False
    preview: bool = True
    solids: bool = False

    def __post_init__(self) -> None:
        unknown = [f for f in self.formats if f not in FORMATS]
        if unknown:
            raise ValueError(f"unknown format(s) {', '.join(unknown)}; choose from {', '.join(FORMAT_NAMES)}")
        object.__setattr__(self, "formats", tuple(f for f in FORMAT_NAMES if f in self.formats))

    @property
    def needs_solids(self) -> bool:
        """Whether the solids are built: for the check, a format written from them, or asked for."""
        return self.check or self.solids or any(FORMATS[f].needs_solids for f in self.formats)

    def stages(self) -> tuple[Stage, ...]:
        """The stages the outputs run, in order, for the size estimate (the build's own stages first)."""
        stages: tuple[Stage, ...] = (Stage.RELAX, Stage.CENTRELINE_CHECKS)
        stages += (Stage.PREVIEW,) if self.preview else ()
        stages += (Stage.SOLIDS,) if self.needs_solids else ()
        stages += (Stage.INTERFERENCE,) if self.check else ()
        return stages + tuple(s for s in (FORMATS[f].stage for f in self.formats) if s is not None)


@dataclass(frozen=True)
class WrittenOutputs:
    """What :func:`write_build_outputs` wrote.

    Attributes
    ----------
    files : tuple of str
        The file names written into the folder, in order (``report.json`` last when it was written).
    n_solids : int or None
        Solids built (None: none was needed).
    interference : InterferenceReport or None
        The check (None with ``check=False``).
    report : dict or None
        The report written (None when the caller writes its own).
    """

    files: tuple[str, ...]
    n_solids: int | None
    interference: InterferenceReport | None
    report: dict[str, Any] | None


def write_build_outputs(
    model: FabricModel,
    folder: str | Path,
    outputs: BuildOutputs = BuildOutputs(),
    *,
    progress: Progress | None = None,
    report: bool = True,
    sections: Mapping[str, Any] | None = None,
    started: float | None = None,
) -> WrittenOutputs:
    """Build the solids, check them, write the formats, the preview and the report into ``folder``.

    Parameters
    ----------
    model : FabricModel
        The built fabric.
    folder : path
        Where the files go (it must exist; the caller publishes it).
    outputs : BuildOutputs
        What to write.
    progress : callable, optional
        ``progress(stage, done, total)``: ``solids`` (from the CAD stage),
        ``interference``, then ``export`` once per file.
    report : bool
        Write ``report.json`` last, listing the files (a caller that adds
        to the report later, such as a study's case, writes its own).
    sections : mapping, optional
        Further report sections.
    started : float, optional
        ``time.perf_counter()`` when the run began: the report's ``total`` time is counted from it.

    Returns
    -------
    WrittenOutputs
        The files, in order, and what was checked.

    Raises
    ------
    InterferenceError
        The check failed (nothing after it is written).
    KnitcadError
        A stage failed.
    """
    tick = progress or (lambda stage, done, total: None)
    out = Path(folder)
    n_solids = len(model.solids) if outputs.needs_solids else None
    interference = None
    if outputs.check:
        tick("interference", 0, 1)
        interference = model.interference(strict=outputs.strict_cad)
        interference.raise_if_failed()
    names: list[str] = []
    n_export = len(outputs.formats) + int(outputs.preview) + int(report)
    tick("export", 0, n_export)
    for name in outputs.formats:
        fmt = FORMATS[name]
        getattr(model, fmt.method)(out / fmt.filename)
        names.append(fmt.filename)
        tick("export", len(names), n_export)
    if outputs.preview:
        model.write_preview(out / PREVIEW_FILE)
        names.append(PREVIEW_FILE)
        tick("export", len(names), n_export)
    written = None
    if report:
        if started is not None:
            model.timings["total"] = time.perf_counter() - started
        names.append(REPORT_FILE)
        written = model.report({**(sections or {}), "files": list(names)})
        write_json(out / REPORT_FILE, written)
    tick("export", n_export, n_export)
    return WrittenOutputs(tuple(names), n_solids, interference, written)

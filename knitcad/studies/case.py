"""One case of a study, run as one task in a worker: a full build in its own folder.

:func:`run_case` is what the study submits. It runs every stage in the
worker's own process (``executor=None``: a process pool inside a Dask worker
would compete with the other workers for the same cores), writes the files
``knitcad build`` writes (and the mesh, deck and CalculiX output when asked)
into a temporary folder, and publishes it with its marker
(:mod:`knitcad.studies.folders`). A case that fails is published too, with
``report.json`` saying where and why, and the study goes on; only an
interrupt (or the worker's death) leaves nothing behind.
"""

from __future__ import annotations

import os
import socket
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .._types import Progress
from .._version import __version__
from ..api.formats import FORMATS
from ..io.atomic import write_json
from ..io.report import failure_report, failure_section
from .folders import DONE, FAILED, MARKER_FORMAT, CaseFolder
from .results import case_row
from .study import Case, Outputs

if TYPE_CHECKING:
    from ..api import FabricModel
    from ..fea.pipeline import MeshRun

__all__ = ["CaseResult", "CaseTask", "result_from_marker", "run_case"]


@dataclass(frozen=True)
class CaseTask:
    """Everything a worker needs to run one case (it pickles; paths are absolute).

    Attributes
    ----------
    case : Case
        The pattern and parameters.
    outputs : Outputs
        What to write.
    case_id : str
        Its id (:func:`knitcad.studies.case_id.case_id`).
    key : dict
        What the id hashes (kept in the marker).
    cases_dir : str
        ``DIR/cases``, absolute (a folder the workers share with the study).
    run : str
        The study run's token: two copies of one task in one run keep the first.
    rerun : bool
        Replace a case completed by an earlier run.
    use_cache : bool
        Read and write the unit-cell cache.
    """

    case: Case
    outputs: Outputs
    case_id: str
    key: dict[str, Any]
    cases_dir: str
    run: str
    rerun: bool = False
    use_cache: bool = True


@dataclass(frozen=True)
class CaseResult:
    """What a study knows of one case after it ran (or was found complete).

    Attributes
    ----------
    case_id : str
        Its id.
    number : int
        Its place in the study.
    status : str
        ``ok`` or ``failed``.
    row : dict
        Its row of ``results.csv``.
    error : str or None
        ``stage: message`` of a failed case.
    ran : bool
        Run in this run of the study (False: complete from an earlier run).
    seconds : float
        Wall time of the case on its worker.
    """

    case_id: str
    number: int
    status: str
    row: dict[str, Any]
    error: str | None
    ran: bool
    seconds: float

    @property
    def ok(self) -> bool:
        """Whether the case succeeded."""
        return self.status == "ok"


def result_from_marker(marker: dict[str, Any], *, ran: bool) -> CaseResult:
    """Return the result a case's marker (``done.json`` / ``failed.json``) records."""
    failure = marker.get("failure") or None
    error = None if failure is None else f"{failure.get('stage') or 'start'}: {failure.get('error')}"
    return CaseResult(
        case_id=str(marker["case_id"]),
        number=int(marker["case"]["number"]),
        status=str(marker["status"]),
        row=dict(marker["row"]),
        error=error,
        ran=ran,
        seconds=float(marker.get("seconds") or 0.0),
    )


def run_case(task: CaseTask) -> CaseResult:
    """Run one case in this process and publish its folder; return its result.

    A failure of the case (any exception but an interrupt) is recorded in its
    folder and returned, not raised: one bad fabric does not stop a study.
    """
    t0 = time.perf_counter()
    case, outputs = task.case, task.outputs
    stage: list[str | None] = [None]

    def track(name: str, done: int, total: int) -> None:
        stage[0] = name

    worker = f"{socket.gethostname()}:{os.getpid()}"
    with CaseFolder(task.cases_dir, task.case_id) as folder:
        model: FabricModel | None = None
        sections: dict[str, Any] = {}
        fea: dict[str, Any] | None = None
        error: Exception | None = None
        try:
            from ..api import build

            track("cells", 0, 1)
            model = build(
                case.pattern,
                case.params,
                use_cache=task.use_cache,
                progress=track,
                force_size=True,
                periodic=outputs.periodic,
            )
            fea = _write_outputs(model, outputs, folder, sections, track)
        except Exception as exc:  # noqa: BLE001 - a failed case is recorded, and the study goes on
            error = exc
        timings = dict(model.timings) if model is not None else {}
        timings["total"] = time.perf_counter() - t0
        if model is not None:
            model.timings["total"] = timings["total"]
        failure = None if error is None else failure_section(stage[0], error)
        if model is None:
            assert error is not None  # build() returned a model or raised
            report = failure_report(
                pattern=case.pattern, params=case.params, stage=stage[0], error=error, timings=timings
            )
        else:
            extra = sections if failure is None else {**sections, "status": "failed", "failure": failure}
            report = model.report(extra)
        write_json(folder.path("report.json"), report)
        status = "ok" if error is None else "failed"
        row = case_row(
            case,
            task.case_id,
            status=status,
            report=report,
            fea=fea,
            files=folder.files(),
            timings=timings,
            worker=worker,
            failure=failure,
        )
        marker = {
            "format": MARKER_FORMAT,
            "format_version": 1,
            "case_id": task.case_id,
            "status": status,
            "run": task.run,
            "knitcad": __version__,
            "case": {"number": case.number, "label": case.label, "inputs": dict(case.inputs)},
            "key": task.key,
            "files": sorted(folder.files()),
            "seconds": timings["total"],
            "worker": worker,
            "failure": failure,
            "row": row,
        }

        def keep_existing(existing: dict[str, Any]) -> bool:
            # A completed copy stays unless --rerun asked to replace an earlier run's.
            return existing.get("status") == "ok" and (existing.get("run") == task.run or not task.rerun)

        kept = folder.publish(DONE if error is None else FAILED, marker, keep_existing)
    return result_from_marker(kept, ran=True)


def _write_outputs(
    model: FabricModel,
    outputs: Outputs,
    folder: CaseFolder,
    sections: dict[str, Any],
    track: Progress,
) -> dict[str, Any] | None:
    """Run the stages ``outputs`` asks for and write their files; return the FEA columns (None: no solver).

    The build's own files go through the one writer of a build's outputs
    (:func:`knitcad.api.outputs.write_build_outputs`); the case writes its
    report.json itself afterwards, with the mesh and any failure in it.
    """
    from ..api.outputs import write_build_outputs

    write_build_outputs(model, folder.folder, outputs.build_outputs, progress=track, report=False)
    if outputs.stretch is not None:
        sections["stretch"] = _stretch(model, outputs, folder, track)
    if outputs.mesh is None:
        return None
    options = outputs.mesh_options
    if "step" in outputs.formats:
        options["step_path"] = folder.path(FORMATS["step"].filename)
    track("mesh", 0, 1)
    if outputs.run_ccx:
        track("calculix", 0, 1)
    # One process per case inside a Dask worker: CalculiX gets one thread.
    run = model.mesh(folder.folder, run_ccx=outputs.run_ccx, ccx_timeout=outputs.ccx_timeout, threads=1, **options)
    sections["mesh"] = run.mesh_section()
    fea: dict[str, Any] = {"fea_nodes": run.mesh.n_nodes, "fea_elements": run.mesh.n_elements}
    if run.calculix is None:
        return fea
    model.timings["calculix"] = run.calculix.wall_time
    sections["calculix"] = run.calculix_section()
    fea.update(_curve_columns(run))
    return fea


#: The prefix of a case's stretch files (``stretch_curve.csv``, ...), beside the build's own.
STRETCH_PREFIX = "stretch_"


def _stretch(model: FabricModel, outputs: Outputs, folder: CaseFolder, track: Progress) -> dict[str, Any]:
    """Stretch the case as ``[outputs.stretch]`` says; write its files; return report.json's ``stretch`` section.

    A stretch that stops before its strain is a result (the curve so far, its stop reason), not a
    failed case: its files are written and the summary says how far it got.
    """
    from ..rod.outputs import curve_summary, write_all, write_curve, write_curve_png, write_report
    from ..rod.results import StretchStopped

    track("stretch", 0, 1)
    try:
        result = model.stretch(**outputs.stretch_options)
        files = write_all(
            folder.folder, result, model.pattern, previews=outputs.preview, html=False, prefix=STRETCH_PREFIX
        )
    except StretchStopped as exc:
        result = exc.result
        files = [STRETCH_PREFIX + n for n in ("curve.csv", "curve.png", "report.json")]
        write_curve(folder.path(files[0]), result)
        write_curve_png(folder.path(files[1]), result, model.pattern)
        write_report(folder.path(files[2]), result, model.pattern, files)
    return {
        "load": result.options.load_name.value,
        "reference": result.options.reference,
        "completed": result.completed,
        "summary": curve_summary(result),
        "files": files,
    }


def _curve_columns(run: MeshRun) -> dict[str, Any]:
    """Initial stiffness (N per unit strain), final force (N) and strain of the run's force-strain curve.

    A load case with a curve gives them (the tension tests); one without
    (the small step) gives no FEA columns.
    """
    c = run.curve
    if c is None or c.strain.size < 2:
        return {}
    return {
        "fea_initial_stiffness": float(c.force[1] / c.strain[1]) if c.strain[1] > 0 else None,
        "fea_final_force": float(c.force[-1]),
        "fea_final_strain": c.strain_reached,
    }

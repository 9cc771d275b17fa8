"""A study on a Dask cluster: :func:`sweep` (the Python API) and :func:`run_study` (the command).

The study is validated whole before anything starts. Each case not complete
in ``DIR/cases`` (or every case, with ``rerun``) becomes one task,
:func:`knitcad.studies.case.run_case`; the cluster is the given client, the
scheduler at ``scheduler``, or a ``LocalCluster`` of ``workers`` processes
started and stopped here. Dask reschedules the case of a worker that dies;
a case that fails is recorded and the study goes on. At the end the study
writes ``DIR/results.csv`` (and Parquet), ``DIR/plots/`` and returns the
table.
"""

from __future__ import annotations

import contextlib
import os
import time
import uuid
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._version import __version__
from ..errors import UsageError
from ..parallel import default_workers
from .case import CaseResult, CaseTask, result_from_marker, run_case
from .case_id import case_id, case_key
from .folders import CASES, completed, remove_temporary, study_lock
from .study import Case, Study, load_study

if TYPE_CHECKING:
    import pandas

__all__ = ["SweepOutcome", "SweepProgress", "run_study", "sweep"]


@dataclass(frozen=True)
class SweepProgress:
    """Where a study is, after each case.

    Attributes
    ----------
    total : int
        Cases in the study.
    done, failed : int
        Cases that succeeded / failed in this run.
    skipped : int
        Cases complete from an earlier run (not run again).
    running : int
        Cases the workers are busy with (at most one per worker thread).
    elapsed : float
        Seconds since the first case was submitted.
    eta : float or None
        Seconds left, from this run's pace so far (None before the first case ends).
    last : CaseResult or None
        The case that just ended.
    """

    total: int
    done: int
    failed: int
    skipped: int
    running: int
    elapsed: float
    eta: float | None
    last: CaseResult | None = None

    @property
    def finished(self) -> int:
        """Cases that need no more work."""
        return self.done + self.failed + self.skipped


@dataclass(frozen=True)
class SweepOutcome:
    """What a study produced.

    Attributes
    ----------
    study : Study
        The study.
    results : tuple of CaseResult
        One per case, in study order.
    table : pandas.DataFrame
        The rows of ``results.csv``.
    out : Path
        The study folder.
    files : tuple of Path
        ``results.csv`` (``results.parquet``) and the plots.
    seconds : float
        Wall time of the run.
    workers : int
        Worker threads of the cluster when the run started (0: no case had to run).
    """

    study: Study
    results: tuple[CaseResult, ...]
    table: pandas.DataFrame
    out: Path
    files: tuple[Path, ...]
    seconds: float
    workers: int

    @property
    def failed(self) -> tuple[CaseResult, ...]:
        """The cases that failed."""
        return tuple(r for r in self.results if not r.ok)

    @property
    def ran(self) -> tuple[CaseResult, ...]:
        """The cases run in this run."""
        return tuple(r for r in self.results if r.ran)

    @property
    def skipped(self) -> tuple[CaseResult, ...]:
        """The cases complete from an earlier run."""
        return tuple(r for r in self.results if not r.ran)


def _worker_version() -> str:
    """Return the version of knitcad in a worker (run there by ``client.run``)."""
    from .._version import __version__ as worker_version

    return worker_version


def _check_workers(client: Any) -> None:
    """Refuse a cluster whose workers run another knitcad, or none."""
    try:
        versions = client.run(_worker_version)
    except Exception as exc:  # noqa: BLE001 - whatever the workers raise, the answer is the same
        raise UsageError(
            f"the Dask workers cannot run knitcad ({type(exc).__name__}: {exc}): install "
            f"knitcad {__version__} (pip install 'knitcad[cluster]') on every worker"
        ) from exc
    other = {addr: v for addr, v in versions.items() if v != __version__}
    if other:
        addr, v = next(iter(other.items()))
        raise UsageError(
            f"worker {addr} runs knitcad {v}, this process {__version__}: install the same version on every worker"
        )


@contextlib.contextmanager
def _client(client: Any, scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """The study's client: the one given, one of ``scheduler``, or one of a LocalCluster started here."""
    if client is not None:
        _check_workers(client)
        yield client
        return
    from .executor import connect, distributed_module, local_cluster

    Client = distributed_module().Client

    if scheduler is not None:
        with connect(scheduler) as own:
            _check_workers(own)
            yield own
        return
    with local_cluster(workers or default_workers()) as cluster, Client(cluster, set_as_default=False) as own:
        yield own


def _lost(case: Case, cid: str, exc: BaseException) -> CaseResult:
    """The result of a case whose task raised (its workers kept dying, or it could not be sent)."""
    from .results import input_columns

    error = f"{type(exc).__name__}: {' '.join(str(exc).split())}"
    row = {"case": case.number, "case_id": cid, "status": "failed", **input_columns(case)}
    row.update({"failed_stage": "task", "error": error})
    return CaseResult(cid, case.number, "failed", row, f"task: {error}", ran=True, seconds=0.0)


def _run_tasks(
    client: Any, tasks: list[CaseTask], total: int, progress: Callable[[SweepProgress], None] | None
) -> Iterator[CaseResult]:
    """Submit one task per case; yield each result as it ends (a task that raised gives a failed one)."""
    from distributed import as_completed

    token = tasks[0].run[:8]
    futures = {client.submit(run_case, t, key=f"knitcad-case-{t.case_id}-{token}", pure=False): t for t in tasks}
    started = time.perf_counter()
    done = failed = 0

    def tell(last: CaseResult | None) -> None:
        if progress is None:
            return
        ran = done + failed
        running = min(max(1, sum(client.nthreads().values())), len(tasks) - ran)
        eta = None if ran == 0 else (time.perf_counter() - started) / ran * (len(tasks) - ran)
        elapsed = time.perf_counter() - started
        progress(SweepProgress(total, done, failed, total - len(tasks), running, elapsed, eta, last))

    tell(None)
    try:
        for fut in as_completed(list(futures), loop=client.loop):
            task = futures[fut]
            try:
                res = fut.result()
            except Exception as exc:  # noqa: BLE001 - a lost case is recorded like a failed one
                res = _lost(task.case, task.case_id, exc)
            done, failed = (done + 1, failed) if res.ok else (done, failed + 1)
            tell(res)
            yield res
    except BaseException:
        client.cancel(list(futures))
        raise


def run_study(
    study: Study | str | os.PathLike[str] | Mapping[str, Any],
    client: Any = None,
    *,
    out: str | os.PathLike[str],
    scheduler: str | None = None,
    workers: int | None = None,
    rerun: bool = False,
    use_cache: bool = True,
    force_size: bool = False,
    progress: Callable[[SweepProgress], None] | None = None,
) -> SweepOutcome:
    """Run a study and write its results; return what it produced.

    Parameters
    ----------
    study : Study, path or mapping
        A validated study, a STUDY.toml file or the dict it parses to.
    client : distributed.Client, optional
        Run on this client's cluster (it stays open).
    out : path
        The study folder ``DIR`` (created if missing).
    scheduler : str, optional
        Without ``client``: the address of a running scheduler.
    workers : int, optional
        Without ``client`` or ``scheduler``: worker processes of the
        LocalCluster (default: all CPUs).
    rerun : bool
        Run every case again, even those complete in ``DIR``.
    use_cache : bool
        Read and write the unit-cell cache.
    force_size : bool
        Accept cases the size estimate refuses.
    progress : callable, optional
        ``progress(SweepProgress)`` at the start and after each case.

    Returns
    -------
    SweepOutcome
        The results, one per case, and the files written.

    Raises
    ------
    StudyError
        The study has problems (all listed); nothing was started.
    UsageError
        ``DIR`` cannot be written, another study holds it, or the cluster
        cannot be reached or runs another knitcad.
    """
    t_start = time.perf_counter()
    if not isinstance(study, Study):
        study = load_study(study, force_size=force_size)
    if workers is not None and workers < 1:
        raise UsageError(f"workers must be at least 1, got {workers}")
    root = Path(out).absolute()
    if root.exists() and not root.is_dir():
        raise UsageError(f"cannot write to {root}: it exists and is not a directory")
    try:
        (root / CASES).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"cannot write to {root}: {exc.strerror or exc}") from exc
    cases_dir = root / CASES
    token = uuid.uuid4().hex
    ids = {c.number: case_id(c, study.outputs) for c in study.cases}
    with study_lock(root):
        remove_temporary(cases_dir)
        results: dict[int, CaseResult] = {}
        todo: list[Case] = []
        for c in study.cases:
            marker = None if rerun else completed(cases_dir, ids[c.number])
            if marker is None:
                todo.append(c)
            else:
                results[c.number] = result_from_marker(marker, ran=False)
        n_workers = 0
        tasks = [
            CaseTask(
                case=c,
                outputs=study.outputs,
                case_id=ids[c.number],
                key=case_key(c, study.outputs),
                cases_dir=str(cases_dir),
                run=token,
                rerun=rerun,
                use_cache=use_cache,
            )
            for c in todo
        ]
        try:
            if tasks:
                with _client(client, scheduler, workers) as cl:
                    n_workers = max(1, sum(cl.nthreads().values()))
                    for res in _run_tasks(cl, tasks, len(study.cases), progress):
                        results[res.number] = res
        finally:
            remove_temporary(cases_dir)  # what a dead or interrupted worker left
        ordered = tuple(results[c.number] for c in study.cases)
        ordered = tuple(_visible(r, cases_dir) for r in ordered)
        from .plots import write_plots
        from .results import results_table, write_results

        table = results_table([r.row for r in ordered])
        files = write_results(table, root)
        files += write_plots(table, root / "plots")
    return SweepOutcome(
        study=study,
        results=ordered,
        table=table,
        out=root,
        files=tuple(files),
        seconds=time.perf_counter() - t_start,
        workers=n_workers,
    )


def _visible(result: CaseResult, cases_dir: Path) -> CaseResult:
    """A case a worker published must be visible here; else the workers write to another disk."""
    if not result.ran or (cases_dir / result.case_id).is_dir() or result.row.get("failed_stage") == "task":
        return result
    error = (
        f"its folder {cases_dir / result.case_id} is not visible to this process: "
        "the study folder must be on a file system every worker shares"
    )
    row = {**result.row, "status": "failed", "failed_stage": "publish", "error": error}
    return CaseResult(
        result.case_id, result.number, "failed", row, f"publish: {error}", ran=True, seconds=result.seconds
    )


def sweep(
    study: Study | str | os.PathLike[str] | Mapping[str, Any],
    client: Any = None,
    *,
    out: str | os.PathLike[str] = "sweep-out",
    workers: int | None = None,
    rerun: bool = False,
    use_cache: bool = True,
    force_size: bool = False,
    progress: Callable[[SweepProgress], None] | None = None,
) -> pandas.DataFrame:
    """Run a parameter study on a Dask cluster; return one row per case.

    Parameters
    ----------
    study : path, mapping or Study
        A STUDY.toml file (see :mod:`knitcad.studies.study`), the dict it
        parses to, or a :class:`Study`.
    client : distributed.Client, optional
        The cluster to run on; default a ``LocalCluster`` of ``workers``
        processes, started and stopped here.
    out : path
        The study folder: ``cases/<case-id>/`` per case, ``results.csv``,
        ``plots/``. Cases complete there are not run again.
    workers : int, optional
        Processes of the LocalCluster (default: all CPUs).
    rerun : bool
        Run the complete cases again too.
    use_cache : bool
        Read and write the unit-cell cache.
    force_size : bool
        Accept cases the size estimate refuses.
    progress : callable, optional
        ``progress(SweepProgress)`` after each case.

    Returns
    -------
    pandas.DataFrame
        The rows of ``results.csv`` (columns: :mod:`knitcad.studies.results`).

    Raises
    ------
    StudyError
        The study has problems (all listed); nothing was started.
    """
    outcome = run_study(
        study,
        client,
        out=out,
        workers=workers,
        rerun=rerun,
        use_cache=use_cache,
        force_size=force_size,
        progress=progress,
    )
    return outcome.table

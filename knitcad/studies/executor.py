"""A Dask cluster as the executor of the heavy stages, and the clusters a study runs on.

:class:`DaskExecutor` is a Dask client's ``concurrent.futures`` executor
(``client.get_executor()``) that also says how many worker threads the
cluster has, which :func:`knitcad.parallel.map_tasks` reads to size its
chunks. The stages' tasks are module-level functions; OpenCascade shapes
travel as BinTools bytes (exact: the very faces that were checked, where
rebuilding them from their poles on the worker would cost the sweep again).

:func:`connect` reaches an existing scheduler (``--scheduler tcp://host:port``);
:func:`local_cluster` starts ``--workers`` single-threaded worker processes
on this machine, listening on the loopback interface only.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, Future
from typing import Any

from ..errors import UsageError

__all__ = ["CONNECT_TIMEOUT", "DaskExecutor", "connect", "connect_executor", "distributed_module", "local_cluster"]

#: Seconds to wait for a scheduler to answer.
CONNECT_TIMEOUT = 20.0
#: A scheduler address: ``[protocol://]host:port`` (IPv6 hosts in brackets).
_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss|ucx)://)?(?:\[[0-9A-Fa-f:.]+\]|[^\s:/\[\]]+):\d{1,5}$")


class DaskExecutor(Executor):
    """A Dask client as a :class:`concurrent.futures.Executor` that knows its worker count.

    Parameters
    ----------
    client : distributed.Client
        The client; closed by :meth:`shutdown` only if ``owns`` is true.
    owns : bool
        Whether this executor closes the client when shut down.
    """

    def __init__(self, client: Any, *, owns: bool = False) -> None:
        self.client = client
        self._owns = owns
        # pure=False: tasks are not deduplicated by hashing their (large) arguments.
        self._executor = client.get_executor(pure=False)

    @property
    def workers(self) -> int:
        """Worker threads in the cluster now (at least 1)."""
        return max(1, sum(self.client.nthreads().values()))

    def submit(self, fn: Callable[..., Any], /, *args: Any, **kwargs: Any) -> Future[Any]:
        """Run ``fn(*args, **kwargs)`` on a worker."""
        future: Future[Any] = self._executor.submit(fn, *args, **kwargs)
        return future

    def map(
        self, fn: Callable[..., Any], *iterables: Iterable[Any], timeout: float | None = None, chunksize: int = 1
    ) -> Iterator[Any]:
        """Apply ``fn`` on the workers, one task per item (Dask ignores ``chunksize``); results in order."""
        results: Iterator[Any] = self._executor.map(fn, *iterables, timeout=timeout)
        return results

    def shutdown(self, wait: bool = True, *, cancel_futures: bool = False) -> None:
        """Stop submitting; close the client if this executor owns it."""
        self._executor.shutdown(wait=wait and not cancel_futures)
        if self._owns:
            self.client.close()


def distributed_module() -> Any:
    """Return ``distributed``, or raise :class:`UsageError` saying how to install it."""
    try:
        import distributed
    except ImportError as exc:
        raise UsageError("Dask is not installed: pip install 'knitcad[cluster]' (dask[distributed], pandas)") from exc
    return distributed


def connect(address: str, *, timeout: float | None = None) -> Any:
    """Return a ``distributed.Client`` of the scheduler at ``address`` (``tcp://host:port``).

    ``timeout`` (seconds) defaults to :data:`CONNECT_TIMEOUT`, read at the call.

    Raises
    ------
    UsageError
        The address is malformed or no scheduler answers there in ``timeout`` seconds.
    """
    if not _ADDRESS.match(address):
        raise UsageError(f"--scheduler {address!r} is not a scheduler address: give tcp://HOST:PORT")
    Client = distributed_module().Client
    try:
        return Client(address, timeout=CONNECT_TIMEOUT if timeout is None else timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise UsageError(
            f"cannot reach a Dask scheduler at {address!r} ({type(exc).__name__}: {' '.join(str(exc).split())}); "
            "give --scheduler tcp://HOST:PORT of a running scheduler"
        ) from exc


def connect_executor(address: str) -> DaskExecutor:
    """Return a :class:`DaskExecutor` on the scheduler at ``address`` (it closes its client when shut down)."""
    return DaskExecutor(connect(address), owns=True)


def local_cluster(workers: int) -> Any:
    """Start a ``distributed.LocalCluster`` of ``workers`` single-threaded processes on the loopback interface."""
    return distributed_module().LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        # The scheduler's HTTP server (health routes) on a free loopback port, not 8787.
        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
        silence_logs=logging.ERROR,
    )

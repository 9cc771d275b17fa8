"""SIGINT, SIGTERM and SIGHUP as one interruption: the run unwinds, and its cleanup runs.

A batch scheduler, ``timeout`` or a container stop ends a run with SIGTERM; a
closed terminal with SIGHUP; Ctrl-C sends SIGINT. Python's default for the
first two is to die at once, which would leave the staged output folder
behind. Here all three raise :class:`Interrupted` in the main thread (exit
code 128 + the signal: 130, 143, 129).

Python runs a signal handler at the next bytecode of the main thread, which
is not always a place an exception can be raised from. Inside a compiled
kernel's call numba runs Python code of its own (to rebuild a constant, to
load cached machine code through a ctypes callback) and swallows or garbles
what is raised there (``SystemError: ... returned a result with an exception
set``, or a crash); an exception raised while a module is being imported
fails the import as ``ImportError: initialization failed``; one raised in a
finalizer is ignored. So the handler looks at the frames it interrupts: in
any of those it only records the signal and asks again a moment later
(:data:`RETRY_SECONDS`), until the main thread is back in ordinary code,
and raises there. The signal is never lost: leaving
:func:`signals_as_interrupts` with one pending raises it.
"""

from __future__ import annotations

import _thread
import contextlib
import signal
import threading
from collections.abc import Iterator
from types import FrameType

#: Signals turned into :class:`Interrupted`.
HANDLED = tuple(
    s
    for s in (getattr(signal, "SIGINT", None), getattr(signal, "SIGTERM", None), getattr(signal, "SIGHUP", None))
    if s is not None
)
#: Seconds between two looks at a main thread that was in code an exception must not be raised from.
RETRY_SECONDS = 0.05
#: Modules in whose frames (anywhere on the stack) an interruption waits: the import
#: machinery, and the compiler of the kernels and its ctypes callbacks.
UNSAFE_MODULES = ("importlib", "numba", "llvmlite", "ctypes", "weakref")


class Interrupted(KeyboardInterrupt):
    """The run was ended by a signal; ``signum`` says which."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"ended by signal {signal.Signals(signum).name}")
        self.signum = signum

    @property
    def exit_code(self) -> int:
        """The shell's convention: 128 + the signal number."""
        return 128 + self.signum

    def __reduce__(self) -> tuple[object, ...]:  # picklable like the errors
        return (Interrupted, (self.signum,))


def unsafe_frame(frame: FrameType | None) -> bool:
    """Whether an exception raised in ``frame`` could be swallowed or turned into another error.

    True when the frame, or any frame below it, runs in one of
    :data:`UNSAFE_MODULES` (an import in progress, a kernel being compiled or
    loaded, a ctypes callback) or is a finalizer (``__del__``).
    """
    f = frame
    while f is not None:
        name = f.f_globals.get("__name__") or ""
        if f.f_code.co_name == "__del__" or f.f_code.co_filename.startswith("<frozen importlib"):
            return True
        if name.split(".", 1)[0] in UNSAFE_MODULES:
            return True
        f = f.f_back
    return False


def interruption_of(exc: BaseException) -> KeyboardInterrupt | None:
    """The interruption ``exc`` carries, itself or as its cause or context (None if none).

    C code that runs a signal handler but returns a result turns the handler's
    exception into ``SystemError`` with the interruption as its cause.
    """
    seen: set[int] = set()
    e: BaseException | None = exc
    while e is not None and id(e) not in seen:
        if isinstance(e, KeyboardInterrupt):
            return e
        seen.add(id(e))
        e = e.__cause__ or e.__context__
    return None


class _Handler:
    """The handler of one :func:`signals_as_interrupts` block: raise now, or once it is safe to."""

    def __init__(self) -> None:
        self.pending: int | None = None
        self.raised = False
        self._timer: threading.Timer | None = None

    def __call__(self, signum: int, frame: FrameType | None) -> None:
        if self.raised:
            return  # the run is already unwinding; its cleanup holds signals back itself
        if self.pending is None:
            self.pending = signum
        if unsafe_frame(frame):
            self._retry()
            return
        self.raise_pending()

    def _retry(self) -> None:
        signum = self.pending
        if signum is None or (self._timer is not None and self._timer.is_alive()):
            return
        # interrupt_main() trips the signal for the main thread without sending one:
        # the handler runs again at the main thread's next bytecode.
        self._timer = threading.Timer(RETRY_SECONDS, _thread.interrupt_main, (signum,))
        self._timer.daemon = True
        self._timer.start()

    def cancel(self) -> None:
        """Stop asking again (the block is left)."""
        if self._timer is not None:
            self._timer.cancel()

    def raise_pending(self) -> None:
        """Raise the pending interruption (if any)."""
        if self.pending is None or self.raised:
            return
        self.raised = True
        if self._timer is not None:
            self._timer.cancel()
        raise Interrupted(self.pending)


@contextlib.contextmanager
def signals_as_interrupts() -> Iterator[None]:
    """Within the block, SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` (main thread only).

    A signal that arrives where an exception must not be raised is raised a
    moment later, once the main thread is back in ordinary code, or on leaving
    the block.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    handler = _Handler()
    old = {s: signal.signal(s, handler) for s in HANDLED}
    try:
        yield
        handler.raise_pending()
    finally:
        handler.cancel()
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def deferred_signals() -> Iterator[None]:
    """Hold SIGINT, SIGTERM and SIGHUP back for the block (a cleanup that must finish)."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, set(HANDLED))
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)

"""Signals as interruptions: raised where an exception can be, never inside an import or a kernel's callback."""

from __future__ import annotations

import os
import signal
import sys
import textwrap
import threading
import time

import pytest

from knitcad.cli import main
from knitcad.cli.signals import Interrupted, interruption_of, signals_as_interrupts, unsafe_frame


def _frame_in(module_name: str, code_name: str = "f") -> object:
    """A live frame of a function defined in a module of that name."""
    ns: dict[str, object] = {"__name__": module_name, "sys": sys}
    exec(f"def {code_name}():\n    return sys._getframe()\n", ns)
    return ns[code_name]()  # type: ignore[operator]


def test_frames_of_the_import_machinery_the_compiler_and_finalizers_are_unsafe() -> None:
    assert unsafe_frame(_frame_in("numba.core.serialize"))
    assert unsafe_frame(_frame_in("llvmlite.binding.executionengine"))
    assert unsafe_frame(_frame_in("importlib._bootstrap"))
    assert unsafe_frame(_frame_in("somewhere", "__del__"))
    assert not unsafe_frame(_frame_in("knitcad.solve.energy"))
    assert not unsafe_frame(sys._getframe())


def test_an_interruption_hidden_as_the_cause_of_another_error_is_found() -> None:
    try:
        try:
            raise Interrupted(signal.SIGTERM)
        except Interrupted as exc:
            raise SystemError("returned a result with an exception set") from exc
    except SystemError as outer:
        found = interruption_of(outer)
    assert isinstance(found, Interrupted) and found.exit_code == 143
    assert interruption_of(ValueError("x")) is None


def _wait_for_interruption(seconds: float = 10.0) -> None:
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        sum(range(1000))  # ordinary bytecode: where the handler may raise


MODULE = textwrap.dedent(
    """
    import os, signal, time
    STARTED = True
    os.kill(os.getpid(), signal.SIGTERM)
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < 0.3:  # the import goes on while the signal is pending
        sum(range(1000))
    DONE = True
    """
)


def test_a_signal_during_an_import_is_raised_once_the_import_is_done(tmp_path, monkeypatch) -> None:
    """SIGTERM while a module is being imported: the import completes, then the run is interrupted.

    Raised inside the import, the interruption aborted it (for a C extension
    such as OpenCascade's, as ``ImportError: initialization failed``).
    """
    (tmp_path / "knitcad_signal_probe.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("knitcad_signal_probe", None)
    with pytest.raises(Interrupted) as caught:
        with signals_as_interrupts():
            import knitcad_signal_probe  # noqa: F401

            _wait_for_interruption()
    assert caught.value.exit_code == 143
    probe = sys.modules.get("knitcad_signal_probe")
    assert probe is not None and getattr(probe, "DONE", False), "the import was cut short"


def test_a_signal_left_pending_is_raised_on_leaving_the_block(tmp_path, monkeypatch) -> None:
    (tmp_path / "knitcad_signal_probe2.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("knitcad_signal_probe2", None)
    with pytest.raises(Interrupted):
        with signals_as_interrupts():
            import knitcad_signal_probe2  # noqa: F401
    assert getattr(sys.modules["knitcad_signal_probe2"], "DONE", False)


@pytest.fixture(scope="module")
def energy():
    """The energy function of one unit cell (its kernel compiled), and its start point."""
    from knitcad.knit.unit_cells import ALL_CONTEXTS
    from knitcad.params import FabricParams
    from knitcad.solve.energy import DEFAULT_WEIGHTS, energy_function
    from knitcad.solve.unit_cells import unit_cell_contacts, unit_cell_curveset, unit_cell_map

    params = FabricParams()
    cmap = unit_cell_map(ALL_CONTEXTS[0], params)
    cs = unit_cell_curveset(cmap)
    contacts = unit_cell_contacts(cs, cs.nodes(cmap.x0))
    R, D, ell = params.yarn_radius, params.contact_distance, params.course_spacing
    fun = energy_function(cs, contacts, R, D, ell, DEFAULT_WEIGHTS)
    fun(cmap.x0)
    return fun, cmap.x0


@pytest.mark.parametrize("delay", [0.0, 0.003, 0.007, 0.011, 0.02, 0.03, 0.05, 0.08])
def test_a_signal_during_compiled_calls_is_an_interruption(energy, delay) -> None:
    """SIGTERM while the cost function runs its kernel: Interrupted, never SystemError.

    The compiled energy calls back into Python (numba rebuilding a constant);
    a handler raising there gave ``SystemError: CPUDispatcher(<function
    energy>) returned a result with an exception set`` (3 runs in 3 of
    ``knitcad build jersey:8x8``, killed in the relaxation).
    """
    fun, x0 = energy
    started = threading.Event()

    def send() -> None:
        started.wait()
        time.sleep(delay)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=send, daemon=True).start()
    with pytest.raises(Interrupted):
        with signals_as_interrupts():
            started.set()
            t0 = time.perf_counter()
            while time.perf_counter() - t0 < 30:
                fun(x0)


def test_debug_shows_the_traceback_and_keeps_the_exit_code(tmp_path, capsys) -> None:
    assert main(["--debug", "build", "jersy", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" in err and err.rstrip().splitlines()[-1].startswith("knitcad: error: unknown preset")
    assert not (tmp_path / "o").exists()

"""A mesh is counted from its own options before a node is made; the tet worker leaves nothing outside --out."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import knitcad
from knitcad.cli import main
from knitcad.params import FabricParams
from knitcad.sizing import mesh_estimate


@pytest.mark.parametrize(
    "options",
    [
        ["--element-size", "1e-9"],
        ["--element-size", "0.001"],
        ["--around", "1000"],
        ["--elements", "tet", "--element-size", "0.001"],
    ],
    ids=["size-1e-9", "size-0.001", "around-1000", "tet-size-0.001"],
)
def test_a_mesh_too_large_is_refused_before_any_work(options, tmp_path, capsys, error_line) -> None:
    """Before: 1e-9 asked for 942 GiB after 4 s (``internal error: MemoryError``, no report); 0.001 ran
    over 90 s to 2.6 GB, --around 1000 over 120 s, until killed."""
    out = tmp_path / "D"
    t0 = time.perf_counter()
    assert main(["mesh", "kp;pk", *options, "--out", str(out)]) == 2
    assert time.perf_counter() - t0 < 30
    line = error_line(capsys.readouterr().err)
    assert "meshed into about" in line and "nodes" in line and "--force-size" in line and "--element-size" in line
    assert not out.exists()


def test_a_forced_mesh_that_runs_out_of_memory_is_a_failure_with_its_report(tmp_path) -> None:
    """--element-size 1e-9 forced past the estimate: exit 1 and a failed report.json naming the stage.

    Before: ``internal error: MemoryError: Unable to allocate 942. GiB`` (exit 1), no report.
    """
    import json
    import resource

    def limited() -> None:  # the allocation fails whatever the machine's memory and overcommit
        resource.setrlimit(resource.RLIMIT_AS, (6 * 2**30, 6 * 2**30))

    out = tmp_path / "D"
    argv = ["mesh", "kp;pk", "--element-size", "1e-9", "--force-size", "--load", "none", "--out", str(out)]
    r = subprocess.run(
        [sys.executable, "-m", "knitcad", *argv], capture_output=True, text=True, timeout=600, preexec_fn=limited
    )
    assert r.returncode == 1, r.stderr[-1000:]
    last = r.stderr.rstrip().splitlines()[-1]
    assert last.startswith("knitcad: error: out of memory in stage mesh") and f"kept in {out}: report.json" in last
    assert "internal error" not in r.stderr and "Traceback" not in r.stderr
    rep = json.loads((out / "report.json").read_text())
    assert rep["status"] == "failed" and rep["failure"]["stage"] == "mesh" and rep["files"] == ["report.json"]
    assert sorted(p.name for p in out.iterdir()) == ["report.json"]


def test_the_mesh_estimate_bounds_a_real_mesh_from_above(tmp_path) -> None:
    """Hexahedra of kp;pk at 8 and 16 around: the estimate at or above the nodes made, within three times."""
    from knitcad.fea.options import MeshOptions

    fabric = knitcad.build("kp;pk")
    p = FabricParams()
    for around in (8, 16):
        run = fabric.mesh(tmp_path / f"m{around}", MeshOptions(around=around, load="none"))
        est = mesh_estimate(4, p.peirce_loop_length, p.yarn_radius, around=around)
        assert run.mesh.n_nodes <= est.nodes <= 3 * run.mesh.n_nodes, (around, run.mesh.n_nodes, est.nodes)


def test_a_study_mesh_is_counted_from_its_options(tmp_path) -> None:
    from knitcad.errors import StudyError
    from knitcad.studies.study import load_study

    with pytest.raises(StudyError, match="meshed into about"):
        load_study({"pattern": "kp;pk", "outputs": {"mesh": {"element-size": 1e-6}}})
    load_study({"pattern": "kp;pk", "outputs": {"mesh": {"element-size": 0.5}}})


def _children(pid: int) -> list[int]:
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(x) for x in text.split()]


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
    except OSError:
        return ""


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_sigkill_during_a_tet_mesh_leaves_no_worker_and_nothing_outside_out(tmp_path) -> None:
    """Before: a ``knitcad-gmsh-XXXX`` folder (3.4 MB) stayed in the system temp directory, the gmsh
    worker kept running, and the next run did not clean it."""
    out = tmp_path / "D"
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    env = {**os.environ, "TMPDIR": str(tmp)}
    proc = subprocess.Popen(
        # A fine mesh (about a minute of gmsh): the worker is still meshing when its parent dies.
        [sys.executable, "-m", "knitcad", "mesh", "kp;pk", "--elements", "tet", "--element-size", "0.15"]
        + ["--out", str(out), "--workers", "1"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    assert proc.stderr is not None
    for line in proc.stderr:
        if line.startswith("mesh ..."):
            break
    else:
        pytest.fail("the mesh stage never started")
    worker = None
    t0 = time.perf_counter()
    while worker is None and time.perf_counter() - t0 < 120:
        worker = next((c for c in _children(proc.pid) if "gmsh_worker" in _cmdline(c)), None)
        time.sleep(0.05)
    assert worker is not None, "no gmsh worker started"
    proc.send_signal(signal.SIGKILL)
    proc.wait(30)
    t0 = time.perf_counter()
    while Path(f"/proc/{worker}").exists() and "gmsh_worker" in _cmdline(worker) and time.perf_counter() - t0 < 10:
        time.sleep(0.1)
    assert "gmsh_worker" not in _cmdline(worker), "the gmsh worker outlived its parent"
    assert list(tmp.iterdir()) == []  # its temporary folder was under --out, not in TMPDIR
    staged = [p for p in out.iterdir() if p.name.startswith(".knitcad-tmp-")]
    assert staged and any((s / n).is_dir() for s in staged for n in os.listdir(s) if n.startswith(".knitcad-gmsh-"))
    # The next run into --out removes what the killed one left.
    assert main(["mesh", "kp;pk", "--out", str(out), "--load", "none", "--quiet"]) == 0
    assert not [p for p in out.iterdir() if p.name.startswith(".knitcad-")]

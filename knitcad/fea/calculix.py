"""Run CalculiX (``ccx``) on an input deck and read back the reaction forces.

:func:`run_calculix` runs ``ccx -i <job>`` in a work directory (with
``OMP_NUM_THREADS``), under a timeout, and checks that the job finished:
return code 0, ``Job finished`` in its output, no ``*ERROR`` line, and the
``.sta`` file reaching the end of the step. It parses the total forces that
``*NODE PRINT, NSET=..., TOTALS=ONLY`` with ``RF`` writes to the ``.dat`` file
(one block per converged increment). Any failure raises :class:`CalculixError`
(a :class:`~knitcad.errors.SolverError`) with the tail of the solver output --
unless ``require_complete=False``: then a run that stops early (no
convergence, timeout) returns a result with ``completed=False``, the
increments that did converge and the reason, so the caller can keep the curve
up to there. :func:`read_frd_displacements` reads the last nodal
displacement block of the ``.frd`` file (``*NODE FILE`` U).
"""

from __future__ import annotations

import math
import os
import re
import resource
import shutil
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import SolverError

__all__ = [
    "CalculixError",
    "CalculixResult",
    "FrdDisplacements",
    "run_calculix",
    "parse_dat_totals",
    "parse_sta",
    "read_frd_displacements",
    "parse_dat_displacements",
]


class CalculixError(SolverError):
    """CalculiX is missing, failed, did not converge or timed out."""


@dataclass(frozen=True, eq=False)
class CalculixResult:
    """Outcome of one CalculiX job.

    ``reaction_forces`` maps a node set name (upper case, as CalculiX prints
    it) to its total force (fx, fy, fz) at the last output time;
    ``history`` maps it to ``(times, forces)`` arrays of every increment.
    ``increments`` lists ``(increment, attempts, iterations, total time)`` from
    the ``.sta`` file.
    """

    jobname: str
    workdir: Path
    returncode: int
    wall_time: float
    final_time: float
    reaction_forces: dict[str, np.ndarray]
    history: dict[str, tuple[np.ndarray, np.ndarray]]
    increments: list[tuple[int, int, int, float]] = field(default_factory=list)
    stdout_tail: str = ""
    completed: bool = True
    stop_reason: str = ""
    target_time: float | None = None
    equations: int | None = None
    cpu_time: float | None = None

    @property
    def dat_path(self) -> Path:
        """The job's ``.dat`` file (printed totals)."""
        return self.workdir / f"{self.jobname}.dat"

    @property
    def frd_path(self) -> Path:
        """The job's ``.frd`` file (field output)."""
        return self.workdir / f"{self.jobname}.frd"

    def reaction(self, *sets: str) -> np.ndarray:
        """Sum of the final total forces of the given node sets."""
        return np.sum([self.reaction_forces[s.upper()] for s in sets], axis=0)


_TOTAL_RE = re.compile(
    r"total force \(fx,fy,fz\) for set (\S+) and time\s+(\S+)\s*\n\s*\n?"
    r"\s*(\S+)\s+(\S+)\s+(\S+)",
    re.IGNORECASE,
)


def _float(s: str) -> float:
    # Fortran may write 1.0-100 for 1.0E-100
    try:
        return float(s)
    except ValueError:
        m = re.match(r"^([-+]?\d*\.?\d+)([-+]\d+)$", s)
        if m:
            return float(m.group(1) + "E" + m.group(2))
        raise


def parse_dat_totals(text: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Read the total forces per node set from a CalculiX ``.dat`` file.

    Returns ``{set: (times (k,), forces (k, 3))}`` from its
    ``total force (fx,fy,fz) for set ... and time ...`` blocks.
    """
    acc: dict[str, tuple[list[float], list[list[float]]]] = {}
    for m in _TOTAL_RE.finditer(text):
        name = m.group(1).upper()
        t = _float(m.group(2))
        f = [_float(m.group(k)) for k in (3, 4, 5)]
        ts, fs = acc.setdefault(name, ([], []))
        ts.append(t)
        fs.append(f)
    return {k: (np.array(ts), np.array(fs).reshape(-1, 3)) for k, (ts, fs) in acc.items()}


_NODAL_RE = re.compile(
    r"displacements \(vx,vy,vz\) for set (\S+) and time\s+(\S+)\s*\n\s*\n?"
    r"\s*(\d+)\s+(\S+)\s+(\S+)\s+(\S+)",
    re.IGNORECASE,
)


def parse_dat_displacements(text: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Read printed displacements of one-node sets from a CalculiX ``.dat`` file.

    Returns ``{set: (times (k,), displacement of the set's first node (k, 3))}``
    from its ``displacements (vx,vy,vz) for set ... and time ...`` blocks
    (``*NODE PRINT`` U), as the periodic decks print their reference nodes.
    """
    acc: dict[str, tuple[list[float], list[list[float]]]] = {}
    for m in _NODAL_RE.finditer(text):
        ts, us = acc.setdefault(m.group(1).upper(), ([], []))
        ts.append(_float(m.group(2)))
        us.append([_float(m.group(k)) for k in (4, 5, 6)])
    return {k: (np.array(ts), np.array(us).reshape(-1, 3)) for k, (ts, us) in acc.items()}


def parse_sta(text: str) -> list[tuple[int, int, int, float]]:
    """Converged increments ``(inc, attempts, iterations, total time)`` from a .sta file."""
    rows = []
    for line in text.splitlines():
        parts = line.split()
        if len(parts) >= 7 and parts[0].isdigit() and parts[1].isdigit():
            try:
                rows.append((int(parts[1]), int(parts[2].rstrip("U")), int(parts[3]), _float(parts[4])))
            except ValueError:
                continue
    return rows


def _total_step_time(deck: str) -> float | None:
    """Sum of the ``*STATIC`` step periods of a deck (None if it has none)."""
    lines = [ln.strip() for ln in deck.splitlines() if ln.strip() and not ln.startswith("**")]
    total, found = 0.0, False
    for k, ln in enumerate(lines):
        if ln.upper().split(",")[0].strip() == "*STATIC":
            found = True
            period = 1.0
            if k + 1 < len(lines) and not lines[k + 1].startswith("*"):
                fields = [f.strip() for f in lines[k + 1].split(",")]
                if len(fields) > 1 and fields[1]:
                    period = _float(fields[1])
            total += period
    return total if found else None


def _tail(text: str, n: int = 25) -> str:
    return "\n".join(text.strip().splitlines()[-n:])


@dataclass(frozen=True, eq=False)
class FrdDisplacements:
    """One nodal displacement block of a CalculiX ``.frd`` file.

    Attributes
    ----------
    time : float
        Step time of the block.
    node_ids : (n,) int
        Node numbers (1-based, as in the deck).
    values : (n, 3) float
        Displacements (mm).
    """

    time: float
    node_ids: np.ndarray
    values: np.ndarray


def read_frd_displacements(path: str | os.PathLike) -> FrdDisplacements | None:
    """Return the last complete ``DISP`` block of an ASCII ``.frd`` file (None if it has none).

    Data lines are fixed-width (``-1``, node id i10, values e12.5), values
    may touch each other, so the columns are cut by position.
    """
    last: FrdDisplacements | None = None
    t = math.nan
    ids: list[int] = []
    vals: list[tuple[float, float, float]] = []
    in_disp = False
    try:
        fh = open(path, errors="replace")
    except FileNotFoundError:
        return None
    with fh:
        for line in fh:
            code = line[:5].strip()
            if line[:7].strip() == "100CL":
                parts = line.split()
                try:
                    t = _float(parts[2])
                except (IndexError, ValueError):
                    t = math.nan
            elif code == "-4":
                in_disp = line.split()[1].upper() == "DISP"
                ids, vals = [], []
            elif in_disp and code == "-1":
                try:
                    ids.append(int(line[3:13]))
                    vals.append((_float(line[13:25]), _float(line[25:37]), _float(line[37:49])))
                except ValueError:
                    in_disp = False  # a truncated line: the block was cut off by a kill
            elif in_disp and code == "-3":
                last = FrdDisplacements(t, np.array(ids, dtype=np.int64), np.array(vals, dtype=float).reshape(-1, 3))
                in_disp = False
    return last


def run_calculix(
    inp_path: str | os.PathLike,
    workdir: str | os.PathLike | None = None,
    *,
    timeout: float = 600,
    threads: int = 2,
    ccx: str = "ccx",
    step_time: float | str | None = "auto",
    require_complete: bool = True,
) -> CalculixResult:
    """Run ``ccx -i <job>`` on ``inp_path`` in ``workdir`` and check it.

    Parameters
    ----------
    inp_path
        The ``.inp`` deck; copied into ``workdir`` if it lives elsewhere.
    workdir
        Where CalculiX writes ``.dat``/``.frd``/``.sta``/``.cvg``
        (default: the deck's directory).
    timeout
        Seconds before the solver is killed.
    threads
        ``OMP_NUM_THREADS`` (and ``CCX_NPROC_EQUATION_SOLVER``).
    ccx
        The executable (name on PATH or path).
    step_time
        The total time the ``.sta`` file must reach (within 1e-6):
        ``"auto"`` sums the periods of the deck's ``*STATIC`` steps
        (default 1.0 each), a number is taken as is, None skips the check.
    require_complete
        If False, a run that stops early (timeout, no convergence, step not
        completed) returns a result with ``completed=False``, the totals of
        the increments that converged and ``stop_reason``, instead of raising.

    Raises
    ------
    CalculixError
        ccx missing, or (with ``require_complete``) nonzero exit, ``*ERROR``
        in the output, no ``Job finished``, step not completed, timeout, or
        no reaction totals in the ``.dat`` file.
    """
    exe = shutil.which(ccx)
    if exe is None:
        raise CalculixError(f"CalculiX executable '{ccx}' not found on PATH")
    inp = Path(inp_path).resolve()
    if not inp.is_file():
        raise CalculixError(f"no such input deck: {inp}")
    wd = Path(workdir).resolve() if workdir is not None else inp.parent
    wd.mkdir(parents=True, exist_ok=True)
    job = inp.stem
    if inp.parent != wd:
        shutil.copyfile(inp, wd / inp.name)
    for ext in (".dat", ".sta", ".cvg", ".frd"):
        try:
            (wd / f"{job}{ext}").unlink()
        except FileNotFoundError:
            pass
    env = dict(os.environ)
    env["OMP_NUM_THREADS"] = str(int(threads))
    env["CCX_NPROC_EQUATION_SOLVER"] = str(int(threads))
    t0 = time.monotonic()
    ru0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    timed_out = False
    try:
        proc = subprocess.run(
            [exe, "-i", job],
            cwd=wd,
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            timeout=timeout,
            text=True,
            errors="replace",
        )
        out, returncode = proc.stdout or "", proc.returncode
    except subprocess.TimeoutExpired as exc:
        raw = exc.stdout or ""
        out = raw.decode(errors="replace") if isinstance(raw, bytes) else raw
        if require_complete:
            raise CalculixError(f"CalculiX timed out after {timeout:g} s on {inp.name}:\n{_tail(out)}") from None
        timed_out, returncode = True, -9
    wall = time.monotonic() - t0
    ru1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (ru1.ru_utime - ru0.ru_utime) + (ru1.ru_stime - ru0.ru_stime)
    (wd / f"{job}.out").write_text(out)
    sta_file = wd / f"{job}.sta"
    sta_text = sta_file.read_text(errors="replace") if sta_file.exists() else ""
    errors = [ln.strip() for ln in out.splitlines() if "*ERROR" in ln]
    target: float | None = (
        _total_step_time(inp.read_text(errors="replace")) if step_time == "auto" else step_time  # type: ignore[assignment]
    )
    increments = parse_sta(sta_text)
    final_time = increments[-1][3] if increments else 0.0
    reasons: list[str] = []
    if timed_out:
        reasons.append(f"timed out after {timeout:g} s")
    else:
        if returncode != 0:
            reasons.append(f"exit code {returncode}")
        reasons += errors[:1]
        if "Job finished" not in out:
            reasons.append("no 'Job finished' in the output")
    if target is not None and not (increments and abs(final_time - target) <= 1e-6 * max(1.0, target)):
        reasons.append(f"reached time {final_time:g} of {target:g}")
    if reasons and require_complete:
        raise CalculixError(
            f"CalculiX failed on {inp.name} ({'; '.join(reasons)}):\n{_tail(out)}"
            + (f"\n--- {job}.sta ---\n{_tail(sta_text, 8)}" if sta_text else "")
        )
    dat_file = wd / f"{job}.dat"
    dat = dat_file.read_text(errors="replace") if dat_file.exists() else ""
    history = parse_dat_totals(dat)
    if not history and require_complete:
        raise CalculixError(
            f"CalculiX wrote no reaction totals to {dat_file.name} "
            f"(needs *NODE PRINT, NSET=..., TOTALS=ONLY with RF):\n{_tail(out, 10)}"
        )
    final = {k: fs[-1].copy() for k, (ts, fs) in history.items()}
    for k, v in final.items():
        if not np.all(np.isfinite(v)):
            if require_complete:
                raise CalculixError(f"CalculiX reaction total of set {k} is not finite: {v}")
            reasons.append(f"the reaction total of set {k} is not finite")
    m = re.search(r"number of equations\s*\n\s*(\d+)", out)
    return CalculixResult(
        jobname=job,
        workdir=wd,
        returncode=returncode,
        wall_time=wall,
        final_time=final_time,
        reaction_forces=final,
        history=history,
        increments=increments,
        stdout_tail=_tail(out, 15),
        completed=not reasons,
        stop_reason="; ".join(reasons),
        target_time=target,
        equations=int(m.group(1)) if m else None,
        cpu_time=cpu,
    )

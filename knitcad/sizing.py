"""How long a run will take and how much memory it needs, estimated before it starts.

The estimate is the stitch count times measured per-stitch costs, stage by
stage (:data:`COSTS`, the one table of them: ``scripts/bench.py`` measures the
figures and whoever changes a stage's cost updates its row). A run whose
estimate exceeds :data:`MAX_SECONDS` or :data:`MAX_MEMORY_FRACTION` of the
memory available when it starts is refused with one line naming the
estimate, unless the caller forces it (``--force-size``).

Standard library only.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

from .errors import UsageError

#: Longest run accepted without forcing, in seconds (2 hours).
MAX_SECONDS = 2 * 3600.0
#: Largest share of the memory available at start-up a run may plan to use.
MAX_MEMORY_FRACTION = 0.8
#: Most cases a study may have without forcing: counted before a case is built
#: (a 1000 x 1000 grid was still being checked after 120 s at 1.5 GB).
MAX_STUDY_CASES = 10_000
#: Longest a study may take on the workers it runs on, without forcing (24 hours).
MAX_STUDY_SECONDS = 24 * 3600.0


class Stage(Enum):
    """The stages whose cost grows with the stitch count."""

    RELAX = "relax"
    CENTRELINE_CHECKS = "centreline checks"
    SOLIDS = "solids"
    INTERFERENCE = "interference"
    STEP = "step"
    IGES = "iges"
    GLB = "glb"
    PREVIEW = "preview"
    MESH = "mesh"
    STRETCH = "stretch"


@dataclass(frozen=True)
class StageCost:
    """Cost of one stage per stitch: seconds, and megabytes held while it runs."""

    seconds: float
    megabytes: float


#: Per-stitch costs on the 2-core development machine, in one process, from
#: ``scripts/bench.py`` (jersey and random patterns, 16 to 4096 stitches; the
#: dearer of the two; memory is what the stage holds per stitch on top of
#: :data:`FIXED`). Workers divide the CAD stages' time when they start.
COSTS: dict[Stage, StageCost] = {
    # relaxation to stationarity (trust-region Newton, docs/minimizer.md), from
    # ``scripts/bench_relax.py`` at load 8: paper 4 x 4 2.2 s a stitch (a small fabric's
    # path is as long as a large one's), jersey 16 x 16 0.76 s, random 32 x 32 1.26 s;
    # about half that on a quiet machine. Memory: the factor (jersey 16 x 16: 299 MB peak).
    Stage.RELAX: StageCost(0.6, 1.0),
    Stage.CENTRELINE_CHECKS: StageCost(0.004, 0.05),
    Stage.SOLIDS: StageCost(0.012, 0.75),
    Stage.INTERFERENCE: StageCost(0.003, 0.75),
    Stage.STEP: StageCost(0.002, 0.75),
    Stage.IGES: StageCost(0.01, 0.9),
    # glb: measured on a loaded machine (paper 4 x 4: 4 s in one process; jersey 16 x 16:
    # 88 s on two workers); memory from its arrays (8 000 triangles a stitch at 0.05 R).
    Stage.GLB: StageCost(0.25, 1.0),
    Stage.PREVIEW: StageCost(0.004, 0.1),
    Stage.MESH: StageCost(0.5, 4.0),
    # stretch (the rod model), a fabric with free edges: jersey 8 x 8 tension-course to 30 % with the
    # default 50 steps took 1841 s in the run (29 s a stitch; 171 states, the machine at load 8), 700 MB.
    Stage.STRETCH: StageCost(30.0, 5.0),
}
#: A periodic cell's stages where they cost more than a free fabric's, per stitch of the repeat: its
#: pieces are split from the tubes and their cut faces paired (solids, the box's choice included), the
#: interference check and the preview run on the periodic cell tiled 3 x 3, and the relaxation sees periodic
#: images. From ``python scripts/bench.py --periodic --sizes 1 2 4 8 16 --kinds jersey random
#: --paper-runs 0 --workers 1`` (docs/data/bench_periodic.json) and ``knitcad build seed:2x2|paper|jersey:8x8
#: --periodic --workers 1``, the dearest at 16 stitches and more: solids 0.16-0.27 s a stitch,
#: interference 0.22-0.31 s, preview 0.02-0.08 s at 64 stitches and more (a small cell's preview is
#: mostly fixed cost);
#: peak memory 774 MB at 8 x 8 (4.3 MB a stitch over FIXED), 989 MB at 16 x 16.
PERIODIC_COSTS: dict[Stage, StageCost] = {
    # relaxation to stationarity: the paper's 4 x 4 cell 6.9 s (0.43 s a stitch of the repeat).
    Stage.RELAX: StageCost(0.6, 1.0),
    # stretch (the rod model, a periodic cell): jersey 1 x 1 to 50 % with the default 50 steps
    # (relaxation included) took 27-45 s on the loaded development machine; the cost per stitch of
    # the repeat grows with the contacts, so the dearer figure, with room.
    Stage.STRETCH: StageCost(60.0, 5.0),
    Stage.SOLIDS: StageCost(0.27, 4.0),
    Stage.INTERFERENCE: StageCost(0.31, 4.0),
    Stage.PREVIEW: StageCost(0.08, 1.0),
}
#: One local boolean of the interference check (own-face windows at a near
#: point; only where the centreline distance proves nothing, or with
#: ``--strict-cad`` at every near pair), and one analyzer run per 16 stitches.
SECONDS_PER_BOOLEAN = 1.0
#: What any run costs whatever its size: start-up and the eight unit cells; the interpreter and libraries.
FIXED = StageCost(3.0, 500.0)


@dataclass(frozen=True)
class Estimate:
    """A run's estimated cost.

    Attributes
    ----------
    stitches : int
        Stitches of the fabric.
    seconds : float
        Wall time.
    megabytes : float
        Peak resident memory.
    stages : tuple of Stage
        The stages counted.
    """

    stitches: int
    seconds: float
    megabytes: float
    stages: tuple[Stage, ...]


def estimate(stitches: int, stages: tuple[Stage, ...], *, periodic: bool = False) -> Estimate:
    """Estimate a run of ``stages`` on a fabric of ``stitches`` stitches (a periodic cell's repeat if ``periodic``).

    Time adds up over the stages; memory is the fixed part plus the most any
    one stage holds on top of the centrelines (stages release their work).

    Parameters
    ----------
    stitches : int
        Columns times rows.
    stages : tuple of Stage
        What the run does.
    periodic : bool
        The fabric is a periodic cell (:data:`PERIODIC_COSTS` where they differ).

    Returns
    -------
    Estimate
        Seconds and megabytes.
    """
    costs = {**COSTS, **PERIODIC_COSTS} if periodic else COSTS
    seconds = FIXED.seconds + stitches * sum(costs[s].seconds for s in stages)
    held = max((costs[s].megabytes for s in stages), default=0.0)
    return Estimate(stitches, seconds, FIXED.megabytes + stitches * held, tuple(stages))


#: Yarn per stitch over Peirce's loop length 2C + W + 5.94 d, for the mesh estimate: the model's loops
#: are 13 % longer at the paper's parameters (kp;pk 63 mm a stitch against 55.7; jersey 4 x 4 the same).
LOOP_OVER_PEIRCE = 1.15


@dataclass(frozen=True)
class MeshCosts:
    """What a mesh costs per node, and how many nodes it has, from ``knitcad mesh 'kp;pk'`` runs.

    Hexahedra: the yarn is cut into stations every ``h`` along it, each an
    O-grid of about max(12, N^2 / 4) cells (N around: 12 at 8, 35 at 16, 237
    at 32 measured), with 5.3 nodes a cell for 20-node types (1.45 for 8-node).
    Tetrahedra: gmsh fills the volume with about 6 V / h^3 tetrahedra (5.9 at
    h = R / 2, 5.1 at R / 4), 2 V / h^3 nodes for C3D4 and 12 V / h^3 for C3D10
    (an upper bound of the measured 1.7 and 10). Time and memory per node: the
    dearest seen, hexahedra 0.1 ms and 1 kB (around 32: 177,000 nodes in 11 s
    and 75 MB), tetrahedra 1 ms and 3 kB (h = R / 4: 78,000 nodes in 45 s, C3D10
    90,000 in 46 s; the gmsh worker's memory included).
    """

    hex_seconds_per_node: float = 1e-4
    hex_megabytes_per_node: float = 1e-3
    tet_seconds_per_node: float = 1e-3
    tet_megabytes_per_node: float = 3e-3


MESH_COSTS = MeshCosts()


@dataclass(frozen=True)
class MeshEstimate:
    """A mesh's estimated size: nodes, seconds, megabytes (see :class:`MeshCosts`)."""

    nodes: float
    seconds: float
    megabytes: float


def mesh_estimate(
    stitches: int,
    loop_length: float,
    radius: float,
    *,
    elements: str = "hex",
    element_size: float | None = None,
    around: int = 8,
    quadratic: bool = True,
    costs: MeshCosts = MESH_COSTS,
) -> MeshEstimate:
    """Estimate the mesh of a fabric from its options, before a node is made.

    Parameters
    ----------
    stitches : int
        Columns times rows.
    loop_length : float
        Peirce's loop length 2C + W + 5.94 d (mm): the yarn per stitch is about
        :data:`LOOP_OVER_PEIRCE` times it.
    radius : float
        Yarn radius R (mm).
    elements : str
        ``hex`` or ``tet``.
    element_size : float, optional
        Station spacing (hex; default 2R quadratic, R linear) or maximum size (tet; default R / 2).
    around : int
        Hexahedra: element edges around the yarn.
    quadratic : bool
        20-node hexahedra or 10-node tetrahedra.

    Returns
    -------
    MeshEstimate
        Nodes, seconds and megabytes (floats: a tiny element size gives astronomical
        figures, not an overflow).
    """
    length = stitches * LOOP_OVER_PEIRCE * loop_length
    if elements == "tet":
        h = float(element_size) if element_size is not None else radius / 2.0
        nodes = (12.0 if quadratic else 2.0) * math.pi * radius**2 * length / h**3
        return MeshEstimate(nodes, nodes * costs.tet_seconds_per_node, nodes * costs.tet_megabytes_per_node)
    h = float(element_size) if element_size is not None else (2.0 if quadratic else 1.0) * radius
    cells = length / h * max(12.0, around * around / 4.0)
    nodes = cells * (5.3 if quadratic else 1.45)
    return MeshEstimate(nodes, nodes * costs.hex_seconds_per_node, nodes * costs.hex_megabytes_per_node)


def with_mesh(est: Estimate, mesh: MeshEstimate) -> Estimate:
    """The run's estimate with its mesh: the mesh's time added, its memory held on top of :data:`FIXED`."""
    stages = est.stages if Stage.MESH in est.stages else (*est.stages, Stage.MESH)
    return Estimate(
        est.stitches, est.seconds + mesh.seconds, max(est.megabytes, FIXED.megabytes + mesh.megabytes), stages
    )


def available_megabytes() -> float | None:
    """Return the memory available now (``MemAvailable`` of /proc/meminfo), or None if unknown."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return float(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        pass
    try:
        return float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")) / 2**20
    except (ValueError, OSError, AttributeError):
        return None


class SizeError(UsageError):
    """A run is estimated to take too long or need too much memory."""


def check_study_cases(n_cases: int, *, flag: str = "--force-size", force: bool = False) -> None:
    """Refuse a study of more than :data:`MAX_STUDY_CASES` cases (counted before any is built), unless forced.

    Raises
    ------
    SizeError
        Too many cases.
    """
    if force or n_cases <= MAX_STUDY_CASES:
        return
    raise SizeError(
        f"the study has {n_cases:,} cases, more than the {MAX_STUDY_CASES:,} a study may have; "
        f"split it into smaller studies, or {flag} to run it anyway"
    )


def check_study_time(
    n_cases: int, seconds: float, workers: int, *, flag: str = "--force-size", force: bool = False
) -> None:
    """Refuse a study whose cases take more than :data:`MAX_STUDY_SECONDS` on ``workers`` workers, unless forced.

    Parameters
    ----------
    n_cases : int
        Cases to run.
    seconds : float
        Their estimated time, summed (one worker).
    workers : int
        Worker threads they run on.

    Raises
    ------
    SizeError
        The estimate is too long.
    """
    wall = seconds / max(1, workers)
    if force or wall <= MAX_STUDY_SECONDS:
        return
    raise SizeError(
        f"the study's {n_cases:,} cases are estimated to take {format_duration(wall)} on {workers} "
        f"worker{'s' if workers != 1 else ''} ({format_duration(seconds)} of work), beyond "
        f"{format_duration(MAX_STUDY_SECONDS)}; run fewer or smaller cases, more workers, or {flag} to run it anyway"
    )


def format_duration(seconds: float) -> str:
    """A duration as people read it: ``45 s`` below 2 minutes, ``75 min`` below 2 hours, then ``2.5 h``."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def is_quadratic(elements: str, element_type: str | None = None, order: int = 1) -> bool:
    """Whether a mesh's elements carry mid-edge nodes (C3D20, C3D20R, C3D10): hexahedra by default, tetrahedra of order 2."""
    if element_type:
        return element_type.upper() in ("C3D20", "C3D20R", "C3D10")
    return elements != "tet" or order == 2


def check_size(
    est: Estimate,
    *,
    what: str,
    flag: str = "--force-size",
    available: float | None = None,
    force: bool = False,
    hint: str = "use a smaller pattern",
) -> None:
    """Refuse a run whose estimate exceeds the limits, unless forced.

    Parameters
    ----------
    est : Estimate
        The run's estimate.
    what : str
        The fabric, as the message names it (``"pattern 500 x 500"``).
    flag : str
        How the caller forces the run, for the message.
    available : float, optional
        Megabytes available (default :func:`available_megabytes`).
    force : bool
        Go ahead whatever the estimate.
    hint : str
        How to make the run smaller, for the message.

    Raises
    ------
    SizeError
        The estimate exceeds :data:`MAX_SECONDS` or :data:`MAX_MEMORY_FRACTION`
        of the available memory.
    """
    if force:
        return
    avail = available_megabytes() if available is None else available
    too_long = est.seconds > MAX_SECONDS
    too_big = avail is not None and est.megabytes > MAX_MEMORY_FRACTION * avail
    if not (too_long or too_big):
        return
    limits = f"{format_duration(MAX_SECONDS)}"
    if avail is not None:
        limits += f" and {MAX_MEMORY_FRACTION:.0%} of the {avail / 1024:.1f} GB available now"
    raise SizeError(
        f"{what} ({est.stitches:,} stitches) is estimated to take {format_duration(est.seconds)} and "
        f"{est.megabytes / 1024:.1f} GB, beyond the limits ({limits}); "
        f"{hint}, or {flag} to run it anyway"
    )

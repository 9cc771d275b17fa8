"""Read ``yarns.json`` back into centrelines: the inverse of :mod:`knitcad.io.yarns_json`.

The file's Catmull-Rom polygons rebuild each course's
:class:`~knitcad.geometry.centreline.YarnPath`; its Bezier segments, which
are what a reader without knitcad uses, are checked to be those polygons'
(a file edited by hand in one and not the other is refused).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ParameterError, PatternError, UsageError
from ..geometry.centreline import YarnPath
from ..geometry.periodic import PeriodicBox, Periods
from ..knit.assembly import FabricCentrelines
from ..knit.pattern import parse_pattern
from ..params import FabricParams
from .yarns_json import YARNS_FORMAT, YARNS_FORMAT_VERSION, YARNS_FORMAT_VERSION_PERIODIC

__all__ = ["BEZIER_MATCH", "YarnsFile", "read_yarns_json", "yarns_from_document"]

#: Largest difference (mm) allowed between a file's Bezier points and those of its Catmull-Rom polygon.
BEZIER_MATCH = 1e-9


@dataclass(frozen=True)
class YarnsFile:
    """The content of a ``yarns.json``.

    Attributes
    ----------
    centrelines : FabricCentrelines
        The courses (``periods`` set for a periodic cell; ``cells`` None).
    box : PeriodicBox or None
        A periodic cell's box, when the file has one.
    """

    centrelines: FabricCentrelines
    box: PeriodicBox | None


def read_yarns_json(path: str | os.PathLike[str]) -> YarnsFile:
    """Read a ``yarns.json`` written by knitcad.

    Parameters
    ----------
    path : path-like
        The file.

    Returns
    -------
    YarnsFile
        Its centrelines and box.

    Raises
    ------
    UsageError
        The file is missing, not JSON, not a knitcad yarns file, or
        inconsistent (see :func:`yarns_from_document`).
    """
    p = Path(path)
    try:
        doc = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UsageError(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UsageError(f"{p}: cannot read yarns.json ({exc})") from exc
    try:
        return yarns_from_document(doc)
    except UsageError as exc:
        raise UsageError(f"{p}: {exc}") from exc


def yarns_from_document(doc: Any) -> YarnsFile:
    """Rebuild the centrelines of a parsed ``yarns.json`` document.

    Parameters
    ----------
    doc : dict
        The document (:func:`knitcad.io.yarns_json.yarns_document`).

    Returns
    -------
    YarnsFile
        Its centrelines and box.

    Raises
    ------
    UsageError
        Not a knitcad yarns document, an unknown version, a missing or
        malformed field, or Bezier segments that are not the Catmull-Rom
        polygon's (to :data:`BEZIER_MATCH`).
    """
    if not isinstance(doc, dict) or doc.get("format") != YARNS_FORMAT:
        raise UsageError(f"not a knitcad yarns file (its 'format' is not {YARNS_FORMAT!r})")
    version = doc.get("format_version")
    if version not in (YARNS_FORMAT_VERSION, YARNS_FORMAT_VERSION_PERIODIC):
        raise UsageError(f"yarns format version {version!r} is not one this knitcad reads (1 or 2)")
    try:
        params = FabricParams(**doc["parameters"])
        pattern = parse_pattern(str(doc["pattern"]))
        courses = []
        for c in doc["courses"]:
            path = YarnPath(
                name=str(c["name"]),
                course=int(c["course"]),
                control_points=np.asarray(c["catmull_rom_points"], dtype=float),
                stitch_breaks=np.asarray(c["stitch_breaks"], dtype=np.int64),
            )
            bez = np.asarray(c["bezier_segments"], dtype=float)
            if bez.shape != path.bezier.shape or not np.allclose(bez, path.bezier, rtol=0.0, atol=BEZIER_MATCH):
                raise UsageError(f"{path.name}: its bezier_segments are not those of its catmull_rom_points")
            courses.append(path)
        periods = box = None
        block = doc.get("periodic")
        if block is not None:
            periods = Periods(float(block["periods"]["x"]), float(block["periods"]["y"]))
            if "box" in block:
                lo = block["box"]["min"]
                box = PeriodicBox(float(lo[0]), float(lo[1]), periods)
    except (KeyError, TypeError, ValueError, ParameterError, PatternError) as exc:
        raise UsageError(f"malformed yarns file ({type(exc).__name__}: {exc})") from exc
    if len(courses) != pattern.n_rows:
        raise UsageError(f"{len(courses)} courses for a pattern of {pattern.n_rows} rows")
    fabric = FabricCentrelines(pattern=pattern, params=params, courses=tuple(courses), periods=periods)
    return YarnsFile(centrelines=fabric, box=box)

"""The load cases of the deck, one class per kind, and the table from load names to them.

- :class:`~.small.SmallStep` (``small``): a small static pull of the top course.
- :class:`~.tension.TensionStep` (``tension-course``, ``tension-wale``): an
  NLGEOM tension test between two clamps.
- :class:`~.strain.PeriodicStep` (``strain-xx``, ``strain-yy``, ``strain-xy``):
  a periodic cell's macroscopic strain.
- :class:`~.model_only.NoStep` (``none``): the model only.

A new load case is a :class:`~.base.LoadCase` subclass in a module of its
own, its name in :class:`knitcad.loads.LoadName`, and its row in
:data:`LOAD_CASES`.
"""

from __future__ import annotations

from collections.abc import Mapping

from ...loads import LoadName
from ..options import MeshOptions
from .base import DeckContext, FabricExtent, LoadCase, StepPlan
from .model_only import NoStep
from .small import SmallStep
from .strain import PeriodicStep
from .tension import TensionStep

__all__ = [
    "LOAD_CASES",
    "DeckContext",
    "FabricExtent",
    "LoadCase",
    "NoStep",
    "PeriodicStep",
    "SmallStep",
    "StepPlan",
    "TensionStep",
    "load_case",
]

#: Each load the deck takes -> the class that writes it.
LOAD_CASES: Mapping[LoadName, type[LoadCase]] = {
    name: cls for cls in (SmallStep, TensionStep, NoStep, PeriodicStep) for name in cls.names
}


def load_case(load: LoadName, options: MeshOptions, fabric: FabricExtent) -> LoadCase:
    """The load case ``load`` with the choices of ``options`` for ``fabric``."""
    return LOAD_CASES[load].from_options(load, options, fabric)

"""``none``: the model data only, no step (for a deck the user loads in their own solver setup)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

from ...loads import LoadName
from ..options import MeshOptions
from .base import DeckContext, FabricExtent, LoadCase, StepPlan

__all__ = ["NoStep"]


@dataclass(frozen=True)
class NoStep(LoadCase):
    """No ``*STEP``: nodes, elements, sets, material, contact (and a periodic cell's constraints) only."""

    names: ClassVar[tuple[LoadName, ...]] = (LoadName.NONE,)
    kind: ClassVar[str] = "the model only"

    load: LoadName = field(default=LoadName.NONE, init=False)

    @classmethod
    def from_options(cls, load: LoadName, options: MeshOptions, fabric: FabricExtent) -> NoStep:
        """Nothing to choose."""
        return cls()

    def plan(self, deck: DeckContext) -> StepPlan:
        """Nothing to add."""
        return StepPlan()

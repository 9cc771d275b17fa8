"""What every yarn mesh answers about its courses, hexahedral or tetrahedral.

Numpy only: shared by :mod:`.hexmesh` and :mod:`.tetmesh`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Generic, Protocol, TypeVar

import numpy as np

from ..errors import ParameterError


class _Course(Protocol):
    @property
    def name(self) -> str: ...

    @property
    def n_elements(self) -> int: ...


C = TypeVar("C", bound=_Course)


class CourseMeshes(Generic[C]):
    """Counts and lookups over ``courses`` (one mesh per course) and ``nodes`` ((n, 3) float)."""

    nodes: np.ndarray
    courses: Sequence[C]

    @property
    def n_nodes(self) -> int:
        """Number of nodes."""
        return int(self.nodes.shape[0])

    @property
    def n_elements(self) -> int:
        """Number of elements over all courses."""
        return sum(c.n_elements for c in self.courses)

    @property
    def course_names(self) -> list[str]:
        """Course names, in course order."""
        return [c.name for c in self.courses]

    def course(self, key: int | str) -> C:
        """A course by index or name."""
        if isinstance(key, str):
            for c in self.courses:
                if c.name == key:
                    return c
            raise KeyError(key)
        return self.courses[key]

    def course_index(self, key: int | str) -> int:
        """The index of a course given by name or by index (negative counts from the end).

        Raises
        ------
        ParameterError
            No course of that name, or the index is out of range.
        """
        if isinstance(key, str):
            names = self.course_names
            if key not in names:
                raise ParameterError(f"no course named {key!r} (courses: {', '.join(names)})")
            return names.index(key)
        if not (-len(self.courses) <= key < len(self.courses)):
            raise ParameterError(f"course index {key} out of range (mesh has {len(self.courses)} courses)")
        return key % len(self.courses)

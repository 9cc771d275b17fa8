"""Deprecated names: the old spelling of a renamed public name, kept for one release.

Every rename is listed in ``CHANGELOG.md`` with its old name. An old name
still works and warns once per call site (:class:`DeprecationWarning`).
"""

from __future__ import annotations

import warnings
from typing import Any

__all__ = ["deprecated_alias", "warn_renamed"]


def warn_renamed(old: str, new: str, *, stacklevel: int = 3) -> None:
    """Warn that ``old`` is now ``new``."""
    warnings.warn(
        f"{old} is deprecated and will be removed in the next release: use {new}",
        DeprecationWarning,
        stacklevel=stacklevel,
    )


def deprecated_alias(new: str, *, owner: str, prop: bool = False) -> Any:
    """A class attribute that forwards to ``new`` and warns: a method, or a property with ``prop``.

    Parameters
    ----------
    new : str
        The attribute's new name on the same class.
    owner : str
        The class name, for the message (``FabricModel``).
    prop : bool
        Forward a property (read-only) rather than a method.
    """

    class _Alias:
        def __set_name__(self, cls: type, name: str) -> None:
            self.old = f"{owner}.{name}"

        def __get__(self, obj: Any, cls: type | None = None) -> Any:
            if obj is None:
                return self
            warn_renamed(self.old, f"{owner}.{new}")
            return getattr(obj, new)

    if prop:
        return _Alias()

    class _MethodAlias(_Alias):
        def __get__(self, obj: Any, cls: type | None = None) -> Any:
            if obj is None:
                return self
            method = getattr(obj, new)

            def forward(*args: Any, **kwargs: Any) -> Any:
                warn_renamed(self.old, f"{owner}.{new}")
                return method(*args, **kwargs)

            forward.__doc__ = f"Deprecated: use :meth:`{owner}.{new}`."
            return forward

    return _MethodAlias()

"""A sequence whose objects are built when first read, for the detections both integrations build in bulk."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any


class LazyObjects(Sequence):
    """``n`` objects, object ``k`` built by :meth:`_build` when first read and kept, so every reader sees one object.

    Subclasses build their host's object of row ``k``; a slice is the list of its objects.
    """

    __slots__ = ("_objects",)

    def __init__(self, n: int) -> None:
        self._objects: list[Any] = [None] * n

    def __len__(self) -> int:
        return len(self._objects)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        obj = self._objects[k]
        if obj is None:
            obj = self._objects[k] = self._build(k)
        return obj

    def _build(self, k: int) -> Any:
        """The object of row ``k``."""
        raise NotImplementedError

"""Frame-size arrays kept from one frame to the next, so the detector's intermediates are written in place.

A new array of a megabyte or more for each intermediate of each frame is memory the allocator may give back to the
system when the frame ends and take again, page by page, on the next one: about 2,500 page faults a frame at 640x512
with ``fine_kernel`` before the detector kept its arrays, a third of the frame's time on the development VM
(docs/speed.md). Each thread of the detector has its own :class:`FrameScratch`.
"""

from __future__ import annotations

import numpy as np

__all__ = ("FrameScratch",)


class FrameScratch:
    """Named arrays of one thread, kept from frame to frame.

    ``get`` returns the same array for the same name, shape and dtype; its contents are what the last frame left
    there. An array taken from it is valid until the next frame asks for the same name.
    """

    def __init__(self) -> None:
        self._arrays: dict[str, np.ndarray] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype=np.float32) -> np.ndarray:
        """The array kept under ``name``, new when there is none of this ``shape`` and ``dtype`` yet."""
        kept = self._arrays.get(name)
        if kept is None or kept.shape != shape or kept.dtype != dtype:
            kept = self._arrays[name] = np.empty(shape, dtype)
        return kept

    def put(self, name: str, array: np.ndarray) -> None:
        """Keep ``array`` under ``name`` from now on (an array its owner no longer reads, to be written next time)."""
        self._arrays[name] = array

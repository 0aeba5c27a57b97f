"""The AKKF pipeline's output decision (paper Sec. 3.2), shared by the Ultralytics and BoxMOT integrations.

Pure functions over track objects that expose ``is_activated``, ``start_frame``, ``end_frame`` (frame of the last
association) and ``state``; no library is imported here.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ("select_output_tracks",)


def select_output_tracks(
    tracked: Sequence[Any],
    lost: Sequence[Any],
    frame_id: int,
    *,
    tfps: bool,
    coast_frames: int,
    lost_state: Any,
) -> tuple[list[Any], list[Any]]:
    """Split this frame's tracks into those output with their state box and those output as coasted.

    Args:
        tracked: Tracks in the Tracked state (confirmed and unconfirmed), in the tracker's order.
        lost: Tracks in the lost pool.
        frame_id: The current frame number (1-based, as both libraries count).
        tfps: Transient false-positive suppression (Sec. 3.2.1). True: only confirmed (activated) tracks are output.
            False: tracks born this frame (``start_frame == frame_id``) are output too, as the original BoT-SORT did.
        coast_frames: ``tau_coast`` (Sec. 3.2.2): a lost track whose last association is at most this many frames
            ago is output with its predicted box; 0 switches coasting off.
        lost_state: The library's value of ``TrackState.Lost`` (long-lost or removed tracks never coast).

    Returns:
        ``(shown, coasted)``: lists of track objects; coasted rows carry detection index -1.
    """
    shown = [t for t in tracked if t.is_activated or (not tfps and t.start_frame == frame_id)]
    if not coast_frames:
        return shown, []
    coasted = [t for t in lost if t.state == lost_state and frame_id - t.end_frame <= coast_frames]
    return shown, coasted

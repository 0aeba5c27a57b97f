"""The AKKF pipeline's output decision (paper Sec. 3.2), shared by the Ultralytics and BoxMOT integrations.

Functions over track objects that expose ``is_activated``, ``start_frame``, ``end_frame`` (frame of the last
association) and ``state``; no library is imported here. The only state they keep is a track's hit count for
``coast_min_hit_rate`` (attributes ``akkf_hits`` and ``akkf_hit_frame`` on the track object).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ("hit_rate", "select_output_tracks")


def select_output_tracks(
    tracked: Sequence[Any],
    lost: Sequence[Any],
    frame_id: int,
    *,
    tfps: bool,
    coast_frames: int,
    lost_state: Any,
    coast_min_hit_rate: float = 0.0,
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
        coast_min_hit_rate: Above 0, a lost track coasts only if it was associated in at least this share of the
            frames since its birth (:func:`hit_rate`): flickering clutter and false tracks, detected now and then,
            are not carried through their gaps, while a target its detector finds in most frames is (issue 10).
            Call once per frame, after the frame's associations: it counts this frame's hits (a second call in the
            same frame counts nothing again).

    Returns:
        ``(shown, coasted)``: lists of track objects; coasted rows carry detection index -1.
    """
    shown = [t for t in tracked if t.is_activated or (not tfps and t.start_frame == frame_id)]
    if not coast_frames:
        return shown, []
    coasted = [t for t in lost if t.state == lost_state and frame_id - t.end_frame <= coast_frames]
    if coast_min_hit_rate > 0:
        _count_hits(tracked, frame_id)
        coasted = [t for t in coasted if hit_rate(t, frame_id) >= coast_min_hit_rate]
    return shown, coasted


def _count_hits(tracked: Sequence[Any], frame_id: int) -> None:
    """Add one hit to every track associated in frame ``frame_id``, once per frame."""
    for t in tracked:
        if t.end_frame == frame_id and getattr(t, "akkf_hit_frame", None) != frame_id:
            t.akkf_hit_frame = frame_id
            t.akkf_hits = getattr(t, "akkf_hits", 0) + 1


def hit_rate(track: Any, frame_id: int) -> float:
    """Share of the frames from ``track``'s birth to ``frame_id`` (both included) in which it was associated.

    The hits are those counted by :func:`select_output_tracks` with ``coast_min_hit_rate > 0`` (0 before any).
    """
    return getattr(track, "akkf_hits", 0) / max(1, frame_id - track.start_frame + 1)

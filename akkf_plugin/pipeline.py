"""The AKKF pipeline's output decision (paper Sec. 3.2), shared by the Ultralytics and BoxMOT integrations.

Functions over track objects that expose ``is_activated``, ``start_frame``, ``end_frame`` (frame of the last
association), ``state`` and ``tracklet_len`` (updates since the last activation or re-activation, as both libraries
count them); no library is imported here. The only state they keep is a lost track's hit count for
``coast_min_hit_rate`` (attributes ``akkf_hits_before``, ``akkf_run`` and ``akkf_run_end`` on the track object).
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
            are not carried through their gaps, while a target its detector finds in most frames is.
            Call it every frame, after the frame's associations (the hit count of :func:`hit_rate` relies on it);
            calling it again in the same frame changes nothing.

    Returns:
        ``(shown, coasted)``: lists of track objects; coasted rows carry detection index -1.
    """
    shown = [t for t in tracked if t.is_activated or (not tfps and t.start_frame == frame_id)]
    if not coast_frames:
        return shown, []
    coasted = [t for t in lost if t.state == lost_state and frame_id - t.end_frame <= coast_frames]
    if coast_min_hit_rate > 0:
        coasted = [t for t in coasted if hit_rate(t, frame_id) >= coast_min_hit_rate]
    return shown, coasted


def hit_rate(track: Any, frame_id: int) -> float:
    """Share of the frames from a lost ``track``'s birth to ``frame_id`` (both included) in which it was associated.

    A run of associations ends in the frame before the track is lost and holds ``tracklet_len + 1`` frames (the
    activation or re-activation, then one update per frame). A run is recorded the first time its end is seen here
    (any call in the frame after the loss: :func:`select_output_tracks` calls it for every track lost at most
    ``coast_frames`` frames ago, so each run is seen) and the run before it is added to the earlier hits; further
    calls count nothing again. Costs nothing for tracks that are followed.
    """
    end = track.end_frame
    if getattr(track, "akkf_run_end", None) != end:
        track.akkf_hits_before = getattr(track, "akkf_hits_before", 0) + getattr(track, "akkf_run", 0)
        track.akkf_run_end, track.akkf_run = end, track.tracklet_len + 1
    return (track.akkf_hits_before + track.akkf_run) / max(1, frame_id - track.start_frame + 1)

"""Scene and detector-model profiles for the synthetic swarm benchmark (one frozen dataclass each).

A :class:`Profile` bundles how a scene is laid out (:class:`SceneModel`) and how the simulated tiny-target detector
turns ground truth into detections (:class:`DetectorModel`). Every field is documented here and in ``docs/eval.md``;
the generator in :mod:`akkf_plugin.eval.scenes` reads nothing else. Sizes are pixels of a 640x512 frame, rates are
per target per frame unless stated otherwise.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ("PROFILES", "DetectorModel", "Profile", "SceneModel", "get_profile")


@dataclass(frozen=True)
class SceneModel:
    """How one scene is assembled from real Anti-UAV410 trajectories.

    Attributes:
        n_frames: Scene length in frames.
        width: Frame width (px).
        height: Frame height (px).
        n_targets: Inclusive range of the number of trajectories per ordinary scene.
        dense_every: Every ``dense_every``-th scene (indices ``dense_every-1, 2*dense_every-1, ...``) is dense;
            0 means no dense scenes.
        dense_targets: Inclusive range of the number of trajectories in a dense scene.
        box_px: ``(min, max)`` of the target's median box side sqrt(w*h) after shrinking; each trajectory draws
            its median side uniformly from this range and is shrunk about its mean centre by the matching factor
            (centres and sizes together, so the motion-to-size ratio of the real flight is kept). Every output
            w and h is finally clipped to this range.
        cross_fraction: Fraction of targets placed in crossing groups: the members of a group are translated so
            that at one common frame their centres lie within ``cross_spread_px`` of a common point.
        cross_group: Inclusive range of crossing-group sizes.
        cross_spread_px: Standard deviation (px) of the member centres about the crossing point at the crossing frame.
        late_start: Fraction of the scene in which a target's first frame is drawn uniformly (0: all start at 1).
        frame_rate: Written to ``seqinfo.ini`` (the source gives none; 25 is typical for this footage).
        formation_fraction: Fraction of targets (after the crossing groups) flown in formations: the members of a
            formation follow one leader's real path, offset by a ``grid`` or ``line``-abreast pattern, each with a
            small wobble from its own real trajectory; 0 means no formations (the easy and hard profiles).
        formation_size: Inclusive range of formation sizes.
        formation_spacing: Inclusive range of the spacing between neighbouring members, in box sides.
        formation_squeeze: Inclusive range of the factor the spacing reaches at the end of the scene (linearly from
            1 at the formation's first frame): below 1 the formation merges, above 1 it splits.
        formation_wobble: Scale of each member's own (shrunk) real trajectory added to the leader's path.
        stream_fraction: Fraction of formations paired into crossing streams: two formations whose leaders pass
            within ``cross_spread_px`` of a common point at one common frame.
    """

    n_frames: int = 300
    width: int = 640
    height: int = 512
    n_targets: tuple[int, int] = (4, 8)
    dense_every: int = 0
    dense_targets: tuple[int, int] = (50, 64)
    box_px: tuple[float, float] = (6.0, 16.0)
    cross_fraction: float = 0.5
    cross_group: tuple[int, int] = (2, 3)
    cross_spread_px: float = 4.0
    late_start: float = 0.3
    frame_rate: int = 25
    formation_fraction: float = 0.0
    formation_size: tuple[int, int] = (4, 9)
    formation_spacing: tuple[float, float] = (1.5, 3.0)
    formation_squeeze: tuple[float, float] = (0.5, 1.5)
    formation_wobble: float = 0.15
    stream_fraction: float = 0.5


@dataclass(frozen=True)
class DetectorModel:
    """A seeded model of a tiny-target detector's errors, applied to the ground truth of a scene.

    Attributes:
        recall_max: Detection probability of a large box (outside bursts).
        recall_min: Detection probability as the box area goes to 0.
        recall_area_px2: Area scale (px^2) of the recall curve
            ``p(A) = recall_min + (recall_max - recall_min) * (1 - exp(-A / recall_area_px2))``.
        burst_rate: Per-frame probability that a visible target enters a burst of consecutive misses.
        burst_len: Inclusive range (frames) of a burst's length, drawn uniformly.
        jitter_frac: Std of the centre noise on each axis, as a fraction of sqrt(w*h).
        size_jitter_frac: Std of the multiplicative noise on w and h (independently), e.g. 0.08 = 8 %.
        aspect_rate: Probability that a detection is an aspect-ratio anomaly: its w or h (either, 50/50) is
            multiplied by a factor drawn uniformly from ``aspect_scale``, keeping the centre (what DMNE targets).
        aspect_scale: Inclusive range of the anomaly's stretch factor.
        conf_mean: Mean confidence of an ordinary true detection (normal, clipped to ``[0.3, 1]``).
        conf_sd: Std of that confidence.
        low_conf_rate: Probability that a true detection instead gets a low score drawn uniformly from
            ``low_conf_range`` (below the first-association threshold; what ByteTrack's second stage recovers).
        low_conf_range: Score range of low-score true detections.
        fp_per_frame: Mean number (Poisson) of transient one-frame false positives per frame, uniformly placed,
            side drawn from ``box_px``-like sizes (what TFPS suppresses).
        fp_conf_range: Score range (uniform) of transient false positives.
        clutter_spots: Number of static clutter hot spots per scene (warm rooftops, birds in a tree line).
        clutter_on_prob: Per-frame probability that a hot spot fires (independently each frame, so it flickers).
        clutter_conf_range: Score range (uniform) of hot-spot detections.
        clutter_jitter_px: Std (px) of a hot spot's position noise per firing.
    """

    recall_max: float = 0.95
    recall_min: float = 0.55
    recall_area_px2: float = 60.0
    burst_rate: float = 0.01
    burst_len: tuple[int, int] = (2, 4)
    jitter_frac: float = 0.05
    size_jitter_frac: float = 0.06
    aspect_rate: float = 0.02
    aspect_scale: tuple[float, float] = (1.5, 2.2)
    conf_mean: float = 0.75
    conf_sd: float = 0.12
    low_conf_rate: float = 0.08
    low_conf_range: tuple[float, float] = (0.1, 0.25)
    fp_per_frame: float = 0.5
    fp_conf_range: tuple[float, float] = (0.25, 0.55)
    clutter_spots: int = 2
    clutter_on_prob: float = 0.3
    clutter_conf_range: tuple[float, float] = (0.25, 0.5)
    clutter_jitter_px: float = 1.0


@dataclass(frozen=True)
class Profile:
    """A named benchmark profile: the scene layout and the detector model."""

    name: str
    scene: SceneModel = field(default_factory=SceneModel)
    detector: DetectorModel = field(default_factory=DetectorModel)


PROFILES: dict[str, Profile] = {
    "easy": Profile(
        "easy",
        SceneModel(n_targets=(3, 6), box_px=(8.0, 16.0), cross_fraction=0.4),
        DetectorModel(recall_max=0.97, recall_min=0.75, burst_rate=0.005, jitter_frac=0.03, size_jitter_frac=0.04,
                      aspect_rate=0.01, low_conf_rate=0.05, fp_per_frame=0.2, clutter_spots=1, clutter_on_prob=0.2),
    ),
    "hard": Profile(
        "hard",
        SceneModel(n_targets=(6, 12), box_px=(6.0, 14.0), cross_fraction=0.6, dense_every=4),
        DetectorModel(recall_max=0.92, recall_min=0.45, recall_area_px2=80.0, burst_rate=0.02, burst_len=(2, 6),
                      jitter_frac=0.08, size_jitter_frac=0.1, aspect_rate=0.05, low_conf_rate=0.15,
                      fp_per_frame=1.5, clutter_spots=4, clutter_on_prob=0.35),
    ),
    # dense swarms: 80-100 targets of about 10 px per frame, most of them in formations (grids, lines
    # abreast, crossing streams, merging and splitting), pairs crossing within 1-2 box sides, the hard detector model
    "dense": Profile(
        "dense",
        SceneModel(n_targets=(90, 110), box_px=(8.0, 12.0), cross_fraction=0.2, cross_group=(2, 2),
                   cross_spread_px=3.0, late_start=0.0, formation_fraction=0.7, formation_size=(4, 12),
                   formation_spacing=(1.5, 3.0), formation_squeeze=(0.5, 1.6), formation_wobble=0.15,
                   stream_fraction=0.5),
        DetectorModel(recall_max=0.92, recall_min=0.45, recall_area_px2=80.0, burst_rate=0.02, burst_len=(2, 6),
                      jitter_frac=0.08, size_jitter_frac=0.1, aspect_rate=0.05, low_conf_rate=0.15,
                      fp_per_frame=1.5, clutter_spots=4, clutter_on_prob=0.35),
    ),
}


def get_profile(name: str) -> Profile:
    """The profile called ``name`` (easy, hard or dense); an unknown name is an error listing the known ones."""
    try:
        return PROFILES[name]
    except KeyError:
        raise ValueError(f"unknown profile '{name}'; known: {sorted(PROFILES)}") from None

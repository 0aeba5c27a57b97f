"""Validated tracker configurations: one frozen dataclass per tracker type, whose fields are the YAML keys.

Every field carries its allowed type and range as metadata, so the same table drives validation, the README's
key reference and the test that checks the shipped YAML files.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

from .association import MATCH_METRICS

__all__ = (
    "AKKFConfig",
    "BoTSORTHooksConfig",
    "ByteTrackHooksConfig",
    "ConfigError",
    "FilterParams",
)

# Keys Ultralytics adds to the parsed YAML at run time; accepted and ignored by validation.
RUNTIME_KEYS = frozenset({"device"})
GMC_METHODS = ("sparseOptFlow", "orb", "sift", "ecc", "none", None)


class ConfigError(ValueError):
    """A tracker configuration key is unknown, has the wrong type, or is out of range."""


def _key(default: Any, kind: type, low: float | None = None, high: float | None = None, *, open_low: bool = False,
         choices: tuple | None = None, doc: str = "") -> Any:  # pragma: no mutate block (runs at import)
    """A dataclass field that knows its type, its range ``[low, high]`` (``(low, high]`` if ``open_low``), choices."""
    if high is not None and low is None:
        raise TypeError("a key with an upper bound needs a lower bound")
    meta = {"kind": kind, "low": low, "high": high, "open_low": open_low, "choices": choices, "doc": doc}
    return field(default=default, metadata=meta)


def describe(f) -> str:
    """The allowed values of one config field, as a human-readable string (used in errors and the README)."""
    m = f.metadata
    if m["choices"] is not None:
        return "one of " + ", ".join(repr(c) for c in m["choices"])
    kind = m["kind"].__name__
    if m["low"] is None and m["high"] is None:
        return kind
    lo = f"{m['low']:g}"  # a bounded key always has a lower bound (_key)
    hi = "inf" if m["high"] is None else f"{m['high']:g}"
    return f"{kind} in {'(' if m['open_low'] else '['}{lo}, {hi}{')' if m['high'] is None else ']'}"


def _check(f, value: Any, where: str) -> Any:
    """Return ``value`` converted to the field's type, or raise ``ConfigError`` naming the key and allowed range."""
    m = f.metadata
    bad = ConfigError(f"{where}: invalid value {value!r} for key '{f.name}'; allowed: {describe(f)}")
    if m["choices"] is not None:
        if value not in m["choices"]:
            raise bad
        return value
    kind = m["kind"]
    if kind in (bool, str):
        if not isinstance(value, kind):
            raise bad
        return value
    return _check_number(m, value, bad)


def _check_number(m: Mapping[str, Any], value: Any, bad: ConfigError) -> float | int:
    """``value`` as the field's int/float type, within its range, else raise ``bad``."""
    kind = m["kind"]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise bad
    if kind is int:
        if isinstance(value, float) and not value.is_integer():
            raise bad
        value = int(value)
    else:
        value = float(value)
    if not math.isfinite(value):
        raise bad
    low, high = m["low"], m["high"]
    if low is not None and (value < low or (m["open_low"] and value == low)):
        raise bad
    if high is not None and value > high:
        raise bad
    return value


class _Validated:
    """Mixin: validate every field after construction and build from a YAML mapping with typo detection."""

    def __post_init__(self) -> None:
        where = type(self).__name__
        for f in fields(self):
            object.__setattr__(self, f.name, _check(f, getattr(self, f.name), where))
        self._check_relations()

    def _check_relations(self) -> None:
        """Cross-key constraints; overridden where a config has any."""

    @classmethod
    def keys(cls) -> tuple[str, ...]:
        """The YAML keys of this config, in declaration order."""
        return tuple(f.name for f in fields(cls))

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, Any], source: str = "tracker config"):
        """Build from a parsed YAML mapping; unknown keys are an error that suggests the closest valid key."""
        known = cls.keys()
        values = {}
        for key, value in mapping.items():
            if key in RUNTIME_KEYS:
                continue
            if key not in known:
                close = difflib.get_close_matches(str(key), known, n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise ConfigError(f"{source}: unknown key '{key}'{hint}; valid keys are: {', '.join(known)}")
            values[key] = value
        try:  # every key has a default, so a partial mapping is complete
            return cls(**values)
        except ConfigError as e:
            raise ConfigError(f"{source}: {e}") from None


@dataclass(frozen=True)
class FilterParams(_Validated):
    """Parameters of the Adaptive Kinematic Kalman Filter (paper Sec. 3.1).

    Defaults: tuned on Anti-UAV410 train swarm scenes, checked on val with bootstrap intervals
    (``benchmarks/choose_defaults.py``, ``docs/defaults.md``). ``size_noise`` is not an AKKF term of the paper: it
    sets the size part of the measurement noise ``R`` that DMNE scales (BoT-SORT's value at 0.05).
    """

    aamd: bool = _key(True, bool, doc="Area-adaptive motion damping: F[4,4]=F[5,5]=1-alpha*A/(A+beta)")
    aamd_mode: str = _key(
        "unobserved", str, choices=("always", "unobserved"), doc="AAMD on every prediction, or lost only"
    )
    pavb: bool = _key(True, bool, doc="Perspective-aware velocity braking: F[6,6]=1-gamma/max(w,eps), F[7,7] with h")
    dmne: bool = _key(False, bool, doc="Dynamic measurement noise: R <- rho*R, rho=1+kappa*(|a_m-a_p|/a_p)^2, a=w/h")
    alpha: float = _key(0.1272, float, 0.0, 1.0, doc="AAMD maximum damping strength")
    beta: float = _key(15.5813, float, 0.0, None, open_low=True, doc="AAMD saturation area (px^2)")
    gamma: float = _key(1.3691, float, 0.0, None, doc="PAVB braking strength (px)")
    kappa: float = _key(7.7482, float, 0.0, None, doc="DMNE sensitivity to aspect-ratio deviation")
    eps: float = _key(0.3495, float, 0.0, None, open_low=True, doc="PAVB floor on w and h (px)")
    size_noise: float = _key(
        0.48, float, 0.0, 1.0, open_low=True, doc="Measurement noise std of w, h as a share of the size (BoT-SORT 0.05)"
    )


@dataclass(frozen=True)
class ByteTrackHooksConfig(_Validated):
    """ByteTrack's keys plus the pipeline hooks TFPS and predictive coasting (paper Sec. 3.2)."""

    tracker_type: str = _key("bytetrack_hooks", str, doc="Tracker backend registered in Ultralytics' TRACKER_MAP")
    track_high_thresh: float = _key(0.25, float, 0.0, 1.0, doc="First-association detection score threshold")
    track_low_thresh: float = _key(0.1, float, 0.0, 1.0, doc="Second (low-score) association threshold")
    new_track_thresh: float = _key(0.25, float, 0.0, 1.0, doc="Minimum score to start a new track")
    track_buffer: int = _key(30, int, 0, None, doc="Frames a lost track is kept for re-identification")
    match_thresh: float = _key(0.8, float, 0.0, 1.0, doc="First-association cost threshold (1 - IoU, fused)")
    fuse_score: bool = _key(True, bool, doc="Fuse detection score into the IoU cost")
    tfps: bool = _key(True, bool, doc="Transient false-positive suppression: output confirmed tracks only")
    coast_frames: int = _key(1, int, 0, None, doc="tau_coast: frames a missed track is still output, predicted")
    coast_min_hit_rate: float = _key(
        0.0, float, 0.0, 1.0, doc="Coast only tracks associated in at least this share of frames since birth (0: all)"
    )
    match_metric: str = _key("iou", str, choices=MATCH_METRICS, doc="Association cost: iou, centre or maha gate")
    iou_buffer: float = _key(0.0, float, 0.0, 2.0, doc="Buffered-IoU buffer b (box grown by b*w, b*h per side)")
    iou_buffer_lost: float = _key(0.0, float, 0.0, 2.0, doc="Buffered-IoU buffer for lost tracks (recovery)")
    gate_thresh: float = _key(1.0, float, 0.0, None, open_low=True, doc="Gate scale: box sizes (centre), chi^2 (maha)")
    gating_min_pairs: int = _key(
        20000, int, 0, None, doc="Score only nearby pairs (grid) when tracks x detections >= this (0: always)"
    )
    lost_cascade: bool = _key(False, bool, doc="Match lost tracks only to detections the tracked ones left (cascade)")
    lost_buffer_reach: float = _key(
        0.0, float, 0.0, None, doc="Lost buffer reaches at most this share of the way to the nearest track (0: off)"
    )

    def _check_relations(self) -> None:
        if self.track_low_thresh > self.track_high_thresh:
            raise ConfigError(
                f"track_low_thresh ({self.track_low_thresh}) must not exceed track_high_thresh "
                f"({self.track_high_thresh})"
            )
        if self.coast_frames > self.track_buffer:
            raise ConfigError(
                f"coast_frames ({self.coast_frames}) must be <= track_buffer ({self.track_buffer}): "
                "a track is removed after track_buffer missed frames and cannot coast longer"
            )


@dataclass(frozen=True)
class BoTSORTHooksConfig(ByteTrackHooksConfig):
    """BoT-SORT's keys (stock Kalman filter) plus TFPS and coasting."""

    tracker_type: str = _key("botsort_hooks", str, doc="Tracker backend registered in Ultralytics' TRACKER_MAP")
    gmc_method: str | None = _key("sparseOptFlow", str, choices=GMC_METHODS, doc="Camera motion compensation")
    proximity_thresh: float = _key(0.5, float, 0.0, 1.0, doc="Min IoU for a ReID match to be considered")
    appearance_thresh: float = _key(0.8, float, 0.0, 1.0, doc="Min appearance similarity for a ReID match")
    with_reid: bool = _key(False, bool, doc="Use appearance features (detector features with model: auto)")
    model: str = _key("auto", str, doc="ReID model path, or 'auto' for the detector's own features")


@dataclass(frozen=True)
class AKKFConfig(FilterParams, BoTSORTHooksConfig):
    """The full AKKF pipeline: BoT-SORT keys, the AKKF filter parameters, TFPS and coasting."""

    tracker_type: str = _key("akkf", str, doc="Tracker backend registered in Ultralytics' TRACKER_MAP")
    # the tuned pipeline and association defaults of the AKKF tracker (docs/defaults.md); the stock-tracker hook
    # variants keep the stock behaviour (plain IoU, coasting 1 for every track)
    gmc_method: str | None = _key(
        "phase", str, choices=(*GMC_METHODS, "phase"),
        doc="Camera motion compensation (phase: a translation by phase correlation, targets masked, 0 on bare sky)",
    )
    coast_frames: int = _key(1, int, 0, None, doc="tau_coast: frames a missed track is still output, predicted")
    coast_min_hit_rate: float = _key(
        0.5, float, 0.0, 1.0, doc="Coast only tracks associated in at least this share of frames since birth (0: all)"
    )
    iou_buffer: float = _key(0.5469, float, 0.0, 2.0, doc="Buffered-IoU buffer b (box grown by b*w, b*h per side)")
    iou_buffer_lost: float = _key(1.8438, float, 0.0, 2.0, doc="Buffered-IoU buffer for lost tracks (recovery)")
    gate_thresh: float = _key(
        8.3785, float, 0.0, None, open_low=True, doc="Gate scale: box sizes (centre), chi^2 (maha)"
    )
    lost_buffer_reach: float = _key(
        1.9698, float, 0.0, None, doc="Lost buffer reaches at most this share of the way to the nearest track (0: off)"
    )

    def filter_params(self) -> FilterParams:
        """The filter part of this config."""
        return FilterParams(**{k: getattr(self, k) for k in FilterParams.keys()})

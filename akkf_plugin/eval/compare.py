"""Is a HOTA difference real? Paired bootstrap confidence intervals over sequences.

Two trackers run on the same sequences; resampling the *sequences* with replacement (the same resample for both, so
the comparison is paired) and recomputing each tracker's combined HOTA gives the distribution of the difference that
another draw of sequences of the same kind would show. The interval is the percentile interval of ``n_boot``
seeded resamples. With ``strata`` (e.g. one group of sequences per scene profile) sequences are resampled within each
stratum and the statistic is the mean over strata of the combined HOTA difference, the quantity
``benchmarks/choose_defaults.py`` decides on.

The combined HOTA of a resample is TrackEval's combination (:func:`akkf_plugin.eval.metrics.combine_hota`) of the
sequences' summed counts, so the point estimate equals the HOTA difference printed in the tables.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .metrics import combine_hota

__all__ = ("Difference", "compare_to_baseline", "paired_bootstrap")

N_BOOT = 2000
LEVEL = 0.95


@dataclass(frozen=True)
class Difference:
    """HOTA of a tracker minus the baseline's (fractions), with its bootstrap interval ``[low, high]``."""

    diff: float
    low: float
    high: float
    n_sequences: int

    @property
    def significant(self) -> bool:
        """Whether the interval excludes 0 (the sign of the difference is established at this level)."""
        return self.low > 0 or self.high < 0

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready: ``dHOTA``, ``dHOTA_low``, ``dHOTA_high``, ``significant``, ``n_sequences``."""
        return {"dHOTA": self.diff, "dHOTA_low": self.low, "dHOTA_high": self.high,
                "significant": self.significant, "n_sequences": self.n_sequences}

    def __str__(self) -> str:
        if not np.isfinite(self.low):
            return f"{100 * self.diff:+.2f} (no interval: {self.n_sequences} sequence)"
        mark = "" if self.significant else " ~0"
        return f"{100 * self.diff:+.2f} [{100 * self.low:+.2f}, {100 * self.high:+.2f}]{mark}"


def _parts(result: Mapping[str, Any], seqs: Sequence[str]) -> np.ndarray:
    """(S, 4, 19) HOTA counts of ``seqs`` from an :func:`~akkf_plugin.eval.evaluate.evaluate` result."""
    parts = result.get("hota_parts")
    if parts is None:
        raise ValueError("result has no per-sequence HOTA counts ('hota_parts'); it was not made by evaluate()")
    missing = [s for s in seqs if s not in parts]
    if missing:
        raise ValueError(f"the two results were not run on the same sequences: {missing[:5]} missing")
    return np.stack([np.asarray(parts[s], dtype=float) for s in seqs])


def paired_bootstrap(
    result: Mapping[str, Any] | Sequence[Mapping[str, Any]],
    baseline: Mapping[str, Any] | Sequence[Mapping[str, Any]],
    n_boot: int = N_BOOT,
    seed: int = 0,
    level: float = LEVEL,
) -> Difference:
    """HOTA(result) - HOTA(baseline) with a paired bootstrap interval over sequences.

    Args:
        result: One :func:`~akkf_plugin.eval.evaluate.evaluate` result (``results[label]``), or a list of results,
            one per stratum (e.g. per scene profile).
        baseline: The baseline's result(s), on the same sequences (and strata, in the same order).
        n_boot: Number of resamples.
        seed: Seed of the resampling (``numpy.random.default_rng``): the same seed gives the same interval.
        level: Coverage of the percentile interval, in (0, 1).
    """
    if not 0 < level < 1:
        raise ValueError(f"level must be in (0, 1); got {level}")
    if n_boot < 1:
        raise ValueError(f"n_boot must be >= 1; got {n_boot}")
    strata_a = [result] if isinstance(result, Mapping) else list(result)
    strata_b = [baseline] if isinstance(baseline, Mapping) else list(baseline)
    if len(strata_a) != len(strata_b):
        raise ValueError(f"{len(strata_a)} result strata against {len(strata_b)} baseline strata")
    rng = np.random.default_rng(seed)
    point, boot, n_total = 0.0, np.zeros(n_boot), 0
    for a, b in zip(strata_a, strata_b, strict=True):
        seqs = sorted(b.get("hota_parts") or {})
        pa, pb = _parts(a, seqs), _parts(b, seqs)
        if len(seqs) == 0:
            raise ValueError("no sequences to compare")
        point += float(combine_hota(pa.sum(0)) - combine_hota(pb.sum(0)))
        # resample counts: how often each sequence is drawn in each of the n_boot resamples, (n_boot, S)
        weights = rng.multinomial(len(seqs), np.full(len(seqs), 1 / len(seqs)), size=n_boot).astype(float)
        resampled = [combine_hota(np.einsum("bs,sij->bij", weights, p)) for p in (pa, pb)]
        boot += resampled[0] - resampled[1]
        n_total += len(seqs)
    k = len(strata_a)
    if n_total < 2:  # one sequence: every resample is that sequence, an interval would claim false certainty
        return Difference(point / k, float("nan"), float("nan"), n_total)
    low, high = np.quantile(boot / k, [(1 - level) / 2, (1 + level) / 2])
    return Difference(point / k, float(low), float(high), n_total)


def compare_to_baseline(
    results: Mapping[str, Mapping[str, Any]], baseline: str | None = None, n_boot: int = N_BOOT, seed: int = 0
) -> dict[str, Difference]:
    """:func:`paired_bootstrap` of every result against ``results[baseline]`` (default: the first label).

    The baseline itself is left out. An unknown ``baseline`` is a ``KeyError`` that lists the labels.
    """
    labels = list(results)
    base = labels[0] if baseline is None else baseline
    if base not in results:
        raise KeyError(f"baseline {base!r} is not one of the trackers: {', '.join(labels)}")
    return {label: paired_bootstrap(r, results[base], n_boot, seed) for label, r in results.items() if label != base}

"""Tables and files from :func:`akkf_plugin.eval.evaluate.evaluate` results: markdown / text table, JSON, CSV."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ("TABLE_KEYS", "format_table", "spread", "write_results")

TABLE_KEYS = ("HOTA", "HOTA0", "MOTA", "IDF1", "IDSW", "FP", "FN", "fps")
_PERCENT = {"HOTA", "HOTA0", "DetA", "AssA", "MOTA", "IDF1"}  # fractions shown as percent


def _fmt(key: str, value: Any) -> str:
    if value is None:
        return "-"
    if key in _PERCENT:
        return f"{100 * value:.1f}"
    if isinstance(value, float):
        return f"{value:.0f}" if abs(value) >= 100 else f"{value:.1f}"
    return str(value)


def spread(result: dict, key: str) -> float:
    """Sample standard deviation of ``key`` across the sequences of one tracker's result (0 for one sequence)."""
    vals = [m[key] for m in result["per_sequence"].values()]
    return float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0


def format_table(results: dict[str, dict], keys: tuple[str, ...] = TABLE_KEYS, with_spread: bool = False,
                 differences: dict | None = None, baseline: str | None = None) -> str:
    """A markdown table, one row per tracker label; metrics in percent, ``with_spread`` adds ``± std`` over scenes.

    ``differences`` (``{label: Difference}`` from :func:`akkf_plugin.eval.compare.compare_to_baseline`) adds a column
    with the HOTA difference to ``baseline`` and its 95 % paired bootstrap interval over sequences; ``~0`` marks an
    interval that contains 0 (no established difference).
    """
    head = "| tracker | " + " | ".join(keys) + " |"
    sep = "|---|" + "---:|" * len(keys)
    if differences is not None:
        head += f" ΔHOTA vs {baseline} [95% CI] |"
        sep += "---|"
    lines = [head, sep]
    for label, r in results.items():
        cells = []
        for k in keys:
            cell = _fmt(k, r.get(k))
            if with_spread and k in _PERCENT and r.get("per_sequence"):
                cell += f" ± {100 * spread(r, k):.1f}"
            cells.append(cell)
        if differences is not None:
            cells.append(str(differences[label]) if label in differences else "baseline")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _jsonable(r: dict) -> dict:
    """A result without the raw tracks and HOTA counts (arrays)."""
    return {k: v for k, v in r.items() if k not in ("tracks", "hota_parts")}


def write_results(results: dict[str, dict], out_dir: str | Path, stem: str = "results",
                  differences: dict | None = None, baseline: str | None = None) -> tuple[Path, Path]:
    """Write ``<stem>.json`` (everything but the tracks) and ``<stem>.csv`` (one row per tracker and sequence).

    CSV columns: ``tracker, sequence, HOTA, HOTA0, DetA, AssA, MOTA, IDF1, IDSW, FP, FN, fps, ms_per_frame,
    state_kib``; the row with ``sequence = COMBINED`` holds the combined metrics, fractions in [0, 1]. With
    ``differences`` (see :func:`format_table`) the JSON gets ``vs_baseline`` per tracker and the CSV the columns
    ``dHOTA, dHOTA_low, dHOTA_high, significant`` on the COMBINED rows.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    jpath, cpath = out / f"{stem}.json", out / f"{stem}.csv"
    diffs = differences or {}
    payload = {k: {**_jsonable(v), **({"vs_baseline": {"baseline": baseline, **diffs[k].as_dict()}} if k in diffs
                                      else {})} for k, v in results.items()}
    jpath.write_text(json.dumps(payload, indent=1))
    metric_keys = ["HOTA", "HOTA0", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "FP", "FN"]
    diff_keys = ["dHOTA", "dHOTA_low", "dHOTA_high", "significant"] if differences is not None else []
    with cpath.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["tracker", "sequence", *metric_keys, "fps", "ms_per_frame", "state_kib", *diff_keys])
        for label, r in results.items():
            d = diffs[label].as_dict() if label in diffs else {}
            w.writerow([label, "COMBINED", *(r[k] for k in metric_keys), r["fps"], r["ms_per_frame"], r["state_kib"],
                        *(d.get(k, "") for k in diff_keys)])
            for seq, m in r["per_sequence"].items():
                w.writerow([label, seq, *(m[k] for k in metric_keys), "", "", "", *([""] * len(diff_keys))])
    return jpath, cpath

"""Matplotlib figures of evaluation results, written to files; pyplot and the backend the caller uses stay untouched."""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ("FramePanel", "plot_alpha_curves", "plot_bubble", "plot_coasting", "plot_delta_hota", "plot_frames",
           "plot_table")


def _figure(figsize: tuple[float, float]) -> Any:
    """A figure outside pyplot (no window, no backend switch in a notebook)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, dpi=120)


def _axes(figsize: tuple[float, float]) -> tuple:
    """A figure outside pyplot and its axes."""
    fig = _figure(figsize)
    return fig, fig.subplots()


def plot_coasting(coasting: dict[str, dict], path: str | Path) -> Path:
    """HOTA against coasting frames tau, one line per filter.

    Args:
        coasting: ``{label: result}`` with labels ``"<filter> tau=<k>"`` (see :mod:`akkf_plugin.eval.ablation`).
        path: Output PNG path.
    """
    lines: dict[str, list[tuple[int, float]]] = {}
    for label, r in coasting.items():
        m = re.fullmatch(r"(.*) tau=(\d+)", label)
        if m:
            lines.setdefault(m.group(1), []).append((int(m.group(2)), 100 * r["HOTA"]))
    fig, ax = _axes((5, 3.5))
    for name, pts in lines.items():
        pts.sort()
        ax.plot([p[0] for p in pts], [p[1] for p in pts], marker="o", label=name)
    ax.set_xlabel("coasting frames tau")
    ax.set_ylabel("HOTA (%)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)


def plot_bubble(results: dict[str, dict], path: str | Path) -> Path:
    """FPS-HOTA bubble chart: x tracker throughput (frames/s of tracker update), y HOTA, area the tracker's state size.

    Args:
        results: ``{label: result}`` from :func:`akkf_plugin.eval.evaluate.evaluate`.
        path: Output PNG path.
    """
    fig, ax = _axes((6, 4))
    sizes = [r["state_kib"] or 0.0 for r in results.values()]
    top = max(sizes) or 1.0
    for (label, r), kib in zip(results.items(), sizes, strict=True):
        ax.scatter(r["fps"], 100 * r["HOTA"], s=80 + 1200 * kib / top, alpha=0.5)
        ax.annotate(label, (r["fps"], 100 * r["HOTA"]), fontsize=7, ha="center", va="bottom")
    ax.set_xlabel("tracker throughput (frames/s, update only)")
    ax.set_ylabel("HOTA (%)")
    ax.set_title(f"bubble area ~ pickled tracker state (max {top:.0f} KiB)", fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)


def plot_table(header: Sequence[str], rows: Sequence[Sequence[str]], path: str | Path, title: str = "") -> Path:
    """A table of already formatted cells as a PNG (the summary table of a report).

    Args:
        header: Column titles.
        rows: One list of cell strings per row, as long as ``header``.
        path: Output PNG path.
        title: Text above the table.
    """
    widths = [max(len(str(c)) for c in col) for col in zip(header, *rows, strict=True)]
    fig, ax = _axes((max(4.0, 0.085 * sum(widths) + 0.3 * len(widths)), 0.6 + 0.3 * (len(rows) + 1)))
    ax.axis("off")
    table = ax.table(cellText=[list(map(str, r)) for r in rows] or None, colLabels=list(header), loc="center",
                     cellLoc="right", colWidths=[w / sum(widths) for w in widths])
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    for (row, col), cell in table.get_celld().items():
        if row == 0:
            cell.set_text_props(weight="bold")
            cell.set_facecolor("#e8e8e8")
        if col == 0:
            cell.set_text_props(ha="left")
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)


def plot_delta_hota(results: Mapping[str, Mapping[str, Any]], differences: Mapping[str, Any], baseline: str,
                    path: str | Path) -> Path:
    """Per-sequence HOTA difference to the baseline, one bar per (sequence, tracker), with each tracker's interval.

    Bars: HOTA(tracker) - HOTA(baseline) on each sequence, in points. Vertical line and band, one per tracker: its
    combined HOTA difference and the 95 % paired bootstrap interval over sequences
    (:func:`akkf_plugin.eval.compare.paired_bootstrap`, given as ``differences``).

    Args:
        results: ``{label: result}`` from :func:`akkf_plugin.eval.evaluate.evaluate` (with ``per_sequence``).
        differences: ``{label: Difference}`` of every compared tracker (the baseline left out).
        baseline: The baseline's label.
        path: Output PNG path.
    """
    labels = [k for k in results if k in differences]
    seqs = sorted(results[baseline]["per_sequence"])
    base = np.array([results[baseline]["per_sequence"][s]["HOTA"] for s in seqs])
    n, k = len(seqs), max(1, len(labels))
    fig, ax = _axes((7.0, 1.8 + n * (0.1 + 0.06 * min(k, 4)) + 0.15 * k))
    height = 0.8 / k
    colors = {label: f"C{i}" for i, label in enumerate(results)}  # as in plot_alpha_curves
    for j, label in enumerate(labels):
        color = colors[label]
        delta = 100 * (np.array([results[label]["per_sequence"][s]["HOTA"] for s in seqs]) - base)
        y = np.arange(n) + (j - (k - 1) / 2) * height
        d = differences[label]
        interval = (f"{100 * d.diff:+.2f} [{100 * d.low:+.2f}, {100 * d.high:+.2f}]" if np.isfinite(d.low)
                    else f"{100 * d.diff:+.2f} (one sequence: no interval)")
        ax.barh(y, delta, height=height, color=color, alpha=0.75, label=f"{label}: {interval}")
        ax.axvline(100 * d.diff, color=color, lw=1.5)
        if np.isfinite(d.low):
            ax.axvspan(100 * d.low, 100 * d.high, color=color, alpha=0.12)
    ax.axvline(0, color="black", lw=0.8)
    ax.set_yticks(np.arange(n))
    ax.set_yticklabels(seqs, fontsize=7 if n <= 30 else 6)
    ax.set_ylim(n - 0.5, -0.5)  # first sequence on top, no margin
    ax.set_xlabel(f"ΔHOTA vs {baseline} (points)")
    ax.set_title("bars: per sequence; line and band: combined ΔHOTA and its 95% paired bootstrap interval "
                 "over sequences", fontsize=7)
    ax.grid(axis="x", alpha=0.3)
    height_in = fig.get_size_inches()[1]
    legend_in = 0.2 * -(-k // 2) + 0.15  # rows of two entries
    fig.legend(fontsize=7, loc="lower center", ncol=min(k, 2), frameon=False)
    fig.tight_layout(rect=(0, legend_in / height_in, 1, 1))
    fig.savefig(path)
    return Path(path)


def plot_alpha_curves(results: Mapping[str, Mapping[str, Any]], path: str | Path) -> Path:
    """HOTA, DetA and AssA against the localization threshold alpha, one line per tracker (TrackEval's arrays).

    Args:
        results: ``{label: result}`` with ``per_alpha`` (:func:`akkf_plugin.eval.metrics.score`).
        path: Output PNG path.
    """
    fig = _figure((10.5, 3.4))
    panels = fig.subplots(1, 3, sharey=True)
    for ax, key in zip(panels, ("HOTA", "DetA", "AssA"), strict=True):
        for j, (label, r) in enumerate(results.items()):
            curve = r["per_alpha"]
            ax.plot(curve["alpha"], 100 * np.asarray(curve[key]), color=f"C{j}", marker=".", label=label)
        ax.set_title(key, fontsize=9)
        ax.set_xlabel("localization threshold alpha (IoU)")
        ax.set_xlim(0, 1)
        ax.grid(alpha=0.3)
    panels[0].set_ylabel("%")
    panels[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)


@dataclass
class FramePanel:
    """One frame of a sequence for :func:`plot_frames`.

    Attributes:
        title: Row title (sequence and frame).
        image: (H, W, 3) uint8 BGR frame.
        gt: (K, >=4) ground-truth boxes ``x, y, w, h`` (top-left, pixels).
        tracks: ``{tracker label: (M, >=5) rows id, x, y, w, h}`` of that frame.
    """

    title: str
    image: np.ndarray
    gt: np.ndarray
    tracks: dict[str, np.ndarray]


def _draw_boxes(ax: Any, panel: FramePanel, label: str, ids: bool) -> None:
    """The frame, its ground truth (green dashed) and one tracker's boxes (ID colours, IDs as text if ``ids``)."""
    from matplotlib.patches import Rectangle

    from ..visualize import id_color

    ax.imshow(panel.image[..., ::-1], interpolation="nearest")
    for x, y, bw, bh in np.asarray(panel.gt, dtype=float).reshape(-1, 4):
        ax.add_patch(Rectangle((x, y), bw, bh, fill=False, ec="lime", lw=1.2, ls="--"))
    for tid, x, y, bw, bh in np.asarray(panel.tracks[label], dtype=float).reshape(-1, 5):
        b, g, r = id_color(int(tid))
        color = (r / 255, g / 255, b / 255)
        ax.add_patch(Rectangle((x, y), bw, bh, fill=False, ec=color, lw=1.2))
        if ids:
            ax.text(x + bw, y, str(int(tid)), color=color, fontsize=6, va="bottom")
    ax.set_xticks([])
    ax.set_yticks([])


def plot_frames(panels: Sequence[FramePanel], path: str | Path) -> Path:
    """A grid of frames (rows) by trackers (columns): ground truth green, each tracker's boxes in its IDs' colours.

    Each panel has an inset, 4x or more enlarged, around the first ground-truth box (tiny targets).

    Args:
        panels: The frames, each with the tracks of every tracker (the same trackers in every panel).
        path: Output PNG path.
    """
    labels = list(panels[0].tracks) if panels else []
    rows, cols = max(1, len(panels)), max(1, len(labels))
    h, w = panels[0].image.shape[:2] if panels else (256, 320)
    scale = 3.2 / w
    fig = _figure((cols * w * scale + 0.2, rows * (h * scale + 0.35) + 0.3))
    grid = fig.subplots(rows, cols, squeeze=False)
    for i, panel in enumerate(panels):
        gt = np.asarray(panel.gt, dtype=float).reshape(-1, 4)
        for j, label in enumerate(labels):
            ax = grid[i][j]
            _draw_boxes(ax, panel, label, ids=True)
            ax.set_title(f"{label}\n{panel.title}" if i == 0 else panel.title, fontsize=7)
            if len(gt):
                x, y, bw, bh = gt[0]
                half = min(max(12.0, 1.5 * max(bw, bh), min(w, h) / 16), min(w, h) / 2)
                cx, cy = np.clip(x + bw / 2, half, w - half), np.clip(y + bh / 2, half, h - half)  # inside the frame
                # the inset in the quarter away from the target, so both show
                inset = ax.inset_axes([0.01 if cx > w / 2 else 0.64, 0.6 if cy > h / 2 else 0.02, 0.35, 0.38])
                _draw_boxes(inset, panel, label, ids=False)
                inset.set_xlim(cx - half, cx + half)
                inset.set_ylim(cy + half, cy - half)
                for side in inset.spines.values():
                    side.set_edgecolor("yellow")
                ax.indicate_inset_zoom(inset, edgecolor="yellow")
    fig.suptitle("ground truth: green dashed; tracker boxes: solid, coloured by track ID; inset: enlarged", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    return Path(path)

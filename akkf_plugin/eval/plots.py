"""Matplotlib figures of evaluation results, written to files; pyplot and the backend the caller uses stay untouched."""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ("plot_bubble", "plot_coasting")


def _axes(figsize: tuple[float, float]) -> tuple:
    """A figure outside pyplot (no window, no backend switch in a notebook) and its axes."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=120)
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

"""Tables and files from :func:`akkf_plugin.eval.evaluate.evaluate` results: markdown table, JSON, CSV, HTML report.

:func:`write_report` writes ``report.html`` and its PNGs (summary table, per-sequence ΔHOTA with the bootstrap
intervals, HOTA / DetA / AssA against alpha, frames with ground truth and tracker boxes for data with pixels). The
PNGs are embedded in the HTML as data URIs (it opens offline, alone) and also written beside it.
"""

from __future__ import annotations

import base64
import csv
import datetime
import html
import json
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ("REPORT_KEYS", "TABLE_KEYS", "format_table", "report_frames", "spread", "table_cells", "write_report",
           "write_results")

TABLE_KEYS = ("HOTA", "HOTA0", "MOTA", "IDF1", "IDSW", "FP", "FN", "fps")
REPORT_KEYS = ("HOTA", "HOTA0", "DetA", "AssA", "MOTA", "IDF1", "IDSW", "FP", "FN", "fps")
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


def table_cells(results: dict[str, dict], keys: tuple[str, ...] = TABLE_KEYS, with_spread: bool = False,
                differences: dict | None = None, baseline: str | None = None) -> tuple[list[str], list[list[str]]]:
    """``(header, rows)`` of :func:`format_table` as strings: the tracker label, then one cell per key."""
    header = ["tracker", *keys] + ([f"ΔHOTA vs {baseline} [95% CI]"] if differences is not None else [])
    rows = []
    for label, r in results.items():
        cells = [label]
        for k in keys:
            cell = _fmt(k, r.get(k))
            if with_spread and k in _PERCENT and r.get("per_sequence"):
                cell += f" ± {100 * spread(r, k):.1f}"
            cells.append(cell)
        if differences is not None:
            cells.append(str(differences[label]) if label in differences else "baseline")
        rows.append(cells)
    return header, rows


def format_table(results: dict[str, dict], keys: tuple[str, ...] = TABLE_KEYS, with_spread: bool = False,
                 differences: dict | None = None, baseline: str | None = None) -> str:
    """A markdown table, one row per tracker label; metrics in percent, ``with_spread`` adds ``± std`` over scenes.

    ``differences`` (``{label: Difference}`` from :func:`akkf_plugin.eval.compare.compare_to_baseline`) adds a column
    with the HOTA difference to ``baseline`` and its 95 % paired bootstrap interval over sequences; ``~0`` marks an
    interval that contains 0 (no established difference).
    """
    header, rows = table_cells(results, keys, with_spread, differences, baseline)
    lines = ["| " + " | ".join(header) + " |", "|---|" + "---:|" * len(keys) + ("---|" if differences is not None
                                                                                else "")]
    lines += ["| " + " | ".join(cells) + " |" for cells in rows]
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


def _sequence_views(data_dir: Path, classes: tuple[int, ...] | None) -> dict[str, tuple[np.ndarray, Any]]:
    """``{sequence: (gt rows, frames source)}`` of the sequences of ``data_dir`` that have pixels.

    det.txt sequences (:func:`~akkf_plugin.eval.evaluate.load_sequence`) name their frames in ``seqinfo.ini``
    (``source``); labelled video folders (:mod:`akkf_plugin.eval.video`) hold them.
    """
    from .evaluate import load_sequence
    from .video import frame_source, read_gt

    views = {}
    for p in sorted(q for q in Path(data_dir).iterdir() if q.is_dir()):
        if (p / "det" / "det.txt").is_file():
            seq = load_sequence(p)
            if seq.source is not None:
                views[p.name] = (seq.gt, seq.source)
        elif (p / "gt" / "gt.txt").is_file() and frame_source(p) is not None:
            views[p.name] = (read_gt(p, classes), p)
    return views


def report_frames(results: dict[str, dict], data_dir: str | Path, n: int = 4,
                  classes: tuple[int, ...] | None = (1,)) -> list:
    """Up to ``n`` frames with ground truth and every tracker's boxes, for :func:`~akkf_plugin.eval.plots.plot_frames`.

    From ``n`` sequences spread over the sorted names of those with pixels, labels and every tracker's output
    (``results[label]["tracks"]``), the middle one of each sequence's labelled frames. Empty for data without pixels
    (``akkf scenes`` sets).
    """
    from ..detectors.base import display_bgr
    from .plots import FramePanel
    from .video import read_frames

    if n < 1 or not results or any("tracks" not in r for r in results.values()):
        return []
    views = {k: v for k, v in _sequence_views(Path(data_dir), classes).items()
             if len(v[0]) and all(k in r["tracks"] for r in results.values())}
    names = sorted(views)
    chosen = [names[i] for i in sorted({round(x) for x in np.linspace(0, len(names) - 1, min(n, len(names)))})]
    panels = []
    for name in chosen if names else []:
        gt, source = views[name]
        labelled = np.unique(gt[:, 0].astype(int))
        frame_no = int(labelled[len(labelled) // 2])
        image = next((f for i, f in enumerate(read_frames(source), 1) if i == frame_no), None)
        if image is None:
            continue
        tracks = {}
        for label, r in results.items():
            rows = np.asarray(r["tracks"][name], dtype=float)
            rows = rows.reshape(-1, rows.shape[-1]) if rows.size else np.zeros((0, 7))
            tracks[label] = rows[rows[:, 0] == frame_no][:, 1:6]
        panels.append(FramePanel(f"{name} frame {frame_no}", display_bgr(image), gt[gt[:, 0] == frame_no][:, 2:6],
                                 tracks))
    return panels


def _img(path: Path, alt: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    return (f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(alt)}">'
            f'<figcaption>{html.escape(alt)} (<a href="{html.escape(path.name)}">{html.escape(path.name)}</a>)'
            "</figcaption></figure>")


_STYLE = """body{font-family:sans-serif;margin:2em;max-width:75em;color:#222}
table{border-collapse:collapse;font-size:.9em}td,th{border:1px solid #ccc;padding:.25em .6em;text-align:right}
td:first-child,th:first-child{text-align:left}th{background:#eee}img{max-width:100%;border:1px solid #ddd}
figure{margin:1em 0}figcaption{font-size:.85em;color:#555}.note{font-size:.9em;color:#555}"""

# tells a checker (a headless browser's --dump-dom) how many images decoded: <body data-images-loaded="ok/total">
_IMAGE_CHECK = """<script>
window.addEventListener("load", function () {
  var all = Array.prototype.slice.call(document.images);
  var ok = all.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length;
  document.body.setAttribute("data-images-loaded", ok + "/" + all.length);
});
</script>"""


def write_report(results: dict[str, dict], out_dir: str | Path, data_dir: str | Path | None = None,
                 differences: dict | None = None, baseline: str | None = None, title: str = "akkf eval",
                 n_frames: int = 4, classes: tuple[int, ...] | None = (1,), notes: tuple[str, ...] = ()) -> Path:
    """Write ``out_dir/report.html`` and its PNGs; returns the HTML's path.

    PNGs: ``table.png`` (the summary table), ``delta_hota.png`` (per-sequence ΔHOTA against ``baseline`` with every
    tracker's 95 % paired bootstrap interval; with ``differences``), ``alpha.png`` (HOTA, DetA, AssA against the
    localization threshold alpha; results with ``per_alpha``) and ``frames.png`` (``n_frames`` frames with the
    ground truth and each tracker's boxes; data with pixels only, :func:`report_frames`).

    Args:
        results: ``{label: result}`` from :func:`~akkf_plugin.eval.evaluate.evaluate` or
            :func:`~akkf_plugin.eval.metrics.score`.
        out_dir: Output folder (made if missing).
        data_dir: The sequences the results were scored on (frames are drawn from those with pixels).
        differences: ``{label: Difference}`` (:func:`~akkf_plugin.eval.compare.compare_to_baseline`).
        baseline: The label the differences are against.
        title: Page title.
        n_frames: Frames to draw (0: none).
        classes: Ground-truth classes drawn, for labelled video folders (None: all).
        notes: Extra lines shown under the title (data, command, ...).
    """
    from . import plots

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    keys = tuple(k for k in REPORT_KEYS if any(r.get(k) is not None for r in results.values()))
    header, rows = table_cells(results, keys, differences=differences, baseline=baseline)
    body = [f"<h1>{html.escape(title)}</h1>"]
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    body += [f'<p class="note">{html.escape(line)}</p>' for line in (*notes, f"written {stamp}")]
    body.append("<h2>Summary</h2><table><tr>" + "".join(f"<th>{html.escape(h)}</th>" for h in header) + "</tr>"
                + "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
                + "</table>")
    body.append('<p class="note">HOTA, HOTA0 (alpha 0.05), DetA, AssA, MOTA, IDF1 in percent (TrackEval); IDSW, FP, '
                "FN counts; fps: frames per second of the tracker update alone."
                + (" ΔHOTA: points against the baseline with the 95% paired bootstrap interval over sequences; "
                   "~0: the interval contains 0." if differences else "") + "</p>")
    body.append(_img(plots.plot_table(header, rows, out / "table.png", title), "summary table"))
    if differences and baseline in results and results[baseline].get("per_sequence"):
        body.append("<h2>Per-sequence ΔHOTA against " + html.escape(str(baseline)) + "</h2>")
        body.append(_img(plots.plot_delta_hota(results, differences, baseline, out / "delta_hota.png"),
                         f"per-sequence HOTA difference to {baseline}, with each tracker's combined difference and "
                         "its 95% paired bootstrap interval"))
    elif len(results) > 1:
        body.append('<p class="note">No ΔHOTA chart: no comparison was made (one sequence or --bootstrap 0).</p>')
    if all(r.get("per_alpha") for r in results.values()):
        body.append("<h2>Against the localization threshold</h2>")
        body.append(_img(plots.plot_alpha_curves(results, out / "alpha.png"),
                         "HOTA, DetA and AssA against alpha (TrackEval's 19 thresholds; HOTA is their mean)"))
    panels = report_frames(results, data_dir, n_frames, classes) if data_dir is not None else []
    if panels:
        body.append("<h2>Frames</h2>")
        body.append(_img(plots.plot_frames(panels, out / "frames.png"),
                         "frames with the ground truth (green dashed) and each tracker's boxes and IDs"))
    elif n_frames:
        body.append('<p class="note">No frames drawn: the data has no pixels (detections only) or no labelled '
                    "frame with tracker output.</p>")
    warned = {label: r["warnings"] for label, r in results.items() if (r.get("warnings") or {}).get("counts")}
    if warned:
        from ..console import summary_line

        body.append("<h2>Warnings counted</h2><ul>" + "".join(
            f"<li>{html.escape(label)}: {html.escape(summary_line(w['counts'], w.get('rows')) or '')}</li>"
            for label, w in warned.items()) + "</ul>")
    page = (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{_STYLE}</style></head><body>\n" + "\n".join(body) + f"\n{_IMAGE_CHECK}\n</body></html>\n")
    path = out / "report.html"
    path.write_text(page, encoding="utf-8")
    return path

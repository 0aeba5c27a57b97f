"""``akkf demo``: the whole pipeline on a generated thermal swarm clip, no weights and no network needed.

Generates the seeded clip of :func:`akkf_plugin.synthetic.make_swarm_clip` (small warm targets crossing, an
occlusion, clutter, noise, camera jitter), detects with the weight-free hot-spot detector once, runs each tracker
config on those same detections and prints HOTA / MOTA / IDF1 (TrackEval, :func:`akkf_plugin.eval.metrics.score`)
for the AKKF pipeline next to stock BoT-SORT. Then the same on one real labelled thermal clip shipped in the package
(``akkf_plugin/data/svanstrom_ir/``, CC0, provenance next to it): the thermal ``hotspot`` detector on its frames, each
tracker on those detections with the frames for camera-motion compensation, scored against the human labels. Last,
a dense swarm: a short thermal clip rendered from a real MultiUAV layout of 34 drones a frame
(``akkf_plugin/data/swarm_multiuav/``, provenance next to it), the same way.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from . import CommandError

__all__ = ("REAL_CLIPS", "SWARM_CLIPS", "add_parser", "run", "run_demo", "run_real_demo", "run_swarm_demo")

REAL_CLIPS = Path(__file__).resolve().parents[1] / "data" / "svanstrom_ir"
SWARM_CLIPS = Path(__file__).resolve().parents[1] / "data" / "swarm_multiuav"

COLUMNS = ("HOTA", "HOTA0", "MOTA", "IDF1", "IDSW", "FP", "FN")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``demo`` subcommand."""
    p = subparsers.add_parser(
        "demo", help="synthetic thermal swarm clip -> hot-spot detector -> AKKF vs BoT-SORT, with HOTA/MOTA/IDF1",
        description="Generate a seeded synthetic thermal swarm clip with ground truth, detect with the weight-free "
                    "hot-spot detector, track with each tracker config and print HOTA, MOTA, IDF1 side by side.")
    p.add_argument("--trackers", nargs="+", default=["akkf.yaml", "botsort.yaml"],
                   help="tracker configs to compare (default: %(default)s)")
    p.add_argument("--frames", type=int, default=90, help="clip length (default: %(default)s)")
    p.add_argument("--targets", type=int, default=6, help="number of targets (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="clip seed (default: %(default)s)")
    p.add_argument("--no-real", action="store_true", help="skip the real thermal clip")
    p.add_argument("--save", type=Path, default=None,
                   help="also write the clip (clip.mp4, gt.txt) and each tracker's MOT file and video here")
    p.set_defaults(func=run)
    return p


def run_demo(trackers: list[str], n_frames: int = 90, n_targets: int = 6, seed: int = 0,
             save: Path | None = None) -> dict[str, dict]:
    """Run the demo; returns ``{tracker: metrics}`` (the keys of :func:`akkf_plugin.eval.metrics.score`)."""
    from ..detectors import HotSpotDetector
    from ..eval.metrics import score
    from ..runner import build_tracker, mot_rows, run_tracker
    from ..synthetic import make_swarm_clip
    from .track import resolve_tracker_arg

    paths = {t: resolve_tracker_arg(t) for t in trackers}
    clip = make_swarm_clip(n_frames=n_frames, n_targets=n_targets, seed=seed)
    detector = HotSpotDetector()
    dets = [detector(f) for f in clip.frames]
    h, w = clip.frames.shape[1:3]
    metrics = {}
    for name, path in paths.items():
        tracker = build_tracker(path)
        # the detector's lowest scores are above every shipped track_low_thresh; cut like TrackedDetector would
        low = float(tracker.args.track_low_thresh)
        frames = [d[d[:, 4] >= low] for d in dets]
        rows = [
            mot_rows(out, f) for f, out in enumerate(run_tracker(tracker, frames, (h, w), images=clip.frames), 1)
        ]
        res = np.concatenate(rows)
        metrics[name] = score({"swarm": clip.gt}, {"swarm": res})
        if save is not None:
            _save(save, name, clip, res)
    if save is not None:
        clip.write_video(save / "clip.mp4")
        clip.write_gt(save / "gt.txt")
    return metrics


def run_real_demo(trackers: list[str], clips: Path = REAL_CLIPS, detector_config: str | dict = "svanstrom_ir",
                  ) -> dict[str, dict]:
    """The shipped real clip(s): hot-spot detector once, every tracker on its detections; ``{tracker: metrics}``.

    ``detector_config``: the detector's config (:mod:`akkf_plugin.detectors.thermal.presets`); the real clip's labels
    are svanstrom_ir's own (loose, hand-drawn), so by default the box calibration fitted to them.
    """
    import tempfile

    from ..detectors.thermal.presets import detector_config as resolve
    from ..eval.evaluate import TrackerSetting, evaluate
    from ..eval.video import prepare_detections

    with tempfile.TemporaryDirectory(prefix="akkf_demo_") as tmp:
        det_dir = prepare_detections(clips, Path(tmp), "hotspot", detector_kwargs=resolve(detector_config),
                                     workers=1, progress=False)
        return evaluate(det_dir, [TrackerSetting.of(t) for t in trackers], workers=1, progress=False)


def run_swarm_demo(trackers: list[str], clips: Path = SWARM_CLIPS) -> dict[str, dict]:
    """The shipped swarm clip rendered from a real dense layout, tight boxes: the default detector; per tracker."""
    return run_real_demo(trackers, clips, {})


def _save(folder: Path, name: str, clip, res: np.ndarray) -> None:
    """Write one tracker's MOT file and annotated video into ``folder``."""
    from ..visualize import TrackAnnotator, VideoSink

    stem = Path(name).stem
    folder.mkdir(parents=True, exist_ok=True)
    rows = np.column_stack([res, -np.ones((len(res), 3))])
    np.savetxt(folder / f"{stem}.txt", rows, fmt=["%d", "%d"] + ["%.2f"] * 4 + ["%.4f"] + ["%d"] * 3, delimiter=",")
    annotator = TrackAnnotator(names={0: "target"})
    with VideoSink(folder / f"{stem}.mp4", clip.fps) as sink:
        for f, frame in enumerate(clip.frames, 1):
            r = res[res[:, 0] == f]
            xyxy = np.column_stack([r[:, 2:4], r[:, 2:4] + r[:, 4:6]])
            sink.write(annotator.draw(frame, xyxy, r[:, 1].astype(int), r[:, 6], np.zeros(len(r), int),
                                      np.zeros(len(r), bool)))


def format_table(metrics: dict[str, dict]) -> str:
    """The metrics as an aligned text table, one row per tracker (fractions as percent)."""
    head = f"{'tracker':<22}" + "".join(f"{c:>8}" for c in COLUMNS)
    lines = [head, "-" * len(head)]
    for name, m in metrics.items():
        cells = [f"{100 * m[c]:8.1f}" if c in ("HOTA", "HOTA0", "MOTA", "IDF1") else f"{int(m[c]):8d}" for c in COLUMNS]
        lines.append(f"{name:<22}" + "".join(cells))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Print the demo's metrics table."""
    try:
        import trackeval  # noqa: F401
    except ImportError:
        raise CommandError("akkf demo needs TrackEval (a dependency of akkf-plugin): pip install trackeval") from None
    t0 = time.perf_counter()
    metrics = run_demo(args.trackers, args.frames, args.targets, args.seed, args.save)
    print(f"synthetic thermal swarm: {args.frames} frames 640x512, {args.targets} targets, seed {args.seed}; "
          "detector: hot-spot (no weights)")
    print(format_table(metrics))
    if not args.no_real:
        clips = sorted(p.name for p in REAL_CLIPS.iterdir() if p.is_dir())
        print(f"\nreal thermal video {', '.join(clips)} (Svanstrom et al., CC0): 320x256, 30 fps, human-labelled "
              "drone; detector: hotspot (no weights)")
        print(format_table(run_real_demo(args.trackers)))
        print(f"\nswarm clip {', '.join(sorted(p.name for p in SWARM_CLIPS.iterdir() if p.is_dir()))}: 640x512, "
              "rendered from a real MultiUAV layout of 34 drones a frame (akkf_plugin/data/swarm_multiuav/"
              "PROVENANCE.md); detector: hotspot (no weights)")
        print(format_table(run_swarm_demo(args.trackers)))
    print(f"({time.perf_counter() - t0:.1f} s)" + (f"; files in {args.save}" if args.save else ""))
    return 0

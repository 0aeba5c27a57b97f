"""``akkf track --source S [--model M] [--tracker T]``: track a video, image folder, glob or webcam.

Writes, per sequence (a video, or all images of a folder / glob), into ``--out``:

- ``<seq>.txt``: MOT rows ``frame,id,x,y,w,h,conf,-1,-1,-1`` (1-based frames, top-left boxes, coasted boxes
  included: they are tracker output);
- ``<seq>.mp4``: the frames with boxes, IDs and trails; coasted boxes dashed grey with ``[coast]``.

YOLO models run through the real ``model.track(..., stream=True, persist=True)``; RF-DETR and the hot-spot detector
run through :class:`~akkf_plugin.detectors.tracking.TrackedDetector` (same per-frame tracker update).
"""

from __future__ import annotations

import argparse
import glob
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from . import CommandError, positive_int
from ._data import add_detector_args_arg, detector_args, load_detector_with_args, resolve_tracker_arg

__all__ = ("add_parser", "batch_videos", "check_source", "mot_rows", "resolve_tracker_arg", "run", "source_length",
           "track_source")

MOT_FMT = ["%d", "%d", "%.2f", "%.2f", "%.2f", "%.2f", "%.4f", "%d", "%d", "%d"]


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Register the ``track`` subcommand."""
    p = subparsers.add_parser(
        "track", help="track a video, image folder, glob or webcam; write MOT results and an annotated video",
        description="Detect and track every frame of SOURCE with any tracker config; write <seq>.txt (MOT rows "
                    "frame,id,x,y,w,h,conf,-1,-1,-1) and <seq>.mp4 (IDs, trails, coasted boxes dashed) to --out.")
    p.add_argument("--source", required=True, help="video file, image folder, glob ('frames/*.png') or webcam index")
    add_model_args(p)
    p.add_argument("--out", type=Path, default=Path("runs/akkf/track"), help="output folder (default: %(default)s)")
    p.add_argument("--vid-stride", type=positive_int, default=1, help="read every n-th video frame (default: 1)")
    p.add_argument("--trail", type=int, default=30, help="trail length in frames (default: %(default)s)")
    p.add_argument("--no-video", action="store_true", help="write only the MOT text files")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    p.add_argument("--backend", choices=("serial", "process", "ray"), default=None,
                   help="batch mode for a folder or glob of videos: each video is one job, tracked independently, "
                        "in --workers local processes or as Ray tasks (default: one stream in this process)")
    p.add_argument("--workers", type=positive_int, default=2, help="parallel jobs of --backend (default: %(default)s)")
    p.add_argument("--address", default=None, help="Ray cluster to join with --backend ray (auto, ray://host:port)")
    p.set_defaults(func=run)
    return p


def add_model_args(p: argparse.ArgumentParser) -> None:
    """The detector and tracker options shared by ``track`` and ``bsb``."""
    p.add_argument("--model", default=None,
                   help="yolo*.pt / .yaml (Ultralytics), rfdetr-nano|small|medium|large or an RF-DETR .pth "
                        "checkpoint, or hotspot (weight-free thermal detector; the default)")
    p.add_argument("--tracker", default="akkf.yaml",
                   help="tracker config: packaged (akkf.yaml...), Ultralytics (botsort.yaml...) or a path")
    p.add_argument("--imgsz", type=int, nargs="+", default=None,
                   help="inference size: N or H W (RF-DETR: multiples of 32, e.g. 512 640)")
    add_detector_args_arg(p)
    p.add_argument("--conf", type=float, default=None,
                   help="detection threshold (default: the tracker's track_low_thresh; 0.1 for YOLO)")
    p.add_argument("--device", default=None, help="device for the model (cpu, 0, cuda:0...)")


def check_source(source: str) -> str:
    """Validate a source and say what it is (``webcam``, ``stream``, ``glob``, ``video``, ``images``, ``image``)."""
    import cv2
    from ultralytics.data.utils import IMG_FORMATS, VID_FORMATS

    if source.isnumeric():
        return "webcam"
    if source.lower().startswith(("rtsp://", "rtmp://", "tcp://", "http://", "https://")):
        return "stream"
    if any(c in source for c in "*?["):
        if not glob.glob(source, recursive=True):
            raise CommandError(f"no files match the source glob '{source}'")
        return "glob"
    path = Path(source)
    if not path.exists():
        raise CommandError(f"source not found: {source}")
    if path.is_dir():
        if not any(f.suffix[1:].lower() in IMG_FORMATS | VID_FORMATS for f in path.iterdir()):
            raise CommandError(f"no images or videos in the source folder {source}")
        return "images"
    suffix = path.suffix[1:].lower()
    if suffix in VID_FORMATS:
        cap = cv2.VideoCapture(str(path))
        ok = cap.isOpened() and cap.read()[0]
        cap.release()
        if not ok:
            raise CommandError(f"cannot read the video {source} (not a video, or no codec for it)")
        return "video"
    if suffix in IMG_FORMATS:
        if cv2.imread(str(path)) is None:
            raise CommandError(f"cannot read the image {source}")
        return "image"
    raise CommandError(f"unsupported source {source}: not a video ({', '.join(sorted(VID_FORMATS))}) or image file")


def source_length(source: str, kind: str, vid_stride: int = 1) -> int | None:
    """Number of frames a source will give, when it can be known in advance (progress bar)."""
    import cv2
    from ultralytics.data.utils import IMG_FORMATS, VID_FORMATS

    def n_video(p: Path) -> int:
        cap = cv2.VideoCapture(str(p))
        n = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        cap.release()
        return -(-n // vid_stride)

    if kind == "video":
        return n_video(Path(source))
    if kind == "image":
        return 1
    if kind in ("images", "glob"):
        files = sorted(Path(source).iterdir()) if kind == "images" else [Path(f) for f in glob.glob(source)]
        images = sum(f.suffix[1:].lower() in IMG_FORMATS for f in files)
        return images + sum(n_video(f) for f in files if f.suffix[1:].lower() in VID_FORMATS)
    return None


def mot_rows(result: Any, frame: int) -> np.ndarray:
    """(M, 10) MOT rows ``frame, id, x, y, w, h, conf, -1, -1, -1`` of one tracked ``Results`` (1-based frame)."""
    boxes = result.boxes
    if boxes is None or not len(boxes) or not boxes.is_track:
        return np.zeros((0, 10))
    xyxy = boxes.xyxy.cpu().numpy().astype(float)
    ids, conf = boxes.id.cpu().numpy(), boxes.conf.cpu().numpy()
    n = len(ids)
    return np.column_stack([np.full(n, frame), ids, xyxy[:, :2], xyxy[:, 2:] - xyxy[:, :2], conf, -np.ones((n, 3))])


def _imgsz(values: list[int] | None) -> Any:
    if values is None:
        return None
    if len(values) not in (1, 2):
        raise CommandError(f"--imgsz takes N or H W, got {len(values)} values")
    return values[0] if len(values) == 1 else tuple(values)


def _reset_per_sequence() -> Any:
    """Callback resetting the trackers where a new sequence starts: each video is one, the images are one.

    ``model.track(persist=False)`` would reset on every image (Ultralytics treats each as its own sequence), and
    ``persist=True`` alone carries the tracks of one video into the next; the sequences are those of
    :func:`_sequence_name`.
    """
    from ultralytics.data.utils import VID_FORMATS

    current: list[str] = []

    def reset(predictor: Any) -> None:
        for result in predictor.results:
            sequence = result.path if Path(result.path).suffix[1:].lower() in VID_FORMATS else ""
            if current and current[0] != sequence:
                for tracker in getattr(predictor, "trackers", []):
                    tracker.reset()
            current[:] = [sequence]

    return reset


def tracked_results(args: argparse.Namespace, source: Any, tracker_path: str) -> Iterator[Any]:
    """Tracked ``Results`` of the source: ``model.track()`` for YOLO, :class:`TrackedDetector` otherwise."""
    from ..detectors import TrackedDetector, model_kind

    try:
        kind = model_kind(args.model)
    except ValueError as e:
        raise CommandError(str(e)) from None
    imgsz = _imgsz(args.imgsz)
    if kind == "yolo":
        if detector_args(args):
            raise CommandError("--detector-args is for the hotspot, tophat and RF-DETR detectors; a YOLO model runs "
                               "through model.track (use its own options)")
        from ultralytics import YOLO

        try:
            model = YOLO(args.model)
        except (FileNotFoundError, OSError) as e:
            raise CommandError(f"cannot load the model '{args.model}': {e}") from None
        kw = {"imgsz": imgsz} if imgsz is not None else {}
        if args.device is not None:
            kw["device"] = args.device
        model.add_callback("on_predict_postprocess_end", _reset_per_sequence())  # runs before the tracker's
        return model.track(source=source, stream=True, persist=True, tracker=tracker_path, conf=args.conf,
                           vid_stride=getattr(args, "vid_stride", 1), verbose=False, **kw)
    kw = {"device": args.device} if args.device is not None and kind == "rfdetr" else {}
    detector = load_detector_with_args(args, args.model, imgsz=imgsz, **kw)
    try:
        pipeline = TrackedDetector(detector, tracker_path, conf=args.conf)
    except ValueError as e:  # a config this detector cannot serve (with_reid on YOLO's own features)
        raise CommandError(str(e)) from None
    return pipeline.track(source, vid_stride=getattr(args, "vid_stride", 1))


def _sequence_name(result_path: str, source: str, kind: str) -> str:
    """One output name per video; all images of a folder or glob share the source's name."""
    from ultralytics.data.utils import VID_FORMATS

    if Path(result_path).suffix[1:].lower() in VID_FORMATS:
        return Path(result_path).stem
    if kind == "webcam":
        return f"webcam{source}"
    if kind == "images":
        return Path(source).resolve().name
    return "images" if kind == "glob" else Path(result_path).stem or "stream"


def batch_videos(source: str, kind: str) -> list[Path]:
    """The videos of a folder or glob source, sorted; two with the same file stem are an error (same output)."""
    from ultralytics.data.utils import VID_FORMATS

    files = sorted(Path(source).iterdir()) if kind == "images" else sorted(Path(f) for f in glob.glob(source))
    videos = [f for f in files if f.is_file() and f.suffix[1:].lower() in VID_FORMATS]
    stems = [v.stem for v in videos]
    clash = sorted({s for s in stems if stems.count(s) > 1})
    if clash:
        raise CommandError(f"videos with the same name would write the same output files: {', '.join(clash)}")
    return videos


def _parallel_detector_args(args: argparse.Namespace, backend: Any) -> str | None:
    """``--detector-args`` of batch jobs: the thermal detector's second thread off where the jobs fill the cores.

    :func:`akkf_plugin.eval.video.parallel_detector_kwargs`; unchanged for other detectors and unknown models (their
    error comes from the job).
    """
    import json

    from ..eval.video import parallel_detector_kwargs

    given = detector_args(args)
    try:
        kwargs = parallel_detector_kwargs(args.model, given, backend.workers, backend.name)
    except ValueError:  # an unknown model
        return args.detector_args
    return json.dumps(kwargs) if kwargs != given else args.detector_args


def _track_job(options: dict, video: str, show_warnings: str = "none") -> tuple[list[str], dict]:
    """Worker entry point of batch mode: track one video with the command's options.

    Returns its summary lines and its per-frame warning counts (:mod:`akkf_plugin.console`), of which it shows
    ``show_warnings`` (``"first"``: the first of each kind; ``"none"``).
    """
    from ..console import WarningTally

    args = argparse.Namespace(**{**options, "source": video, "no_progress": True})
    with WarningTally(show_warnings, note="[akkf: repeats are counted and summarized at the end]") as tally:
        lines = track_source(args)
    return lines, tally.as_dict()


def run(args: argparse.Namespace) -> int:
    """Track the source, write ``<seq>.txt`` and ``<seq>.mp4`` per sequence, print where they are.

    With ``--backend`` and a folder or glob holding videos, each video is a job (batch mode).
    """
    backend_name = getattr(args, "backend", None)
    if backend_name is not None:
        kind = check_source(args.source)
        videos = batch_videos(args.source, kind) if kind in ("images", "glob") else []
        if videos:
            from ..console import add_counts
            from ..eval.backends import MissingExtraError, make_backend

            resolve_tracker_arg(args.tracker)  # a bad config fails once, here, not in every worker
            options = {k: v for k, v in vars(args).items() if k != "func"}
            try:
                with make_backend(backend_name, args.workers, args.address) as backend:
                    options["detector_args"] = _parallel_detector_args(args, backend)
                    jobs = [(options, str(v), "first" if i == 0 else "none") for i, v in enumerate(videos)]
                    outs = backend.map(_track_job, jobs, not args.no_progress, "akkf track")
            except (MissingExtraError, ValueError) as e:
                raise CommandError(str(e)) from None
            for per_video, counts in outs:
                add_counts(counts)  # for the command's summary of the warnings counted
                for line in per_video:
                    print(line)
            return 0
    for line in track_source(args):
        print(line)
    return 0


def track_source(args: argparse.Namespace) -> list[str]:
    """Track ``args.source`` in this process; write the files and return one summary line per sequence."""
    import cv2
    from ultralytics.utils import TQDM

    from ..visualize import TrackAnnotator, VideoSink

    kind = check_source(args.source)
    tracker_path = resolve_tracker_arg(args.tracker)
    source: Any = int(args.source) if kind == "webcam" else args.source
    total = source_length(args.source, kind, args.vid_stride)
    fps = 30.0
    if kind == "video":
        cap = cv2.VideoCapture(args.source)
        fps = (cap.get(cv2.CAP_PROP_FPS) or 30.0) / args.vid_stride
        cap.release()
    args.out.mkdir(parents=True, exist_ok=True)
    rows: dict[str, list[np.ndarray]] = {}
    sinks: dict[str, VideoSink] = {}
    annotators: dict[str, TrackAnnotator] = {}
    results = tracked_results(args, source, tracker_path)
    bar = TQDM(results, total=total, desc="akkf track", unit="frame", disable=args.no_progress, file=sys.stderr)
    interrupted = False
    try:
        for result in bar:
            seq = _sequence_name(result.path, args.source, kind)
            frames = rows.setdefault(seq, [])
            frames.append(mot_rows(result, len(frames) + 1))
            if not args.no_video:
                if seq not in sinks:
                    sinks[seq] = VideoSink(args.out / f"{seq}.mp4", fps)
                    annotators[seq] = TrackAnnotator(trail=args.trail, names=result.names)
                sinks[seq].write(annotators[seq].draw_result(result))
    except KeyboardInterrupt:  # Ctrl-C (the way a webcam or stream ends): the frames so far are written
        interrupted = True
    except ConnectionError as e:  # Ultralytics' stream loader: the camera or stream cannot be opened
        raise CommandError(f"cannot open the {kind} {args.source}: {e}") from None
    finally:
        bar.close()
        for sink in sinks.values():
            sink.close()
    if not rows:
        if interrupted:
            raise KeyboardInterrupt
        raise CommandError(f"the source {args.source} gave no frames")
    lines = []
    for seq, per_frame in rows.items():
        mot = np.concatenate(per_frame) if per_frame else np.zeros((0, 10))
        path = args.out / f"{seq}.txt"
        np.savetxt(path, mot, fmt=MOT_FMT, delimiter=",")
        video = f", {args.out / (seq + '.mp4')}" if seq in sinks else ""
        n_ids = len(np.unique(mot[:, 1]))
        lines.append(f"{seq}: {len(per_frame)} frames, {n_ids} track IDs, {len(mot)} boxes -> {path}{video}")
    if interrupted:
        print("\n".join(lines))
        raise KeyboardInterrupt
    return lines

"""Arguments and checks shared by the commands: detector and tracker-config checks, options for folders of sequences.

The detector options and :func:`resolve_tracker_arg` serve every command (track, bsb, demo, eval, ablate, tune);
the sequence options those that read a folder of sequences (eval, ablate, tune).

``DATA_DIR`` is either a folder of MOTChallenge sequences with detections (``<seq>/det/det.txt``, e.g. from
``akkf scenes``) or a folder of labelled videos (``<seq>/gt/gt.txt`` with ``<seq>/<seq>.mp4`` or ``<seq>/img1/``,
e.g. ``svanstrom_ir/val``). For labelled videos, or whenever ``--detector`` is given, the detector runs once over
every frame (:func:`akkf_plugin.eval.video.prepare_detections`) into ``<out>/detections/`` and every tracker is then
run on those same detections, with the frames for camera-motion compensation.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from . import CommandError, positive_int

__all__ = ("add_backend_args", "add_comparison_args", "add_detector_args_arg", "add_sequence_args", "backend_of",
           "compare", "detector_args", "load_detector_with_args", "require_sequences", "resolve_tracker_arg",
           "sequences_dir")


def add_detector_args_arg(p: argparse.ArgumentParser) -> None:
    """``--detector-args JSON``: keyword arguments of the detector (e.g. thermal ``ThermalParams`` fields)."""
    p.add_argument("--detector-args", default=None, metavar="JSON",
                   help="detector keyword arguments as a JSON object, e.g. '{\"dwell_hold\": 90}' or '{\"c_d\": 0}' "
                        "for the hotspot detector (docs/detectors.md), a preset (svanstrom_ir: its loose labels; "
                        "swarm_sky: dense swarms against the sky, no ground) or a JSON file (akkf calibrate --out)")


def detector_args(args: argparse.Namespace) -> dict:
    """The parsed ``--detector-args`` (empty without it); ``CommandError`` unless it is a JSON object."""
    import json

    text = getattr(args, "detector_args", None)
    if text is None:
        return {}
    from ..detectors.thermal.presets import detector_config, preset_names

    if text.strip() in preset_names() or (text.strip().endswith(".json") and Path(text.strip()).expanduser().is_file()):
        try:  # a preset name or a JSON file (akkf calibrate --out)
            return detector_config(text)
        except ValueError as e:
            raise CommandError(f"--detector-args: {e}") from None
    try:
        value = json.loads(text)
    except json.JSONDecodeError as e:
        raise CommandError(f"--detector-args is not valid JSON ({e.msg}): {text}") from None
    if not isinstance(value, dict):
        raise CommandError(f"--detector-args must be a JSON object of keyword arguments, got: {text}")
    return value


def load_detector_with_args(args: argparse.Namespace, model: str | None, **kwargs):
    """``load_detector(model, **kwargs)`` with ``--detector-args``; arguments it rejects are a ``CommandError``."""
    from ..detectors import load_detector

    extra = detector_args(args)
    try:
        return load_detector(model, **kwargs, **extra)
    except (TypeError, ValueError) as e:
        if not extra:
            raise
        raise CommandError(f"--detector-args {args.detector_args}: {e}") from None


def resolve_tracker_arg(tracker: str) -> str:
    """Path of a tracker config; a clear :class:`CommandError` when there is no such config."""
    import yaml
    from ultralytics.utils.checks import check_yaml

    from ..integrations.ultralytics_callbacks import resolve_tracker
    from ..packaged import packaged_configs
    from ..runner import check_tracker_config

    try:
        path = str(check_yaml(resolve_tracker(tracker)))
    except FileNotFoundError:
        raise CommandError(
            f"unknown tracker config '{tracker}'; packaged: {', '.join(packaged_configs())}; Ultralytics: "
            "botsort.yaml, bytetrack.yaml; or the path of a YAML file"
        ) from None
    try:
        check_tracker_config(path)  # a bad key or value fails here, before any frame is read
    except (ValueError, yaml.YAMLError) as e:
        raise CommandError(f"tracker config {tracker}: {e}" if tracker not in str(e) else str(e)) from None
    return path


def add_sequence_args(p: argparse.ArgumentParser, data_help: str) -> None:
    """``DATA_DIR``, ``--workers``, ``--no-progress`` and the detector options for labelled videos."""
    p.add_argument("data_dir", type=Path, help=data_help + "; or a folder of labelled videos (<seq>/gt/gt.txt and "
                   "<seq>/<seq>.mp4 or <seq>/img1/)")
    p.add_argument("--workers", type=positive_int, default=2, help="parallel processes (default: %(default)s)")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")
    p.add_argument("--detector", default=None,
                   help="detector run on the frames of labelled videos: hotspot (the default there), tophat, "
                        "rfdetr-nano..., an RF-DETR .pth or a YOLO .pt; given for det.txt data, it re-detects")
    add_detector_args_arg(p)
    p.add_argument("--det-conf", type=float, default=0.05,
                   help="keep detections scored at least this (default: %(default)s; below every track_low_thresh)")
    p.add_argument("--classes", type=int, nargs="+", default=[1],
                   help="ground-truth classes scored, column 8 of gt.txt (default: 1 = drone); 0 = all")


def require_sequences(data_dir: Path) -> None:
    """Raise ``CommandError`` unless ``data_dir`` holds sequences with detections or labelled videos."""
    from ..eval.evaluate import find_sequences
    from ..eval.video import find_labelled_videos

    if not data_dir.is_dir():
        raise CommandError(f"data folder not found: {data_dir}")
    try:
        find_sequences(data_dir)
    except FileNotFoundError:
        try:
            find_labelled_videos(data_dir)
        except FileNotFoundError:
            raise CommandError(f"no sequences in {data_dir}: need <seq>/det/det.txt (akkf scenes) or labelled "
                               "videos (<seq>/gt/gt.txt with <seq>/<seq>.mp4 or <seq>/img1/)") from None


def check_trackers(names: list[str], option: str = "--trackers") -> None:
    """Every tracker name exists and every config is valid, once, before any detection or job runs.

    Names are tracker configs (packaged, Ultralytics or paths; checked as ``akkf track`` checks ``--tracker``) or
    ``bm:<name>`` BoxMOT trackers; a name given twice is an error (each is one row of the table).
    """
    from ..eval.trackers import BOXMOT_PREFIX

    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise CommandError(f"{option} names {', '.join(twice)} more than once")
    for name in names:
        if not name.startswith(BOXMOT_PREFIX):
            resolve_tracker_arg(name)
            continue
        try:
            from boxmot.trackers.registry import get_tracker_definition
        except ImportError:
            raise CommandError(f"{name} needs BoxMOT: pip install 'akkf-plugin[boxmot]'") from None
        try:
            get_tracker_definition(name[len(BOXMOT_PREFIX):])
        except ValueError as e:
            raise CommandError(f"{option} {name}: {e}") from None


def add_backend_args(p: argparse.ArgumentParser) -> None:
    """``--backend`` (serial, process, ray) and ``--address`` (a Ray cluster)."""
    p.add_argument("--backend", choices=("serial", "process", "ray"), default=None,
                   help="where the (tracker, sequence) jobs run: serial, a local process pool of --workers, or Ray "
                        "tasks (pip install 'akkf-plugin[ray]') (default: process, serial for --workers 1)")
    p.add_argument("--address", default=None,
                   help="Ray cluster to join (auto, or ray://host:port); default: start a local Ray with --workers "
                        "CPUs")


def backend_of(args: argparse.Namespace):
    """The backend of ``--backend``, ``--address`` and ``--workers``; a missing Ray is a ``CommandError``."""
    from ..eval.backends import MissingExtraError, make_backend

    try:
        return make_backend(getattr(args, "backend", None), args.workers, getattr(args, "address", None))
    except (MissingExtraError, ValueError) as e:
        raise CommandError(str(e)) from None


def sequences_dir(args: argparse.Namespace, backend=None) -> Path:
    """The folder of det.txt sequences the trackers run on: DATA_DIR itself, or detections made from its videos."""
    from ..eval.evaluate import find_sequences
    from ..eval.video import prepare_detections

    require_sequences(args.data_dir)
    kwargs = detector_args(args)
    if args.detector is None and not kwargs:
        try:
            find_sequences(args.data_dir)
        except FileNotFoundError:
            pass  # labelled videos without detections: detect first
        else:
            return args.data_dir
    classes = None if args.classes == [0] else args.classes
    out = args.out / "detections"
    try:
        prepare_detections(args.data_dir, out, args.detector, detector_kwargs=kwargs, conf=args.det_conf,
                           classes=classes, workers=args.workers, progress=not args.no_progress, backend=backend)
    except (FileNotFoundError, ValueError) as e:
        raise CommandError(str(e)) from None
    print(f"detections ({args.detector or 'hotspot'}) of {args.data_dir} written to {out}")
    return out


def add_comparison_args(p: argparse.ArgumentParser, baseline_help: str) -> None:
    """``--baseline``, ``--bootstrap`` and ``--bootstrap-seed``: the paired bootstrap interval of HOTA differences."""
    p.add_argument("--baseline", default=None, help=baseline_help)
    p.add_argument("--bootstrap", type=int, default=2000, metavar="N",
                   help="resamples of the sequences for the 95%% interval of each HOTA difference; 0 = no "
                        "comparison (default: %(default)s)")
    p.add_argument("--bootstrap-seed", type=int, default=0, help="seed of the resampling (default: %(default)s)")


def compare(results: dict, baseline: str | None, args: argparse.Namespace) -> tuple[dict | None, str | None]:
    """``({label: Difference}, baseline label)`` for the table and files, or ``(None, None)`` with nothing to compare.

    ``baseline`` None means the first label; an unknown one is a ``CommandError`` that lists the labels.
    """
    from ..eval.compare import compare_to_baseline

    if args.bootstrap <= 0 or len(results) < 2:
        return None, None
    base = next(iter(results)) if baseline is None else baseline
    if base not in results:
        raise CommandError(f"--baseline {base!r} is not one of the trackers run: {', '.join(results)}")
    return compare_to_baseline(results, base, n_boot=args.bootstrap, seed=args.bootstrap_seed), base

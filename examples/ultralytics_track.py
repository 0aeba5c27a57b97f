"""Ultralytics tracking with AKKF: the one change is ``tracker="akkf.yaml"``.

After ``pip install akkf-plugin`` nothing needs importing. This example runs offline: the YOLO model is built without
weights (``yolo26n.yaml``), so its detections are random; with your weights use ``YOLO("yolo26n.pt")`` and a video.

    python examples/ultralytics_track.py [--source VIDEO] [--model yolo26n.pt] [--tracker akkf.yaml]
"""

from __future__ import annotations

import argparse

import numpy as np
from ultralytics import YOLO


def main() -> None:
    """Track a source (default: generated frames) and print IDs and coasted flags per frame."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--source", default=None, help="video / image folder; default: 5 generated frames")
    parser.add_argument("--model", default="yolo26n.yaml")
    parser.add_argument("--tracker", default="akkf.yaml", help="akkf.yaml, akkf_paper.yaml, botsort.yaml, ...")
    args = parser.parse_args()

    model = YOLO(args.model)
    frames = args.source or [np.full((256, 320, 3), 30, np.uint8) for _ in range(5)]
    sources = [frames] if args.source else frames
    for k, source in enumerate(sources):
        for result in model.track(source, tracker=args.tracker, persist=True, stream=True, verbose=False, conf=0.1):
            ids = result.boxes.id.int().tolist() if result.boxes.is_track else []
            coasted = getattr(result, "coasted", np.zeros(len(ids), bool)).tolist()
            print(f"frame {k}: {type(model.predictor.trackers[0]).__name__} ids={ids} coasted={coasted}")


if __name__ == "__main__":
    main()

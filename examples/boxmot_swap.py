"""An existing BoxMOT tracking loop, switched from ``botsort`` to ``akkf`` by changing only the tracker name.

After ``pip install akkf-plugin[boxmot]`` there is nothing to import: the start-up hook registers ``akkf`` with
BoxMOT. Runs offline: detections and frames are generated here (a small drone crossing a textured background, with a
missed detection and a one-frame false positive), and ReID is off (``use_embeddings=False``: no weights needed).

    python examples/boxmot_swap.py              # akkf
    python examples/boxmot_swap.py --tracker botsort
"""

from __future__ import annotations

import argparse

import numpy as np
from boxmot.trackers import TrackerSpec, create_tracker


def synthetic_sequence(frames: int = 30, seed: int = 0):
    """Yield ``(image, detections)``: uint8 (480, 640, 3) BGR frames and (N, 6) ``x1, y1, x2, y2, conf, cls`` rows."""
    rng = np.random.default_rng(seed)
    texture = np.repeat(np.repeat((rng.random((60, 80, 3)) * 255).astype(np.uint8), 8, axis=0), 8, axis=1)
    for f in range(frames):
        image = np.ascontiguousarray(np.roll(texture, f, axis=1))  # slow camera pan, for CMC
        drone = np.array([100 + 6 * f, 200 + 1.5 * f])  # centre (px); the box shrinks as the drone moves away
        w, h = 24 - 0.3 * f, 14 - 0.2 * f
        rows = [] if f == 12 else [[*(drone - (w / 2, h / 2)), *(drone + (w / 2, h / 2)), 0.8, 0]]  # miss at f=12
        rows.append([400.0 + f, 80.0, 440.0 + f, 110.0, 0.9, 1])  # a static object of another class (pans too)
        if f == 20:
            rows.append([300.0, 400.0, 310.0, 408.0, 0.7, 0])  # a one-frame false positive
        yield image, np.asarray(rows, dtype=np.float64)


def main() -> None:
    """Track the synthetic sequence with the tracker named on the command line and print every output row."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tracker", default="akkf", help="akkf (the swap) or botsort (the loop before it)")
    args = parser.parse_args()

    # The existing loop. The only change for AKKF is the tracker name: "botsort" -> "akkf".
    tracker = create_tracker(TrackerSpec(args.tracker, options=(("use_embeddings", False),)))
    for frame_idx, (image, dets) in enumerate(synthetic_sequence()):
        tracks = tracker.update(dets, image)  # (M, 8): x1, y1, x2, y2, id, conf, cls, det_ind (-1: coasted)
        for x1, y1, x2, y2, track_id, conf, cls, det_ind in tracks:
            note = "  coasted (predicted box)" if det_ind < 0 else ""
            print(f"frame {frame_idx:2d}  id {int(track_id)}  cls {int(cls)}  "
                  f"box ({x1:6.1f}, {y1:6.1f}, {x2:6.1f}, {y2:6.1f})  conf {conf:.2f}{note}")


if __name__ == "__main__":
    main()

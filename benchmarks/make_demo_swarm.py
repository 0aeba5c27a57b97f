"""Render the demo's swarm clip into the package: a real dense layout (MultiUAV-054) as a short 8-bit thermal video.

The layout (``multiuav_layouts/train/MultiUAV-054``: 34 drones a frame, 1.10 ids per drone, so its identities are
usable, ``multiuav_layouts/README.md``) is read at run time; what ships is the rendered clip of its first ``--frames``
frames (``akkf_plugin.eval.render``, clear sky with sensor noise, seed 0), its boxes and this provenance, in
``akkf_plugin/data/swarm_multiuav/``. Rerunning gives the same files.

    python benchmarks/make_demo_swarm.py [--layouts ../shared/data/multiuav_layouts] [--frames 60]
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np

from akkf_plugin.eval.render import VideoModel, layout_sequences, write_video_sequence

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "akkf_plugin" / "data" / "swarm_multiuav"
SEQ = "MultiUAV-054"

PROVENANCE = """# Demo swarm clip: {name} (thermal video rendered from a real dense swarm layout)

- What: {frames} frames (640x512, 30 fps, 8-bit mp4) of {drones:.0f} drones a frame on average, as used by `akkf demo`;
  `gt/gt.txt` holds their boxes (MOTChallenge rows `frame,id,x,y,w,h,1,1,1`).
- Layout (positions, sizes, identities): the first {frames} frames of `multiuav_layouts/train/{seq}`, the track states
  of the baseline tracker (YOLOv5 + DeepSORT) that the organisers of the 4th Anti-UAV workshop (CVPR 2025) published
  for the MultiUAV test videos (public GitHub repository wangyf2001/MM-AntiUAV, folder `output/predict/`), taken as
  pseudo ground truth; 1.10 ids per drone over the whole sequence. A `train` layout: the demo is not a `val` score.
- Pixels: rendered by `python benchmarks/make_demo_swarm.py` (`akkf_plugin.eval.render`, seed 0): a featureless sky
  with fixed-pattern and temporal sensor noise, each drone a warm Gaussian blob whose extent follows its box, its
  contrast drawn per drone between {lo:g} and {hi:g} noise sigmas. No real video frame is in it.
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--layouts", type=Path, default=REPO.parent / "shared" / "data" / "multiuav_layouts")
    ap.add_argument("--frames", type=int, default=60)
    args = ap.parse_args()
    (name, gt, info), = [s for s in layout_sequences(args.layouts / "train") if s[0] == SEQ]
    gt = gt[gt[:, 0] <= args.frames]
    model = VideoModel(bit_depth=8, contrast=(6.0, 40.0))
    if OUT.exists():
        shutil.rmtree(OUT)
    seq = write_video_sequence(OUT / f"{name}-sky", gt, args.frames, int(info.get("imwidth", 640)),
                               int(info.get("imheight", 512)), model, np.random.default_rng([0, 0, 2]), video="mp4",
                               meta={"source": "multiuav_layouts", "split": "train", "sequence": name,
                                     "frames": f"1-{args.frames}", "seed": 0})
    drones = len(gt) / args.frames
    (OUT / "PROVENANCE.md").write_text(PROVENANCE.format(name=seq.name, frames=args.frames, drones=drones, seq=name,
                                                         lo=model.contrast[0], hi=model.contrast[1]))
    print(f"wrote {seq} ({sum(f.stat().st_size for f in seq.rglob('*') if f.is_file()) / 1024:.0f} KiB)")


if __name__ == "__main__":
    main()

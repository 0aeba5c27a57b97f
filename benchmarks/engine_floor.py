"""How fast could AKKF's frame be with every track's state in arrays? A floor, beside the Ultralytics side and C++.

Issue 29 proposes one host-independent engine that keeps all track state in arrays and runs predict, association,
update, birth, death and output for all tracks at once. Before building it: this script times a sketch of that
frame (:class:`ArrayFrame`), the package's own mathematics (:class:`akkf_plugin.kalman.AKKFKalmanFilter`,
:func:`akkf_plugin.association.lost_buffers`, :func:`~akkf_plugin.association.match_cost`,
:func:`~akkf_plugin.association.linear_assignment`) with ``trackers_cfg/akkf.yaml``'s parameters, BoT-SORT's stages in
Ultralytics' order (first association of the tracked and lost pool with the high-score rows, the low-score stage, the
one-frame tracks, births, the lost tracks' removal, the tracked-vs-lost duplicate test, TFPS and coasting) and no host
objects at all. It is not a tracker this package ships (ids, hit counts and the duplicate test are simplified, and no
host could read its tracks): it measures what the bookkeeping of the hosts' objects costs, by leaving it out.

Columns, in one run on the same seeded swarm detections as ``bench_peers.py``: Ultralytics ``akkf.yaml``, the array
frame, and BoxMOT's C++ BoT-SORT when its native build is present; ms per ``update()``, the best pass's median. The
rows per frame of the first two show that the sketch does the same work (it outputs about as many tracks).

Run: ``python benchmarks/engine_floor.py [--sizes 5 20 50 90] [--frames 200] [--passes 5] [--no-docs]``; the output
is written into docs/speed.md between its ``<!-- floor -->`` markers (not with ``--no-docs``).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from _report import provenance, record_run
from bench_peers import WARMUP, makers, run_one
from bench_tracker import swarm_scene

from akkf_plugin.association import linear_assignment, lost_buffers, match_cost
from akkf_plugin.config import AKKFConfig
from akkf_plugin.kalman import AKKFKalmanFilter

TRACKED, LOST = 1, 2


class ArrayFrame:
    """All tracks as rows of arrays; :meth:`update` takes (N, 6) rows ``x1, y1, x2, y2, conf, cls``."""

    def __init__(self, config: AKKFConfig) -> None:
        self.c, self.kf = config, AKKFKalmanFilter(**vars(config.filter_params()))
        self.mean, self.cov = np.empty((0, 8)), np.empty((0, 8, 8))
        self.ids, self.state, self.start, self.last, self.hits = (np.empty(0, int) for _ in range(5))
        self.activated = np.empty(0, bool)
        self.meta = np.empty((0, 3))  # score, class, detection index
        self.frame, self.next_id = 0, 1

    def _cost(self, tracks: np.ndarray, boxes: np.ndarray, lost: np.ndarray | None, scores: np.ndarray | None):
        c = self.c
        xywh = self.mean[tracks, :4]
        buffer = c.iou_buffer if lost is None else lost_buffers(xywh, lost, c.iou_buffer, c.iou_buffer_lost,
                                                                 c.lost_buffer_reach)
        cov = self.cov[tracks] if c.match_metric == "maha" else None
        cost = match_cost(c.match_metric, xywh, boxes, buffer, c.gate_thresh, cov)
        return cost if scores is None else 1 - (1 - cost) * scores

    def _stage(self, tracks, dets, xywh, rows, thresh, lost=None, fuse=True):
        """Match ``tracks`` (indices) to detection rows ``dets``; update the matched; the unmatched of both."""
        if not len(tracks) or not len(dets):
            return tracks, dets
        cost = self._cost(tracks, xywh[dets], lost, rows[dets, 4] if fuse else None)
        matches, u_tracks, u_dets = linear_assignment(cost, thresh)
        t, d = tracks[matches[:, 0]], dets[matches[:, 1]]
        if len(t):
            self.mean[t], self.cov[t] = self.kf.multi_update(self.mean[t], self.cov[t], xywh[d])
            self.state[t], self.activated[t], self.last[t] = TRACKED, True, self.frame
            self.hits[t] += 1
            self.meta[t, :2], self.meta[t, 2] = rows[d, 4:6], d
        return tracks[u_tracks], dets[u_dets]

    def update(self, rows: np.ndarray, img: np.ndarray | None = None) -> np.ndarray:
        """One frame (``img`` unread: GMC off); the (M, 8) rows ``x1, y1, x2, y2, id, score, cls, det_idx``."""
        c = self.c
        self.frame += 1
        f = self.frame
        corners, conf = rows[:, :4], rows[:, 4]
        wh = corners[:, 2:] - corners[:, :2]
        xywh = np.concatenate([(corners[:, :2] + corners[:, 2:]) / 2, wh], axis=1)
        valid = (wh[:, 0] > 0) & (wh[:, 1] > 0)
        high = np.flatnonzero(valid & (conf >= c.track_high_thresh))
        low = np.flatnonzero(valid & (conf > c.track_low_thresh) & (conf < c.track_high_thresh))
        pool, unconfirmed = np.flatnonzero(self.activated), np.flatnonzero(~self.activated)
        untracked = self.state[pool] != TRACKED
        if len(pool) == len(self.mean):  # no one-frame track: the whole arrays (no gather and scatter)
            self.mean[untracked, 6:8] = 0.0
            self.mean, self.cov = self.kf.multi_predict(self.mean, self.cov, unobserved=untracked)
        elif len(pool):
            m, cov = self.mean[pool], self.cov[pool]
            m[untracked, 6:8] = 0.0
            self.mean[pool], self.cov[pool] = self.kf.multi_predict(m, cov, unobserved=untracked)
        u_pool, u_high = self._stage(pool, high, xywh, rows, c.match_thresh, lost=untracked)
        remaining = u_pool[self.state[u_pool] == TRACKED]
        remaining, _ = self._stage(remaining, low, xywh, rows, 0.5, fuse=False)
        self.state[remaining] = LOST
        removed = np.zeros(len(self.mean), bool)
        u_unconfirmed, u_high = self._stage(unconfirmed, u_high, xywh, rows, 0.7)
        removed[u_unconfirmed] = True
        removed |= (self.state == LOST) & (f - self.last > c.track_buffer)
        self._duplicates(removed)
        self._births(u_high[conf[u_high] >= c.new_track_thresh], xywh, rows, ~removed)
        return self._output()

    def _duplicates(self, removed: np.ndarray) -> None:
        """Tracked vs lost pairs with IoU above 0.85: the younger of each is removed (ties: the tracked one)."""
        tracked = np.flatnonzero((self.state == TRACKED) & ~removed)
        lost = np.flatnonzero((self.state == LOST) & ~removed)
        if not len(tracked) or not len(lost):
            return
        p, q = np.nonzero(match_cost("iou", self.mean[tracked, :4], self.mean[lost, :4]) < 0.15)
        age = self.last - self.start
        older = age[tracked[p]] > age[lost[q]]
        removed[lost[q[older]]] = True
        removed[tracked[p[~older]]] = True

    def _births(self, new: np.ndarray, xywh: np.ndarray, rows: np.ndarray, keep: np.ndarray) -> None:
        k = len(new)
        if not k and keep.all():
            return
        mean, cov = np.zeros((k, 8)), np.zeros((k, 8, 8))
        mean[:, :4] = xywh[new]
        for i in range(k):  # the filter's own initiate (few births a frame)
            mean[i], cov[i] = self.kf.initiate(xywh[new[i]])
        self.mean, self.cov = np.concatenate([self.mean[keep], mean]), np.concatenate([self.cov[keep], cov])
        ones = np.ones(k, int)
        self.ids = np.concatenate([self.ids[keep], np.arange(self.next_id, self.next_id + k)])
        self.next_id += k
        self.state = np.concatenate([self.state[keep], TRACKED * ones])
        self.activated = np.concatenate([self.activated[keep], np.full(k, self.frame == 1)])
        self.start, self.last = (np.concatenate([a[keep], self.frame * ones]) for a in (self.start, self.last))
        self.hits = np.concatenate([self.hits[keep], ones])
        self.meta = np.concatenate([self.meta[keep], np.column_stack([rows[new, 4:6], new]).reshape(-1, 3)])

    def _output(self) -> np.ndarray:
        c, f = self.c, self.frame
        shown = np.flatnonzero((self.state == TRACKED) & self.activated)
        coasted = np.flatnonzero((self.state == LOST) & (f - self.last <= c.coast_frames)
                                 & (self.hits >= c.coast_min_hit_rate * (f - self.start + 1)))
        tracks = np.concatenate([shown, coasted])
        box = self.mean[tracks, :4]
        top_left = box[:, :2] - box[:, 2:] / 2
        out = np.concatenate([top_left, top_left + box[:, 2:], self.ids[tracks, None], self.meta[tracks]], axis=1)
        out[len(shown):, 7] = -1
        return out.astype(np.float32)


def measure(args: argparse.Namespace) -> None:
    start = time.time()
    cols, notes = makers()
    config = cols["UL akkf.yaml"][0]().config  # akkf.yaml as the Ultralytics side validates it
    peers = {k: cols[k] for k in ("UL akkf.yaml", "BoxMOT C++ botsort") if k in cols}
    print(f"ms per update(), the best of {args.passes} passes' medians of {args.frames} frames; swarm detections "
          "(6-16 px, 10 % misses), GMC and ReID off; rows: output rows per frame")
    print("| targets | UL akkf.yaml | array frame | BoxMOT C++ botsort | array / UL | array / C++ | UL rows | "
          "array rows |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|", flush=True)
    for n in args.sizes:
        frames, shape = swarm_scene(n, args.frames + WARMUP, seed=n)
        times = {k: [] for k in [*peers, "array"]}
        for p in range(args.passes):
            for k in (list(times) if p % 2 == 0 else list(times)[::-1]):
                if k == "array":
                    times[k].append(float(np.median(run_one(lambda: ArrayFrame(config), "rows", frames, shape))))
                else:
                    times[k].append(float(np.median(run_one(*peers[k], frames, shape))))
        ms = {k: 1e3 * min(v) for k, v in times.items()}
        cpp = ms.get("BoxMOT C++ botsort")
        rows = [output_rows(k, peers.get(k), config, frames, shape) for k in ("UL akkf.yaml", "array")]
        print(f"| {n} | {ms['UL akkf.yaml']:.2f} | {ms['array']:.2f} | " + (f"{cpp:.2f}" if cpp else "-")
              + f" | {ms['array'] / ms['UL akkf.yaml']:.2f}x | " + (f"{ms['array'] / cpp:.2f}x" if cpp else "-")
              + f" | {rows[0]:.1f} | {rows[1]:.1f} |", flush=True)
    for note in notes:
        print(f"note: {note}")
    print(provenance(time.time() - start))


def output_rows(name: str, peer, config: AKKFConfig, frames, shape) -> float:
    """Mean output rows per frame of the Ultralytics side (``peer``) or the array frame over ``frames``."""
    from akkf_plugin.runner import to_boxes

    if name == "array":
        frame = ArrayFrame(config)
        return float(np.mean([len(frame.update(f)) for f in frames]))
    tracker = peer[0]()
    return float(np.mean([len(tracker.update(to_boxes(f, shape))) for f in frames]))


def small_swarm_args(description: str) -> argparse.ArgumentParser:
    """The options of this script and of ``compiled_probe.py``: the small-swarm sizes, frames, passes, ``--no-docs``."""
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--sizes", type=int, nargs="+", default=[5, 20, 50, 90])
    ap.add_argument("--frames", type=int, default=200, help="timed frames per pass (10 more run first, untimed)")
    ap.add_argument("--passes", type=int, default=5)
    ap.add_argument("--no-docs", action="store_true", help="only print: leave docs/speed.md")
    return ap


def main() -> None:
    record_run("floor", "engine_floor.py", measure, small_swarm_args(__doc__.splitlines()[0]).parse_args())


if __name__ == "__main__":
    main()

"""Would a compiled kernel from PyPI put AKKF below BoxMOT's C++ BoT-SORT at 5-20 targets? A probe with numba.

Issue 29 allows "a compiled kernel from a package on PyPI with wheels for the common platforms". numba is one (no
compiler at install; it compiles at run time). This script measures what it would buy before anything depends on it:
three kernels (:func:`_predict`, :func:`_update`, :func:`_buffered_iou`) replace the NumPy forms of the steps whose
time is NumPy's cost per call on a few rows, while everything AKKF-specific stays the package's own code:

- the prediction's ``x = F x``, ``P = F P F^T + Q`` for ``F = [[I, I], [0, diag(r)]]``, with ``r``
  (:meth:`~akkf_plugin.kalman.AKKFKalmanFilter.retention`: AAMD, PAVB) and ``Q`` (``_process_noise``) computed by
  the package's filter;
- the update's ``S = P[:n, :n] + diag(rho R)``, ``K^T = S^-1 P[:n, :]``, ``x + (z - H x) K^T``, ``P - P H^T K^T``, with
  ``rho R`` (DMNE, NSA) from the package's filter;
- the buffered IoU of the dense cost (:func:`akkf_plugin.association.buffered_iou`), its buffers (lost tracks' reach)
  still :func:`~akkf_plugin.association.lost_buffers`'.

They are swapped in for the class and module attributes the trackers call, in two places: under the hosts' trackers as
they are (Ultralytics ``akkf.yaml`` and BoxMOT ``akkf``, their objects kept) and under ``engine_floor.py``'s array-only
frame (no host objects). Every run first checks, for each tracker and scene, that the output rows and the float64
states of every track it keeps are bit for bit the same with and without the kernels on every frame, and that the
tracker called each kernel; it stops otherwise. Then it times both, beside BoxMOT's C++ BoT-SORT, on
``bench_peers.py``'s scenes: ms per ``update()``, the best of ``--passes`` passes' medians, the order alternating. It
also reports numba's import time, each kernel's first call (no cache, so its compile included: what a process without
one pays on its first frames) and, at the end, numba's compile time over every argument layout the trackers passed
(each layout compiles once: contiguous or strided, writable or read-only arrays). Last, what numba costs a new
process before the kernels run at speed (:func:`start_cost`: its import and each layout's compile, or its read from
numba's cache, which a first process writes), and after how many frames the table's saving per frame has paid that.

It is a measurement, not a code path of the package: nothing in ``akkf_plugin`` imports numba. Without numba
installed (``pip install numba``) it says so and stops.

Run: ``python benchmarks/compiled_probe.py [--sizes 5 20 50 90] [--frames 200] [--passes 5] [--no-docs]``; the output
is written into docs/speed.md between its ``<!-- compiled -->`` markers (not with ``--no-docs``).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

os.environ.setdefault("YOLO_OFFLINE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np
from _report import provenance, record_run
from bench_peers import WARMUP, _inputs, makers, run_one
from bench_tracker import swarm_scene
from engine_floor import ArrayFrame, small_swarm_args

from akkf_plugin import association
from akkf_plugin.kalman import AKKFKalmanFilter

HOSTS = ("UL akkf.yaml", "BoxMOT akkf")


# The kernels, plain Python until Kernels compiles them with numba.njit (a call, not a decorator).
def _predict(mean, cov, r, q):
    """``F x`` and ``F P F^T + diag(q)`` per row, ``F = [[I, I], [0, diag(r)]]``."""
    k, d = mean.shape
    n = d // 2
    new_mean, new_cov, fp = np.empty_like(mean), np.empty_like(cov), np.empty((d, d))
    for t in range(k):
        for i in range(n):
            new_mean[t, i] = mean[t, i] + mean[t, i + n]
            new_mean[t, i + n] = mean[t, i + n] * r[t, i]
        for i in range(n):  # F P: position rows += velocity rows, velocity rows *= r
            for j in range(d):
                fp[i, j] = cov[t, i, j] + cov[t, i + n, j]
                fp[i + n, j] = cov[t, i + n, j] * r[t, i]
        for i in range(d):  # (F P) F^T: the same on the columns
            for j in range(n):
                new_cov[t, i, j] = fp[i, j] + fp[i, j + n]
                new_cov[t, i, j + n] = fp[i, j + n] * r[t, j]
        for i in range(d):
            new_cov[t, i, i] += q[t, i]
    return new_mean, new_cov


def _update(mean, cov, z, noise):
    """``K^T = S^-1 P[:n, :]`` with ``S = P[:n, :n] + diag(noise)``; ``x + (z - H x) K^T``, ``P - P H^T K^T``."""
    k, d = mean.shape
    n = z.shape[1]
    new_mean, new_cov = np.empty_like(mean), np.empty_like(cov)
    s, rhs = np.empty((n, n)), np.empty((n, d))
    for t in range(k):
        for i in range(n):
            for j in range(n):
                s[i, j] = cov[t, i, j]
            s[i, i] += noise[t, i]
            for j in range(d):
                rhs[i, j] = cov[t, i, j]
        gain_t = np.linalg.solve(s, rhs)
        for j in range(d):
            acc = 0.0
            for i in range(n):
                acc += (z[t, i] - mean[t, i]) * gain_t[i, j]
            new_mean[t, j] = mean[t, j] + acc
        for i in range(d):
            for j in range(d):
                acc = 0.0
                for m in range(n):
                    acc += cov[t, i, m] * gain_t[m, j]
                new_cov[t, i, j] = cov[t, i, j] - acc
    return new_mean, new_cov


def _buffered_iou(t, det, half):
    """IoU of boxes whose half sides are ``half * (w, h)``; ``half`` per track, or one for all."""
    n, m = t.shape[0], det.shape[0]
    out = np.empty((n, m))
    for i in range(n):
        h = half[i] if half.shape[0] > 1 else half[0]
        tw, th = t[i, 2] * h, t[i, 3] * h
        for j in range(m):
            dw, dh = det[j, 2] * h, det[j, 3] * h
            ox = min(t[i, 0] + tw, det[j, 0] + dw) - max(t[i, 0] - tw, det[j, 0] - dw)
            oy = min(t[i, 1] + th, det[j, 1] + dh) - max(t[i, 1] - th, det[j, 1] - dh)
            inter = max(ox, 0.0) * max(oy, 0.0)
            out[i, j] = inter / max(4.0 * (tw * th + dw * dh) - inter, 1e-12)
    return out


class Kernels:
    """The compiled kernels and :meth:`swapped`, which puts them under every tracker for a ``with`` block.

    With ``cache``, numba writes each compiled layout to its cache (``NUMBA_CACHE_DIR``) and a later process reads it
    instead of compiling (:func:`start_cost`).
    """

    def __init__(self, cache: bool = False) -> None:
        t0 = time.perf_counter()
        import numba

        self.import_s = time.perf_counter() - t0
        self.version = numba.__version__
        predict, update, biou = (numba.njit(cache=cache)(f) for f in (_predict, _update, _buffered_iou))
        self.dispatchers = {"predict": predict, "update": update, "buffered IoU": biou}
        self.calls: Counter = Counter()  # wrapper calls by kernel name, read by same_frames
        k, eye = 3, np.tile(np.eye(8), (3, 1, 1))  # first calls, timed: each compiles for contiguous float64 arrays
        self.first_s = {}
        for name, args in (("predict", (np.ones((k, 8)), eye, np.ones((k, 4)), np.ones((k, 8)))),
                           ("update", (np.ones((k, 8)), eye, np.ones((k, 4)), np.ones((k, 4)))),
                           ("buffered IoU", (np.ones((k, 4)), np.ones((2, 4)), np.ones(k)))):
            t0 = time.perf_counter()
            self.dispatchers[name](*args)
            self.first_s[name] = time.perf_counter() - t0
        own = (AKKFKalmanFilter.multi_predict, AKKFKalmanFilter.multi_update, association.buffered_iou)
        calls = self.calls

        def multi_predict(kf, mean, covariance, unobserved=None):  # r and Q are the package's filter's
            calls["predict"] += 1
            mean, covariance = np.asarray(mean, dtype=np.float64), np.asarray(covariance, dtype=np.float64)
            return predict(mean, covariance, kf.retention(mean, unobserved), kf._process_noise(mean))

        def multi_update(kf, mean, covariance, measurement, confidence=None):  # rho R is the package's filter's
            calls["update"] += 1
            mean, covariance = np.asarray(mean, dtype=np.float64), np.asarray(covariance, dtype=np.float64)
            measurement = np.asarray(measurement, dtype=np.float64)
            rho = kf.noise_scale(mean, measurement) if kf.dmne else None
            if confidence is not None:
                nsa = np.maximum(1.0 - np.asarray(confidence, dtype=np.float64), 0.05)
                rho = nsa if rho is None else rho * nsa
            return update(mean, covariance, measurement, kf._scaled_noise(mean, rho))

        def buffered_iou(tracks_xywh, dets_xywh, buffer=0.0):
            calls["buffered IoU"] += 1
            t = np.asarray(tracks_xywh, dtype=np.float64).reshape(-1, 4)
            d = np.asarray(dets_xywh, dtype=np.float64).reshape(-1, 4)
            return biou(t, d, 0.5 + np.reshape(np.asarray(buffer, dtype=np.float64), -1))

        self._own, self._compiled = own, (multi_predict, multi_update, buffered_iou)

    @contextlib.contextmanager
    def swapped(self):
        """The kernels in place of the NumPy forms (class and module attributes) inside the block."""
        self._set(self._compiled)
        try:
            yield
        finally:
            self._set(self._own)

    def compiled(self) -> str:
        """Each kernel's argument layouts compiled so far and numba's compile time over all of them."""
        seconds = {name: sum(c.metadata["timers"]["compiler_lock"] for c in fn.overloads.values())
                   for name, fn in self.dispatchers.items()}
        return ", ".join(f"{name} {len(fn.signatures)} layouts, {seconds[name]:.2f} s"
                         for name, fn in self.dispatchers.items())

    @staticmethod
    def _set(fns) -> None:
        AKKFKalmanFilter.multi_predict, AKKFKalmanFilter.multi_update, association.buffered_iou = fns


def _states(tracker) -> bytes:
    """The float64 means and covariances of every track a tracker keeps, as bytes (the array frame: its arrays)."""
    if isinstance(tracker, ArrayFrame):
        return tracker.mean.tobytes() + tracker.cov.tobytes()
    pools = ("tracked_stracks", "lost_stracks") if hasattr(tracker, "tracked_stracks") else ("active_tracks",
                                                                                             "lost_stracks")
    return b"".join(np.asarray(t.mean).tobytes() + np.asarray(t.covariance).tobytes()
                    for pool in pools for t in getattr(tracker, pool))


def _frames_out(factory, kind: str, frames: list[np.ndarray], shape: tuple[int, int]) -> list[tuple[bytes, bytes]]:
    """A fresh tracker's output rows and its tracks' states after each frame, as bytes (-0.0 differs from 0.0)."""
    tracker = factory()
    inputs = _inputs(kind, frames, shape)
    out = []
    for x in inputs:
        rows = np.asarray(tracker.update(*x))
        out.append((str(rows.shape).encode() + rows.tobytes(), _states(tracker)))
    return out


def same_frames(kernels: Kernels, factory, kind: str, frames, shape) -> bool:
    """Whether a fresh tracker gives bit for bit the same rows and track states on every frame with the kernels.

    Raises when the trackers did not call each kernel (a call site the swap misses would make the check empty).
    """
    plain = _frames_out(factory, kind, frames, shape)
    kernels.calls.clear()
    with kernels.swapped():
        compiled = _frames_out(factory, kind, frames, shape)
    missed = [name for name in kernels.dispatchers if not kernels.calls[name]]
    if missed:
        raise SystemExit(f"the tracker never called the kernels {missed}: the swap missed their call sites")
    return plain == compiled


def first_frames_cost(sizes: list[int], frames: int = 20) -> float:
    """Seconds numba adds to a fresh process's first frames: its import, then each layout's compile or cache read.

    Run in a child process by :func:`start_cost`. Both hosts' trackers first run ``frames`` frames at each size with
    NumPy (their imports and first calls out of the way); then, timed, numba is imported, the kernels are built with
    its cache (:class:`Kernels`, ``cache=True``) and the same runs go with them, twice: the cost is the first time
    less the second.
    """
    cols, _ = makers()
    runs = [(cols[k], *swarm_scene(n, frames, seed=n)) for n in sizes for k in HOSTS]

    def run_all() -> None:
        for (factory, kind), scene, shape in runs:
            run_one(factory, kind, scene, shape)

    run_all()
    t0 = time.perf_counter()
    kernels = Kernels(cache=True)
    with kernels.swapped():
        run_all()
        t1 = time.perf_counter()
        run_all()
    return (t1 - t0) - (time.perf_counter() - t1)


def start_cost(sizes: list[int]) -> tuple[float, float]:
    """:func:`first_frames_cost` of a process with an empty numba cache (it compiles) and of the next (it reads it).

    Each runs in its own Python process, sharing one temporary ``NUMBA_CACHE_DIR``.
    """
    here = str(Path(__file__).resolve().parent)
    code = f"import compiled_probe as p; print(p.first_frames_cost({list(sizes)!r}))"
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache,
               "PYTHONPATH": os.pathsep.join(filter(None, (here, os.environ.get("PYTHONPATH"))))}
        seconds = [float(subprocess.run([sys.executable, "-c", code], env=env, check=True, capture_output=True,
                                        text=True).stdout.split()[-1]) for _ in range(2)]
    return seconds[0], seconds[1]


def measure(args: argparse.Namespace) -> None:
    start = time.time()
    try:
        kernels = Kernels()
    except ImportError:
        raise SystemExit("compiled_probe.py needs numba (pip install numba); akkf-plugin itself does not") from None
    cols, notes = makers()
    config = cols["UL akkf.yaml"][0]().config  # akkf.yaml as the Ultralytics side validates it
    trackers = {k: cols[k] for k in HOSTS}
    trackers["array frame"] = (lambda: ArrayFrame(config), "rows")
    cpp = cols.get("BoxMOT C++ botsort")
    first = ", ".join(f"{k} {v:.2f} s" for k, v in kernels.first_s.items())
    print(f"numba {kernels.version}: import {kernels.import_s:.2f} s; first call (no cache), compile included: {first}")
    print(f"ms per update(), the best of {args.passes} passes' medians of {args.frames} frames; swarm detections "
          "(6-16 px, 10 % misses), GMC and ReID off; '+ nb': with the kernels (output rows and float64 track states "
          "bit for bit the same on every frame, checked)")
    names = [n for k in trackers for n in (k, f"{k} + nb")]
    print("| targets | " + " | ".join(names) + " | BoxMOT C++ botsort | UL + nb / C++ | BoxMOT + nb / C++ | "
          "array + nb / C++ |")
    print("|---:" * (len(names) + 5) + "|", flush=True)
    saved = {}  # ms per frame the kernels save, per size and host
    for n in args.sizes:
        frames, shape = swarm_scene(n, args.frames + WARMUP, seed=n)
        for k, (factory, kind) in trackers.items():
            if not same_frames(kernels, factory, kind, frames, shape):
                raise SystemExit(f"{k} at {n} targets: rows or track states differ with the kernels")
        times: dict[str, list[float]] = {k: [] for k in [*names, *(["cpp"] if cpp else [])]}
        for p in range(args.passes):
            for k in (list(times) if p % 2 == 0 else list(times)[::-1]):
                base = k.removesuffix(" + nb")
                factory, kind = cpp if k == "cpp" else trackers[base]
                with kernels.swapped() if k != base else contextlib.nullcontext():
                    times[k].append(float(np.median(run_one(factory, kind, frames, shape))))
        ms = {k: 1e3 * min(v) for k, v in times.items()}
        saved[n] = {k: ms[k] - ms[f"{k} + nb"] for k in HOSTS}
        c = ms.get("cpp")
        ratios = [f"{ms[f'{k} + nb'] / c:.2f}x" if c else "-" for k in trackers]
        print(f"| {n} | " + " | ".join(f"{ms[k]:.3f}" for k in names) + (f" | {c:.3f} | " if c else " | - | ")
              + " | ".join(ratios) + " |", flush=True)
    print(f"compiled by the end (each argument layout the trackers passed; numba's compile time): {kernels.compiled()}")
    cold, warm = start_cost(args.sizes)
    print(f"numba's cost to a new process running both hosts with the kernels at {', '.join(map(str, args.sizes))} "
          f"targets (import, then each layout compiled or read from its cache): {cold:.2f} s with an empty cache, "
          f"{warm:.2f} s with the cache the first wrote")
    print("frames a process must track before the kernels have saved that cost, from the table's saving per frame "
          "(empty cache / cache written):")
    print("| targets | " + " | ".join(f"{k}: ms saved per frame | frames" for k in HOSTS) + " |")
    print("|---:" * (1 + 2 * len(HOSTS)) + "|")
    for n in args.sizes:
        print(f"| {n} | " + " | ".join(f"{saved[n][k]:.3f} | {_break_even(saved[n][k], cold, warm)}" for k in HOSTS)
              + " |")
    for note in notes:
        print(f"note: {note}")
    print(provenance(time.time() - start))


def _break_even(saved_ms: float, cold: float, warm: float) -> str:
    """The frames after which ``saved_ms`` per frame has paid ``cold`` / ``warm`` seconds ("never" without a saving)."""
    if saved_ms <= 0:
        return "never"
    return f"{cold / saved_ms * 1e3:,.0f} / {warm / saved_ms * 1e3:,.0f}"


def main() -> None:
    record_run("compiled", "compiled_probe.py", measure, small_swarm_args(__doc__.splitlines()[0]).parse_args())


if __name__ == "__main__":
    main()

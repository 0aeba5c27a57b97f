"""Behaviour the README promises that no other test pins: each test names the README statement it checks."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
from conftest import box, boxmot_tracker, frames_from

from akkf_plugin.runner import build_tracker, run_tracker, to_boxes

os.environ.setdefault("YOLO_OFFLINE", "1")
torch = pytest.importorskip("torch")


# ------------------------------------------------------------------------------------------------------------------
# "ReID": with_reid uses appearance in the first association, as the stock BoT-SORT does
# ------------------------------------------------------------------------------------------------------------------
def crossing_pair(frames_before=5):
    """Two overlapping 30x24 px targets, A at x=100 and B at x=110, that cross: then A is at 108 and B at 102.

    By overlap alone the track at 100 takes the detection at 102 (B); by appearance it takes A's detection at 108.
    Returns the detections and per-frame (N, 2) appearance features (A = [1, 0], B = [0, 1]).
    """
    dets, feats = [], []
    for _ in range(frames_before):
        dets.append([box(100, 200, 30, 24), box(110, 200, 30, 24)])
        feats.append([[1.0, 0.0], [0.0, 1.0]])
    dets.append([box(108, 200, 30, 24), box(102, 200, 30, 24)])
    feats.append([[1.0, 0.0], [0.0, 1.0]])
    return frames_from(dets), [torch.tensor(f) for f in feats]


@pytest.mark.parametrize("association", [{}, {"iou_buffer": 0.0, "iou_buffer_lost": 0.0}],
                         ids=["buffered", "stock-stages"])
def test_reid_changes_the_assignment(association):
    frames, feats = crossing_pair()

    def ids_by_detection(with_reid):
        """Track ID per detection index, in the first frame and in the crossing frame."""
        tracker = build_tracker("akkf.yaml", gmc_method="none", with_reid=with_reid, **association)
        outs = [tracker.update(to_boxes(d), None, feats=f if with_reid else None) for d, f in zip(frames, feats,
                                                                                                   strict=True)]
        return [{int(r[7]): int(r[4]) for r in outs[k]} for k in (0, -1)]

    first, crossing = ids_by_detection(with_reid=True)
    assert crossing[0] == first[0] and crossing[1] == first[1]  # appearance: A (detection 0) keeps its identity
    first, crossing = ids_by_detection(with_reid=False)
    assert crossing[0] == first[1] and crossing[1] == first[0]  # overlap alone: the identities swap


# ------------------------------------------------------------------------------------------------------------------
# "rows with NaN/inf values are dropped with a warning ... and never reach a track"
# ------------------------------------------------------------------------------------------------------------------
def test_nan_rows_are_dropped_with_a_warning_naming_them():
    import logging

    from ultralytics.utils import LOGGER

    tracker = build_tracker("akkf.yaml", gmc_method="none")
    # two targets; the second is seen with a high score once, then with low scores (kept by the low-score stage)
    clean = frames_from([[box(100, 100, 20, 20), box(300, 200, 20, 20, conf=c)] for c in (0.9, 0.15, 0.15)])
    reference = [o.copy() for o in run_tracker(build_tracker("akkf.yaml", gmc_method="none"), clean)]
    dirty = [np.vstack([f[:1], [[np.nan, 5, 30, 30, 0.9, 0]], f[1:], [[10, 10, 40, 40, np.inf, 0]],
                        [[10, 10, 40, np.nan, 0.15, 0]]]).astype(np.float32) for f in clean]
    messages = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = lambda record: messages.append(record.getMessage())
    LOGGER.addHandler(handler)
    try:
        outs = list(run_tracker(tracker, dirty))
    finally:
        LOGGER.removeHandler(handler)
    warnings = [m for m in messages if "NaN/inf" in m]
    expected = "AKKF: dropped 3 detection(s) with NaN/inf coordinates or score at rows [1, 3, 4]"
    assert len(warnings) == 1 and warnings[0].split(" [akkf:")[0].endswith(expected)  # one line, the rest counted:
    assert tracker.warning_tally.as_dict() == {"counts": {"nonfinite": 3}, "rows": {"nonfinite": 9}}
    assert sum(len(o) for o in reference) >= 4  # both targets tracked (the low-score one through stage two)
    for a, b in zip(outs, reference, strict=True):
        a = a.copy()
        a[:, 7] = np.where(a[:, 7] == 2, 1, a[:, 7])  # detection indices refer to the dirty rows: 2 was clean row 1
        np.testing.assert_array_equal(a, b)  # the same tracks as without the bad rows
    assert all(np.isfinite(t.mean).all() for t in tracker.tracked_stracks)


def test_dropped_rows_leave_both_score_stages_as_without_them():
    """A high-score detection that the first stage rejects (fused cost 0.835 > 0.8) must not reach the low-score stage
    (plain IoU cost 0.45 < 0.5 would match it) because of the NaN row next to it."""
    shifted = box(208.7, 200, 30, 24, conf=0.3)  # IoU 0.55 with the still track; score 0.3 >= track_high_thresh
    clean = frames_from([[box(200, 200, 30, 24)]] * 4 + [[shifted]])
    dirty = [np.vstack([f, [[np.nan, 0, 10, 10, 0.9, 0]]]).astype(np.float32) for f in clean]
    plain = dict(gmc_method="none", match_metric="iou", iou_buffer=0.0, iou_buffer_lost=0.0, coast_frames=1)
    a = list(run_tracker(build_tracker("akkf.yaml", **plain), clean))
    b = list(run_tracker(build_tracker("akkf.yaml", **plain), dirty))
    assert a[4][:, [4, 7]].tolist() == [[1, -1]]  # not matched in either stage: the track coasts
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x, y)


# ------------------------------------------------------------------------------------------------------------------
# "coasted rows ... have an all-zero mask and zero keypoints" (pose models)
# ------------------------------------------------------------------------------------------------------------------
def test_coasted_row_of_a_pose_result_has_zero_keypoints():
    from types import SimpleNamespace

    from ultralytics.engine.results import Results

    from akkf_plugin.integrations.ultralytics_callbacks import on_predict_postprocess_end

    tracker = build_tracker("akkf.yaml", gmc_method="none", coast_frames=1)
    img = np.zeros((512, 640, 3), np.uint8)
    predictor = SimpleNamespace(trackers=[tracker], vid_path=["f.png"], args=SimpleNamespace(mode="track", task="pose"),
                                dataset=SimpleNamespace(mode="video"))
    outs = []
    for k in range(4):
        dets = [] if k == 3 else [[100.0 + 3 * k, 100, 130 + 3 * k, 124, 0.9, 0]]
        kpts = torch.tensor([[[110.0 + 3 * k, 110, 0.9]] * 17]) if dets else torch.zeros((0, 17, 3))
        predictor.results = [Results(img, path="f.png", names={0: "uav"}, boxes=torch.tensor(dets).reshape(-1, 6),
                                     keypoints=kpts)]
        on_predict_postprocess_end(predictor, persist=True)
        outs.append(predictor.results[0])
    last = outs[3]
    assert len(last.boxes) == 1 and last.boxes.is_track and last.coasted.tolist() == [True]
    assert last.keypoints.data.shape == (1, 17, 3) and float(last.keypoints.data.abs().sum()) == 0.0
    assert outs[2].coasted.tolist() == [False]
    np.testing.assert_allclose(outs[2].keypoints.data[0, :, 0].numpy(), 116.0)  # matched: its detection's keypoints


# ------------------------------------------------------------------------------------------------------------------
# "with match_metric: iou and both buffers 0 the stock stages run unchanged" (Ultralytics side)
# ------------------------------------------------------------------------------------------------------------------
def seeded_scene(seed=0, n=10, frames=50):
    rng = np.random.default_rng(seed)
    pos, vel, size = rng.uniform(60, 500, (n, 2)), rng.uniform(-4, 4, (n, 2)), rng.uniform(8, 30, (n, 2))
    out = []
    for f in range(frames):
        keep = rng.random(n) > 0.15
        c = pos + vel * f + rng.normal(0, 0.7, (n, 2))
        rows = np.c_[c - size / 2, c + size / 2, rng.uniform(0.05, 0.95, n), np.zeros(n)][keep]
        out.append(rows.astype(np.float32))
    return out


def test_plain_iou_runs_the_stock_stages_of_botsort():
    """AKKF terms off, plain IoU, no coasting: Ultralytics' BOTSORT on a seeded scene (incl. low scores).

    The same IDs, scores, classes and detection indices; boxes to float32 resolution (the stacked filter update
    rounds the float64 state differently in the last bits, which can flip the float32 output by one unit)."""
    from ultralytics.trackers.bot_sort import BOTSORT

    frames = seeded_scene()
    ours = build_tracker("akkf.yaml", gmc_method="none", aamd=False, pavb=False, dmne=False, size_noise=0.05,
                         coast_frames=0, match_metric="iou", iou_buffer=0.0, iou_buffer_lost=0.0)
    assert ours._plain_iou
    stock = build_tracker("botsort.yaml", gmc_method="none")
    assert type(stock) is BOTSORT
    rows = 0
    for a, b in zip(run_tracker(ours, frames), run_tracker(stock, frames), strict=True):
        np.testing.assert_array_equal(a[:, 4:], b[:, 4:])
        np.testing.assert_allclose(a[:, :4], b[:, :4], rtol=2e-7, atol=0)
        rows += len(a)
    assert rows > 200


# ------------------------------------------------------------------------------------------------------------------
# "Stock trackers are unchanged": the same tracks with the plugin loaded as in an interpreter where it never loads
# ------------------------------------------------------------------------------------------------------------------
STOCK_RUN = textwrap.dedent("""
    import json, sys
    import numpy as np
    from ultralytics.engine.results import Boxes
    from ultralytics.trackers.track import TRACKER_MAP
    from ultralytics.utils import YAML, IterableSimpleNamespace
    from ultralytics.utils.checks import check_yaml
    assert "akkf" not in TRACKER_MAP and "akkf_plugin" not in sys.modules, "the plugin was loaded"
    data = np.load(sys.argv[1])
    out = {}
    for name in ("botsort.yaml", "bytetrack.yaml"):
        cfg = IterableSimpleNamespace(**YAML.load(check_yaml(name)))
        tracker = TRACKER_MAP[cfg.tracker_type](args=cfg)
        out[name] = [tracker.update(Boxes(data[f"f{k}"], (256, 320)), data[f"i{k}"]).tolist()
                     for k in range(int(data["n"]))]
    print(json.dumps(out))
""")


@pytest.mark.slow
def test_stock_trackers_equal_an_unpatched_interpreter(tmp_path):
    frames = seeded_scene(3, frames=25)
    rng = np.random.default_rng(5)
    texture = np.repeat(np.repeat((rng.random((40, 48, 3)) * 255).astype(np.uint8), 8, 0), 8, 1)
    images = [np.ascontiguousarray(np.roll(texture, (k, 2 * k), (0, 1))[:256, :320]) for k in range(len(frames))]
    np.savez(tmp_path / "scene.npz", n=len(frames), **{f"f{k}": f for k, f in enumerate(frames)},
             **{f"i{k}": im for k, im in enumerate(images)})
    env = {k: v for k, v in os.environ.items() if not k.startswith("AKKF_")}
    env.update(AKKF_PLUGIN_AUTOLOAD="0", YOLO_OFFLINE="1")
    r = subprocess.run([sys.executable, "-c", STOCK_RUN, str(tmp_path / "scene.npz")], capture_output=True,
                       text=True, env=env, timeout=120, check=False)
    assert r.returncode == 0, r.stderr
    unpatched = json.loads(r.stdout.strip().splitlines()[-1])
    import akkf_plugin  # noqa: F401  (registers: patches TRACKER_MAP and the tracking callbacks)

    for name in ("botsort.yaml", "bytetrack.yaml"):
        tracker = build_tracker(name)
        assert type(tracker).__module__.startswith("ultralytics.")
        outs = list(run_tracker(tracker, frames, (256, 320), images))
        assert sum(len(o) for o in outs) > 100
        for k, (a, b) in enumerate(zip(outs, unpatched[name], strict=True)):
            np.testing.assert_array_equal(a, np.asarray(b, dtype=np.float32).reshape(a.shape), err_msg=f"{name} {k}")


# ------------------------------------------------------------------------------------------------------------------
# BoxMOT: second_match_thresh is BoxMOT's low-score stage threshold (0.5, Ultralytics' fixed value)
# ------------------------------------------------------------------------------------------------------------------
def test_boxmot_second_match_thresh_decides_the_low_score_match():
    high = [np.array([[85.0, 188, 115, 212, 0.9, 0]])] * 4
    # a low-score detection (0.15: between track_low_thresh and track_high_thresh) shifted 9 px: plain IoU
    # 21 x 24 / (2 * 720 - 504) = 0.54, so the low-score stage's cost is 0.46 (that stage fuses no score)
    low = [np.array([[94.0, 188, 124, 212, 0.15, 0]])]

    def matched(thresh):
        tracker = boxmot_tracker(second_match_thresh=thresh, iou_buffer=0.0, iou_buffer_lost=0.0, coast_frames=1)
        for f in high:
            tracker.update(f)
        out = tracker.update(low[0])
        return out[:, 7].tolist()

    assert matched(0.5) == [0.0]  # cost 0.46 < 0.5: the low-score detection continues the track
    assert matched(0.4) == [-1.0]  # cost above the threshold: no match, the track coasts


# ------------------------------------------------------------------------------------------------------------------
# "a test checks the shipped files match" (tools/write_configs.py writes them from the dataclasses)
# ------------------------------------------------------------------------------------------------------------------
def test_shipped_configs_are_what_write_configs_renders():
    import importlib.util
    from pathlib import Path

    from akkf_plugin.packaged import CONFIG_DIR

    spec = importlib.util.spec_from_file_location("write_configs", Path(__file__).parents[1] / "tools" /
                                                  "write_configs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    for name, (cls, overrides, title) in module.CONFIGS.items():
        assert (Path(CONFIG_DIR) / name).read_text() == module.render(cls, overrides, title), name


# ------------------------------------------------------------------------------------------------------------------
# "Ultralytics 8.4's stock trackers already hide unconfirmed tracks, so stock botsort.yaml behaves like
# botsort_tfps.yaml"; "each tracker instance owns its filter and its ID counter"
# ------------------------------------------------------------------------------------------------------------------
def test_stock_botsort_behaves_like_botsort_tfps():
    frames = seeded_scene(7)
    stock = list(run_tracker(build_tracker("botsort.yaml", gmc_method="none"), frames))
    hooked = list(run_tracker(build_tracker("botsort_tfps.yaml", gmc_method="none"), frames))
    for a, b in zip(stock, hooked, strict=True):
        np.testing.assert_array_equal(a, b)
    assert sum(map(len, stock)) > 200


def test_each_tracker_has_its_own_id_counter():
    a = build_tracker("akkf.yaml", gmc_method="none")
    b = build_tracker("akkf.yaml", gmc_method="none")
    frames = frames_from([[box(100, 100, 20, 20), box(300, 100, 20, 20)]] * 2)
    ids_a = [o[:, 4].tolist() for o in run_tracker(a, frames)]
    ids_b = [o[:, 4].tolist() for o in run_tracker(b, frames)]  # a second live tracker starts again at 1
    assert ids_a == ids_b and sorted(ids_b[-1]) == [1.0, 2.0]


# ------------------------------------------------------------------------------------------------------------------
# "the configured cost is used in the low-score stage too" (both integrations)
# ------------------------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("side", ["ultralytics", "boxmot"])
@pytest.mark.parametrize(("buffer", "matched"), [(0.3, True), (0.0, False)])
def test_low_score_stage_uses_the_buffered_cost(side, buffer, matched):
    """A low-score (0.15) detection 12 px off a 30 px wide track: buffered IoU 0.6 (cost 0.4 < 0.5) matches in the
    low-score stage; plain IoU 18 / 42 = 0.43 (cost 0.57) does not, and the track coasts."""
    frames = [np.asarray([box(200, 200, 30, 24)], np.float64)] * 4 + [np.asarray([box(212, 200, 30, 24, conf=0.15)])]
    opts = dict(match_metric="iou", iou_buffer=buffer, iou_buffer_lost=buffer, coast_frames=1)
    if side == "ultralytics":
        outs = list(run_tracker(build_tracker("akkf.yaml", gmc_method="none", **opts), frames))
    else:
        tracker = boxmot_tracker(**opts)
        outs = [tracker.update(f) for f in frames]
    assert len(outs[4]) == 1 and outs[4][0, 7] == (0 if matched else -1)


# ------------------------------------------------------------------------------------------------------------------
# "Ctrl-C stops the workers"
# ------------------------------------------------------------------------------------------------------------------
def interrupting_job(k):
    if k == 1:
        raise KeyboardInterrupt
    return k


@pytest.mark.slow  # worker processes: out of the mutation runs' reach, and 9 s
def test_interrupt_in_a_job_stops_the_process_pool():
    from akkf_plugin.eval.backends import make_backend

    backend = make_backend("process", 2)
    with pytest.raises(KeyboardInterrupt):
        backend.map(interrupting_job, [(0,), (1,), (2,), (3,)])
    assert backend._pool is None  # shut down, queued jobs cancelled
    assert backend.map(interrupting_job, [(0,), (2,)]) == [0, 2]  # a new pool on the next call
    backend.close()


# ------------------------------------------------------------------------------------------------------------------
# "16-bit PNG/TIFF folders are read unchanged"
# ------------------------------------------------------------------------------------------------------------------
def test_uint16_image_folder_is_read_unchanged(tmp_path):
    import cv2

    from akkf_plugin.detectors import iter_source

    rng = np.random.default_rng(1)
    frames = [(rng.random((64, 80)) * 60000 + 1000).astype(np.uint16) for _ in range(3)]
    for i, f in enumerate(frames):
        assert cv2.imwrite(str(tmp_path / f"{i:04d}.png"), f)
    read = [frame for _, frame, _ in iter_source(str(tmp_path))]
    assert len(read) == 3 and all(r.dtype == np.uint16 for r in read)
    for a, b in zip(read, frames, strict=True):
        np.testing.assert_array_equal(a, b)


# ------------------------------------------------------------------------------------------------------------------
# "akkf eval ... --trackers akkf.yaml botsort.yaml: the detector runs once" per sequence, for all trackers
# ------------------------------------------------------------------------------------------------------------------
def test_eval_on_labelled_video_detects_once_for_all_trackers(tmp_path, monkeypatch):
    from akkf_plugin.cli import main
    from akkf_plugin.eval import video
    from akkf_plugin.synthetic import make_swarm_clip

    clip = make_swarm_clip(n_frames=12, n_targets=3, seed=5)
    seq = tmp_path / "data" / "clip"
    (seq / "gt").mkdir(parents=True)
    clip.write_video(seq / "clip.mp4")
    clip.write_gt(seq / "gt" / "gt.txt")
    calls = []
    real = video._detect_job
    monkeypatch.setattr(video, "_detect_job", lambda *a: calls.append(a[0]) or real(*a))
    args = ["eval", str(tmp_path / "data"), "--detector", "tophat", "--classes", "0", "--trackers", "akkf.yaml",
            "botsort.yaml", "bytetrack.yaml", "--workers", "1", "--no-progress", "--out", str(tmp_path / "o")]
    assert main(args) == 0
    assert calls == [str(seq)]  # one detection pass, shared by the three trackers


# ------------------------------------------------------------------------------------------------------------------
# "pip install akkf-plugin alone (without extras) gives the Ultralytics tracker, the akkf command and evaluation"
# ------------------------------------------------------------------------------------------------------------------
def test_eval_runs_without_any_extra(tiny_scenes, tmp_path, monkeypatch):
    from akkf_plugin.cli import main

    for extra in ("boxmot", "rfdetr", "optuna", "ray"):
        monkeypatch.setitem(sys.modules, extra, None)
    assert main(["eval", str(tiny_scenes), "--trackers", "akkf.yaml", "botsort.yaml", "--workers", "1",
                 "--no-progress", "--out", str(tmp_path)]) == 0
    assert set(json.loads((tmp_path / "results.json").read_text())) == {"akkf.yaml", "botsort.yaml"}


# ------------------------------------------------------------------------------------------------------------------
# BoxMOT's unconfirmed_match_thresh (0.7, Ultralytics' fixed value) decides whether a newborn track is confirmed
# ------------------------------------------------------------------------------------------------------------------
def test_boxmot_unconfirmed_match_thresh_decides_confirmation():
    a = box(100, 100, 30, 24)
    frames = [np.array([a]), np.array([a]), np.array([a, box(400, 400, 30, 24)]),
              np.array([a, box(406, 400, 30, 24)])]  # B born in frame 3; frame 4: IoU 24/36, fused cost 0.4

    def rows_in_frame_4(thresh):
        tracker = boxmot_tracker(unconfirmed_match_thresh=thresh, iou_buffer=0.0, iou_buffer_lost=0.0)
        return [len(tracker.update(f.astype(np.float64))) for f in frames][-1]

    assert rows_in_frame_4(0.7) == 2  # matched: B confirmed and output
    assert rows_in_frame_4(0.3) == 1  # cost 0.4 above the threshold: B stays unconfirmed (a new birth), hidden


# ------------------------------------------------------------------------------------------------------------------
# "A changed table in a future BoxMOT is a RuntimeError naming it (reported as a warning by the start-up hook)"
# ------------------------------------------------------------------------------------------------------------------
def test_start_up_hook_reports_a_failed_registration_as_a_warning(monkeypatch):
    import _akkf_plugin_startup
    from akkf_plugin import registry

    def broken(module):
        raise RuntimeError("boxmot.trackers.registry.TRACKER_MAP changed")

    monkeypatch.setattr(registry, "register_boxmot", broken)
    with pytest.warns(RuntimeWarning, match="could not register its trackers with boxmot.trackers.registry: "
                                            "RuntimeError: boxmot.trackers.registry.TRACKER_MAP changed"):
        _akkf_plugin_startup._run("boxmot.trackers.registry", object(), strict=False)
    with pytest.raises(RuntimeError, match="TRACKER_MAP changed"):
        _akkf_plugin_startup._run("boxmot.trackers.registry", object(), strict=True)  # import akkf_plugin: strict


# ------------------------------------------------------------------------------------------------------------------
# The examples run as documented (offline)
# ------------------------------------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("args", [["examples/boxmot_swap.py"], ["examples/ultralytics_track.py"]],
                         ids=["boxmot_swap", "ultralytics_track"])
def test_examples_run_offline(args):
    if "boxmot" in args[0]:
        pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")
    from pathlib import Path

    repo = Path(__file__).parents[1]
    env = {k: v for k, v in os.environ.items() if not k.startswith("AKKF_")}
    env["YOLO_OFFLINE"] = "1"
    r = subprocess.run([sys.executable, *args], cwd=repo, capture_output=True, text=True, env=env, timeout=300,
                       check=False)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.strip()


def test_benchmark_provenance_names_the_commit_of_a_snapshot(monkeypatch):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        import _report
    finally:
        sys.path.pop(0)
    monkeypatch.setenv("AKKF_SNAPSHOT_OF", "a73f447")
    assert _report.provenance(12.4).startswith("code a73f447 (run from a snapshot of it), ")
    assert _report.provenance(12.4).endswith(" cores, 12 s")
    monkeypatch.delenv("AKKF_SNAPSHOT_OF")
    assert "snapshot" not in _report.git_state()

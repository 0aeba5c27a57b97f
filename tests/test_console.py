"""A quiet console: per-frame warnings shown once (or at 1, 10, 100...) and counted, scoped to our runs."""

from __future__ import annotations

import logging
import os
import re
import subprocess
import sys

import cv2
import numpy as np
import pytest
from conftest import box, frames_from

from akkf_plugin import console
from akkf_plugin.console import WarningTally, add_counts, classify, summary_line

AKKF = [sys.executable, "-m", "akkf_plugin.cli"]
GMC_LINE = "not enough matching points"


def ultralytics_logger() -> logging.Logger:
    from ultralytics.utils import LOGGER

    assert LOGGER is logging.getLogger(console.LOGGER_NAME)  # the logger the tallies filter
    return LOGGER


class Lines:
    """Collects the messages that reach Ultralytics' logger's handlers (i.e. that are printed), less its prefix."""

    def __init__(self) -> None:
        self.messages: list[str] = []
        self.handler = logging.Handler(logging.WARNING)
        self.handler.emit = lambda record: self.messages.append(re.sub(r"^WARNING \S+ ", "", record.getMessage()))

    def __enter__(self) -> list[str]:
        ultralytics_logger().addHandler(self.handler)
        return self.messages

    def __exit__(self, *exc) -> None:
        ultralytics_logger().removeHandler(self.handler)


def textureless_frame(i: int, shape=(128, 160)) -> np.ndarray:
    """A flat sky with one small warm target: GMC finds a corner or two, never the 5 points it needs."""
    f = np.full((*shape, 3), 60, np.uint8)
    x = 40 + i % 60
    cv2.rectangle(f, (x, 50), (x + 6, 55), (200, 200, 200), -1)
    return f


@pytest.fixture(autouse=True)
def not_verbose(monkeypatch):
    monkeypatch.delenv(console.VERBOSE_ENV, raising=False)


# ------------------------------------------------------------------------------------------------------------------
# through the real command
# ------------------------------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def textureless_frames(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sky") / "sky"
    folder.mkdir()
    for i in range(100):
        cv2.imwrite(str(folder / f"{i:04d}.png"), textureless_frame(i))
    return folder


# the trackers that run Ultralytics' GMC on every frame (akkf.yaml's own camera motion, gmc_method "phase", warns
# about nothing: a textureless frame is no motion)
GMC_TRACKER = "botsort_hooks.yaml"


def akkf_track(source, out, *extra, tracker=GMC_TRACKER):
    env = dict(os.environ, YOLO_OFFLINE="1")
    env.pop(console.VERBOSE_ENV, None)
    r = subprocess.run([*AKKF, "track", "--source", str(source), "--out", str(out), "--tracker", tracker,
                        "--no-video", "--no-progress", *extra], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr
    return r


def warning_lines(r) -> list[str]:
    return [line for line in (r.stdout + r.stderr).splitlines() if "WARNING" in line]


def test_a_textureless_track_run_prints_one_gmc_warning_and_a_summary_with_the_count(textureless_frames, tmp_path):
    from akkf_plugin.runner import load_tracker_config

    assert load_tracker_config(GMC_TRACKER).gmc_method == "sparseOptFlow"  # the config runs GMC on every frame
    quiet = akkf_track(textureless_frames, tmp_path / "quiet")
    lines = warning_lines(quiet)
    assert 1 <= len(lines) <= 3 and GMC_LINE in lines[0] and "--verbose shows each" in lines[0]
    summary = [line for line in quiet.stderr.splitlines() if line.startswith("akkf track: warnings counted:")]
    assert len(summary) == 1 and quiet.stderr.rstrip().endswith(summary[0])  # the last line
    n = int(re.search(r"(\d+) x Ultralytics GMC 'not enough matching points'", summary[0]).group(1))
    assert n == 99  # every frame after the first
    assert (tmp_path / "quiet" / "sky.txt").stat().st_size > 0  # it tracked: the target is there

    verbose = akkf_track(textureless_frames, tmp_path / "verbose", "--verbose")
    shown = [line for line in warning_lines(verbose) if GMC_LINE in line]
    assert len(shown) == n  # --verbose shows each one the summary counted
    assert f"{n} x Ultralytics GMC" in verbose.stderr.splitlines()[-1]
    # the same tracks either way: only the printing differs
    assert (tmp_path / "quiet" / "sky.txt").read_text() == (tmp_path / "verbose" / "sky.txt").read_text()


def test_outside_our_run_ultralytics_gmc_warning_still_reaches_its_logger(tmp_path):
    from ultralytics.trackers.utils.gmc import GMC

    import akkf_plugin  # noqa: F401  (importing the package mutes nothing)
    from akkf_plugin.cli import main

    logger = ultralytics_logger()
    folder = tmp_path / "sky"
    folder.mkdir()
    for i in range(4):
        cv2.imwrite(str(folder / f"{i}.png"), textureless_frame(i))
    assert main(["track", "--source", str(folder), "--out", str(tmp_path / "out"), "--no-video",
                 "--no-progress"]) == 0
    assert not any(isinstance(f, console._Router) for f in logger.filters)  # removed after the run
    gmc = GMC("sparseOptFlow")
    with Lines() as messages:
        for i in range(3):
            gmc.apply(textureless_frame(i))
    assert messages == [GMC_LINE, GMC_LINE]  # every one, unchanged, as Ultralytics logs it


# ------------------------------------------------------------------------------------------------------------------
# our trackers, outside the commands (yolo track, model.track, scripts)
# ------------------------------------------------------------------------------------------------------------------
def test_a_tracker_shows_its_gmc_warning_at_1_10_100_with_the_count():
    from akkf_plugin.runner import build_tracker, run_tracker

    tracker = build_tracker(GMC_TRACKER)
    frames = frames_from([[box(45 + i % 60, 52, 7, 6)] for i in range(101)])
    images = [textureless_frame(i) for i in range(101)]
    with Lines() as messages:
        list(run_tracker(tracker, frames, orig_shape=(128, 160), images=images))
    gmc = [m for m in messages if GMC_LINE in m]
    assert len(gmc) == 3 and gmc[0].startswith(GMC_LINE) and "tracker.warning_tally" in gmc[0]
    assert gmc[1].endswith("[akkf: 10 times so far]") and gmc[2].endswith("[akkf: 100 times so far]")
    assert tracker.warning_tally.counts["gmc_points"] == 100
    assert not ultralytics_logger().filters or not any(isinstance(f, console._Router)
                                                       for f in ultralytics_logger().filters)


def test_a_tracker_in_a_command_leaves_its_warnings_to_the_command():
    from akkf_plugin.runner import build_tracker, run_tracker

    tracker = build_tracker(GMC_TRACKER)
    frames = frames_from([[box(45 + i, 52, 7, 6)] for i in range(12)])
    with Lines() as messages, WarningTally("first") as command:
        list(run_tracker(tracker, frames, orig_shape=(128, 160), images=[textureless_frame(i) for i in range(12)]))
    assert len([m for m in messages if GMC_LINE in m]) == 1
    assert command.counts["gmc_points"] == 11 and tracker.warning_tally.counts["gmc_points"] == 0


# ------------------------------------------------------------------------------------------------------------------
# the tally
# ------------------------------------------------------------------------------------------------------------------
def log(logger, n, message="not enough matching points"):
    for _ in range(n):
        logger.warning(message)


def test_first_shows_one_of_each_kind_with_the_note_and_counts_all():
    logger = ultralytics_logger()
    with Lines() as messages, WarningTally("first", note="[counted]") as tally:
        log(logger, 5)
        log(logger, 2, "AKKF: dropped 2 detection(s) with NaN/inf coordinates or score at rows [0, 1]")
        log(logger, 3, "something else")  # not a per-frame kind: untouched
    assert messages == ["not enough matching points [counted]",
                        "AKKF: dropped 2 detection(s) with NaN/inf coordinates or score at rows [0, 1] [counted]",
                        "something else", "something else", "something else"]
    assert tally.as_dict() == {"counts": {"gmc_points": 5, "nonfinite": 2}, "rows": {"nonfinite": 4}}
    assert tally.summary() == ("5 x Ultralytics GMC 'not enough matching points' (textureless frames: no "
                               "camera-motion estimate), 2 x frames with detections dropped for NaN/inf coordinates "
                               "or score (4 detections)")


def test_none_counts_silently_and_verbose_shows_all(monkeypatch):
    logger = ultralytics_logger()
    with Lines() as messages, WarningTally("none") as tally:
        log(logger, 4)
    assert messages == [] and tally.counts["gmc_points"] == 4
    monkeypatch.setenv(console.VERBOSE_ENV, "1")
    with Lines() as messages, WarningTally("none") as tally:
        log(logger, 4)
    assert messages == [GMC_LINE] * 4 and tally.counts["gmc_points"] == 4


def test_records_go_to_the_innermost_tally_that_does_not_defer():
    logger = ultralytics_logger()
    outer, job, tracker = WarningTally("first"), WarningTally("none"), WarningTally("decades", defer=True)
    with outer, job, tracker:
        log(logger, 3)
    with outer, tracker:
        log(logger, 2)
    with tracker:
        log(logger, 1)
    assert (outer.counts["gmc_points"], job.counts["gmc_points"], tracker.counts["gmc_points"]) == (2, 3, 1)
    with outer:
        add_counts(job.as_dict())  # a worker's counts join the command's
        with tracker:
            add_counts({"counts": {"gmc_ecc": 2}})  # a deferring tally never takes them
    assert outer.counts == {"gmc_points": 5, "gmc_ecc": 2} and tracker.counts == {"gmc_points": 1}
    assert console.active_tallies() == []


def test_the_filter_is_on_the_logger_only_while_a_tally_is_active():
    logger = ultralytics_logger()
    routers = lambda: [f for f in logger.filters if isinstance(f, console._Router)]  # noqa: E731
    assert routers() == []
    with WarningTally():
        with WarningTally():
            assert len(routers()) == 1
        assert len(routers()) == 1
    assert routers() == []


def test_kinds_and_summary():
    assert classify("GMC failed, falling back to identity: boom") == ("gmc_failed", 0)
    assert classify("findTransformECC failed; using identity warp. x") == ("gmc_ecc", 0)
    assert classify("AKKF: dropped 12 detection(s) with NaN/inf coordinates") == ("nonfinite", 12)
    assert classify("affine estimation failed") == ("gmc_affine", 0)
    assert classify("model loaded") is None
    assert summary_line({}) is None and summary_line({"gmc_points": 0}) is None
    assert summary_line({"gmc_affine": 3}) == "3 x Ultralytics GMC 'affine estimation failed'"
    with pytest.raises(ValueError, match="show must be"):
        WarningTally("all")


def test_akkf_yaml_s_phase_camera_motion_is_silent_and_still_on_a_textureless_sky(textureless_frames, tmp_path):
    """akkf.yaml's camera motion (``gmc_method: phase``) reads a textureless sky as no motion: no warning, and the
    same tracks as with camera-motion compensation off."""
    from akkf_plugin.runner import load_tracker_config

    assert load_tracker_config("akkf.yaml").gmc_method == "phase"
    phase = akkf_track(textureless_frames, tmp_path / "phase", tracker="akkf.yaml")
    assert not warning_lines(phase)
    off = tmp_path / "off.yaml"
    off.write_text("tracker_type: akkf\ngmc_method: none\n")
    akkf_track(textureless_frames, tmp_path / "none", tracker=str(off))
    assert (tmp_path / "phase" / "sky.txt").read_text() == (tmp_path / "none" / "sky.txt").read_text()
    assert (tmp_path / "phase" / "sky.txt").stat().st_size > 0

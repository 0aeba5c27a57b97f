"""``akkf eval --report DIR``: a self-contained report.html with its PNGs, checked in a real headless browser."""

from __future__ import annotations

import base64
import os
import re
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from check_report import find_browser, render  # noqa: E402

ENV = {**os.environ, "YOLO_OFFLINE": "1"}
ENV.pop("AKKF_VERBOSE", None)
needs_browser = pytest.mark.skipif(find_browser() is None,
                                   reason="no headless Chromium (Debian: apt-get install chromium)")


def akkf_eval(*args, timeout=300):
    r = subprocess.run([sys.executable, "-m", "akkf_plugin.cli", "eval", *map(str, args)], capture_output=True,
                       text=True, timeout=timeout, env=ENV)
    assert r.returncode == 0, r.stderr
    return r


def embedded_pngs(html: str) -> list[bytes]:
    return [base64.b64decode(m) for m in re.findall(r'src="data:image/png;base64,([^"]+)"', html)]


def flat_sky_video(root: Path, name: str, n: int = 30, speed: int = 2) -> Path:
    """A labelled 160x128 video: a flat sky (GMC finds too few points: its warning every frame) and one warm target."""
    seq = root / name
    (seq / "gt").mkdir(parents=True)
    writer = cv2.VideoWriter(str(seq / f"{name}.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), 30, (160, 128))
    rows = []
    for t in range(n):
        f = np.full((128, 160, 3), 60, np.uint8)
        x, y = 20 + speed * t, 40 + (t % 3)
        f[y:y + 6, x:x + 8] = 200
        writer.write(f)
        rows.append(f"{t + 1},1,{x - 2},{y - 2},12,10,1,1,1")
    writer.release()
    (seq / "gt" / "gt.txt").write_text("\n".join(rows) + "\n")
    return seq


@pytest.fixture(scope="module")
def scene_report(tiny_scenes, tmp_path_factory):
    out = tmp_path_factory.mktemp("scene_report")
    r = akkf_eval(tiny_scenes, "--trackers", "botsort.yaml", "akkf.yaml", "--workers", "1", "--no-progress",
                  "--bootstrap", "200", "--out", out / "ev", "--report", out / "report")
    return out / "report", r


@pytest.fixture(scope="module")
def video_report(tmp_path_factory):
    root = tmp_path_factory.mktemp("video_report")
    for i, name in enumerate(("sky_a", "sky_b", "sky_c")):
        flat_sky_video(root / "data", name, speed=2 + i)
    r = akkf_eval(root / "data", "--trackers", "botsort_hooks.yaml", "bytetrack.yaml", "--baseline", "bytetrack.yaml",
                  "--workers", "1", "--no-progress", "--bootstrap", "200", "--out", root / "ev", "--report",
                  root / "report", "--report-frames", "2")
    return root / "report", r


def test_a_scene_report_has_the_table_delta_and_alpha_charts_embedded_and_beside_it(scene_report):
    report, r = scene_report
    html = (report / "report.html").read_text()
    assert f"wrote {report / 'report.html'}" in r.stdout
    names = ["table.png", "delta_hota.png", "alpha.png"]
    assert sorted(p.name for p in report.glob("*.png")) == sorted(names)  # no frames: scenes have no pixels
    assert embedded_pngs(html) == [(report / n).read_bytes() for n in names]  # in this order, the same bytes
    assert all(f'href="{n}"' in html for n in names)  # and linked, relative
    assert "No frames drawn" in html
    assert not re.search(r'src="(?!data:)', html) and "http" not in html  # nothing to fetch: opens offline
    assert "<td>akkf.yaml</td>" in html and "<td>baseline</td>" in html  # the table, against botsort.yaml


def test_a_video_report_draws_frames_and_eval_counts_the_gmc_warnings(video_report):
    report, r = video_report
    names = sorted(p.name for p in report.glob("*.png"))
    assert names == ["alpha.png", "delta_hota.png", "frames.png", "table.png"]
    frames = cv2.imread(str(report / "frames.png"))
    assert frames.shape[0] > 300 and frames.shape[1] > 500  # 2 frames x 2 trackers
    html = (report / "report.html").read_text()
    assert len(embedded_pngs(html)) == 4 and "vs bytetrack.yaml" in html
    # the flat sky: GMC's warning on every frame of every sequence, one line per tracker, the count at the end
    gmc = [line for line in (r.stdout + r.stderr).splitlines() if "not enough matching points" in line]
    shown = [line for line in gmc if "WARNING" in line]
    assert len(shown) == 1  # one line per tracker: botsort_hooks.yaml (ByteTrack has no GMC)
    n = int(re.search(r"akkf eval: warnings counted: (\d+) x Ultralytics GMC", r.stderr).group(1))
    assert n == 3 * 29  # every frame but the first of the 3 sequences, botsort_hooks.yaml only
    assert "Warnings counted" in html and f"botsort_hooks.yaml: {n} x" in html


@needs_browser
def test_the_reports_render_in_a_headless_browser_with_every_image_loaded(scene_report, video_report, tmp_path):
    for (report, _), expected in ((scene_report, 3), (video_report, 4)):
        out = render(report / "report.html", tmp_path / f"{report.name}.png")
        assert (out["loaded"], out["total"]) == (expected, expected)
        shot = cv2.imread(str(out["screenshot"]))
        assert shot is not None and shot.shape[1] == 1280 and shot.std() > 10  # a page, not a blank


@needs_browser
def test_a_broken_image_is_caught(scene_report, tmp_path):
    html = (scene_report[0] / "report.html").read_text()
    broken = tmp_path / "report.html"
    broken.write_text(html.replace("data:image/png;base64,", "data:image/png;base64,AAAA", 1))
    out = render(broken)
    assert (out["loaded"], out["total"]) == (2, 3)


def test_without_a_browser_the_check_says_so_and_exits_2(scene_report, monkeypatch, capsys):
    import check_report

    monkeypatch.setattr(check_report, "find_browser", lambda: None)
    assert check_report.main([str(scene_report[0])]) == 2
    assert "no headless browser" in capsys.readouterr().out
    with pytest.raises(FileNotFoundError, match="apt-get install chromium"):
        check_report.render(scene_report[0] / "report.html")


def test_report_frames_pick_spread_sequences_their_middle_labelled_frame_and_its_boxes(tmp_path):
    from akkf_plugin.eval.report import report_frames

    for i, name in enumerate(("a", "b", "c", "d", "e")):
        flat_sky_video(tmp_path / "data", name, n=9, speed=1 + i)
    tracks = {name: np.array([[f, 5, 2 * f, 40, 12, 10, 0.9] for f in range(1, 10)]) for name in "abcde"}
    results = {"x": {"tracks": tracks}, "y": {"tracks": {k: v[v[:, 0] != 5] for k, v in tracks.items()}}}
    panels = report_frames(results, tmp_path / "data", n=3)
    assert [p.title for p in panels] == ["a frame 5", "c frame 5", "e frame 5"]  # first, middle, last; frame 5 of 9
    assert panels[1].gt.tolist() == [[20 + 3 * 4 - 2, 40 + 4 % 3 - 2, 12, 10]]  # c's label in frame 5
    assert panels[1].tracks["x"].tolist() == [[5, 10, 40, 12, 10]] and len(panels[1].tracks["y"]) == 0
    assert panels[0].image.shape == (128, 160, 3) and panels[0].image.dtype == np.uint8
    frame5 = panels[2].image[..., 0].astype(int)  # e's target (speed 5) at x = 40 in frame 5
    assert frame5[42:46, 42:46].mean() > 150 > frame5[:20].mean()
    assert report_frames(results, tmp_path / "data", n=0) == []
    assert report_frames({"x": {"HOTA": 1.0}}, tmp_path / "data") == []  # results without tracks

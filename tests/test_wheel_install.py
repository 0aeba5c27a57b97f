"""The built wheel, installed into a clean virtual environment, gives `yolo track tracker=akkf.yaml` with no import.

The new environment sees this environment's third-party packages (Ultralytics, torch) through a plain path entry, so
nothing is downloaded, but it has its own site-packages where only the wheel is installed: its ``.pth`` start-up
hook, ``_akkf_plugin_startup`` and the packaged configs must come from the wheel.
"""

from __future__ import annotations

import os
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import cv2
import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.slow


def _run(cmd, **kw):
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=600, **kw)
    assert run.returncode == 0, f"{cmd}\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    return run


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    pytest.importorskip("hatchling", reason="building the wheel offline needs hatchling (in the test extra)")
    dist = tmp_path_factory.mktemp("dist")
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-w", str(dist), str(REPO)])
    (whl,) = dist.glob("akkf_plugin-*.whl")
    return whl


def test_wheel_contents(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    assert {"akkf_plugin_startup.pth", "_akkf_plugin_startup.py", "akkf_plugin/__init__.py"} <= names
    assert {"akkf_plugin/trackers_cfg/akkf.yaml", "akkf_plugin/trackers_cfg/botsort_tfps.yaml"} <= names
    assert not any(n.startswith(("tests/", "benchmarks/")) for n in names)


def test_clean_venv_yolo_track(wheel, tmp_path):
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)])
    py = venv / "bin" / "python"
    purelib = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"]).stdout.strip())
    (purelib / "zz_base_env.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")  # third-party deps only
    _run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "--no-index", str(wheel)])
    env = {k: v for k, v in os.environ.items() if not k.startswith(("AKKF_", "PYTHON"))}
    env["YOLO_OFFLINE"] = "1"
    work = tmp_path / "cwd"
    (work / "images").mkdir(parents=True)
    img = np.random.default_rng(0).integers(0, 255, (128, 160, 3), dtype=np.uint8)
    for i in range(3):
        cv2.imwrite(str(work / "images" / f"{i}.png"), img)
    probe = (
        "import sys, ultralytics.trackers.track as t, akkf_plugin, _akkf_plugin_startup as s;"
        "print(t.TRACKER_MAP['akkf'].__module__, akkf_plugin.__file__, s.__file__, akkf_plugin.packaged.CONFIG_DIR)"
    )
    out = _run([str(py), "-c", probe], cwd=work, env=env).stdout.split()
    assert out[0] == "akkf_plugin.integrations.ultralytics_trackers"
    assert all(p.startswith(str(purelib)) for p in out[1:]), out  # everything from the wheel's install
    yolo = "import sys; from ultralytics.cfg import entrypoint; sys.argv[0] = 'yolo'; entrypoint()"
    _run(  # the bare name resolves to the wheel's packaged config from a directory without it
        [str(py), "-c", yolo, "track", "model=yolo26n.yaml", "source=images", "imgsz=160", "tracker=akkf.yaml",
         "save=False", "project=runs", "name=t"], cwd=work, env=env,
    )
    bad = work / "akkf_typo.yaml"
    bad.write_text((purelib / "akkf_plugin" / "trackers_cfg" / "akkf.yaml").read_text() + "kapa: 1.0\n")
    run = subprocess.run(
        [str(py), "-c", yolo, "track", "model=yolo26n.yaml", "source=images", "imgsz=160", f"tracker={bad.name}",
         "save=False"], cwd=work, env=env, capture_output=True, text=True, timeout=600,
    )
    assert run.returncode != 0 and "did you mean 'kappa'" in run.stdout + run.stderr

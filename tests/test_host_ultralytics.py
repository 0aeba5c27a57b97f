"""Ultralytics' own tracker tests, from the sdist of the installed release, with this package's trackers in their loops.

The sdist is fetched with ``pip download ultralytics==<installed> --no-binary :all: --no-deps`` (PyPI) into a cache
(``$AKKF_HOST_SDIST_DIR``, default ``~/.cache/akkf-plugin/sdists``); only its ``tests/`` folder is unpacked, so the
tests import the installed Ultralytics. They run in a subprocess with ``tests/hosts/ultralytics_akkf_plugin.py``,
which adds every tracker type this package registers to their ``tracker_type`` parametrizations. The check fails on
an akkf-only failure: one of our parametrizations failing, or one of their tests that fails with the plugin loaded
and passes with it switched off (``AKKF_PLUGIN_AUTOLOAD=0``). Offline (no PyPI), it skips, except under CI.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tarfile
import xml.etree.ElementTree as ET
from importlib.metadata import version
from pathlib import Path

import pytest

from akkf_plugin.registry import ULTRALYTICS_TRACKERS

HOSTS = Path(__file__).resolve().parent / "hosts"
SELECTION = ("tests/test_python.py", "-k", "track")  # their tracker tests; those needing weights skip offline


def _sdist(name: str, ver: str) -> Path:
    cache = Path(os.environ.get("AKKF_HOST_SDIST_DIR", Path.home() / ".cache" / "akkf-plugin" / "sdists"))
    found = sorted(cache.glob(f"{name}-{ver}.tar.gz"))
    if found:
        return found[0]
    cache.mkdir(parents=True, exist_ok=True)
    cmd = [sys.executable, "-m", "pip", "download", f"{name}=={ver}", "--no-binary", ":all:", "--no-deps",
           "-d", str(cache), "-q"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    found = sorted(cache.glob(f"{name}-{ver}.tar.gz"))
    if proc.returncode or not found:
        reason = f"could not download the {name} {ver} sdist from PyPI: {proc.stderr.strip()[-300:]}"
        if os.environ.get("CI"):
            pytest.fail(reason)
        pytest.skip(reason)
    return found[0]


def _unpack_tests(sdist: Path, dest: Path) -> Path:
    """Unpack only ``<sdist>/tests/`` into ``dest``; returns the folder holding ``tests/``."""
    with tarfile.open(sdist) as tar:
        members = [m for m in tar.getmembers() if m.name.split("/")[1:2] == ["tests"] and (m.isfile() or m.isdir())]
        assert members, f"{sdist.name} has no tests/ folder"
        tar.extractall(dest, members=members, filter="data")
    return dest / members[0].name.split("/")[0]


def _run(root: Path, tmp_path: Path, args: list[str], plugin: bool) -> dict[str, str]:
    """Run Ultralytics' tests under ``root``; returns each test id's outcome (passed, failed, skipped)."""
    report = tmp_path / f"report_{'on' if plugin else 'off'}.xml"
    env = {**os.environ, "YOLO_OFFLINE": "1"}
    env.pop("PYTEST_ADDOPTS", None)
    cmd = [sys.executable, "-m", "pytest", *args, "-q", "-p", "no:cacheprovider", f"--junitxml={report}"]
    if plugin:
        env["PYTHONPATH"] = os.pathsep.join([str(HOSTS), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
        cmd += ["-p", "ultralytics_akkf_plugin"]
    else:
        env["AKKF_PLUGIN_AUTOLOAD"] = "0"
    proc = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=900)
    assert report.is_file(), f"their pytest wrote no report (rc {proc.returncode}):\n{proc.stdout[-3000:]}"
    outcomes = {}
    for case in ET.parse(report).getroot().iter("testcase"):
        test_id = _node_id(root, case.get("classname"), case.get("name"))
        kinds = {child.tag for child in case}
        outcomes[test_id] = "failed" if kinds & {"failure", "error"} else "skipped" if "skipped" in kinds else "passed"
    return outcomes


def _node_id(root: Path, classname: str, name: str) -> str:
    """Pytest's node id (``tests/test_python.py::test_x[p]``) of a JUnit case (classname ``tests.test_python``)."""
    parts = classname.split(".")
    for n in range(len(parts), 0, -1):
        module = Path(*parts[:n]).with_suffix(".py")
        if (root / module).is_file():
            return "::".join([module.as_posix(), *parts[n:], name])
    return f"{classname}::{name}"


def _ours(test_id: str) -> bool:
    return test_id.endswith(tuple(f"[{t}]" for t in ULTRALYTICS_TRACKERS))


@pytest.mark.slow
def test_ultralytics_release_tracker_tests_pass_with_akkf(tmp_path):
    root = _unpack_tests(_sdist("ultralytics", version("ultralytics")), tmp_path / "sdist")
    outcomes = _run(root, tmp_path, list(SELECTION), plugin=True)
    ran_ours = sorted(t for t, o in outcomes.items() if _ours(t) and o == "passed")
    assert {t.rsplit("[", 1)[1].rstrip("]") for t in ran_ours} == set(ULTRALYTICS_TRACKERS), ran_ours
    failed = sorted(t for t, o in outcomes.items() if o == "failed")
    ours = [t for t in failed if _ours(t)]
    assert not ours, f"their tracker tests fail with our trackers: {ours}"
    if failed:  # theirs: a failure counts against us only if it passes without the plugin
        without = _run(root, tmp_path, failed, plugin=False)
        caused = [t for t in failed if without.get(t) == "passed"]
        assert not caused, f"their tests fail only with akkf_plugin loaded: {caused}"

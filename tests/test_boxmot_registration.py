"""Registration of ``akkf`` with BoxMOT: from fresh interpreters (start-up hook), the real ``boxmot`` command, spawned
workers as ``boxmot eval`` uses them, idempotency, and a clear error when BoxMOT's tables change."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import pytest

pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")

import boxmot.trackers.config as boxmot_config  # noqa: E402
import boxmot.trackers.registry as boxmot_registry  # noqa: E402

from akkf_plugin.integrations import boxmot_registration  # noqa: E402

BOXMOT = shutil.which("boxmot", path=str(Path(sys.executable).parent)) or shutil.which("boxmot")
ENV = {**os.environ, "YOLO_OFFLINE": "1", "AKKF_PLUGIN_AUTOLOAD": "1"}


def run_python(code: str, cwd: Path, **env: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh interpreter (the .pth start-up hook runs; nothing of this test process carries over)."""
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], cwd=cwd, env={**ENV, **env},
        capture_output=True, text=True, timeout=300,
    )


def run_boxmot(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    if BOXMOT is None:
        pytest.skip("the boxmot console script is not installed")
    return subprocess.run([BOXMOT, *args], cwd=cwd, env=ENV, capture_output=True, text=True, timeout=300)


@pytest.mark.slow
def test_create_tracker_works_in_a_fresh_interpreter_without_importing_akkf_plugin(tmp_path):
    result = run_python(
        """
        import sys
        assert "akkf_plugin" not in sys.modules
        import numpy as np
        from boxmot.trackers import TrackerSpec, create_tracker
        tracker = create_tracker(TrackerSpec("akkf", options=(("alpha", 0.2), ("use_cmc", False))))
        out = tracker.update(np.array([[10.0, 10.0, 30.0, 40.0, 0.9, 0.0]]))
        print(type(tracker).__name__, type(tracker.kalman_filter).__name__, tracker.kalman_filter.alpha, out.shape)
        """,
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["AKKFBotSort", "BoxMOTAKKFFilter", "0.2", "(1,", "8)"]


@pytest.mark.slow
def test_without_the_start_up_hook_boxmot_does_not_know_akkf(tmp_path):
    """Shows that the hook (not an import in the test) does the registration."""
    result = run_python(
        """
        from boxmot.trackers import TrackerSpec, create_tracker
        try:
            create_tracker(TrackerSpec("akkf"))
        except ValueError as e:
            print("refused:", e)
        """,
        cwd=tmp_path,
        AKKF_PLUGIN_AUTOLOAD="0",
    )
    assert result.returncode == 0, result.stderr
    assert "refused: Unknown tracker type: 'akkf'" in result.stdout


@pytest.mark.slow
def test_boxmot_cli_lists_akkf(tmp_path):
    track = run_boxmot("track", "--help", cwd=tmp_path)
    assert track.returncode == 0, track.stderr
    choices = next(line for line in track.stdout.splitlines() if line.strip().startswith("--tracker ["))
    assert "|akkf]" in choices or "|akkf|" in choices
    root = run_boxmot("--help", cwd=tmp_path)
    assert root.returncode == 0 and "strongsort, akkf]" in root.stdout


@pytest.mark.slow
@pytest.mark.parametrize("command", ["eval", "tune"])
def test_eval_and_tune_accept_akkf(command, tmp_path):
    """Click accepts ``--tracker akkf`` (the run then stops at the missing dataset) and still rejects unknown names."""
    assert run_boxmot(command, "--tracker", "akkf", "--help", cwd=tmp_path).returncode == 0
    accepted = run_boxmot(command, "--tracker", "akkf", cwd=tmp_path)
    assert accepted.returncode != 0 and "--tracker" not in accepted.stderr
    assert "requires either --dataset" in accepted.stderr
    refused = run_boxmot(command, "--tracker", "nosuch", cwd=tmp_path)
    assert "Invalid value for '--tracker'" in refused.stderr and "'akkf'" in refused.stderr


SPAWN_SCRIPT = """
import multiprocessing as mp
import sys


def replay_worker():
    # What a `boxmot eval` replay worker does first: create the tracker from its TrackerSpec.
    import numpy as np
    from boxmot.engine.eval.replay import _owned_tracker
    from boxmot.trackers import TrackerSpec

    spec = TrackerSpec("akkf", options=(("use_cmc", False),))
    with _owned_tracker(spec) as tracker:
        rows = [len(tracker.update(np.array([[10.0 + f, 10.0, 30.0 + f, 40.0, 0.9, 0.0]]))) for f in range(3)]
    return type(tracker).__name__, rows


if __name__ == "__main__":
    with mp.get_context("spawn").Pool(1) as pool:
        print(*pool.apply(replay_worker))
"""


@pytest.mark.slow
def test_registration_happens_in_spawned_eval_workers(tmp_path):
    script = tmp_path / "spawn_eval.py"
    script.write_text(SPAWN_SCRIPT)
    result = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=ENV, capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "AKKFBotSort [1, 1, 1]"


def test_register_is_idempotent_and_leaves_other_trackers_alone():
    before = dict(boxmot_registry.TRACKER_MAPPING)
    boxmot_registration.register(boxmot_registry)
    boxmot_registration.register()
    assert boxmot_registry.TRACKER_MAPPING == before
    assert list(boxmot_registry.TRACKER_MAPPING).count("akkf") == 1
    assert boxmot_config.get_tracker_config_path("botsort") == boxmot_config.TRACKER_CONFIGS_DIR / "botsort.yaml"
    assert boxmot_config.get_tracker_config_path("akkf") == boxmot_registration.CONFIG_PATH
    original = boxmot_config.get_tracker_config_path.__wrapped__
    assert not hasattr(original, "__wrapped__")  # wrapped once, however often register runs


def fake_registry(**tables) -> types.ModuleType:
    module = types.ModuleType("boxmot.trackers.registry")
    module.__dict__.update(tables)
    return module


def test_a_changed_table_layout_is_a_runtime_error_naming_it():
    with pytest.raises(RuntimeError, match=r"boxmot\.trackers\.registry\._TRACKER_CAPABILITIES is missing"):
        boxmot_registration.register(fake_registry())
    changed = fake_registry(
        _TRACKER_CAPABILITIES={}, TRACKER_DEFINITIONS=[], TRACKER_MAPPING={}, TRACKER_CLASS_SPECS={},
        TrackerDefinition=boxmot_registry.TrackerDefinition,
    )
    with pytest.raises(RuntimeError, match="TRACKER_DEFINITIONS is a list, not a dict"):
        boxmot_registration.register(changed)
    no_botsort = fake_registry(
        _TRACKER_CAPABILITIES={}, TRACKER_DEFINITIONS={}, TRACKER_MAPPING={}, TRACKER_CLASS_SPECS={},
        TrackerDefinition=boxmot_registry.TrackerDefinition,
    )
    with pytest.raises(RuntimeError, match="TRACKER_DEFINITIONS\\['botsort'\\]"):
        boxmot_registration.register(no_botsort)
    assert "akkf" in boxmot_registry.TRACKER_MAPPING  # the real tables are untouched by the failed attempts


@pytest.mark.slow
def test_import_akkf_plugin_registers_when_the_hook_is_off(tmp_path):
    """``AKKF_PLUGIN_AUTOLOAD=0`` switches the hook off; ``import akkf_plugin`` after BoxMOT still registers."""
    result = run_python(
        """
        import boxmot.trackers.registry as r
        before = "akkf" in r.TRACKER_MAPPING
        import akkf_plugin
        print(before, "akkf" in r.TRACKER_MAPPING, r.get_tracker_config("akkf").name)
        """,
        cwd=tmp_path,
        AKKF_PLUGIN_AUTOLOAD="0",
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["False", "True", "akkf.yaml"]

"""Config validation and the shipped YAML files."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from akkf_plugin import AKKFConfig, BoTSORTHooksConfig, ByteTrackHooksConfig, ConfigError, FilterParams
from akkf_plugin.packaged import CONFIG_DIR, packaged_configs
from akkf_plugin.registry import ULTRALYTICS_TRACKERS

CLASSES = {"akkf": AKKFConfig, "botsort_hooks": BoTSORTHooksConfig, "bytetrack_hooks": ByteTrackHooksConfig}


def _ultralytics_yaml_keys(name):
    from ultralytics.utils import ROOT

    return set(yaml.safe_load((ROOT / "cfg" / "trackers" / name).read_text()))


@pytest.mark.parametrize("path", sorted(CONFIG_DIR.glob("*.yaml")), ids=lambda p: p.name)
def test_shipped_yaml_keys_equal_config_fields(path):
    cfg = yaml.safe_load(path.read_text())
    cls = CLASSES[cfg["tracker_type"]]
    assert list(cfg) == list(cls.keys())
    cls.from_mapping(cfg, source=path.name)  # valid as shipped


def test_akkf_yaml_has_every_botsort_key_and_the_akkf_keys():
    keys = set(yaml.safe_load((CONFIG_DIR / "akkf.yaml").read_text()))
    assert _ultralytics_yaml_keys("botsort.yaml") <= keys
    assert {"aamd", "pavb", "dmne", "alpha", "beta", "gamma", "kappa", "eps", "tfps", "coast_frames"} <= keys
    assert _ultralytics_yaml_keys("bytetrack.yaml") <= set(ByteTrackHooksConfig.keys())


def test_akkf_yaml_defaults_equal_filter_defaults():
    cfg = yaml.safe_load((CONFIG_DIR / "akkf.yaml").read_text())
    for f in dataclasses.fields(FilterParams):
        assert cfg[f.name] == f.default, f.name
    akkf = AKKFConfig()
    for key in ("coast_frames", "tfps", "match_metric", "iou_buffer", "iou_buffer_lost", "gate_thresh"):
        assert cfg[key] == getattr(akkf, key), key


def test_ablation_configs_shipped():
    names = set(packaged_configs())
    assert {"akkf.yaml", "akkf_aamd.yaml", "akkf_pavb.yaml", "akkf_dmne.yaml", "akkf_all.yaml"} <= names
    assert {"botsort_tfps.yaml", "botsort_original.yaml", "bytetrack_tfps_coast.yaml"} <= names
    load = lambda n: yaml.safe_load((CONFIG_DIR / n).read_text())  # noqa: E731
    assert (load("akkf_aamd.yaml")["aamd"], load("akkf_aamd.yaml")["pavb"], load("akkf_aamd.yaml")["dmne"]) == (
        True, False, False)
    assert load("botsort_tfps.yaml")["tracker_type"] == "botsort_hooks" and load("botsort_tfps.yaml")["tfps"]
    assert load("botsort_original.yaml")["tfps"] is False
    assert all(load(n)["coast_frames"] == 0 for n in ("akkf_all.yaml", "botsort_tfps.yaml", "akkf_dmne.yaml"))
    paper = load("akkf_paper.yaml")
    assert (paper["match_metric"], paper["iou_buffer"], paper["coast_frames"]) == ("iou", 0.0, 1)
    assert paper["aamd_mode"] == "always"


def test_registered_types_have_config_classes():
    assert set(ULTRALYTICS_TRACKERS) == set(CLASSES)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("coast_frames", -1, r"coast_frames.*int in \[0, inf\)"),
        ("coast_frames", 1.5, "coast_frames"),
        ("alpha", 1.2, r"alpha.*float in \[0, 1\]"),
        ("alpha", -0.1, "alpha"),
        ("beta", 0.0, r"beta.*\(0, inf\)"),
        ("eps", -2.0, "eps"),
        ("gamma", -1.0, "gamma"),
        ("kappa", float("nan"), "kappa"),
        ("size_noise", 0.0, r"size_noise.*float in \(0, 1\]"),
        ("size_noise", 1.5, "size_noise"),
        ("size_noise", "big", "size_noise"),
        ("aamd", "yes", "aamd.*bool"),
        ("tfps", 1, "tfps.*bool"),
        ("track_buffer", 10.5, "track_buffer"),
        ("match_thresh", 2.0, "match_thresh"),
        ("gmc_method", "flow", "gmc_method.*one of"),
    ],
)
def test_bad_values_name_key_and_range(key, value, message):
    with pytest.raises(ConfigError, match=message):
        AKKFConfig.from_mapping({key: value})


def test_unknown_key_suggests_the_right_one():
    with pytest.raises(ConfigError, match=r"unknown key 'coast_frame'.*did you mean 'coast_frames'"):
        AKKFConfig.from_mapping({"coast_frame": 1})


def test_cross_key_constraints():
    with pytest.raises(ConfigError, match="coast_frames.*track_buffer"):
        AKKFConfig.from_mapping({"coast_frames": 40, "track_buffer": 30})
    with pytest.raises(ConfigError, match="track_low_thresh"):
        AKKFConfig.from_mapping({"track_low_thresh": 0.5, "track_high_thresh": 0.3})


def test_ints_accepted_for_floats_and_runtime_keys_ignored():
    cfg = AKKFConfig.from_mapping({"beta": 100, "device": "cpu", "gmc_method": None})
    assert isinstance(cfg.beta, float) and cfg.gmc_method is None


@pytest.mark.parametrize("name", ["akkf.yaml", "botsort_tfps.yaml", "bytetrack_tfps_coast.yaml"])
def test_tracker_construction_validates(make_tracker, name):
    with pytest.raises(ConfigError, match="coast_frames"):
        make_tracker(name, coast_frames=-3)
    with pytest.raises(ConfigError, match="unknown key 'alhpa'"):
        make_tracker(name, alhpa=0.1)


def test_docs_key_table_is_current():
    import importlib.util

    path = CONFIG_DIR.parent / "tools" / "write_configs.py"
    if not path.is_file():  # installed from a wheel: no tools/ next to the package
        path = Path(__file__).resolve().parents[1] / "tools" / "write_configs.py"
    spec = importlib.util.spec_from_file_location("write_configs", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    page = (Path(__file__).resolve().parents[1] / "docs" / "config.md").read_text()
    assert module.key_table() in page, "docs/config.md key table is stale: run python tools/write_configs.py"


def test_error_messages_name_the_class_key_value_and_range():
    with pytest.raises(ConfigError, match=r"^AKKFConfig: invalid value 3 for key 'alpha'; allowed: float in \[0, 1\]$"):
        AKKFConfig(alpha=3)
    beta = r"^FilterParams: invalid value 'big' for key 'beta'; allowed: float in \(0, inf\)$"
    with pytest.raises(ConfigError, match=beta):
        FilterParams(beta="big")  # a string for a number is refused, not converted
    with pytest.raises(ConfigError, match=r"^akkf.yaml: AKKFConfig: invalid value 1.5 for key 'coast_frames'"):
        AKKFConfig.from_mapping({"coast_frames": 1.5}, source="akkf.yaml")


def test_unknown_key_without_a_close_match_lists_the_valid_keys():
    with pytest.raises(ConfigError) as e:
        ByteTrackHooksConfig.from_mapping({"zzzz": 1})
    assert str(e.value) == ("tracker config: unknown key 'zzzz'; valid keys are: "
                            + ", ".join(ByteTrackHooksConfig.keys()))


def test_coasting_as_long_as_the_track_lives_is_allowed():
    assert ByteTrackHooksConfig(coast_frames=30, track_buffer=30).coast_frames == 30
    with pytest.raises(ConfigError) as e:
        ByteTrackHooksConfig(coast_frames=31, track_buffer=30)
    assert str(e.value) == ("coast_frames (31) must be <= track_buffer (30): a track is removed after track_buffer "
                            "missed frames and cannot coast longer")


def test_partial_mapping_takes_the_defaults_for_the_rest():
    cfg = AKKFConfig.from_mapping({"alpha": 0.2})
    assert cfg.alpha == 0.2 and cfg.beta == AKKFConfig().beta and cfg.tracker_type == "akkf"


def test_the_paper_config_s_filter_takes_float32_boxes_in_float64():
    """akkf_paper.yaml turns DMNE on: its aspect-ratio factor of float32 boxes is that of their float64 values."""
    import numpy as np

    from akkf_plugin import AKKFKalmanFilter

    raw = yaml.safe_load((CONFIG_DIR / "akkf_paper.yaml").read_text())
    cfg = AKKFConfig.from_mapping(raw, source="akkf_paper.yaml")
    assert cfg.dmne
    kf = AKKFKalmanFilter(**vars(cfg.filter_params()))
    mean, cov = kf.initiate(np.array([100.0, 80.0, 9.0, 7.0]))
    mean, cov = kf.multi_predict(mean[None], cov[None])
    z = np.array([[101.3, 80.7, 10.1, 6.3]], np.float32)  # aspect 1.603 against the predicted 1.286
    for a, b in zip(kf.multi_update(mean, cov, z), kf.multi_update(mean, cov, z.astype(np.float64)), strict=True):
        np.testing.assert_array_equal(a, b)


def test_boxmot_max_obs_reaches_every_detection_built_in_bulk():
    """BoxMOT's ``max_obs`` option bounds the history of every first-stage detection, also of those built in bulk
    (issue 29), as BoxMOT's own ``STrack`` construction does; with the default the bound is 50."""
    np = pytest.importorskip("numpy")
    pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")
    from boxmot.trackers import TrackerSpec, create_tracker
    from boxmot.trackers.box.botsort.tracker import BotSort

    rows = np.array([[10, 10, 20, 22, 0.9, 0, 0], [40, 40, 49, 50, 0.8, 1, 1], [70, 5, 78, 14, 0.7, 0, 2]], np.float32)
    for max_obs in (64, None):  # BoxMOT raises max_obs to max_age + 5 below that (35 by default)
        options = {"use_cmc": False} if max_obs is None else {"use_cmc": False, "max_obs": max_obs}
        tracker = create_tracker(TrackerSpec("akkf", options=tuple(sorted(options.items()))))
        ours, theirs = tracker._create_detections(rows, None), BotSort._create_detections(tracker, rows, None)
        assert [d.history_observations.maxlen for d in ours] == [d.history_observations.maxlen for d in theirs]
        assert {d.history_observations.maxlen for d in ours} == {tracker.max_obs} == {max_obs or 50}

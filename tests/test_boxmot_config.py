"""The shipped BoxMOT schema ``trackers_cfg/boxmot/akkf.yaml``: keys, defaults, search space, where BoxMOT finds it."""

from __future__ import annotations

import inspect
from dataclasses import fields

import numpy as np
import pytest
import yaml

pytest.importorskip("boxmot", reason="BoxMOT is the optional extra akkf-plugin[boxmot]")

from boxmot.engine.tuning.search_space import (  # noqa: E402
    default_tune_config,
    flatten_yaml_config,
    load_yaml_config,
    validate_tuning_config,
    yaml_to_tune_space,
)
from boxmot.trackers import TrackerSpec, create_tracker  # noqa: E402
from boxmot.trackers.box.botsort.tracker import BotSort  # noqa: E402
from boxmot.trackers.config import TRACKER_CONFIGS_DIR, load_tracker_defaults  # noqa: E402
from boxmot.trackers.registry import get_tracker_definition  # noqa: E402

from akkf_plugin.config import AKKFConfig, FilterParams  # noqa: E402
from akkf_plugin.integrations.boxmot_registration import CONFIG_PATH  # noqa: E402
from akkf_plugin.integrations.boxmot_tracker import AKKFBotSort  # noqa: E402
from akkf_plugin.packaged import CONFIG_DIR  # noqa: E402

SHIPPED = CONFIG_DIR / "boxmot" / "akkf.yaml"
BASE_TRACKER_TUNED = {"asso_func"}  # a BaseTracker option that BoxMOT's own botsort.yaml also tunes
TIMING_KEYS = {"variable_dt", "kf_time_unit", "kf_reference_dt_s"}  # fixed BoxMOT keys AKKF does not support


def named_parameters(cls) -> set[str]:
    """Names of the keyword parameters a class's own ``__init__`` declares (not ``**kwargs``, not keyword-only)."""
    return {
        p.name
        for p in inspect.signature(cls.__init__).parameters.values()
        if p.name != "self" and p.kind is inspect.Parameter.POSITIONAL_OR_KEYWORD
    }


def flat_schema() -> dict:
    return flatten_yaml_config(yaml.safe_load(SHIPPED.read_text()))


def test_boxmot_reads_the_packaged_file_not_a_copy_in_site_packages():
    assert get_tracker_definition("akkf").config_path == CONFIG_PATH == SHIPPED
    assert not (TRACKER_CONFIGS_DIR / "akkf.yaml").exists()
    assert load_tracker_defaults("akkf") == {k: v["default"] for k, v in flat_schema().items()}


def test_yaml_keys_equal_the_constructor_parameters():
    expected = named_parameters(AKKFBotSort) | named_parameters(BotSort) | BASE_TRACKER_TUNED
    assert set(flat_schema()) == expected


def test_yaml_covers_every_tuned_botsort_key():
    """Every key BoxMOT's botsort.yaml tunes is in the AKKF schema, except the timing / kf_* keys AKKF refuses."""
    botsort = set(load_tracker_defaults("botsort"))
    missing = botsort - set(flat_schema()) - TIMING_KEYS - {k for k in botsort if k.startswith("kf_")}
    assert not missing


def test_akkf_defaults_equal_the_validated_dataclass_defaults():
    """FilterParams / AKKFConfig are the single source; this keeps the YAML in sync when they are retuned."""
    schema, hooks = flat_schema(), AKKFConfig()
    for f in fields(FilterParams):
        assert schema[f.name]["default"] == f.default, f.name
    assert schema["tfps"]["default"] == hooks.tfps
    assert schema["coast_frames"]["default"] == hooks.coast_frames
    tracker = AKKFBotSort(use_cmc=False)  # constructor defaults: the same source
    assert vars(tracker.filter_params) == vars(FilterParams())


def test_every_key_has_type_default_and_range_or_options_within_allowed_values():
    for key, details in flat_schema().items():
        assert {"type", "default"} <= set(details), key
        if details["type"] == "choice":
            assert details["default"] in details["options"], key
        else:
            low, high = details["range"]
            assert low <= details["default"] <= high, key
            if key in FilterParams.keys():  # the whole search range is valid for the filter
                FilterParams(**{key: float(low)})
                FilterParams(**{key: float(high)})
    validate_tuning_config("akkf", load_yaml_config("akkf"))  # BoxMOT's own check used by `boxmot tune`


class _SamplingTune:
    """Stand-in for Ray Tune's samplers (``ray`` is not installed here): each returns a seeded draw function."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def uniform(self, low, high):
        return lambda: float(self.rng.uniform(low, high))

    def loguniform(self, low, high):
        return lambda: float(np.exp(self.rng.uniform(np.log(low), np.log(high))))

    def randint(self, low, high):
        return lambda: int(self.rng.integers(low, high))  # upper bound exclusive, as in Ray Tune

    def qrandint(self, low, high, q=1):
        return lambda: int(self.rng.integers(low, high + 1) // q * q)

    def choice(self, options):
        return lambda: options[int(self.rng.integers(len(options)))]


@pytest.mark.parametrize("seed", range(5))
def test_points_of_the_tune_search_space_build_working_trackers(seed):
    """BoxMOT's own conversion of the schema to a search space; every sampled point is a valid AKKF tracker."""
    schema = load_yaml_config("akkf")
    space = yaml_to_tune_space(schema, _SamplingTune(seed))
    assert {"aamd", "alpha", "beta", "pavb", "gamma", "eps", "dmne", "kappa", "tfps", "coast_frames"} <= set(space)
    point = {**default_tune_config(schema, unconditional=True), **{k: draw() for k, draw in space.items()}}
    point.update(use_cmc=False, use_embeddings=False)  # no frames or embeddings in this test
    point["track_low_thresh"] = min(point["track_low_thresh"], point["track_high_thresh"])
    tracker = create_tracker(TrackerSpec("akkf", options=tuple(sorted(point.items()))))
    assert tracker.kalman_filter.alpha == point["alpha"] and tracker.coast_frames == point["coast_frames"]
    frame = np.zeros((480, 640, 3), dtype=np.uint8)  # asso_func=centroid normalizes by the frame size
    out = tracker.update(np.array([[10.0, 10.0, 30.0, 40.0, 0.9, 0.0]]), frame)
    assert out.shape[1] == 8


def test_capabilities_in_the_registry_equal_the_class_declaration():
    assert get_tracker_definition("akkf").capabilities == AKKFBotSort.capabilities

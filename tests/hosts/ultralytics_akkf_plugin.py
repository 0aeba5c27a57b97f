"""A pytest plugin that runs Ultralytics' own release tests with this package's trackers in their tracker loops.

Loaded with ``-p ultralytics_akkf_plugin`` into a pytest run over the ``tests/`` of Ultralytics' sdist (see
``tests/test_host_ultralytics.py``). Two things, nothing else:

- every ``@pytest.mark.parametrize("tracker_type", [...])`` of theirs also runs each ``tracker_type`` this package
  adds to ``TRACKER_MAP`` whose class is a subclass of a listed stock tracker's class (``akkf`` is a ``BOTSORT``, so
  it runs wherever ``botsort`` or ``bytetrack`` is listed; ``bytetrack_hooks`` only where ``bytetrack`` is): a test
  written for a stock tracker holds for every tracker that claims to be one;
- their tests read a tracker's YAML from Ultralytics' own folder (``ROOT / "cfg/trackers/<type>.yaml"``); for our
  types, which do not live there, ``YAML.load`` reads the packaged file of that name instead, as
  ``model.track(tracker="<type>.yaml")`` does.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from akkf_plugin.registry import ULTRALYTICS_TRACKERS

ARGNAME = "tracker_type"


@pytest.hookimpl(tryfirst=True)
def pytest_generate_tests(metafunc):
    """Append our tracker types to the values of every ``tracker_type`` parametrization they belong to."""
    from ultralytics.trackers.track import TRACKER_MAP

    markers = metafunc.definition.own_markers
    for i, mark in enumerate(markers):
        if mark.name != "parametrize" or not mark.args or mark.args[0] != ARGNAME:
            continue
        values = list(mark.args[1])
        stock = tuple(TRACKER_MAP[v] for v in values if v in TRACKER_MAP and v not in ULTRALYTICS_TRACKERS)
        values += [t for t in ULTRALYTICS_TRACKERS if t not in values and issubclass(TRACKER_MAP[t], stock)]
        markers[i] = pytest.mark.parametrize(ARGNAME, values, *mark.args[2:], **mark.kwargs).mark


def pytest_configure(config):
    """Make ``YAML.load`` of a missing ``ROOT/cfg/trackers/<ours>.yaml`` read our packaged config of that name."""
    from ultralytics.utils import ROOT, YAML

    from akkf_plugin.packaged import packaged_config

    original = YAML.load.__func__
    trackers_dir = (ROOT / "cfg" / "trackers").resolve()

    def load(cls, file="data.yaml", append_filename=False):
        path = Path(file)
        if not path.exists() and path.parent.resolve() == trackers_dir and path.stem in ULTRALYTICS_TRACKERS:
            file = packaged_config(path.name) or file
        return original(cls, file, append_filename)

    YAML.load = classmethod(load)

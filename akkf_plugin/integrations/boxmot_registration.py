"""Registration of the ``akkf`` tracker with BoxMOT 25, which has no plugin API.

Called by the start-up hook (``_akkf_plugin_startup.py``) right after ``boxmot.trackers.registry`` has executed (and
after ``boxmot.engine.cli``), in every process, spawned ``boxmot eval`` workers included. It patches, idempotently:

1. the tracker tables: ``boxmot._tracker_exports._TRACKER_MANIFEST`` and, in ``boxmot.trackers.registry``,
   ``_TRACKER_CAPABILITIES``, ``TRACKER_DEFINITIONS``, ``TRACKER_MAPPING`` and ``TRACKER_CLASS_SPECS`` each get an
   ``akkf`` entry (``create_tracker``, ``get_tracker_class``, and the click ``--tracker`` choices that
   ``boxmot.engine.commands._options`` builds from ``TRACKER_MAPPING`` when a command module is imported);
2. the config lookup: ``get_tracker_config_path`` in ``boxmot.trackers.config`` and the copy of that name in
   ``boxmot.trackers.registry`` are wrapped so that ``"akkf"`` resolves to this package's
   ``trackers_cfg/boxmot/akkf.yaml`` (runtime defaults for ``create_tracker``, search space for ``boxmot tune``);
   every other name is passed to BoxMOT's function unchanged. Nothing is copied into BoxMOT's site-packages;
3. ``boxmot.engine.cli._TRACKER_HELP`` (the root ``--help`` text), if that module is loaded.

If a BoxMOT release changes any of these names, :func:`register` raises ``RuntimeError`` naming what changed.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from types import ModuleType

from ..packaged import CONFIG_DIR

__all__ = ("CLASS_PATH", "CONFIG_PATH", "NAME", "register")

NAME = "akkf"
CLASS_PATH = "akkf_plugin.integrations.boxmot_tracker.AKKFBotSort"
CONFIG_PATH: Path = CONFIG_DIR / "boxmot" / f"{NAME}.yaml"
_SUPPORTED = "akkf_plugin supports the layout of boxmot 25.0"
_PATCH_MARK = "_akkf_plugin_original"


def _require(module: ModuleType, name: str, kind: type | None = None):
    """``module.name``, or a RuntimeError that names the missing or changed attribute."""
    if not hasattr(module, name):
        raise RuntimeError(f"{module.__name__}.{name} is missing in this BoxMOT version; {_SUPPORTED}")
    value = getattr(module, name)
    if kind is not None and not isinstance(value, kind):
        raise RuntimeError(
            f"{module.__name__}.{name} is a {type(value).__name__}, not a {kind.__name__}, in this BoxMOT version; "
            f"{_SUPPORTED}"
        )
    return value


def _capabilities(specs: ModuleType, structures: ModuleType):
    """AKKF's static capabilities; equal to ``AKKFBotSort.capabilities`` (a test checks), built without torch."""
    return specs.TrackerCapabilities(
        family=specs.TrackerFamily.BOX,
        geometry_kinds=frozenset({structures.GeometryKind.AABB, structures.GeometryKind.OBB}),  # as BotSort
        accepts_embeddings=True,
        accepts_frame=True,
    )


def _wrap_config_path(module: ModuleType) -> None:
    """Make ``module.get_tracker_config_path("akkf")`` return :data:`CONFIG_PATH`; other names unchanged."""
    original = _require(module, "get_tracker_config_path")
    if not callable(original):
        raise RuntimeError(f"{module.__name__}.get_tracker_config_path is not callable; {_SUPPORTED}")
    if hasattr(original, _PATCH_MARK):
        return

    def get_tracker_config_path(tracker_name: str) -> Path:
        """BoxMOT's config path for ``tracker_name``, or akkf_plugin's own YAML for ``"akkf"``."""
        return CONFIG_PATH if tracker_name == NAME else original(tracker_name)

    setattr(get_tracker_config_path, _PATCH_MARK, original)
    get_tracker_config_path.__wrapped__ = original
    module.get_tracker_config_path = get_tracker_config_path


def _register_tables(registry: ModuleType) -> None:
    """Add ``akkf`` to BoxMOT's manifest and registry tables; a no-op when it is already there."""
    exports = importlib.import_module("boxmot._tracker_exports")
    specs = importlib.import_module("boxmot.trackers.specs")
    structures = importlib.import_module("boxmot.structures")
    manifest = _require(exports, "_TRACKER_MANIFEST", dict)
    entry_cls = _require(exports, "_TrackerManifestEntry", type)
    capabilities = _require(registry, "_TRACKER_CAPABILITIES", dict)
    definitions = _require(registry, "TRACKER_DEFINITIONS", dict)
    mapping = _require(registry, "TRACKER_MAPPING", dict)
    class_specs = _require(registry, "TRACKER_CLASS_SPECS", dict)
    definition_cls = _require(registry, "TrackerDefinition", type)
    for name in ("TrackerCapabilities", "TrackerFamily", "TrackerSpec"):
        _require(specs, name)
    botsort = definitions.get("botsort")
    if getattr(botsort, "class_path", None) != "boxmot.trackers.box.botsort.tracker.BotSort":
        raise RuntimeError(
            "boxmot.trackers.registry.TRACKER_DEFINITIONS['botsort'] no longer points to "
            f"boxmot.trackers.box.botsort.tracker.BotSort, which AKKFBotSort subclasses; {_SUPPORTED}"
        )
    existing = definitions.get(NAME)
    if existing is not None:
        if existing.class_path != CLASS_PATH:
            raise RuntimeError(f"BoxMOT already has a tracker named {NAME!r} ({existing.class_path}); not replaced")
        return
    caps = _capabilities(specs, structures)
    try:
        manifest[NAME] = entry_cls(CLASS_PATH)
        capabilities[NAME] = caps
        definitions[NAME] = definition_cls(name=NAME, class_path=CLASS_PATH, capabilities=caps)
        mapping[NAME] = CLASS_PATH
        class_specs[CLASS_PATH] = specs.TrackerSpec(name=NAME, backend="python")
    except TypeError as e:  # a constructor signature changed
        for table in (manifest, capabilities, definitions, mapping):
            table.pop(NAME, None)
        class_specs.pop(CLASS_PATH, None)
        raise RuntimeError(f"BoxMOT's tracker table entries changed their fields ({e}); {_SUPPORTED}") from e


def _update_cli_help(cli: ModuleType, registry: ModuleType) -> None:
    """Refresh the root ``boxmot --help`` tracker list, built from the manifest when the CLI module loads."""
    if isinstance(getattr(cli, "_TRACKER_HELP", None), str):
        cli._TRACKER_HELP = ", ".join(registry.TRACKER_MAPPING)


def register(module: ModuleType | None = None) -> None:
    """Register ``akkf`` with BoxMOT; ``module`` is ``boxmot.trackers.registry`` or ``boxmot.engine.cli``.

    Safe to call repeatedly and from the start-up hook while ``module`` has just executed.
    """
    if module is not None and module.__name__ == "boxmot.engine.cli":
        registry = importlib.import_module("boxmot.trackers.registry")  # runs this function for the registry first
    else:
        registry = module if module is not None else importlib.import_module("boxmot.trackers.registry")
    config = importlib.import_module("boxmot.trackers.config")
    _register_tables(registry)
    _wrap_config_path(config)
    _wrap_config_path(registry)
    cli = sys.modules.get("boxmot.engine.cli")
    if cli is not None:
        _update_cli_help(cli, registry)

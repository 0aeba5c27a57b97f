"""Registration of the AKKF trackers with Ultralytics (and BoxMOT, see ``integrations/boxmot_*``).

Ultralytics has no plugin API: its trackers live in ``ultralytics.trackers.track.TRACKER_MAP`` and the tracking
callbacks are module functions that ``register_tracker`` looks up by name each time. We patch exactly three names in
that module, each idempotently and each documented in ``integrations/ultralytics_callbacks.py``:

- ``TRACKER_MAP``: adds the tracker types of :data:`ULTRALYTICS_TRACKERS`;
- ``on_predict_start``: resolves bare names such as ``akkf.yaml`` to the packaged configs;
- ``on_predict_postprocess_end``: for this package's trackers, handles coasted rows (no detection behind them).
"""

from __future__ import annotations

from types import ModuleType

__all__ = ("ULTRALYTICS_TRACKERS", "register", "register_boxmot", "register_ultralytics")

# tracker_type in the YAML -> class in akkf_plugin.integrations.ultralytics_trackers
ULTRALYTICS_TRACKERS = {"akkf": "AKKF", "botsort_hooks": "BoTSORTHooks", "bytetrack_hooks": "ByteTrackHooks"}


def register_ultralytics(track_module: ModuleType | None = None) -> None:
    """Add this package's trackers to Ultralytics' ``TRACKER_MAP`` and install its callbacks; safe to repeat."""
    if track_module is None:
        import ultralytics.trackers.track as track_module
    from .integrations import ultralytics_callbacks, ultralytics_trackers

    if not isinstance(getattr(track_module, "TRACKER_MAP", None), dict):
        raise RuntimeError(
            "ultralytics.trackers.track.TRACKER_MAP is missing or not a dict in this Ultralytics version; "
            "akkf_plugin supports the layout of ultralytics 8.4"
        )
    ultralytics_callbacks.patch(track_module)
    if not all(hasattr(ultralytics_trackers, name) for name in ULTRALYTICS_TRACKERS.values()):
        # Importing ultralytics_trackers imports Ultralytics' tracker package, which can fire the start-up hook
        # before the classes exist; that module calls this function again once they do.
        return
    for tracker_type, cls_name in ULTRALYTICS_TRACKERS.items():
        track_module.TRACKER_MAP[tracker_type] = getattr(ultralytics_trackers, cls_name)


def register_boxmot(registry_module: ModuleType | None = None) -> None:
    """Register the ``akkf`` tracker with BoxMOT's tables; safe to repeat.

    ``registry_module`` is ``boxmot.trackers.registry`` or ``boxmot.engine.cli`` (whichever the start-up hook saw
    executing), or None to import the registry; see ``integrations/boxmot_registration.py`` for what is patched.
    """
    from .integrations import boxmot_registration

    boxmot_registration.register(registry_module)


def register() -> None:
    """Register now with every supported library already imported, and arrange it for those imported later."""
    import _akkf_plugin_startup

    _akkf_plugin_startup.install(strict=True)

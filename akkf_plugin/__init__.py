"""akkf-plugin: the Adaptive Kinematic Kalman Filter (AKKF) tracking pipeline for tiny UAVs in thermal video.

``import akkf_plugin`` registers the trackers with Ultralytics and BoxMOT (now if they are imported, else when they
are). After ``pip install`` the start-up hook does the same without this import.
"""

from __future__ import annotations

from .config import AKKFConfig, BoTSORTHooksConfig, ByteTrackHooksConfig, ConfigError, FilterParams
from .kalman import AKKFKalmanFilter
from .packaged import packaged_config, packaged_configs
from .registry import register, register_boxmot, register_ultralytics

__version__ = "0.1.0"
__all__ = (
    "AKKF",
    "AKKFConfig",
    "AKKFKalmanFilter",
    "BoTSORTHooks",
    "BoTSORTHooksConfig",
    "ByteTrackHooks",
    "ByteTrackHooksConfig",
    "ConfigError",
    "FilterParams",
    "packaged_config",
    "packaged_configs",
    "register",
    "register_boxmot",
    "register_ultralytics",
)

_ULTRALYTICS_CLASSES = ("AKKF", "BoTSORTHooks", "ByteTrackHooks")


def __getattr__(name: str):
    """Import the Ultralytics tracker classes on first use, so importing the package does not import Ultralytics."""
    if name in _ULTRALYTICS_CLASSES:
        from .integrations import ultralytics_trackers

        return getattr(ultralytics_trackers, name)
    raise AttributeError(f"module 'akkf_plugin' has no attribute {name!r}")


register()

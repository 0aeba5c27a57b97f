"""Detector configs: named presets shipped with the package, or JSON files (``akkf calibrate`` writes them).

A detector config is a JSON object of detector keyword arguments (:class:`~.detector.ThermalParams` fields for the
thermal detector), either bare or as ``{"args": {...}, "about": ...}`` with a note of where it came from. Everywhere a
detector takes keyword arguments it takes a config too: ``akkf track`` / ``akkf eval --detector-args`` (a JSON
object, a preset name or a ``.json`` path), and in Python ``ThermalDetector.from_config("svanstrom_ir")`` or
``load_detector("hotspot", **detector_config(path))``.

Presets (``akkf_plugin/data/detectors/<name>.json``): ``svanstrom_ir``, the box calibration fitted on the loose human
labels of the ``svanstrom_ir`` train videos (on the pixel extent of the blob core it was fitted on); ``swarm_sky``,
the settings for dense swarms against the sky (the full-resolution 9 px top-hat, the split of touching drones, no
first-frame dwell credit, a higher confidence intercept; not for footage with ground in view,
docs/results_swarm_video.md).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

__all__ = ("PRESET_DIR", "detector_config", "preset_names", "write_detector_config")

PRESET_DIR = Path(__file__).resolve().parents[2] / "data" / "detectors"


def preset_names() -> list[str]:
    """The names of the packaged detector presets, sorted."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.json"))


def detector_config(spec: str | Path | dict[str, Any]) -> dict[str, Any]:
    """The detector keyword arguments a config stands for.

    Args:
        spec: A dict (returned as a copy), JSON object text, a preset name (:func:`preset_names`) or a ``.json`` path.

    Raises:
        ValueError: Not valid JSON, not a JSON object, or neither a preset nor an existing file (names the presets).
    """
    if isinstance(spec, dict):
        value: Any = spec
    else:
        text = str(spec).strip()
        where = None
        if not text.startswith("{"):
            path = PRESET_DIR / f"{text}.json" if text in preset_names() else Path(text).expanduser()
            if not path.is_file():
                raise ValueError(f"detector config '{text}' is neither a JSON object, a preset "
                                 f"({', '.join(preset_names())}) nor a JSON file")
            where, text = path, path.read_text()
        try:
            value = json.loads(text)
        except json.JSONDecodeError as e:
            raise ValueError(f"detector config {where or text} is not valid JSON ({e.msg})") from None
    if isinstance(value, dict) and isinstance(value.get("args"), dict):
        value = value["args"]
    if not isinstance(value, dict):
        raise ValueError(f"a detector config must be a JSON object of keyword arguments, got {value!r}")
    return dict(value)


def write_detector_config(path: str | Path, args: dict[str, Any], about: Any = None) -> Path:
    """Write ``{"about": about, "args": args}`` as JSON to ``path`` (parents created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"about": about, "args": args}, indent=1) + "\n")
    return path

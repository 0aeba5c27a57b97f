"""The packaged tracker YAML files (``trackers_cfg/``, shipped inside the wheel as ``akkf_plugin/trackers_cfg``)."""

from __future__ import annotations

from pathlib import Path

__all__ = ("CONFIG_DIR", "packaged_config", "packaged_configs")


def _config_dir() -> Path:
    here = Path(__file__).resolve().parent
    for candidate in (here / "trackers_cfg", here.parent / "trackers_cfg"):  # wheel layout, then source checkout
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"akkf_plugin: tracker configs not found next to {here}; the installation is incomplete")


CONFIG_DIR = _config_dir()


def packaged_configs() -> dict[str, Path]:
    """Packaged config file names (``akkf.yaml``, ...) mapped to their paths."""
    return {p.name: p for p in sorted(CONFIG_DIR.glob("*.yaml"))}


def packaged_config(name: str) -> Path | None:
    """The packaged config called ``name`` (with or without ``.yaml``), or None."""
    if Path(name).name != name:  # a path, not a bare name
        return None
    path = CONFIG_DIR / (name if name.endswith((".yaml", ".yml")) else f"{name}.yaml")
    return path if path.is_file() else None

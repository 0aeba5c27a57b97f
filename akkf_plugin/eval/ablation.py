"""The paper's ablations as tracker settings: Table 3 (component combos), the coasting sweep, TFPS on/off.

All rows run on the same detections through :func:`akkf_plugin.eval.evaluate.evaluate`. Groups:

- ``components``: the 8 on/off combinations of AAMD / PAVB / DMNE on ``akkf.yaml`` (BoT-SORT + TFPS) with
  ``coast_frames: 0``; plus ``botsort_tfps.yaml`` (stock filter) as the reference first row.
- ``coasting``: ``coast_frames = tau`` for tau in 0..5, for the stock filter (``botsort_tfps.yaml``) and AKKF
  (``akkf.yaml``).
- ``tfps``: ``akkf.yaml`` with ``tfps`` on and off.
- ``comparison``: AKKF against stock Ultralytics and BoxMOT trackers (for the FPS-HOTA bubble chart).
"""

from __future__ import annotations

from itertools import product
from pathlib import Path
from typing import Any

from .evaluate import TrackerSetting, evaluate

__all__ = ("COAST_TAUS", "COMPARISON", "ablation_settings", "run_ablation")

COAST_TAUS = tuple(range(6))
COMPARISON = ("akkf.yaml", "botsort.yaml", "bytetrack.yaml", "ocsort.yaml", "bm:botsort", "bm:bytetrack")


def _components_label(aamd: bool, pavb: bool, dmne: bool) -> str:
    on = [n for n, v in (("AAMD", aamd), ("PAVB", pavb), ("DMNE", dmne)) if v]
    return "AKKF[" + ("+".join(on) if on else "none") + "] tau=0"


def ablation_settings(comparison: tuple[str, ...] = COMPARISON) -> dict[str, list[TrackerSetting]]:
    """The settings of every ablation group (see module docstring), labels unique across groups."""
    components = [TrackerSetting.of("botsort_tfps.yaml", label="BoT-SORT+TFPS (stock KF) tau=0", coast_frames=0)]
    for aamd, pavb, dmne in product((False, True), repeat=3):
        components.append(TrackerSetting.of("akkf.yaml", label=_components_label(aamd, pavb, dmne),
                                            aamd=aamd, pavb=pavb, dmne=dmne, coast_frames=0))
    coasting = []
    for tau in COAST_TAUS:
        coasting.append(TrackerSetting.of("botsort_tfps.yaml", label=f"stock KF+TFPS tau={tau}", coast_frames=tau))
        coasting.append(TrackerSetting.of("akkf.yaml", label=f"AKKF+TFPS tau={tau}", coast_frames=tau))
    tfps = [TrackerSetting.of("akkf.yaml", label=f"AKKF tfps={on}", tfps=on) for on in (True, False)]
    return {"components": components, "coasting": coasting, "tfps": tfps,
            "comparison": [TrackerSetting.of(name) for name in comparison]}


def run_ablation(data_dir: str | Path, workers: int = 2, progress: bool = True,
                 comparison: tuple[str, ...] = COMPARISON, backend: Any = None) -> dict[str, dict[str, dict[str, Any]]]:
    """Run every group once (identical settings shared between groups are run once), on ``backend`` if given.

    Returns:
        ``{group: {label: result}}`` with the results of :func:`~akkf_plugin.eval.evaluate.evaluate`.
    """
    groups = ablation_settings(comparison)
    unique: dict[tuple, TrackerSetting] = {}
    for settings in groups.values():
        for s in settings:
            unique.setdefault((s.name, s.overrides), s)
    results = evaluate(data_dir, list(unique.values()), workers=workers, progress=progress, backend=backend)
    return {g: {s.label: results[unique[(s.name, s.overrides)].label] for s in settings}
            for g, settings in groups.items()}

"""Write the packaged tracker YAML files in ``trackers_cfg/`` from the config dataclasses (their single source).

Each file is the dataclass defaults plus the overrides below; ``akkf.yaml``'s values are the tuned defaults of
``akkf_plugin.config`` (see README, "How the defaults were chosen"). Run after changing a config dataclass:
``python tools/write_configs.py``; ``tests/test_config.py`` checks the files match the dataclasses.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from akkf_plugin.config import AKKFConfig, BoTSORTHooksConfig, ByteTrackHooksConfig

OUT = Path(__file__).resolve().parents[1] / "trackers_cfg"
NO_COAST = {"coast_frames": 0}
PAPER = {"match_metric": "iou", "iou_buffer": 0.0, "iou_buffer_lost": 0.0, "aamd_mode": "always"}
CONFIGS = {
    "akkf.yaml": (AKKFConfig, {}, "AKKF pipeline, best measured configuration for thermal UAV swarms."),
    "akkf_paper.yaml": (AKKFConfig, {**PAPER, "coast_frames": 1},
                        "The paper's pipeline as published: AKKF + TFPS + coasting 1, plain IoU association."),
    "akkf_aamd.yaml": (AKKFConfig, {**PAPER, **NO_COAST, "pavb": False, "dmne": False},
                       "Ablation (paper Table 3): BoT-SORT + TFPS + AAMD only, no coasting."),
    "akkf_pavb.yaml": (AKKFConfig, {**PAPER, **NO_COAST, "aamd": False, "dmne": False},
                       "Ablation (paper Table 3): BoT-SORT + TFPS + PAVB only, no coasting."),
    "akkf_dmne.yaml": (AKKFConfig, {**PAPER, **NO_COAST, "aamd": False, "pavb": False},
                       "Ablation (paper Table 3): BoT-SORT + TFPS + DMNE only, no coasting."),
    "akkf_all.yaml": (AKKFConfig, {**PAPER, **NO_COAST},
                      "Ablation (paper Table 3, last row): BoT-SORT + TFPS + AAMD + PAVB + DMNE, no coasting."),
    "botsort_tfps.yaml": (BoTSORTHooksConfig, NO_COAST,
                          "Ablation baseline (paper Table 3, first row): stock BoT-SORT and filter + TFPS."),
    "botsort_tfps_coast.yaml": (BoTSORTHooksConfig, {}, "Stock BoT-SORT and filter + TFPS + coasting 1."),
    "botsort_original.yaml": (BoTSORTHooksConfig, {"tfps": False, **NO_COAST},
                              "Original BoT-SORT output: born tracks shown in their birth frame, no coasting."),
    "bytetrack_tfps_coast.yaml": (ByteTrackHooksConfig, {}, "Stock ByteTrack and filter + TFPS + coasting 1."),
}


def render(cls, overrides: dict, title: str) -> str:
    """YAML text of one config: a header, then ``key: value # meaning`` in declaration order."""
    note = "# akkf-plugin tracker config; every key is validated when the tracker is built (README)."
    lines = [f"# {title}", note, ""]
    for f in dataclasses.fields(cls):
        value = overrides.get(f.name, f.default)
        text = "null" if value is None else str(value)
        lines.append(f"{f.name}: {text} # {f.metadata['doc']}")
    return "\n".join(lines) + "\n"


def main() -> None:
    """Validate and write every config file."""
    for name, (cls, overrides, title) in CONFIGS.items():
        cls(**overrides)  # validates the overrides
        (OUT / name).write_text(render(cls, overrides, title))
        print(f"wrote {OUT / name}")


if __name__ == "__main__":
    main()

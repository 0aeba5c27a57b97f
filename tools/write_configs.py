"""Write the packaged tracker YAML files in ``trackers_cfg/`` from the config dataclasses (their single source).

Each file is the dataclass defaults plus the overrides below; ``akkf.yaml``'s values are the tuned defaults of
``akkf_plugin.config`` (see docs/config.md, "How the defaults were chosen"). Run after changing a config dataclass:
``python tools/write_configs.py``; ``tests/test_config.py`` checks the files match the dataclasses. It also rewrites
the key table of ``docs/config.md`` (between the ``<!-- keys -->`` markers), which a test checks as well.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from akkf_plugin.config import AKKFConfig, BoTSORTHooksConfig, ByteTrackHooksConfig, FilterParams, describe

OUT = Path(__file__).resolve().parents[1] / "trackers_cfg"
KEYS_PAGE = OUT.parent / "docs" / "config.md"
BOXMOT_YAML = OUT / "boxmot" / "akkf.yaml"
KEYS_BEGIN, KEYS_END = "<!-- keys -->", "<!-- /keys -->"
NO_COAST = {"coast_frames": 0}
# the paper's pipeline: all three AKKF components, plain IoU association, coasting 1 (paper Sec. 3, Fig. 3), BoT-SORT's
# measurement noise; the filter constants (which the paper does not give) are the ones chosen for this pipeline's
# AAMD on every prediction (docs/defaults.md before 2026-12-18); the shipped akkf.yaml's alpha etc. suit AAMD on lost
# tracks only
PAPER = {"aamd": True, "pavb": True, "dmne": True, "aamd_mode": "always", "alpha": 0.0162, "beta": 28.7279,
         "gamma": 1.043, "kappa": 5.5657, "eps": 0.9887, "size_noise": 0.05, "match_metric": "iou", "iou_buffer": 0.0,
         "iou_buffer_lost": 0.0, "gate_thresh": 1.0, "lost_buffer_reach": 0.0, "lost_cascade": False,
         "coast_min_hit_rate": 0.0}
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
    # one file named after each tracker_type the plugin adds to Ultralytics' TRACKER_MAP, so that code looping over
    # TRACKER_MAP with tracker=f"{key}.yaml" (as Ultralytics' own tests do) finds one: the stock behaviour
    "botsort_hooks.yaml": (BoTSORTHooksConfig, {"tfps": False, **NO_COAST},
                           "BoT-SORT through the hooks, stock behaviour (as botsort.yaml: no TFPS, no coasting)."),
    "bytetrack_hooks.yaml": (ByteTrackHooksConfig, {"tfps": False, **NO_COAST},
                             "ByteTrack through the hooks, stock behaviour (as bytetrack.yaml: no TFPS, no coasting)."),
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


def key_table() -> str:
    """Markdown table of every ``akkf`` key: default, allowed values, meaning."""
    rows = ["| key | default | allowed | meaning |", "|---|---|---|---|"]
    for f in dataclasses.fields(AKKFConfig):
        doc = f.metadata["doc"].replace("|", "\\|")
        rows.append(f"| `{f.name}` | `{f.default}` | {describe(f)} | {doc} |")
    return "\n".join(rows)


def sync_boxmot_defaults() -> None:
    """Set the ``default:`` of every AKKF key in the BoxMOT-schema YAML to the ``AKKFConfig`` default."""
    defaults = {f.name: f.default for f in dataclasses.fields(AKKFConfig)}
    keys = set(FilterParams.keys()) | {"tfps", "coast_frames", "coast_min_hit_rate", "match_metric", "iou_buffer",
                                       "iou_buffer_lost", "gate_thresh", "lost_buffer_reach", "lost_cascade",
                                       "gating_min_pairs"}
    lines, key = BOXMOT_YAML.read_text().splitlines(), None
    for i, line in enumerate(lines):
        name = line.strip().split(":")[0]
        if line.rstrip().endswith(":") or ": " in line and line.strip().startswith(f"{name}:  #"):
            key = name if name in keys else None
        elif key and line.strip().startswith("default:"):
            lines[i] = line[: line.index("default:")] + f"default: {defaults[key]}"
            key = None
    BOXMOT_YAML.write_text("\n".join(lines) + "\n")
    print(f"synced the AKKF defaults of {BOXMOT_YAML}")


def main() -> None:
    """Validate and write every config file, and the key table of docs/config.md."""
    for name, (cls, overrides, title) in CONFIGS.items():
        cls(**overrides)  # validates the overrides
        (OUT / name).write_text(render(cls, overrides, title))
        print(f"wrote {OUT / name}")
    sync_boxmot_defaults()
    text = KEYS_PAGE.read_text()
    start, end = text.index(KEYS_BEGIN) + len(KEYS_BEGIN), text.index(KEYS_END)
    KEYS_PAGE.write_text(text[:start] + "\n" + key_table() + "\n" + text[end:])
    print(f"wrote the key table of {KEYS_PAGE}")


if __name__ == "__main__":
    main()

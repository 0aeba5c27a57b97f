"""Mutation testing of the core with mutmut: run it, then print the score per module and every survivor.

    pip install -e ".[dev]"          # mutmut
    python tools/mutation.py          # mutate and test (about 12 min on 2 cores), then report
    python tools/mutation.py --report # report the last run only

What is mutated and which tests run is configured once, in ``[tool.mutmut]`` of ``pyproject.toml``: the AKKF
filter (``kalman.py``), the output decision (``pipeline.py``), the association costs (``association.py``), config
validation (``config.py``) and the two integrations' tracker classes; the fast tests that exercise them (the
``slow`` subprocess tests are left out, and mutmut runs only the tests that reach a mutated function).

Score = killed / (all - equivalent), over every mutant mutmut made, "no tests" mutants counted as not killed. An
equivalent mutant changes the code but not what it computes; each is listed in :data:`EQUIVALENT` with the function,
the mutated line and a one-line reason, so the list is checked against every run (an entry that no longer matches a
survivor is reported as stale). Exit status 1 when the score is below ``--target`` (default 90 %).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import subprocess
import sys
from collections import Counter, defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# (mutated function, the line as mutated, reason). The function is mutmut's name without the __mutmut_N suffix.
PROMOTED = "float32 / int inputs are promoted exactly to float64 by the next float64 operand"
NEG_DIM = "numpy reads any negative reshape dimension as 'the rest', like -1"
FOUR_COLS = "the array has exactly 4 columns, so the slice 2:5 is 2:4"
MASK_DTYPE = "a float 0/1 mask selects and multiplies like a bool one"
COUNT_HINT = "the count of np.fromiter is only a preallocation hint"
TIE = "differs only when a cost equals the threshold exactly; with continuous boxes and features such ties do not occur"
EQUIVALENT: list[tuple[str, str, str]] = [
    # association.py
    ("x_buffered_iou", "t = np.asarray(tracks_xywh, dtype=None).reshape(-1, 4)", PROMOTED),
    ("x_buffered_iou", "t = np.asarray(tracks_xywh, ).reshape(-1, 4)", PROMOTED),
    ("x_buffered_iou", "d = np.asarray(dets_xywh, dtype=None).reshape(-1, 4)", PROMOTED),
    ("x_buffered_iou", "d = np.asarray(dets_xywh, ).reshape(-1, 4)", PROMOTED),
    ("x_buffered_iou", "t = np.asarray(tracks_xywh, dtype=np.float64).reshape(-2, 4)", NEG_DIM),
    ("x_buffered_iou", "d = np.asarray(dets_xywh, dtype=np.float64).reshape(-2, 4)", NEG_DIM),
    ("x_buffered_iou", "half = 0.5 + np.reshape(buffer, (-2, 1, 1))  # (N, 1, 1) or (1, 1, 1): half of the buffered "
     "side, per unit side", NEG_DIM),
    ("x_buffered_iou", "t_half = t[:, None, 2:5] * half  # (N, 1, 2)", FOUR_COLS),
    ("x_buffered_iou", "d_half = d[None, :, 2:5] * half  # (N or 1, M, 2)", FOUR_COLS),
    ("x_mahalanobis_gate_cost", "r = np.square(STD_WEIGHT_POSITION * tracks_xywh[:, 2:5])", FOUR_COLS),
    ("x_pool_cost", "lost = np.fromiter((t.state != tracked_state for t in tracks), None, len(tracks))", MASK_DTYPE),
    ("x_pool_cost", "lost = np.fromiter((t.state != tracked_state for t in tracks), bool, )", COUNT_HINT),
    # config.py
    ("xǁ_Validatedǁfrom_mapping", "close = difflib.get_close_matches(str(key), known, )",
     "only the closest match is shown, whatever the number asked for"),
    ("xǁ_Validatedǁfrom_mapping", "close = difflib.get_close_matches(str(key), known, n=2)",
     "only the closest match is shown, whatever the number asked for"),
    # kalman.py
    ("xǁAKKFKalmanFilterǁgating_distance", "measurements = np.asarray(measurements, dtype=None)", PROMOTED),
    ("xǁAKKFKalmanFilterǁgating_distance", "measurements = np.asarray(measurements, )", PROMOTED),
    ("xǁAKKFKalmanFilterǁinitiate", "wh = np.r_[measurement[2:5], measurement[2:4]]", FOUR_COLS),
    ("xǁAKKFKalmanFilterǁinitiate", "wh = np.r_[measurement[2:4], measurement[2:5]]", FOUR_COLS),
    ("xǁAKKFKalmanFilterǁretention", "damping = damping * (np.zeros(len(mean), None) if unobserved is None else "
     "unobserved)", MASK_DTYPE),
    ("xǁAKKFKalmanFilterǁretention", "damping = damping * (np.zeros(len(mean), ) if unobserved is None else "
     "unobserved)", MASK_DTYPE),
    # integrations/boxmot_tracker.py
    ("xǁAKKFBotSortǁ__init__", 'self._mark_unobserved = self.filter_params.aamd or self.filter_params.aamd_mode == '
     '"unobserved"', "the filter uses the mask only with aamd on and aamd_mode unobserved, and ignores it otherwise"),
    ("xǁAKKFBotSortǁ_first_association", "dets, None, active_tracks, unconfirmed, img, detections, activated_stracks, "
     "refind_stracks,", "BoxMOT 25's BotSort._first_association does not read dets_first"),
    ("xǁAKKFBotSortǁ_first_association", "dets, dets_first, None, unconfirmed, img, detections, activated_stracks, "
     "refind_stracks,", "BoxMOT 25's BotSort._first_association does not read active_tracks"),
    ("xǁAKKFBotSortǁ_first_association", "(t.state != TrackState.Tracked for t in strack_pool), None, len(strack_pool)",
     MASK_DTYPE),
    ("xǁAKKFBotSortǁ_first_association", "(t.state != TrackState.Tracked for t in strack_pool), bool, )", COUNT_HINT),
    ("xǁAKKFBotSortǁ_prepare_output", "return np.vstack([confirmed, np.asarray(rows, dtype=None)])",
     "the coasted rows hold float32 values already (their box is cast before), so the stacked values are the same"),
    ("xǁAKKFBotSortǁ_prepare_output", "return np.vstack([confirmed, np.asarray(rows, )])",
     "the coasted rows hold float32 values already (their box is cast before), so the stacked values are the same"),
    ("xǁAKKFBotSortǁassociation_distance", "if not tracks and not dets:",
     "with one side empty, pool_cost returns the same empty (N, 0) or (0, M) matrix"),
    ("xǁAKKFBotSortǁassociation_distance", "t_xywh = np.asarray([t._current_aabb_xywh() for t in tracks], dtype=None)",
     "BoxMOT's boxes (the track mean) are float64 already"),
    ("xǁAKKFBotSortǁassociation_distance", "t_xywh = np.asarray([t._current_aabb_xywh() for t in tracks], )",
     "BoxMOT's boxes (the track mean) are float64 already"),
    ("xǁAKKFBotSortǁassociation_distance", "d_xywh = np.asarray([d._current_aabb_xywh() for d in dets], dtype=None)",
     "BoxMOT's boxes (the track mean) are float64 already"),
    ("xǁAKKFBotSortǁassociation_distance", "d_xywh = np.asarray([d._current_aabb_xywh() for d in dets], )",
     "BoxMOT's boxes (the track mean) are float64 already"),
    # integrations/ultralytics_trackers.py
    ("xǁAKKFǁmulti_predict", "untracked = np.fromiter((t.state != TrackState.Tracked for t in tracks), bool, )",
     COUNT_HINT),
    ("xǁAKKFǁmulti_predict", "mean[untracked, 6:9] = 0.0", "the state has 8 columns, so 6:9 is 6:8"),
    ("xǁAKKFǁmulti_predict", "for t, m, c in zip(tracks, mean, cov, strict=None):",
     "the three sequences have the same length by construction"),
    ("xǁAKKFǁmulti_predict", "for t, m, c in zip(tracks, mean, cov, ):",
     "the three sequences have the same length by construction"),
    ("xǁAKKFǁmulti_predict", "for t, m, c in zip(tracks, mean, cov, strict=False):",
     "the three sequences have the same length by construction"),
    ("xǁPipelineHooksǁ_cost", "t_xywh = np.asarray([t.mean[:4] for t in tracks] if self.xywh_state else [t.xywh for t "
     "in tracks], )", "the track states are float64 already"),
    ("xǁPipelineHooksǁ_cost", "t_xywh = np.asarray([t.mean[:4] for t in tracks] if self.xywh_state else [t.xywh for t "
     "in tracks], None)", "the track states are float64 already"),
    ("xǁPipelineHooksǁ_cost", "t_xywh = np.asarray([t.mean[:4] for t in tracks] if (self.xywh_state) and False else "
     "[t.xywh for t in tracks], float)", "BOTrack.xywh of a predicted track is its mean[:4]; the shortcut only saves "
     "the property call"),
    ("xǁPipelineHooksǁ_format_output", "return np.asarray(rows, dtype=np.float32).reshape(-2, 8 if not rows else "
     "len(rows[0]))", NEG_DIM),
    ("xǁPipelineHooksǁ_second_association", "self._apply_matches(matches, remaining, detections_second, activated, "
     "None)", "only Tracked tracks reach the low-score stage, so nothing is appended to refind"),
    ("xǁPipelineHooksǁ_second_association", "return super()._second_association(strack_pool, u_track, "
     "detections_second, activated, None, lost)",
     "only Tracked tracks reach the low-score stage, so nothing is appended to refind"),
    ("xǁPipelineHooksǁget_dists", 'far = dists >= (1 - getattr(self, "proximity_thresh", 0.0))', TIE),
    ("xǁPipelineHooksǁget_dists", "emb[emb >= (1 - self.appearance_thresh)] = 1.0", TIE),
    ("xǁPipelineHooksǁget_dists", 'far = dists > (1 - getattr(self, "proximity_thresh", 1.0))',
     "the default only applies to ByteTrack, which has no ReID, so `far` is never used there"),
    ("xǁPipelineHooksǁget_dists", 'if getattr(self.args, "with_reid", False) or getattr(self, "encoder", None) is not '
     'None:', "BoT-SORT builds an encoder only with with_reid on; ByteTrack has none"),
    ("xǁPipelineHooksǁget_dists", 'if getattr(self.args, "with_reid", None) and getattr(self, "encoder", None) is not '
     'None:', "None and False are both false"),
    ("xǁPipelineHooksǁget_dists", 'if getattr(self.args, "with_reid", True) and getattr(self, "encoder", None) is not '
     'None:', "the default only applies to ByteTrack, which has no encoder"),
    ("xǁPipelineHooksǁget_dists", 'if getattr(self.args, "with_reid", False) and getattr(self, "encoder", ) is not '
     'None:', "reached only with with_reid on, i.e. on BoT-SORT, which always has an encoder attribute"),
    ("xǁPipelineHooksǁget_dists", "emb[emb > (1 - self.appearance_thresh)] = 2.0",
     "the fused cost is at most 1, so min(cost, 1) == min(cost, 2)"),
    ("xǁPipelineHooksǁget_dists", "emb[far] = 2.0", "the fused cost is at most 1, so min(cost, 1) == min(cost, 2)"),
]


def mutmut(*args: str, capture: bool = True) -> subprocess.CompletedProcess:
    """Run the mutmut CLI of this interpreter's environment in the repository root."""
    exe = shutil.which("mutmut", path=str(Path(sys.executable).parent)) or shutil.which("mutmut")
    if exe is None:
        sys.exit("mutmut is not installed: pip install -e \".[dev]\"")
    env = dict(os.environ, YOLO_OFFLINE="1")
    return subprocess.run([exe, *args], cwd=REPO, env=env, text=True, capture_output=capture, check=False)


def results() -> dict[str, str]:
    """``{mutant name: status}`` of the last run (killed, survived, no tests, timeout, ...)."""
    out = mutmut("results", "--all", "true").stdout
    status = {}
    for line in out.splitlines():
        name, sep, state = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            status[name] = state.strip()
    return status


def mutated_line(name: str) -> str:
    """The first added line of the mutant's diff, stripped (what the mutant changed the code to)."""
    diff = mutmut("show", name).stdout
    added = [ln[1:].strip() for ln in diff.splitlines() if ln.startswith("+") and not ln.startswith("+++")]
    return added[0] if added else ""


def function_of(name: str) -> str:
    """The mutated function's mutmut name: the mutant name without ``__mutmut_N``."""
    return re.sub(r"__mutmut_\d+$", "", name)


def module_of(name: str) -> str:
    """``akkf_plugin.kalman`` from ``akkf_plugin.kalman.xǁAKKFKalmanFilterǁupdate__mutmut_3``."""
    head = function_of(name)
    parts = head.split(".")
    return ".".join(p for p in parts if not p.startswith("x"))


def match_equivalents(survivors: list[str]) -> tuple[dict[str, str], set[int]]:
    """``{survivor: reason}`` for the survivors listed in :data:`EQUIVALENT`, and the indices of the entries used."""
    equivalent: dict[str, str] = {}
    used: set[int] = set()
    for name in survivors:
        line = mutated_line(name)
        for i, (func, mline, reason) in enumerate(EQUIVALENT):
            if function_of(name).endswith(func) and line == mline:
                equivalent[name] = reason
                used.add(i)
                break
    return equivalent, used


README = REPO / "docs" / "testing.md"
BEGIN, END = "<!-- mutation -->", "<!-- /mutation -->"


def write_readme(table: str) -> None:
    """Put the score table between the README's mutation markers."""
    text = README.read_text()
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        README.write_text(head + BEGIN + "\n" + table + "\n" + END + rest.split(END, 1)[1])


def report(target: float, show: bool, readme: bool = False) -> int:
    """Print the score per module and in all, the survivors and stale equivalents; return the exit status."""
    status = results()
    if not status:
        print("no mutmut results: run `python tools/mutation.py` first")
        return 1
    detected = {"killed", "timeout"}
    survivors = [n for n, s in status.items() if s not in detected]
    equivalent, used = match_equivalents(survivors)
    per_module: dict[str, Counter] = defaultdict(Counter)
    for name, s in status.items():
        per_module[module_of(name)]["equivalent" if name in equivalent else s] += 1
    table = ["| module | mutants | killed | equivalent | survived | no tests | score |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    total = Counter()
    for module in sorted(per_module):
        c = per_module[module]
        total.update(c)
        table.append(_row(module, c))
    table.append(_row("all", total))
    score = _score(total)
    summary = f"mutation score {100 * score:.1f}% = killed / (all - equivalent); target {100 * target:.0f}%"
    print("\n".join(table) + "\n\n" + summary)
    if readme:
        write_readme("`python tools/mutation.py` (mutmut " + _mutmut_version() + "):\n\n" + "\n".join(table)
                     + "\n\n" + summary + ".")
    left = [n for n in survivors if n not in equivalent]
    if left:
        print(f"\n{len(left)} surviving mutants (`mutmut show NAME` for the diff):")
        for name in left:
            print(f"  {name} [{status[name]}]" + (f": {mutated_line(name)}" if show else ""))
    if equivalent:
        print(f"\n{len(equivalent)} equivalent mutants:")
        for name, reason in equivalent.items():
            print(f"  {name}: {reason}")
    stale = [EQUIVALENT[i] for i in range(len(EQUIVALENT)) if i not in used]
    for func, line, _ in stale:
        print(f"stale EQUIVALENT entry (no such survivor now): {func}: {line}")
    return 0 if score >= target else 1


def _mutmut_version() -> str:
    from importlib.metadata import version

    return version("mutmut")


def _score(c: Counter) -> float:
    all_ = sum(c.values())
    return (c["killed"] + c["timeout"]) / max(1, all_ - c["equivalent"])


def _row(module: str, c: Counter) -> str:
    all_ = sum(c.values())
    return (f"| {module} | {all_} | {c['killed'] + c['timeout']} | {c['equivalent']} | {c['survived']} | "
            f"{c['no tests']} | {100 * _score(c):.1f}% |")


def main() -> int:
    """Run mutmut (unless ``--report``) and print the report; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report", action="store_true", help="only report the last run")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2, help="parallel mutants (default: cores)")
    ap.add_argument("--target", type=float, default=0.90, help="required score (default: %(default)s)")
    ap.add_argument("--lines", action="store_true", help="print each survivor's mutated line")
    ap.add_argument("--fresh", action="store_true", help="delete mutmut's cache (mutants/) first")
    ap.add_argument("--no-readme", action="store_true", help="do not write the score table into README.md")
    args = ap.parse_args()
    if not args.report:
        if args.fresh:
            shutil.rmtree(REPO / "mutants", ignore_errors=True)
        run = mutmut("run", "--max-children", str(args.workers), capture=False)
        if run.returncode not in (0, 1):
            print(f"mutmut run failed with exit status {run.returncode}", file=sys.stderr)
            return run.returncode
    return report(args.target, args.lines, readme=not args.no_readme)


if __name__ == "__main__":
    sys.exit(main())

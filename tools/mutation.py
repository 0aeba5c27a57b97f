"""Mutation testing of the core with mutmut: run it, then print the score per module and every survivor.

    pip install -e ".[dev]"                      # mutmut, pinned: EQUIVALENT below is for its operators
    python tools/mutation.py                      # full run (all ~3,300 mutants: hours on 2 cores), README table
    python tools/mutation.py --report             # report the last run only
    python tools/mutation.py --changed BASE       # quick: only the functions changed since git revision BASE
    python tools/mutation.py --changed last-full  # quick, since the commit of the last clean full run (CI)

What is mutated and which tests run is configured once, in ``[tool.mutmut]`` of ``pyproject.toml``: the AKKF
filter (``kalman.py``), the output decision (``pipeline.py``), the association costs (``association.py``), config
validation (``config.py``), the two integrations' tracker classes and their lazy detections (``lazy.py``); the fast
tests that exercise them (the ``slow`` subprocess tests are left out, and mutmut runs only the tests that reach a
mutated function).

Score = killed / (all - equivalent), over every mutant mutmut made, "no tests" mutants counted as not killed. An
equivalent mutant changes the code but not what it computes; each is listed in :data:`EQUIVALENT` with the function,
the mutated line and a one-line reason, so the list is checked against every run (an entry that no longer matches a
survivor is reported as stale). The full run exits 1 when the score is below ``--target`` (default 95 %) or a
survivor or "no tests" mutant is not listed; it writes the README's table between the ``<!-- mutation -->``
markers with the commit and date, and, when clean, records that commit in ``tools/mutation_base.txt``.

The quick mode (``--changed BASE``) maps the lines ``git diff BASE`` changes in the mutated modules (working tree
included; docstrings, comments and blank lines do not count) to the functions and methods that hold them, runs
mutmut on those functions' mutants only, and exits 1 when any of them survives or has no test and is not listed in
:data:`EQUIVALENT`: new core code cannot land without tests that kill its mutants. ``last-full`` reads the base
from ``tools/mutation_base.txt``. It writes neither the README nor the base file.
"""

from __future__ import annotations

import argparse
import ast
import datetime
import io
import os
import re
import shutil
import subprocess
import sys
import tokenize
from collections import Counter, defaultdict
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

# (mutated function, the line as mutated, reason). The function is mutmut's name without the __mutmut_N suffix.
PROMOTED = "float32 / int inputs are promoted exactly to float64 by the next float64 operand"
NEG_DIM = "numpy reads any negative reshape dimension as 'the rest', like -1"
FOUR_COLS = "the array has exactly 4 columns, so the slice 2:5 is 2:4"
MASK_DTYPE = "a float 0/1 mask selects and multiplies like a bool one"
COUNT_HINT = "the count of np.fromiter is only a preallocation hint"
MATCHES_INT = "the matches are an int array already (sparse_assignment's), so the cast changes nothing"
NEW_ID = "BoxMOT 25's re_activate allocates a new id only `if new_id:`, and its default is False"
UPDATE_CASTS = "AKKFKalmanFilter.multi_update casts the measurements to float64 before any arithmetic"
COARSER = ("a larger grid cell only coarsens the grid: every candidate is then filtered by its reach, and neither "
           "caller depends on the pairs' order (sparse_match_cost sorts them row-major, drop_duplicates collects sets)")
LARGER_TABLE = ("a larger span only adds empty cells to the table (the keys stay distinct, the runs of the occupied "
                "cells the same) and may coarsen the cells, which the reach filter absorbs")
CELL_BUDGET = ("the cell budget only decides how far the cells grow, never below the reach: the pairs are the same "
               "(while it stays positive)")
GROWTH = ("the growth factor is above 1 whatever the formula, so the loop still ends with cells at least the reach "
          "and within the budget: a coarser or finer grid, the same pairs")
CELL_ORDER = ("only the order of the detections within a cell changes; neither caller depends on the pairs' order "
              "(sparse_match_cost sorts them row-major, drop_duplicates collects sets)")
WIDER_BLOCK = "a wider block of cells only adds candidates, which the reach filter drops"
AT_LIMIT = ("a pair exactly at the margin-widened limit lies beyond the reach, where the cost is 1 (no buffered "
            "overlap, gate at least 1), so it is dropped either way")
MINLENGTH = "minlength only pads the counts of indices above the largest one, which are never read"
ROWS_DISTINCT = "each row is matched at most once, so the sort keys are distinct and every sort algorithm agrees"
DISTINCT_KEYS = "the sort keys row * M + col are distinct (one per pair), so every sort algorithm gives the same order"
TIE = "differs only when a cost equals the threshold exactly; with continuous boxes and features such ties do not occur"
SPEED = ("selects the faster of two paths that give the same tracks bit for bit (the twin tests run both): only the "
         "speed changes")
REID_NO_FEATURE = ("detections built in bulk carry no appearance feature (init_track builds them so only without an "
                   "encoder or a frame), and Ultralytics' per-track update of their matches gives the tracks the "
                   "stacked update gives (test_reid_without_an_encoder_tracks_as_without_reid): only the speed changes")
SAME_LENGTH = "the sequences are built from the same rows, so they have the same length and zip never truncates"
STATES_F64 = "the trackers' Kalman states are float64 (their filters' initiate makes them so), so the cast is a no-op"
F32_IOU = ("the IoU of the same boxes in float64 instead of Ultralytics' float32 differs in the last bits only; no "
           "duplicate decision lies that close to 1 - dup_thresh")
HAS_KEY = "the tracker's args always carry this key (a validated config key), so the default is never read"
LABEL = "the stage name is a label: run_association_stage does not read it"
NO_OP_HOOK = ("Ultralytics 8.4's BYTETracker._post_first_association returns u_track and u_detection unchanged; "
              "neither BOT-SORT nor these trackers override it")
LOW_STAGE_TRACKED = "only Tracked tracks reach the low-score stage, so nothing is appended to refind"
ONE_SIDE_EMPTY = "with one side empty, pool_cost returns the same empty (N, 0) or (0, M) matrix"
REFIND_UNREAD = "Ultralytics' _init_new_tracks does not read refind (its default is None)"
OBB_INITIATE_CASTS = "AKKFKalmanFilter.initiate casts the box to float64 and the angle is written into a float64 array"
XYWH_F64 = "STrack.xywh is computed from the float64 state"
KERNEL_F32 = "BoxMOT's update casts the tracker's rows to float32 (trackers/base.py) before it builds its output"
_PREPARE, _FORMAT, _ROWS = (f"xǁAKKFBotSortǁ{f}" for f in ("_prepare_output", "format_outputs",
                                                           "_with_births_and_coasted"))
FALSY_NONE = "None and False are both false"
IN_PLACE = "the same values written into a new array instead of the operand's own (which nothing reads again)"
NEAREST_PATHS = "the dense distances and the k-d tree give the same nearest distance: only the speed changes"
ONE_STATE_ONES = "for a single state np.ones of the empty shape is the 0-d 1.0, the same factor"
TEMPLATE = ("a detection template's box, score, class and index are replaced in every detection built from it, so "
            "the row and values it is built from do not matter")
ONE_RHO = "with DMNE off noise_scale is 1 for every state, and R times 1 is R"
NO_MASKS = "BotSort's kernel (_track_detections) does not read masks"
UNUSED_ARG = "a BoxMOT stage argument that AKKFBotSort._first_association does not read"
UNCONFIRMED_ONLY = ("of the three stages only the unconfirmed one reaches this path (the others' detections are rows, "
                    "or carry features): its tracks are all Tracked, so nothing is re-found, it passes activated as "
                    "refind, and without the states they are stacked from the tracks, the same values")
NO_VARIABLE_DT = ("AKKF rejects variable_dt (supports_variable_dt = False), and BaseTracker.update reads timestamp_s "
                  "only with variable_dt")
EQUIVALENT: list[tuple[str, str, str]] = [
    # boxmot_tracker.py: AKKFBotSort.update marks its rows for the array parse and passes the rest to BoxMOT
    ("xǁAKKFBotSortǁupdate", "return super().update(detections, frame, timestamp_s=None)", NO_VARIABLE_DT),
    ("xǁAKKFBotSortǁupdate", "return super().update(detections, frame, )", NO_VARIABLE_DT),
    # kalman.py: the pool prediction both hosts share
    ("x_predict_pool", "untracked = np.fromiter((t.state != tracked_state for t in tracks), bool, )", COUNT_HINT),
    ("x_predict_pool", "mean[untracked, 6:9] = 0.0", "the state has 8 columns, so 6:9 is 6:8"),
    ("x_predict_pool", "for t, m, c in zip(tracks, mean, cov, strict=None):", SAME_LENGTH),
    ("x_predict_pool", "for t, m, c in zip(tracks, mean, cov, ):", SAME_LENGTH),
    ("x_predict_pool", "for t, m, c in zip(tracks, mean, cov, strict=False):", SAME_LENGTH),
    # association.py
    ("x_buffered_iou", "t = np.asarray(tracks_xywh, dtype=None).reshape(-1, 4)", PROMOTED),
    ("x_buffered_iou", "t = np.asarray(tracks_xywh, ).reshape(-1, 4)", PROMOTED),
    ("x_buffered_iou", "d = np.asarray(dets_xywh, dtype=None).reshape(-1, 4)", PROMOTED),
    ("x_buffered_iou", "d = np.asarray(dets_xywh, ).reshape(-1, 4)", PROMOTED),
    ("x_buffered_iou", "t = np.asarray(tracks_xywh, dtype=np.float64).reshape(-2, 4)", NEG_DIM),
    ("x_buffered_iou", "d = np.asarray(dets_xywh, dtype=np.float64).reshape(-2, 4)", NEG_DIM),
    ("x_buffered_iou", "half = 0.5 + np.reshape(buffer, (-2, 1))", NEG_DIM),
    ("x_buffered_iou", "if len(t) * len(d) < SMALL_PAIRS:", SPEED),
    ("x_buffered_iou", "inter = np.maximum(ox, 0.0, out=None)", IN_PLACE),
    ("x_buffered_iou", "inter = np.maximum(ox, 0.0, )", IN_PLACE),
    ("x_buffered_iou", "inter *= np.maximum(oy, 0.0, out=None)", IN_PLACE),
    ("x_buffered_iou", "inter *= np.maximum(oy, 0.0, )", IN_PLACE),
    ("x__innovation_xy", "r = np.square(STD_WEIGHT_POSITION * tracks_xywh[:, 2:5])", FOUR_COLS),
    ("x_match_reach", "reach = (0.5 + buffer)[:, None] * (tracks_xywh[:, 2:5] + max_det_wh)", FOUR_COLS),
    ("x__biou", "t_half = t[..., 2:5] * half", FOUR_COLS),
    ("x__biou", "d_half = d[..., 2:5] * half", FOUR_COLS),
    ("x_candidate_pairs", "cell = max(float(reach.max()), 1.000001) * (1 + 1e-9)", COARSER),
    ("x_candidate_pairs", "max_cells = 4 / (n + m) + 1024", CELL_BUDGET),
    ("x_candidate_pairs", "max_cells = 5 * (n + m) + 1024", CELL_BUDGET),
    ("x_candidate_pairs", "max_cells = 4 * (n + m) + 1025", CELL_BUDGET),
    ("x_candidate_pairs", "while float(span[0]) * float(span[1]) >= max_cells:", COARSER),
    ("x_candidate_pairs", "cell *= float(np.sqrt(float(span[0]) * float(span[1]) * max_cells)) + 1.0", GROWTH),
    ("x_candidate_pairs", "cell *= float(np.sqrt(float(span[0]) / float(span[1]) / max_cells)) + 1.0", GROWTH),
    ("x_candidate_pairs", "cell *= float(np.sqrt(float(span[1]) * float(span[1]) / max_cells)) + 1.0", GROWTH),
    ("x_candidate_pairs", "cell *= float(np.sqrt(float(span[0]) * float(span[1]) / max_cells)) + 2.0", GROWTH),
    ("x_candidate_pairs", "order = np.argsort(d_key, kind=None)", CELL_ORDER),
    ("x_candidate_pairs", "order = np.argsort(d_key, )", CELL_ORDER),
    ("x_candidate_pairs", 'order = np.argsort(d_key, kind="STABLE")', CELL_ORDER),
    ("x_candidate_pairs", "cy_lo, cy_hi = np.maximum(t_cell[:, 1] - 2, 0), np.minimum(t_cell[:, 1] + 1, span[1] - 1)",
     WIDER_BLOCK),
    ("x_candidate_pairs", "cy_lo, cy_hi = np.maximum(t_cell[:, 1] - 1, 0), np.minimum(t_cell[:, 1] + 2, span[1] - 1)",
     WIDER_BLOCK),
    ("x_candidate_pairs", "cx = t_cell[:, 0] - dx", "dx runs over -1, 0, 1, so the same three columns are visited"),
    ("x_candidate_pairs", "near = (offset[:, 0] < limit[:, 0]) & (offset[:, 1] <= limit[:, 1])", AT_LIMIT),
    ("x_candidate_pairs", "near = (offset[:, 0] <= limit[:, 0]) & (offset[:, 1] < limit[:, 1])", AT_LIMIT),
    ("x_candidate_pairs", "span = d_cell.max(axis=None) - lo + 1", LARGER_TABLE),
    ("x_candidate_pairs", "span = d_cell.max(axis=0) - lo + 2", LARGER_TABLE),
    ("x_candidate_pairs", "cell = max(float(reach.max()), 1e-6) * (2 + 1e-9)", COARSER),
    ("x_candidate_pairs", "cell = max(float(reach.max()), 1e-6) * (1 + 1.000000001)", COARSER),
    ("x_sparse_match_cost", "reach = match_reach(metric, t, buffer, gate, d[:, 2:4].max(axis=None), tracks_cov)",
     "the larger of the widest and the tallest detection on both axes only widens the reach: the extra candidates "
     "cost 1 and are dropped"),
    ("x_sparse_match_cost", "reach = match_reach(metric, t, buffer, gate, d[:, 2:5].max(axis=0), tracks_cov)",
     FOUR_COLS),
    ("x_sparse_match_cost", 'keep = keep[np.argsort(rows[keep] * len(d) + cols[keep], kind=None)]', DISTINCT_KEYS),
    ("x_sparse_match_cost", 'keep = keep[np.argsort(rows[keep] * len(d) + cols[keep], )]', DISTINCT_KEYS),
    ("x_sparse_match_cost", 'keep = keep[np.argsort(rows[keep] * len(d) + cols[keep], kind="STABLE")]', DISTINCT_KEYS),
    ("x_sparse_match_cost", "t = np.asarray(tracks_xywh, dtype=np.float64).reshape(-2, 4)", NEG_DIM),
    ("x_sparse_match_cost", "d = np.asarray(dets_xywh, dtype=None).reshape(-1, 4)", PROMOTED),
    ("x_sparse_match_cost", "d = np.asarray(dets_xywh, ).reshape(-1, 4)", PROMOTED),
    ("x_sparse_match_cost", "d = np.asarray(dets_xywh, dtype=np.float64).reshape(-2, 4)", NEG_DIM),
    ("x_linear_assignment", "if n == 0 and m == 0:", "lap.lapjv of an empty side returns no match, so the same "
     "(0, 2) int matches and every row and column unmatched"),
    ("x_sparse_assignment", "alone = (np.bincount(rows, )[rows] == 1) & (np.bincount(cols, minlength=m)[cols] == 1)",
     MINLENGTH),
    ("x_sparse_assignment", "alone = (np.bincount(rows, minlength=n)[rows] == 1) & (np.bincount(cols, )[cols] == 1)",
     MINLENGTH),
    ("x_sparse_assignment", "block = np.full((len(r), len(c)), thresh + 2.0)",
     "the filler only has to exceed thresh: lapjv never matches a pair above cost_limit"),
    ("x__with_unmatched", "matches = matches[np.argsort(matches[:, 0], kind=None)]", ROWS_DISTINCT),
    ("x__with_unmatched", "matches = matches[np.argsort(matches[:, 0], )]", ROWS_DISTINCT),
    ("x__with_unmatched", 'matches = matches[np.argsort(matches[:, 0], kind="STABLE")]', ROWS_DISTINCT),
    ("x_first_stage_assignment", "lost = np.fromiter((t.state != tracked_state for t in tracks), bool, )", COUNT_HINT),
    ("x__pool_terms", "lost = np.fromiter((t.state != tracked_state for t in tracks), bool, )", COUNT_HINT),
    ("x_drop_duplicates", "for p, q in zip(rows[duplicate].tolist(), cols[duplicate].tolist(), strict=None):",
     "rows and cols are the two halves of the same pairs, so they have the same length"),
    ("x_drop_duplicates", "for p, q in zip(rows[duplicate].tolist(), cols[duplicate].tolist(), ):",
     "rows and cols are the two halves of the same pairs, so they have the same length"),
    ("x_drop_duplicates", "for p, q in zip(rows[duplicate].tolist(), cols[duplicate].tolist(), strict=False):",
     "rows and cols are the two halves of the same pairs, so they have the same length"),
    # pipeline.py
    ("x_hit_rate", "return (track.akkf_hits_before + track.akkf_run) / max(2, frame_id - track.start_frame + 1)",
     "a lost track was born at least one frame before, so frame_id - start_frame + 1 is at least 2"),
    # config.py
    ("xǁ_Validatedǁfrom_mapping", "close = difflib.get_close_matches(str(key), known, )",
     "only the closest match is shown, whatever the number asked for"),
    ("xǁ_Validatedǁfrom_mapping", "close = difflib.get_close_matches(str(key), known, n=2)",
     "only the closest match is shown, whatever the number asked for"),
    # kalman.py
    ("xǁAKKFKalmanFilterǁgating_distance", "measurements = np.asarray(measurements, dtype=None)", PROMOTED),
    ("xǁAKKFKalmanFilterǁgating_distance", "measurements = np.asarray(measurements, )", PROMOTED),
    ("xǁAKKFKalmanFilterǁupdate", "np.asarray(measurement, dtype=None)[None], conf)", UPDATE_CASTS),
    ("xǁAKKFKalmanFilterǁupdate", "np.asarray(measurement, )[None], conf)", UPDATE_CASTS),
    ("xǁAKKFKalmanFilterǁinitiate", "wh = np.r_[measurement[2:5], measurement[2:4]]", FOUR_COLS),
    ("xǁAKKFKalmanFilterǁinitiate", "wh = np.r_[measurement[2:4], measurement[2:5]]", FOUR_COLS),
    ("x_lost_buffers", "tracks_xywh: np.ndarray, lost: np.ndarray, iou_buffer: float, iou_buffer_lost: float, "
     "reach: float = 1.0", "the one caller (_pool_terms) always passes reach, so the default is never read"),
    ("x_lost_buffers", "if reach <= 0 or len(lost) < 2 and not lost.any():",
     "the general path gives the same buffers: one lone lost track has no neighbour (distance inf, the full "
     "iou_buffer_lost) and a pool without lost tracks changes no entry"),
    ("x_nearest_other", "if len(idx) / len(centres) < NEAREST_TREE_MIN_PAIRS:",
     NEAREST_PATHS),
    ("x_nearest_other", "if len(idx) * len(centres) <= NEAREST_TREE_MIN_PAIRS:",
     NEAREST_PATHS),
    ("x_nearest_other", "dist, nearest = cKDTree(centres).query(centres[idx], k=3)",
     "the two nearest points come first either way, and only those two columns are read"),
    ("x_nearest_other", "return np.where(nearest[:, 0] == idx, dist[:, 1], dist[:, 1])",
     "the nearest point is another one only when it lies at the point itself, so both nearest distances are 0"),
    ("xǁAKKFKalmanFilterǁnoise_scale", "return np.ones(np.shape(mean)[:-1]) if (np.ndim(mean) > 1) or True else 1.0",
     ONE_STATE_ONES),
    ("xǁAKKFKalmanFilterǁnoise_scale", "return np.ones(np.shape(mean)[:-1]) if np.ndim(mean) >= 1 else 1.0",
     ONE_STATE_ONES),
    # integrations/boxmot_tracker.py
    (_PREPARE, "confirmed = self.format_outputs([t for t in self.active_tracks if t.is_activated], "
     ")", "format_outputs' default dtype is float32, the one passed"),
    (_FORMAT, "return super().format_outputs(tracks, dtype=None)", KERNEL_F32),
    (_FORMAT, "return super().format_outputs(tracks, )", KERNEL_F32),
    ("xǁAKKFBotSortǁ__init__", 'self._mark_unobserved = self.filter_params.aamd or self.filter_params.aamd_mode == '
     '"unobserved"', "the filter uses the mask only with aamd on and aamd_mode unobserved, and ignores it otherwise"),
    ("xǁAKKFBotSortǁ_first_association", "(t.state != TrackState.Tracked for t in strack_pool), None, len(strack_pool)",
     MASK_DTYPE),
    ("xǁAKKFBotSortǁ_first_association", "(t.state != TrackState.Tracked for t in strack_pool), bool, )", COUNT_HINT),
    ("xǁAKKFBotSortǁ_apply_matches", "track.re_activate(det, self.frame_count, new_id=None)", NEW_ID),
    ("xǁAKKFBotSortǁ_apply_matches", "track.re_activate(det, self.frame_count, )", NEW_ID),
    ("xǁAKKFBotSortǁ_apply_matches", "z = np.asarray([t._measurement_for_update(d) for t, d in zip(matched, dets, "
     "strict=True)], dtype=None)", UPDATE_CASTS),
    ("xǁAKKFBotSortǁ_apply_matches", "z = np.asarray([t._measurement_for_update(d) for t, d in zip(matched, dets, "
     "strict=True)], )", UPDATE_CASTS),
    ("xǁAKKFBotSortǁ_apply_matches", "z = np.asarray([t._measurement_for_update(d) for t, d in zip(matched, dets, "
     "strict=None)], dtype=np.float64)", SAME_LENGTH),
    ("xǁAKKFBotSortǁ_apply_matches", "z = np.asarray([t._measurement_for_update(d) for t, d in zip(matched, dets, "
     ")], dtype=np.float64)", SAME_LENGTH),
    ("xǁAKKFBotSortǁ_apply_matches", "z = np.asarray([t._measurement_for_update(d) for t, d in zip(matched, dets, "
     "strict=False)], dtype=np.float64)", SAME_LENGTH),
    ("xǁBoxMOTAKKFOBBFilterǁinitiate", "z = np.asarray(measurement, dtype=None)",
     OBB_INITIATE_CASTS),
    ("xǁBoxMOTAKKFOBBFilterǁinitiate", "z = np.asarray(measurement, )",
     OBB_INITIATE_CASTS),
    ("xǁBoxMOTAKKFOBBFilterǁmulti_update", "mean = np.asarray(mean, dtype=None)", STATES_F64),
    ("xǁBoxMOTAKKFOBBFilterǁmulti_update", "mean = np.asarray(mean, )", STATES_F64),
    ("xǁAKKFBotSortǁ_boxes", "t_xywh = np.asarray([t._current_aabb_xywh() for t in tracks], dtype=None).reshape(-1, "
     "4)", STATES_F64),
    ("xǁAKKFBotSortǁ_boxes", "t_xywh = np.asarray([t._current_aabb_xywh() for t in tracks], ).reshape(-1, 4)",
     STATES_F64),
    ("xǁAKKFBotSortǁ_boxes", "t_xywh = np.asarray([t._current_aabb_xywh() for t in tracks], dtype=np.float64)"
     ".reshape(-2, 4)", NEG_DIM),
    ("xǁAKKFBotSortǁ_boxes", "return t_xywh, np.asarray([d._current_aabb_xywh() for d in dets], dtype=np.float64)"
     ".reshape(-2, 4)", NEG_DIM),
    ("xǁAKKFBotSortǁ_first_association", "None, self._first_association_cost, self.match_thresh, strack_pool, "
     "detections)", LABEL),
    ("xǁAKKFBotSortǁ_second_association", "None, self.association_distance, self.second_match_thresh, remaining, "
     "detections_second)", LABEL),
    ("xǁAKKFBotSortǁ_handle_unconfirmed_tracks", "None, self._unconfirmed_association_cost, "
     "self.unconfirmed_match_thresh, unconfirmed,", LABEL),
    ("xǁAKKFBotSortǁ_handle_unconfirmed_tracks", "self._apply_matches(matches, unconfirmed, detections, "
     "activated_stracks, None)", "unconfirmed tracks are in the Tracked state, so nothing is appended to refind"),
    ("xǁAKKFBotSortǁ_second_association", "self._apply_matches(matches, remaining, detections_second, "
     "activated_stracks, None)", LOW_STAGE_TRACKED),
    ("xǁAKKFBotSortǁ_merge_pools", "if len(a) / len(b) <= 4096:", SPEED),
    ("xǁAKKFBotSortǁ_merge_pools", "if len(a) * len(b) < 4096:", SPEED),
    ("xǁAKKFBotSortǁ_merge_pools", "if len(a) * len(b) <= 4097:", SPEED),
    ("xǁAKKFBotSortǁ_merge_pools", "self.active_tracks, self.lost_stracks = drop_duplicates(tracked, lost_pool, rows, "
     "cols, cost <= dup_thresh,", TIE),
    # issue 29, the BoxMOT side's batches and lazily built detections
    (_FORMAT, "return self.format_output_rows(rows, )", "format_output_rows' default dtype is float32, the one passed"),
    ("xǁAKKFBotSortǁ_output_tracks", "tracks, coasted = select_output_tracks(self.active_tracks if (shown) or True "
     "else [], self.lost_stracks,", "shown=False comes with TFPS on, where select_output_tracks shows activated "
     "tracks only, so no birth row follows either way"),
    ("xǁAKKFBotSortǁ_apply_matches", "index = np.asarray(matches, dtype=None).reshape(-1, 2)", MATCHES_INT),
    ("xǁAKKFBotSortǁ_apply_matches", "index = np.asarray(matches, ).reshape(-1, 2)", MATCHES_INT),
    ("xǁAKKFBotSortǁ_apply_matches", "index = np.asarray(matches, dtype=np.intp).reshape(-2, 2)", NEG_DIM),
    ("xǁAKKFBotSortǁ_apply_matches", "return self._apply_plain_matches(matched, values, z, activated_stracks, None, "
     "states)", UNCONFIRMED_ONLY),
    ("xǁAKKFBotSortǁ_apply_matches", "return self._apply_plain_matches(matched, values, z, activated_stracks, "
     "refind_stracks, None)", UNCONFIRMED_ONLY),
    ("xǁAKKFBotSortǁ_apply_matches", "return self._apply_plain_matches(matched, values, z, refind_stracks, states)",
     UNCONFIRMED_ONLY),
    ("xǁAKKFBotSortǁ_apply_matches", "return self._apply_plain_matches(matched, values, z, activated_stracks, states)",
     UNCONFIRMED_ONLY),
    ("xǁAKKFBotSortǁ_apply_matches", "return self._apply_plain_matches(matched, values, z, activated_stracks, "
     "refind_stracks, )", UNCONFIRMED_ONLY),
    ("xǁAKKFBotSortǁ_apply_plain_matches", "for track, conf, cls, ind, m, c, box in zip(tracks, *values, mean, cov, "
     "history, strict=None):", SAME_LENGTH),
    ("xǁAKKFBotSortǁ_apply_plain_matches", "for track, conf, cls, ind, m, c, box in zip(tracks, *values, mean, cov, "
     "history, ):", SAME_LENGTH),
    ("xǁAKKFBotSortǁ_apply_plain_matches", "for track, conf, cls, ind, m, c, box in zip(tracks, *values, mean, cov, "
     "history, strict=False):", SAME_LENGTH),
    ("xǁAKKFBotSortǁ_apply_plain_matches", "if len(hist) == 1 and hist[0][1] == cls:",
     "the other branch is BoxMOT's update_cls, which gives the same histogram and class"),
    ("xǁAKKFBotSortǁ_boxes", "return t_xywh, dets.xywh.astype(None)", "NumPy reads dtype None as float64"),
    ("xǁAKKFBotSortǁassociation_distance", "if not len(atracks) and not len(btracks):", ONE_SIDE_EMPTY),
    ("xǁAKKFBotSortǁ_merge_pools", "if not self._plain_boxes(tracked) and not self._plain_boxes(lost_pool):", SPEED),
    ("xǁAKKFBotSortǁ_merge_pools", "if self._plain_boxes(tracked) or not self._plain_boxes(lost_pool):", SPEED),
    ("xǁAKKFBotSortǁ_merge_pools", "if not self._plain_boxes(tracked) or self._plain_boxes(lost_pool):", SPEED),
    # integrations/ultralytics_trackers.py
    ("x__centre_boxes", "xywh = np.array(tlwh, dtype=np.float64).reshape(-2, 4)", NEG_DIM),
    ("xǁPipelineHooksǁ_track_boxes", "return np.asarray([t.mean for t in tracks], dtype=None).reshape(-1, 8)[:, "
     ":4].copy()", STATES_F64),
    ("xǁPipelineHooksǁ_track_boxes", "return np.asarray([t.mean for t in tracks], ).reshape(-1, 8)[:, :4].copy()",
     STATES_F64),
    ("xǁPipelineHooksǁ_track_boxes", "return np.asarray([t.mean for t in tracks], dtype=np.float64).reshape(-2, 8)"
     "[:, :4].copy()", NEG_DIM),
    ("xǁPipelineHooksǁ_track_boxes", "return np.asarray([t.xywh for t in tracks], dtype=None).reshape(-1, 4)",
     XYWH_F64),
    ("xǁPipelineHooksǁ_track_boxes", "return np.asarray([t.xywh for t in tracks], ).reshape(-1, 4)",
     XYWH_F64),
    ("xǁPipelineHooksǁ_track_boxes", "return np.asarray([t.xywh for t in tracks], dtype=np.float64).reshape(-2, 4)",
     NEG_DIM),
    ("xǁPipelineHooksǁ_cost", "if not tracks and not detections:",
     ONE_SIDE_EMPTY),
    ("xǁAKKFǁupdate", "u_track, u_detection = self._post_first_association(None, detections, u_track, u_detection, "
     "activated, refind)", NO_OP_HOOK),
    ("xǁAKKFǁupdate", "u_track, u_detection = self._post_first_association(pool, None, u_track, u_detection, "
     "activated, refind)", NO_OP_HOOK),
    ("xǁAKKFǁupdate", "u_track, u_detection = self._post_first_association(pool, detections, u_track, u_detection, "
     "None, refind)", NO_OP_HOOK),
    ("xǁAKKFǁupdate", "u_track, u_detection = self._post_first_association(pool, detections, u_track, u_detection, "
     "activated, None)", NO_OP_HOOK),
    ("xǁAKKFǁupdate", "self._second_association(pool, u_track, detections_second, activated, None, lost)",
     LOW_STAGE_TRACKED),
    ("xǁAKKFǁupdate", "self._init_new_tracks(u_detection, detections, activated, None)",
     REFIND_UNREAD),
    ("xǁAKKFǁupdate", "self._init_new_tracks(u_detection, detections, activated, )",
     REFIND_UNREAD),
    ("xǁAKKFǁ_merge_pools", "pool, lost_pool = remove_duplicate_stracks(pool, lost_pool, )",
     "Ultralytics' default dup_thresh is 0.15, the value passed"),
    ("xǁAKKFǁ_apply_matches", "batch = None", SPEED),
    ("xǁAKKFǁ_apply_matches", "batch = self._predicted_batch(None)", SPEED),
    ("xǁAKKFǁ_apply_matches", "if len(matches) <= 2:", SPEED),
    ("xǁAKKFǁ_apply_matches", "if len(matches) < 3:", SPEED),
    ("xǁAKKFǁ_apply_matches", "rows, cols = (np.asarray(matches, dtype=None).reshape(-1, 2)[:, k] for k in (0, 1))",
     MATCHES_INT),
    ("xǁAKKFǁ_apply_matches", "rows, cols = (np.asarray(matches, ).reshape(-1, 2)[:, k] for k in (0, 1))",
     MATCHES_INT),
    ("xǁAKKFǁ_apply_matches", "rows, cols = (np.asarray(matches, dtype=np.intp).reshape(-2, 2)[:, k] for k in (0, "
     "1))", NEG_DIM),
    ("xǁAKKFǁ_plain_detections", 'return not getattr(self.args, "with_reid", None) and type(dets[0]) is AKKFTrack '
     'and dets[0].angle is None', HAS_KEY),
    ("xǁAKKFǁ_plain_detections", 'return not getattr(self.args, "with_reid", ) and type(dets[0]) is AKKFTrack and '
     'dets[0].angle is None', HAS_KEY),
    ("xǁAKKFǁ_plain_detections", 'return not getattr(self.args, "with_reid", True) and type(dets[0]) is AKKFTrack '
     'and dets[0].angle is None', HAS_KEY),
    ("xǁAKKFǁ_apply_plain_matches", "for track, score, cls, idx, m, c in zip(tracks, *values, mean, cov, "
     "strict=None):", SAME_LENGTH),
    ("xǁAKKFǁ_apply_plain_matches", "for track, score, cls, idx, m, c in zip(tracks, *values, mean, cov, ):",
     SAME_LENGTH),
    ("xǁAKKFǁ_apply_plain_matches", "for track, score, cls, idx, m, c in zip(tracks, *values, mean, cov, "
     "strict=False):", SAME_LENGTH),
    *(("xǁAKKFǁ_apply_matches", f"if isinstance(detections, BuiltDetections) and not getattr({args}):",
       REID_NO_FEATURE) for args in ('None, "with_reid", False', 'self.args, "with_reid", None',
                                     'self.args, "with_reid", ', 'self.args, "XXwith_reidXX", False',
                                     'self.args, "WITH_REID", False', 'self.args, "with_reid", True')),
    ("xǁAKKFǁ_merge_pools", "if len(self.removed_stracks) >= removed_buffer:",
     "trimming a list of exactly removed_buffer entries to its last removed_buffer entries changes nothing"),
    ("xǁPipelineHooksǁ_format_output", "return np.asarray(rows, dtype=np.float32).reshape(-2, 8 if not rows else "
     "len(rows[0]))", NEG_DIM),
    ("xǁPipelineHooksǁ_second_association", "self._apply_matches(matches, remaining, detections_second, activated, "
     "None)", LOW_STAGE_TRACKED),
    ("xǁPipelineHooksǁ_second_association", "return super()._second_association(strack_pool, u_track, "
     "detections_second, activated, None, lost)",
     LOW_STAGE_TRACKED),
    ("xǁPipelineHooksǁ__init__", "self._oriented = None", "None is as false as False, and _split_detections sets "
     "the flag every frame before it is read"),
    ("xǁPipelineHooksǁ_first_association", "gated = gating_applies(n, m, c.gating_min_pairs, None, c.match_thresh,",
     "with plain IoU configured the sparse stage scores the same IoU (score fused as the stock stage does) on the "
     "pairs that can match, and finds the stock stage's matches: only the speed changes"),
    ("xǁPipelineHooksǁ_first_association", 'getattr(self.args, "with_reid", None))', FALSY_NONE),
    ("xǁPipelineHooksǁ_first_association", 'getattr(self.args, "with_reid", True))',
     "BoT-SORT's args carry with_reid; ByteTrack has no ReID key, and there the default only decides whether the "
     "sparse stage runs, which finds the same matches as the stock one"),
    ("xǁPipelineHooksǁ_format_output", "tracks = None", "without the track list the per-track rows are built, the "
     "same values as the vectorised ones: only the speed changes"),
    ("xǁPipelineHooksǁget_dists", "far = dists >= (1 - self.proximity_thresh)", TIE),
    ("xǁPipelineHooksǁget_dists", "emb[emb >= (1 - self.appearance_thresh)] = 1.0", TIE),
    ("xǁPipelineHooksǁget_dists", 'if getattr(self.args, "with_reid", False) or getattr(self, "encoder", None) is not '
     'None:', "BoT-SORT builds an encoder only with with_reid on; ByteTrack has none"),
    ("xǁPipelineHooksǁget_dists", 'if getattr(self.args, "with_reid", None) and getattr(self, "encoder", None) is not '
     'None:', FALSY_NONE),
    ("xǁPipelineHooksǁget_dists", 'if getattr(self.args, "with_reid", True) and getattr(self, "encoder", None) is not '
     'None:', "the default only applies to ByteTrack, which has no encoder"),
    ("xǁPipelineHooksǁget_dists", 'if getattr(self.args, "with_reid", False) and getattr(self, "encoder", ) is not '
     'None:', "reached only with with_reid on, i.e. on BoT-SORT, which always has an encoder attribute"),
    ("xǁPipelineHooksǁget_dists", "emb[emb > (1 - self.appearance_thresh)] = 2.0",
     "the fused cost is at most 1, so min(cost, 1) == min(cost, 2)"),
    ("xǁPipelineHooksǁget_dists", "emb[far] = 2.0", "the fused cost is at most 1, so min(cost, 1) == min(cost, 2)"),
    # issue 29: the bulk steps of both adapters
    ("x__corners", "return np.ascontiguousarray(np.concatenate([top_left, top_left + xywh[:, 2:]], axis=1), "
     "dtype=None)", F32_IOU),
    ("x__corners", "return np.ascontiguousarray(np.concatenate([top_left, top_left + xywh[:, 2:]], axis=1), )",
     F32_IOU),
    ("xǁAKKFǁ_merge_pools", "if len(a) / len(b) <= 4096:", SPEED),
    ("xǁAKKFǁ_merge_pools", "if len(a) * len(b) < 4096:", SPEED),
    ("xǁAKKFǁ_merge_pools", "if len(a) * len(b) <= 4097:", SPEED),
    ("xǁAKKFǁ_merge_pools", "rows, cols = np.nonzero((1 - bbox_ioa(_corners(a), _corners(b), iou=True)) <= "
     "dup_thresh)", TIE),
    ("xǁAKKFǁ_merge_pools", "duplicate = (1 - bbox_ioa(_corners(a[r]), _corners(b[c]), iou=True)[ri, ci]) <= "
     "dup_thresh", TIE),
    # this session's hot paths (issue 29)
    ("xǁAKKFKalmanFilterǁmulti_update", "rho = self.noise_scale(mean, measurement) if (self.dmne) or True else None",
     ONE_RHO),
    ("xǁAKKFKalmanFilterǁmulti_update", "mean = np.asarray(mean, dtype=None)", PROMOTED),
    ("xǁAKKFKalmanFilterǁmulti_update", "mean = np.asarray(mean, )", PROMOTED),
    ("xǁAKKFǁ_detection_template", "template = self._template = vars(AKKFTrack(bboxes[0], None, cls[0])).copy()",
     TEMPLATE),
    ("xǁAKKFǁ_detection_template", "template = self._template = vars(AKKFTrack(bboxes[0], conf[0], None)).copy()",
     TEMPLATE),
    ("xǁAKKFǁ_frame_detections", "for track, i in zip(tracks, np.flatnonzero(mask).tolist(), strict=None):",
     SAME_LENGTH),
    ("xǁAKKFǁ_frame_detections", "for track, i in zip(tracks, np.flatnonzero(mask).tolist(), ):", SAME_LENGTH),
    ("xǁAKKFǁ_frame_detections", "for track, i in zip(tracks, np.flatnonzero(mask).tolist(), strict=False):",
     SAME_LENGTH),
    ("xǁAKKFǁ_frame_detections", "self._oriented = None", FALSY_NONE),
    ("xǁPipelineHooksǁ_format_output", "size = mean[len(shown):, 2:5]", FOUR_COLS),
    ("xǁPipelineHooksǁ_format_output", "coasted = [t for t, keep in zip(coasted, box.tolist(), strict=None) if keep]",
     SAME_LENGTH),
    ("xǁPipelineHooksǁ_format_output", "coasted = [t for t, keep in zip(coasted, box.tolist(), ) if keep]",
     SAME_LENGTH),
    ("xǁPipelineHooksǁ_format_output", "coasted = [t for t, keep in zip(coasted, box.tolist(), strict=False) if keep]",
     SAME_LENGTH),
    ("xǁAKKFBotSortǁ_track_detections", "return super()._track_detections(dets, img, embs, None)", NO_MASKS),
    ("xǁAKKFBotSortǁ_track_detections", "return super()._track_detections(dets, img, embs, )", NO_MASKS),
    ("xǁAKKFBotSortǁ_track_detections", "_, u_track, u_detection = self._first_association(dets, None, "
     "active_tracks, unconfirmed, img,", UNUSED_ARG),
    ("xǁAKKFBotSortǁ_track_detections", "_, u_track, u_detection = self._first_association(dets, dets_first, "
     "None, unconfirmed, img,", UNUSED_ARG),
    ("xǁAKKFBotSortǁ_track_detections", "self._second_association(dets_second, activated, lost, None, u_track, "
     "strack_pool)", LOW_STAGE_TRACKED),
    ("xǁAKKFBotSortǁ_update_arrays", "if len(class_ids) and (class_ids != class_ids[0]).all():", SPEED),
    ("xǁAKKFBotSortǁ_update_arrays", "if len(rows) and (rows[:, 6] != rows[0, 6]).all():", SPEED),
    ("xǁAKKFBotSortǁ_update_arrays", "if len(rows) and (rows[:, 6] == rows[0, 7]).all():",
     "the shortcut is taken only when every class code is one value, and then decodes row 0's: the same rows"),
]


def mutmut(*args: str, capture: bool = True) -> subprocess.CompletedProcess:
    """Run the mutmut CLI of this interpreter's environment in the repository root.

    With ``capture=False`` the output is shown as it comes and also returned (``stdout``, with stderr merged).
    """
    exe = shutil.which("mutmut", path=str(Path(sys.executable).parent)) or shutil.which("mutmut")
    if exe is None:
        sys.exit("mutmut is not installed: pip install -e \".[dev]\"")
    env = dict(os.environ, YOLO_OFFLINE="1")
    if capture:
        return subprocess.run([exe, *args], cwd=REPO, env=env, text=True, capture_output=True, check=False)
    with subprocess.Popen([exe, *args], cwd=REPO, env=env, text=True, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT) as proc:
        out = []
        for chunk in iter(lambda: proc.stdout.read(256), ""):
            sys.stdout.write(chunk)
            sys.stdout.flush()
            out.append(chunk)
    return subprocess.CompletedProcess(proc.args, proc.returncode, "".join(out), "")


def git(*args: str) -> str:
    """Stdout of a git command in the repository root; exits with git's message on failure."""
    run = subprocess.run(["git", *args], cwd=REPO, text=True, capture_output=True, check=False)
    if run.returncode != 0:
        sys.exit(f"git {' '.join(args)} failed: {run.stderr.strip()}")
    return run.stdout


def mutmut_config() -> dict:
    """``[tool.mutmut]`` of the repository's ``pyproject.toml``."""
    try:
        import tomllib
    except ModuleNotFoundError:  # Python 3.10: mutmut depends on toml there
        import toml as tomllib
    text = (REPO / "pyproject.toml").read_text()
    return tomllib.loads(text).get("tool", {}).get("mutmut", {})


def mutated_files() -> list[str]:
    """The files mutmut mutates (``only_mutate``; every ``.py`` under ``source_paths`` when it is not set)."""
    cfg = mutmut_config()
    if cfg.get("only_mutate"):
        return [p for p in cfg["only_mutate"] if (REPO / p).is_file()]
    return sorted(str(p.relative_to(REPO)) for src in cfg.get("source_paths", []) for p in (REPO / src).rglob("*.py"))


def function_spans(source: str) -> list[tuple[int, int, str]]:
    """``(first line, last line, mutmut name)`` of each module-level function and class method of a module.

    Names are mutmut's: ``x_name`` for a function, ``xǁClassǁname`` for a method (nested functions belong to the
    function that holds them, as mutmut mutates them there). Decorator lines count as the function's.
    """
    spans = []

    def add(node: ast.AST, name: str) -> None:
        first = min([node.lineno, *(d.lineno for d in node.decorator_list)])
        spans.append((first, node.end_lineno, name))

    for node in ast.parse(source).body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            add(node, f"x_{node.name}")
        elif isinstance(node, ast.ClassDef):
            for item in node.body:
                if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    add(item, f"xǁ{node.name}ǁ{item.name}")
    return spans


HUNK = re.compile(r"^@@ -\d+(?:,\d+)? \+(\d+)(?:,(\d+))? @@", re.MULTILINE)


def changed_lines(diff: str, source: str | None = None) -> set[int]:
    """Line numbers of the new file that a unified ``-U0`` diff adds or changes, and those beside a deletion.

    With the new file's ``source``, added or changed lines that hold no code (:func:`code_lines`: docstrings,
    comments, blank lines) are left out, since mutmut makes the same mutants without them; the lines beside a
    deletion always count (what was deleted may have been code).
    """
    lines: set[int] = set()
    code = None if source is None else code_lines(source)
    for m in HUNK.finditer(diff):
        start, count = int(m.group(1)), int(m.group(2) if m.group(2) is not None else 1)
        if not count:
            lines.update((start, start + 1))
        else:
            lines.update(n for n in range(start, start + count) if code is None or n in code)
    return lines


def code_lines(source: str) -> set[int]:
    """The lines of ``source`` that hold code: those of any token but comments, line breaks and docstrings.

    A line that holds a docstring and code (a one-line docstring, then ``; x = 1``) counts: only the docstring's own
    tokens are left out, found by their position in the docstring's span.
    """
    docstrings = []
    for node in ast.walk(ast.parse(source)):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            doc = body[0].value
            docstrings.append(((doc.lineno, doc.col_offset), (doc.end_lineno, doc.end_col_offset)))
    prose = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT, tokenize.ENCODING,
             tokenize.ENDMARKER}
    lines: set[int] = set()
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type in prose or (tok.type == tokenize.STRING
                                 and any(first <= tok.start and tok.end <= last for first, last in docstrings)):
            continue
        lines.update(range(tok.start[0], tok.end[0] + 1))
    return lines


def resolve_base(base: str) -> str:
    """The commit ``base`` names; ``last-full`` is the one ``tools/mutation_base.txt`` records.

    A recorded commit that is not in this history (the full run's branch was rebased or squashed) falls back to the
    last commit that changed the file, whose tree is the full run's but for that file and the README.
    """
    if base != "last-full":
        run = subprocess.run(["git", "rev-parse", "--verify", "--quiet", f"{base}^{{commit}}"], cwd=REPO, text=True,
                             capture_output=True, check=False)
        return run.stdout.strip()
    if not BASE_FILE.is_file():
        sys.exit(f"{BASE_FILE.relative_to(REPO)} is missing: run the full run (python tools/mutation.py) first")
    recorded = BASE_FILE.read_text().split()[0]
    found = resolve_base(recorded)
    if not found:
        found = git("log", "-1", "--format=%H", "--", str(BASE_FILE.relative_to(REPO))).strip()
        print(f"recorded full-run commit {recorded[:10]} is not in this history; using {found[:10]}, the last "
              f"commit that changed {BASE_FILE.relative_to(REPO)}")
    return found


def changed_functions(base: str) -> list[str]:
    """The mutmut names (``akkf_plugin.association.x_f``) of the mutated functions changed since ``base``."""
    names = []
    for path in mutated_files():
        source = (REPO / path).read_text()
        lines = changed_lines(git("diff", "-U0", "--no-color", base, "--", path), source)
        if not lines:
            continue
        module = path.removesuffix(".py").replace("/", ".").removesuffix(".__init__")
        spans = function_spans(source)
        names += [f"{module}.{name}" for first, last, name in spans if any(first <= n <= last for n in lines)]
    return names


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
    """The first added line of the mutant's diff (what the mutant changed the code to), without its comment."""
    diff = mutmut("show", name).stdout
    added = [ln[1:].strip() for ln in diff.splitlines() if ln.startswith("+") and not ln.startswith("+++")]
    return code_of(added[0]) if added else ""


def code_of(line: str) -> str:
    """A line without its trailing ``  # comment``."""
    return re.sub(r"\s+#.*$", "", line.strip())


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
            if function_of(name).endswith(func) and line == code_of(mline):
                equivalent[name] = reason
                used.add(i)
                break
    return equivalent, used


README = REPO / "docs" / "testing.md"  # the page holding the score table (docs/testing.md, linked from the README)
BASE_FILE = REPO / "tools" / "mutation_base.txt"  # commit of the last clean full run: the quick mode's last-full
BEGIN, END = "<!-- mutation -->", "<!-- /mutation -->"


def write_readme(table: str) -> None:
    """Put the score table between the README's mutation markers."""
    text = README.read_text()
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        README.write_text(head + BEGIN + "\n" + table + "\n" + END + rest.split(END, 1)[1])


def score_table(status: dict[str, str], equivalent: dict[str, str]) -> tuple[list[str], float]:
    """The markdown table of the counts per module and in all, and the score in all."""
    per_module: dict[str, Counter] = defaultdict(Counter)
    for name, s in status.items():
        per_module[module_of(name)]["equivalent" if name in equivalent else s] += 1
    table = ["| module | mutants | killed | equivalent | survived | no tests | not checked | score |",
             "|---|---:|---:|---:|---:|---:|---:|---:|"]
    total = Counter()
    for module in sorted(per_module):
        c = per_module[module]
        total.update(c)
        table.append(_row(module, c))
    table.append(_row("all", total))
    return table, _score(total)


def report(target: float, show: bool, readme: bool = False, functions: list[str] | None = None) -> int:
    """Print the score per module and in all, the survivors and stale equivalents; return the exit status.

    ``functions``: only the mutants of these functions (mutmut names, the quick mode), stale entries not reported.
    Exit status 1 when the score is below ``target`` or a survivor / "no tests" mutant is not listed equivalent.
    """
    status = results()
    if functions is not None:
        status = {n: s for n, s in status.items() if function_of(n) in set(functions)}
    if not status:
        print("no mutmut results: run `python tools/mutation.py` first")
        return 1
    detected = {"killed", "timeout"}
    unchecked = [n for n, s in status.items() if s == "not checked"]
    survivors = [n for n, s in status.items() if s not in detected and s != "not checked"]
    equivalent, used = match_equivalents(survivors)
    table, score = score_table(status, equivalent)
    summary = f"mutation score {100 * score:.1f}% = killed / (all - equivalent); target {100 * target:.0f}%"
    print("\n".join(table) + "\n\n" + summary)
    left = [n for n in survivors if n not in equivalent]
    if unchecked:
        checked = Counter(s for n, s in status.items() if s != "not checked" and n not in equivalent)
        print(f"\npartial run: {len(unchecked)} of {len(status)} mutants not checked yet (counted as not killed); "
              f"of the {len(status) - len(unchecked)} checked, {100 * _score(checked):.1f}% of the non-equivalent ones "
              "are killed; `python tools/mutation.py` goes on where the last run stopped")
    if readme and unchecked:
        print("README not written: the run is not complete")
    elif readme:
        record_full_run(table, summary, clean=not left and score >= target)
    print_lists(status, left, equivalent, used if functions is None and not unchecked else None, show)
    if left:
        print(f"\nFAIL: {len(left)} mutants survive or have no test and are not listed equivalent: add tests that "
              "kill them (or an EQUIVALENT entry with its reason, for a mutant that computes the same)")
    return 0 if score >= target and not left and not unchecked else 1


def print_lists(status: dict[str, str], left: list[str], equivalent: dict[str, str], used: set[int] | None,
                show: bool) -> None:
    """Print the survivors not listed, the equivalent ones with their reasons and (``used`` given) stale entries."""
    if left:
        print(f"\n{len(left)} surviving mutants (`mutmut show NAME` for the diff):")
        for name in left:
            print(f"  {name} [{status[name]}]" + (f": {mutated_line(name)}" if show else ""))
    if equivalent:
        print(f"\n{len(equivalent)} equivalent mutants:")
        for name, reason in equivalent.items():
            print(f"  {name}: {reason}")
    if used is not None:
        stale = [EQUIVALENT[i] for i in range(len(EQUIVALENT)) if i not in used]
        for func, line, _ in stale:
            print(f"stale EQUIVALENT entry (no such survivor now): {func}: {line}")


def record_full_run(table: list[str], summary: str, clean: bool) -> None:
    """Write the README table with the commit and date; record the commit as the quick mode's base when ``clean``."""
    head = git("rev-parse", "HEAD").strip()
    dirty = " (with uncommitted changes)" if git("status", "--porcelain", "--", *mutated_files()).strip() else ""
    when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    write_readme(f"`python tools/mutation.py` at commit {head[:10]}{dirty}, {when}, mutmut {_mutmut_version()}:"
                 "\n\n" + "\n".join(table) + "\n\n" + summary + ".")
    if clean and not dirty:
        BASE_FILE.write_text(f"{head}\n{when}\nmutmut {_mutmut_version()}\n")
        print(f"\nrecorded {head[:10]} in {BASE_FILE.relative_to(REPO)} (base of --changed last-full)")


def _mutmut_version() -> str:
    from importlib.metadata import version

    return version("mutmut")


def _score(c: Counter) -> float:
    all_ = sum(c.values())
    return (c["killed"] + c["timeout"]) / max(1, all_ - c["equivalent"])


def _row(module: str, c: Counter) -> str:
    all_ = sum(c.values())
    return (f"| {module} | {all_} | {c['killed'] + c['timeout']} | {c['equivalent']} | {c['survived']} | "
            f"{c['no tests']} | {c['not checked']} | {100 * _score(c):.1f}% |")


def quick(base: str, workers: int, target: float, show: bool) -> int:
    """The quick mode: mutate and test only the functions changed since ``base``; returns the exit status."""
    commit = resolve_base(base)
    if not commit:
        sys.exit(f"--changed {base}: no such commit in this repository's history")
    functions = changed_functions(commit)
    if not functions:
        print(f"no mutated function changed since {commit[:10]}: nothing to test")
        return 0
    print(f"{len(functions)} functions changed since {commit[:10]}:\n  " + "\n  ".join(functions))
    run = mutmut("run", "--max-children", str(workers), *(f"{f}__mutmut_*" for f in functions), capture=False)
    if run.returncode != 0:
        if "nothing matches" in run.stdout:
            print("the changed functions have no mutants: nothing to test")
            return 0
        print(f"mutmut run failed with exit status {run.returncode}", file=sys.stderr)
        return run.returncode or 1
    return report(target, show, functions=functions)


def main() -> int:
    """Run mutmut (unless ``--report``) and print the report; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--report", action="store_true", help="only report the last run")
    ap.add_argument("--changed", metavar="BASE", help="only the functions changed since git revision BASE "
                    "(or last-full: the commit of the last clean full run)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 2, help="parallel mutants (default: cores)")
    ap.add_argument("--target", type=float, default=0.95, help="required score (default: %(default)s)")
    ap.add_argument("--lines", action="store_true", help="print each survivor's mutated line")
    ap.add_argument("--fresh", action="store_true", help="delete mutmut's cache (mutants/) first")
    ap.add_argument("--no-readme", action="store_true", help="do not write the score table into README.md")
    args = ap.parse_args()
    if args.fresh:
        shutil.rmtree(REPO / "mutants", ignore_errors=True)
    if args.changed:
        return quick(args.changed, args.workers, args.target, args.lines)
    if not args.report:
        run = mutmut("run", "--max-children", str(args.workers), capture=False)
        if run.returncode not in (0, 1):
            print(f"mutmut run failed with exit status {run.returncode}", file=sys.stderr)
            return run.returncode
    return report(args.target, args.lines, readme=not args.no_readme and not args.report)


if __name__ == "__main__":
    sys.exit(main())

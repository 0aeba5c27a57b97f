# AKKF for BoxMOT 25: BoxMOT's BoT-SORT + the AKKF filter (AAMD, PAVB, DMNE) + TFPS + predictive coasting.
# BoxMOT's combined schema: every key has a runtime `default` and a `boxmot tune` search `range` or `options`;
# `activates` children are only searched while their parent is true. The AKKF keys' defaults equal
# akkf_plugin.config.FilterParams / ByteTrackHooksConfig (tests/test_boxmot_config.py keeps them in sync).
# Shared BoT-SORT keys default to the Ultralytics akkf.yaml values; see docs/boxmot.md for the mapping.

track_high_thresh:
  type: uniform
  default: 0.25
  range: [0.2, 0.7]

track_low_thresh:
  type: uniform
  default: 0.1
  range: [0.05, 0.2]

new_track_thresh:
  type: uniform
  default: 0.25
  range: [0.1, 0.8]

track_buffer:
  type: randint
  default: 30
  range: [10, 81]

match_thresh:
  type: uniform
  default: 0.8
  range: [0.1, 0.9]

asso_func:  # not searched: match_metric / iou_buffer below are AKKF's association search space (they need iou)
  type: choice
  default: iou
  options: [iou]

# Tiny-target association costs (akkf_plugin.association; beyond the paper), as in the Ultralytics akkf.yaml
match_metric:  # iou, or min(1 - BIoU, gate cost) with a centre-distance or Mahalanobis gate
  type: choice
  default: iou
  options: [iou, centre, maha]

iou_buffer:  # buffered IoU: boxes grown by b*w, b*h per side (0: plain IoU)
  type: uniform
  default: 0.5469
  range: [0.0, 0.6]

iou_buffer_lost:  # buffer for lost tracks (recovery)
  type: uniform
  default: 1.8438
  range: [0.0, 2.0]

gate_thresh:  # gate scale: box sizes (centre) or chi^2 (maha)
  type: loguniform
  default: 8.3785
  range: [0.5, 16.0]

gating_min_pairs:  # score only nearby pairs (grid) when tracks x detections >= this (issue 11); not searched
  type: choice
  default: 20000
  options: [20000]

lost_cascade:  # match lost tracks only to the detections tracked ones left (issue 10)
  type: choice
  default: False
  options: [False, True]

lost_buffer_reach:  # bound on the lost buffer: share of the way to the nearest track (0: off; issue 10)
  type: uniform
  default: 1.9698
  range: [0.0, 3.0]

use_cmc:
  type: choice
  default: True
  options: [False, True]
  activates:
    cmc_method:
      type: choice
      default: sof
      options: [sof, ecc]

frame_rate:
  type: choice
  default: 30
  options: [25, 30]

fuse_first_associate:  # Ultralytics' fuse_score (BoxMOT always fuses in the unconfirmed stage)
  type: choice
  default: True
  options: [False, True]

use_embeddings:  # Ultralytics' with_reid
  type: choice
  default: False
  options: [False, True]
  activates:
    proximity_thresh:
      type: uniform
      default: 0.5
      range: [0.25, 0.75]
    appearance_thresh:  # max embedding distance; 0.4 = Ultralytics' appearance_thresh 0.8 gate (docs/boxmot.md)
      type: uniform
      default: 0.4
      range: [0.1, 0.8]
    unconfirmed_emb_scale:
      type: uniform
      default: 2.0
      range: [1.0, 4.0]

second_match_thresh:  # fixed 0.5 in Ultralytics
  type: uniform
  default: 0.5
  range: [0.1, 0.9]

unconfirmed_match_thresh:  # fixed 0.7 in Ultralytics
  type: uniform
  default: 0.7
  range: [0.1, 0.9]

removed_stracks_buffer:
  type: randint
  default: 100
  range: [50, 501]

# AKKF filter (paper Sec. 3.1)
aamd:  # area-adaptive motion damping: F[4,4] = F[5,5] = 1 - alpha * A / (A + beta)
  type: choice
  default: True
  options: [False, True]
  activates:
    aamd_mode:  # always: the paper's AAMD; unobserved: damp only tracks missed in the previous frame
      type: choice
      default: unobserved
      options: [always, unobserved]
    alpha:  # log scale: alpha >= 0.1 clearly hurts on swarm scenes (docs/defaults.md)
      type: loguniform
      default: 0.1272
      range: [0.005, 0.3]
    beta:
      type: loguniform
      default: 15.5813
      range: [10.0, 1000.0]

pavb:  # perspective-aware velocity braking: F[6,6] = 1 - gamma / max(w, eps), F[7,7] with h
  type: choice
  default: True
  options: [False, True]
  activates:
    gamma:
      type: uniform
      default: 1.3691
      range: [0.0, 2.0]
    eps:
      type: loguniform
      default: 0.3495
      range: [0.25, 4.0]

dmne:  # dynamic measurement noise: R <- rho R, rho = 1 + kappa * (|a_m - a_p| / a_p)^2, a = w / h
  type: choice
  default: False
  options: [False, True]
  activates:
    kappa:
      type: uniform
      default: 7.7482
      range: [0.0, 8.0]

size_noise:  # measurement noise of w and h: std as a share of the box size (BoT-SORT: 0.05 = 1/20)
  type: loguniform
  default: 0.48
  range: [0.03, 0.5]

# Pipeline hooks (paper Sec. 3.2)
tfps:  # transient false-positive suppression: output confirmed tracks only
  type: choice
  default: True
  options: [False, True]

coast_frames:  # tau_coast: frames a missed track is still output with its predicted box (det_ind = -1)
  type: randint
  default: 1
  range: [0, 6]

coast_min_hit_rate:  # coast only tracks associated in at least this share of their frames since birth (0: all; issue 10)
  type: uniform
  default: 0.5
  range: [0.0, 0.8]

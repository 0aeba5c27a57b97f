# Ablation (paper Table 3): BoT-SORT + TFPS + AAMD only, no coasting.
# akkf-plugin tracker config; every key is validated when the tracker is built (README).

tracker_type: akkf # Tracker backend registered in Ultralytics' TRACKER_MAP
track_high_thresh: 0.25 # First-association detection score threshold
track_low_thresh: 0.1 # Second (low-score) association threshold
new_track_thresh: 0.25 # Minimum score to start a new track
track_buffer: 30 # Frames a lost track is kept for re-identification
match_thresh: 0.8 # First-association cost threshold (1 - IoU, fused)
fuse_score: True # Fuse detection score into the IoU cost
tfps: True # Transient false-positive suppression: output confirmed tracks only
coast_frames: 0 # tau_coast: frames a missed track is still output, predicted
coast_min_hit_rate: 0.0 # Coast only tracks associated in at least this share of frames since birth (0: all)
match_metric: iou # Association cost: iou, centre or maha gate
iou_buffer: 0.0 # Buffered-IoU buffer b (box grown by b*w, b*h per side)
iou_buffer_lost: 0.0 # Buffered-IoU buffer for lost tracks (recovery)
gate_thresh: 1.0 # Gate scale: box sizes (centre), chi^2 (maha)
gating_min_pairs: 20000 # Score only nearby pairs (grid) when tracks x detections >= this (0: always)
lost_cascade: False # Match lost tracks only to detections the tracked ones left (cascade)
lost_buffer_reach: 0.0 # Lost buffer reaches at most this share of the way to the nearest track (0: off)
gmc_method: phase # Camera motion compensation (phase: a translation by phase correlation, targets masked, 0 on bare sky)
proximity_thresh: 0.5 # Min IoU for a ReID match to be considered
appearance_thresh: 0.8 # Min appearance similarity for a ReID match
with_reid: False # Use appearance features (detector features with model: auto)
model: auto # ReID model path, or 'auto' for the detector's own features
aamd: True # Area-adaptive motion damping: F[4,4]=F[5,5]=1-alpha*A/(A+beta)
aamd_mode: always # AAMD on every prediction, or lost only
pavb: False # Perspective-aware velocity braking: F[6,6]=1-gamma/max(w,eps), F[7,7] with h
dmne: False # Dynamic measurement noise: R <- rho*R, rho=1+kappa*(|a_m-a_p|/a_p)^2, a=w/h
alpha: 0.0162 # AAMD maximum damping strength
beta: 28.7279 # AAMD saturation area (px^2)
gamma: 1.043 # PAVB braking strength (px)
kappa: 5.5657 # DMNE sensitivity to aspect-ratio deviation
eps: 0.9887 # PAVB floor on w and h (px)
size_noise: 0.05 # Measurement noise std of w, h as a share of the size (BoT-SORT 0.05)

"""The sparse (grid-gated) first stage on a handful of tracks: ``gating_min_pairs`` lowered so it runs at test size."""

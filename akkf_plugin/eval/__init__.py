"""Evaluation toolkit: swarm scenes from real UAV trajectories, a tiny-target detector model, TrackEval metrics.

Modules: :mod:`.profiles` (scene / detector parameters), :mod:`.scenes` (scene generator), :mod:`.detector`
(detector model), :mod:`.metrics` (``score`` via TrackEval), :mod:`.evaluate` (running trackers on sequences),
:mod:`.trackers` (building Ultralytics and BoxMOT trackers by name), :mod:`.plots` (matplotlib figures).
Nothing is imported at package import time beyond this docstring.
"""

"""Evaluation of holoscene's outputs against references, shared by every stage that measures itself.

* :mod:`holoscene.evaluation.trajectory`: ATE and RPE of trajectories (TUM / KITTI files), stamp association
  and Umeyama alignment, equal to evo's ``evo_ape`` / ``evo_rpe``.

A leaf beside ``io``: it imports only ``holoscene.io``, so every layer and pipeline may use it.
"""
from .trajectory import (ALIGNMENTS, Trajectory, TrajectoryMetrics, align_trajectory, associate, ate,
                         evaluate_trajectory, read_trajectory, rpe, umeyama)

__all__ = ["ALIGNMENTS", "Trajectory", "TrajectoryMetrics", "align_trajectory", "associate", "ate",
           "evaluate_trajectory", "read_trajectory", "rpe", "umeyama"]

"""Trajectories from bags: the stamped poses of one ``PoseStamped``, ``PoseWithCovarianceStamped``,
``TransformStamped`` or ``Odometry`` topic (header stamps), as ``evo`` reads a bag topic, for
``holoscene eval trajectory BAG ...``."""
from __future__ import annotations

import os

import numpy as np

from .messages import POSE_TYPES, pose_of
from .reader import Bag, BagError, header_stamp

__all__ = ["read_bag_trajectory"]


def read_bag_trajectory(path: str | os.PathLike, topic: str | None = None, flag: str = "--topic"
                        ) -> tuple[np.ndarray, np.ndarray]:
    """(stamps (N,), poses (N, 4, 4)) of ``topic`` (default: the bag's only pose topic; ``flag`` is named in
    the error when there are several), sorted by stamp."""
    with Bag(path) as bag:
        topic = bag.select(POSE_TYPES, flag, topic, "the trajectory")
        msgtype = bag.topics[topic]
        stamps, poses = [], []
        for _, _, msg in bag.messages([topic]):
            try:
                poses.append(pose_of(msg, msgtype))
            except ValueError as exc:
                raise BagError(f"topic {topic}: pose #{len(poses) + 1}: {exc}") from None
            stamps.append(header_stamp(msg))
    if not stamps:
        raise BagError(f"{path}: topic {topic} has no messages")
    order = np.argsort(stamps, kind="stable")
    return np.asarray(stamps)[order], np.asarray(poses)[order]

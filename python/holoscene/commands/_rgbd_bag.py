"""RGB-D ROS bag input shared by the commands that read a TUM RGB-D sequence (tags, scenegraph, indoor, convert):
the topic flags, and the bag turned into a TUM folder once (a folder passes through)."""
from __future__ import annotations

import argparse
from pathlib import Path

_TOPICS = (("rgb_topic", "--rgb-topic", "colour Image/CompressedImage"),
           ("depth_topic", "--depth-topic", "depth Image"),
           ("camera_info_topic", "--camera-info-topic", "colour CameraInfo"),
           ("pose_topic", "--pose-topic", "camera pose"))


def add_topic_flags(parser: argparse.ArgumentParser) -> None:
    """``--rgb-topic``, ``--depth-topic``, ``--camera-info-topic``, ``--pose-topic`` (default: the only fit)."""
    for _, flag, what in _TOPICS:
        parser.add_argument(flag, default=None, metavar="TOPIC", help=f"bag: {what} topic (default: the only one)")


def topics(args: argparse.Namespace) -> dict[str, str | None]:
    """The topic flags as keyword arguments of the io.rosbag.rgbd readers."""
    return {name: getattr(args, name) for name, _, _ in _TOPICS}


def sequence_folder(args: argparse.Namespace, progress: bool = False) -> Path:
    """``args.sequence`` itself for a folder; for a bag, the TUM folder it is converted to once (BAG.tum beside
    it, reused while newer than the bag)."""
    from ..io.rosbag.rgbd import tum_folder

    return tum_folder(args.sequence, progress=progress, **topics(args))

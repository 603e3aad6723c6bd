"""ROS bag input shared by the commands: the topic flags (RGB-D for tags, scenegraph, indoor, convert; stereo +
laser for adas), and an RGB-D bag turned into a TUM folder once (a folder passes through)."""
from __future__ import annotations

import argparse
from pathlib import Path

_TOPICS = (("rgb_topic", "--rgb-topic", "colour Image/CompressedImage"),
           ("depth_topic", "--depth-topic", "depth Image"),
           ("camera_info_topic", "--camera-info-topic", "colour CameraInfo"),
           ("pose_topic", "--pose-topic", "camera pose"))
#: the topics of a stereo + laser bag (io.rosbag.street.StreetBag's keywords)
STREET_TOPICS = (("left_topic", "--left-topic", "left Image/CompressedImage"),
                 ("right_topic", "--right-topic", "right Image/CompressedImage"),
                 ("camera_info_topic", "--camera-info-topic", "right CameraInfo (focal and baseline from its P)"),
                 ("scan_topic", "--scan-topic", "LaserScan"),
                 ("odom_topic", "--odom-topic", "Odometry (laser ICP initial guess; optional)"))


def add_topic_flags(parser: argparse.ArgumentParser, table=_TOPICS) -> None:
    """The flags of ``table`` (default RGB-D: ``--rgb-topic``, ``--depth-topic``, ``--camera-info-topic``,
    ``--pose-topic``; default value: the only fit)."""
    for _, flag, what in table:
        parser.add_argument(flag, default=None, metavar="TOPIC", help=f"bag: {what} topic (default: the only one)")


def topics(args: argparse.Namespace, table=_TOPICS) -> dict[str, str | None]:
    """The topic flags of ``table`` as keyword arguments of the io.rosbag readers."""
    return {name: getattr(args, name) for name, _, _ in table}


def sequence_folder(args: argparse.Namespace, progress: bool = False) -> Path:
    """``args.sequence`` itself for a folder; for a bag, the TUM folder it is converted to once (BAG.tum beside
    it, reused while newer than the bag)."""
    from ..io.rosbag.rgbd import tum_folder

    return tum_folder(args.sequence, progress=progress, **topics(args))

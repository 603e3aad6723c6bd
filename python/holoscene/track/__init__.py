"""Level 1 tracking: image detections lifted to the world ground plane and tracked by a Kalman filter per object
(:class:`MultiObjectTracker`), moving cells of the laser grid (:mod:`holoscene.track.datmo`), track-level evidence
for the context model (:func:`track_support`) and the tracking metrics (:mod:`holoscene.track.metrics`)."""
from .config import LiftConfig, TrackerConfig
from .io import read_tracks, write_tracks
from .lift import CameraGeometry, LiftedDetections, lift_detections, read_camera_geometry
from .support import track_support
from .tracker import FrameTracks, MultiObjectTracker, Track

__all__ = ["TrackerConfig", "LiftConfig", "MultiObjectTracker", "Track", "FrameTracks", "CameraGeometry",
           "LiftedDetections", "lift_detections", "read_camera_geometry", "read_tracks", "write_tracks", "track_support"]

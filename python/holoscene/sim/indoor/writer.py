"""Files of an indoor sequence: the TUM RGB-D layout (:class:`holoscene.io.tum_rgbd.TumRgbdWriter`: ``rgb/``,
``depth/``, ``rgb.txt``, ``depth.txt``, ``groundtruth.txt``, ``intrinsics.json``) plus the simulator's ground
truth and simulated detections (listed in :mod:`holoscene.sim.indoor.generate`), all written atomically."""
from __future__ import annotations

import os

import cv2
import numpy as np

from ...detect.detection import write_detections
from ...io.atomic import atomic_write_bytes
from ...io.tum_rgbd import Intrinsics, TumRgbdWriter
from ...scenegraph import SceneGraph
from ..detector import DetectionResult
from ..sequence import prepare_output, write_json

__all__ = ["IndoorSequenceWriter"]

_SUBDIRS = ("detections", "gt/boxes2d", "gt/detections_eval", "gt/instances")


def _write_json(path, obj) -> None:
    write_json(path, obj, indent=1, sort_keys=False, newline=False)


class IndoorSequenceWriter(TumRgbdWriter):
    """TUM RGB-D writer that also writes the per-frame and per-sequence ground truth files."""

    def __init__(self, directory: str | os.PathLike, intrinsics: Intrinsics) -> None:
        super().__init__(prepare_output(directory, _SUBDIRS), intrinsics)

    def write_boxes2d(self, name: str, boxes2d: list[dict]) -> None:
        """``gt/boxes2d/<t>.json``."""
        _write_json(self.dir / "gt" / "boxes2d" / f"{name}.json", boxes2d)

    def write_detections(self, name: str, result: DetectionResult) -> None:
        """``detections/<t>.json`` (detector output) and ``gt/detections_eval/<t>.json`` (its evaluation)."""
        write_detections(self.dir / "detections" / f"{name}.json", result.detections)
        _write_json(self.dir / "gt" / "detections_eval" / f"{name}.json", result.evaluation())

    def write_instances(self, name: str, instances: np.ndarray) -> None:
        """``gt/instances/<t>.png`` (uint16)."""
        ok, buf = cv2.imencode(".png", instances)
        if not ok:
            raise OSError(f"could not encode the instance image of frame {name}")
        atomic_write_bytes(self.dir / "gt" / "instances" / f"{name}.png", buf.tobytes())

    def write_graph(self, graph: SceneGraph) -> None:
        """``gt_graph.json``."""
        graph.save(self.dir / "gt_graph.json")

    def write_frames(self, records: list[dict]) -> None:
        """``gt/frames.json``."""
        _write_json(self.dir / "gt" / "frames.json", records)

    def write_apriltags(self, records: list[dict]) -> None:
        """``gt/apriltags.json``."""
        _write_json(self.dir / "gt" / "apriltags.json", records)

    def write_tag_map(self, records: list[dict]) -> None:
        """``tag_map.json``: the building's AprilTag registry, what each tag is fixed to (no poses;
        holoscene.scenegraph.tag_objects)."""
        fams = sorted({r["family"] for r in records})
        _write_json(self.dir / "tag_map.json", {"family": fams[0] if fams else "tag36h11",
                                                "tags": {str(r["tag_id"]): r["category"] for r in records}})

    def write_config(self, config: dict) -> None:
        """``config.json``."""
        _write_json(self.dir / "config.json", config)

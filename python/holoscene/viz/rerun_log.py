"""Live view of the pipelines in Rerun (``--rerun FILE.rrd``; needs ``pip install 'holoscene[rerun]'``).

:class:`RerunLog` writes one recording to an ``.rrd`` file (no viewer is spawned; open it later with
``rerun FILE.rrd``). Every frame is logged on two timelines: ``frame`` (the index of the processed frame) and
``time`` (the frame's timestamp, seconds). The pipelines call it as an observer, once per frame and once at the
end, so they stay free of any Rerun code.

Entities of ``holoscene adas`` (vehicle frame: x forward, y left, z up):

* ``camera/image`` left image, ``camera/image/detections`` 2D boxes (label ``category score [#track]``, final
  score), ``camera/disparity`` SGM disparity (TURBO colour map), ``grid/fused`` fused occupancy grid (white
  free, black occupied, grey unknown, as ``frames/NNNNNN_grid.png``);
* ``world/vehicle`` the ICP vehicle pose (Transform3D), ``world/tracks`` confirmed tracks (points at their
  ground position, label ``#id category``).

Entities of ``holoscene indoor`` (world frame, z up):

* ``world/camera`` camera pose (Transform3D), ``world/camera/image`` Pinhole + RGB image,
  ``world/camera/image/depth`` DepthImage (millimetres), ``world/camera/image/detections`` 2D boxes;
* at the last frame: ``world/objects`` 3D boxes of the scene-graph objects (label ``id category``),
  ``world/graph/nodes`` objects and rooms as labelled points, ``world/graph/relations`` one line per relation,
  ``world/octomap`` occupied voxel centres, and ``graph`` the graph as GraphNodes / GraphEdges (relations plus
  object -> room membership).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

__all__ = ["RerunLog", "import_rerun"]

INSTALL_HINT = "pip install 'holoscene[rerun]'"


def import_rerun():
    """The ``rerun`` module, or an ImportError that says how to install it."""
    try:
        import rerun
    except ImportError:
        raise ImportError(f"--rerun needs the Rerun SDK (rerun-sdk): {INSTALL_HINT}") from None
    return rerun


def _adas_layout():
    """Left image + detections and disparity on the left, fused grid and the 3D world (vehicle, tracks) on the
    right (without it the viewer stacks the three images into one view)."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(rrb.Horizontal(
        rrb.Vertical(rrb.Spatial2DView(origin="camera/image", name="left image + detections"),
                     rrb.Spatial2DView(origin="camera/disparity", name="disparity")),
        rrb.Vertical(rrb.Spatial2DView(origin="grid/fused", name="fused grid"),
                     rrb.Spatial3DView(origin="world", name="vehicle + tracks"))))


def _indoor_layout():
    """The 3D world (camera, depth, boxes, graph, OctoMap) beside the camera image and the graph view."""
    import rerun.blueprint as rrb

    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial3DView(origin="world", name="scene"),
        rrb.Vertical(rrb.Spatial2DView(origin="world/camera/image", name="camera + detections",
                                       contents=["$origin/**", "- $origin/depth"]),  # depth: in the 3D view
                     rrb.GraphView(origin="graph", name="scene graph")), column_shares=[3, 2]))


_LAYOUTS = {"adas": _adas_layout, "indoor": _indoor_layout}


def _colors(categories) -> list[tuple[int, int, int]]:
    from .detections import category_color

    return [category_color(c) for c in categories]


class RerunLog:
    """One recording written to ``path`` (module docstring); use as a context manager or call :meth:`close`.
    ``layout`` (``adas`` or ``indoor``) stores the viewer layout of that pipeline with the recording."""

    def __init__(self, path: str | os.PathLike, application_id: str = "holoscene", layout: str | None = None) -> None:
        self.rr = import_rerun()
        if layout not in (None, *_LAYOUTS):
            raise ValueError(f"layout: expected one of {list(_LAYOUTS)} or None, got {layout!r}")
        self.path = Path(path)
        if self.path.suffix != ".rrd":
            raise ValueError(f"--rerun: expected a FILE.rrd path, got {str(self.path)!r}")
        if not self.path.parent.is_dir():
            raise OSError(f"--rerun: folder {str(self.path.parent)!r} of {str(self.path)!r} does not exist")
        if self.path.is_dir():
            raise OSError(f"--rerun: {str(self.path)!r} is a directory, not a FILE.rrd")
        self.rec = self.rr.RecordingStream(application_id)
        self.rec.save(str(self.path), default_blueprint=_LAYOUTS[layout]() if layout else None)
        self.rec.log("world", self.rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        self._pinhole = False

    # ---- shared pieces --------------------------------------------------------------------------------
    def _time(self, frame: int, timestamp: float) -> None:
        self.rec.set_time("frame", sequence=int(frame))
        self.rec.set_time("time", timestamp=float(timestamp))

    def _image(self, entity: str, image: np.ndarray) -> None:
        img = np.ascontiguousarray(image)
        self.rec.log(entity, self.rr.Image(img).compress(jpeg_quality=90) if img.ndim == 3 else self.rr.Image(img))

    def _boxes2d(self, entity: str, boxes, categories, labels) -> None:
        self.rec.log(entity, self.rr.Boxes2D(array=np.asarray(boxes, dtype=float).reshape(-1, 4),
                                             array_format=self.rr.Box2DFormat.XYXY, labels=list(labels),
                                             colors=_colors(categories)))

    # ---- holoscene adas ----------------------------------------------------------------------------------
    def adas_frame(self, frame: int, timestamp: float, image: np.ndarray, disparity: np.ndarray,
                   grid: np.ndarray, records: list[dict], tracks, T_base: np.ndarray) -> None:
        """One ADAS frame: ``records`` are the frame's detection records (``frames/NNNNNN.json``), ``tracks``
        the confirmed tracks (None when tracking is off), ``T_base`` the 3x3 SE(2) vehicle pose."""
        from .colormap import colorize_disparity

        rr = self.rr
        self._time(frame, timestamp)
        self._image("camera/image", image)
        labels = [f"{r['category']} {r['score']:.2f}" + (f" #{r['track_id']}" if r.get("track_id") is not None
                                                        else "") for r in records]
        # the final box (box_context where the context model refined it), as the overlay PNG draws it
        self._boxes2d("camera/image/detections", [r.get("box_context", r["box"]) for r in records],
                      [r["category"] for r in records],
                      labels)
        self._image("camera/disparity", colorize_disparity(np.where(disparity > 0, disparity, np.nan)))
        self.rec.log("grid/fused", rr.Image(np.ascontiguousarray(grid)))
        T = np.asarray(T_base, dtype=float)
        self.rec.log("world/vehicle", rr.Transform3D(
            translation=[T[0, 2], T[1, 2], 0.0],
            rotation_axis_angle=rr.RotationAxisAngle(axis=[0, 0, 1], radians=float(np.arctan2(T[1, 0], T[0, 0])))))
        if tracks is not None:
            pos = np.array([[t.position[0], t.position[1], 0.0] for t in tracks], dtype=float).reshape(-1, 3)
            self.rec.log("world/tracks", rr.Points3D(pos, labels=[f"#{t.id} {t.category}" for t in tracks],
                                                     colors=_colors([t.category for t in tracks]), radii=0.4))

    # ---- holoscene indoor --------------------------------------------------------------------------------
    def indoor_frame(self, frame: int, timestamp: float, image: np.ndarray, depth: np.ndarray, K: np.ndarray,
                     T_world_cam: np.ndarray, detections) -> None:
        """One RGB-D frame: RGB, depth in metres (NaN: none), intrinsics, optical-frame pose, detections used."""
        rr = self.rr
        self._time(frame, timestamp)
        T = np.asarray(T_world_cam, dtype=float)
        self.rec.log("world/camera", rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3]))
        h, w = depth.shape
        if not self._pinhole:  # intrinsics do not change within a sequence
            self.rec.log("world/camera/image", rr.Pinhole(image_from_camera=np.asarray(K, dtype=float),
                                                          width=w, height=h), static=True)
            self._pinhole = True
        self._image("world/camera/image", image)
        mm = np.where(np.isfinite(depth) & (depth > 0), np.round(depth * 1000.0), 0.0)
        self.rec.log("world/camera/image/depth", rr.DepthImage(np.clip(mm, 0, 65535).astype(np.uint16), meter=1000.0))
        self._boxes2d("world/camera/image/detections", [d.box for d in detections],
                      [d.category for d in detections], [f"{d.category} {d.score:.2f}" for d in detections])

    def scene_graph(self, graph, rooms: list[dict], occupied: np.ndarray | None = None) -> None:
        """The final scene graph, its room summaries (``rooms.json``: a room's node sits at its ``center``) and
        the OctoMap's occupied voxel centres, at the last logged frame."""
        rr = self.rr
        objs = list(graph.objects.values())
        self.rec.log("world/objects", rr.Boxes3D(
            centers=np.array([o.box.center for o in objs], dtype=float).reshape(-1, 3),
            half_sizes=np.array([o.box.size for o in objs], dtype=float).reshape(-1, 3) / 2,
            rotation_axis_angles=[rr.RotationAxisAngle(axis=[0, 0, 1], radians=float(o.box.yaw)) for o in objs],
            labels=[f"{o.id} {o.category}" for o in objs], colors=_colors([o.category for o in objs])))
        pos = {o.id: [float(c) for c in o.box.center] for o in objs}
        pos.update({r["id"]: r["center"] for r in rooms if r["id"] is not None and r["center"] is not None})
        ids = list(pos)
        names = {**{o.id: o.category for o in objs}, **{r.id: r.scene_type for r in graph.rooms.values()}}
        self.rec.log("world/graph/nodes", rr.Points3D(np.array([pos[i] for i in ids], dtype=float).reshape(-1, 3),
                                                      labels=[f"{i} {names[i]}" for i in ids]))
        rels = [r for r in graph.relations if r.source in pos and r.target in pos]
        self.rec.log("world/graph/relations", rr.LineStrips3D([[pos[r.source], pos[r.target]] for r in rels],
                                                              labels=[r.specific or r.type for r in rels]))
        if occupied is not None:
            self.rec.log("world/octomap", rr.Points3D(np.asarray(occupied, dtype=float).reshape(-1, 3), radii=0.01,
                                                      colors=[(150, 150, 150)]))  # grey, thin: the boxes stay visible
        edges = [(r.source, r.target) for r in rels] + [(o.id, o.room) for o in objs if o.room in pos]
        self.rec.log("graph", rr.GraphNodes(ids, labels=[f"{i} {names[i]}" for i in ids]),
                     rr.GraphEdges(edges, graph_type="directed"))

    def close(self) -> None:
        """Flush everything to the file."""
        self.rec.flush()
        self.rec.disconnect()

    def __enter__(self) -> "RerunLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

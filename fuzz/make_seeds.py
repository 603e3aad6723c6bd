"""Writes the seed corpora (fuzz/corpus/<harness>/) from holoscene's own writers: small valid files plus a
few near-misses. Deterministic; rerun after a format change: ``python fuzz/make_seeds.py``."""
from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "python"))
CORPUS = HERE / "corpus"


def put(harness: str, name: str, data: bytes) -> None:
    d = CORPUS / harness
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_bytes(data)


def main() -> None:
    import tempfile

    from holoscene.detect.detection import Detection, detections_to_json
    from holoscene.grid import OctoMap3D
    from holoscene.io import CarmenWriter, write_disparity, write_map_server, write_tum
    from holoscene.pipelines.laser_map import LaserMapConfig
    from holoscene.scenegraph import SceneGraph
    from holoscene.sim.street import StreetConfig

    shutil.rmtree(CORPUS, ignore_errors=True)
    rng = np.random.default_rng(13)
    tmp = Path(tempfile.mkdtemp())
    d = rng.uniform(0, 60, (6, 5)).astype(np.float32)
    d[1, 2] = np.nan
    for name in ("a.pfm", "a.png"):
        write_disparity(tmp / name, d)
    put("pfm", "valid.pfm", (tmp / "a.pfm").read_bytes())
    put("pfm", "big_endian.pfm", b"Pf\n2 1\n1.0\n" + np.array([1.5, 2.5], ">f4").tobytes())
    put("pfm", "three_channel.pfm", b"PF\n1 1\n-1.0\n" + b"\0" * 12)
    put("kitti_png", "valid.png", (tmp / "a.png").read_bytes())

    w = CarmenWriter(comments=["seed"], params={"robot_front_laser_max": "30", "robot_front_laser_fov": "180"})
    for i in range(3):
        w.flaser(rng.uniform(0.5, 30, 11).round(3), (0.1 * i, 0.0, 0.01 * i), (0.1 * i, 0.0, 0.01 * i), 1.0 + i)
    w.odom(0.0, 0.0, 0.0, 0.1, 0.0, 0.0, 4.0)
    put("carmen", "valid.log", w.text().encode())
    put("carmen", "resolution_param.log", b"PARAM laser_front_laser_resolution 1.0\n"
        b"FLASER 3 1 2 3 0 0 0 0 0 0 1.0 h 1.0\n")

    T = np.tile(np.eye(4), (3, 1, 1))
    T[:, 0, 3] = [0.0, 1.0, 2.0]
    write_tum(tmp / "t.tum", [0.0, 0.1, 0.2], T, "seed trajectory")
    put("tum", "valid.tum", (tmp / "t.tum").read_bytes())
    put("tum", "quaternion.tum", b"1.0 1 2 3 0.5 0.5 0.5 0.5\n# comment\n2.0 0 0 0 0 0 0.7071 0.7071\n")

    rgb = b"# rgb\n0.000000 rgb/0.png\n0.033333 rgb/1.png\n"
    depth = b"# depth\n0.001000 depth/0.png\n0.034000 depth/1.png\n"
    gt = (tmp / "t.tum").read_bytes()
    intr = json.dumps({"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480,
                       "depth_factor": 5000.0}).encode()
    put("tum_rgbd", "valid.lists", b"\0\0".join([rgb, depth, gt, intr]))
    put("tum_rgbd", "no_gt.lists", b"\0\0".join([rgb, depth]))

    cells = np.full((4, 6), -1, np.int8)
    cells[0, :3], cells[2, 2] = 0, 1
    write_map_server(tmp, cells, 0.05, (1.0, -2.0, 0.0), png=False)
    put("mapserver", "valid.map", (tmp / "map.yaml").read_bytes() + b"\0PGM\0" + (tmp / "map.pgm").read_bytes())

    g = SceneGraph.from_dict({"format": "holoscene.scene_graph", "version": 1, "attributes": {"seed": 1},
                              "rooms": [{"id": "r0", "scene_type": "office", "attributes": {}}],
                              "objects": [{"id": "desk", "category": "desk", "room": "r0",
                                           "box": {"center": [1, 1, 0.4], "size": [1.2, 0.6, 0.8], "yaw": 0.3}},
                                          {"id": "mouse", "category": "mouse", "room": "r0", "score": 0.9,
                                           "box": {"center": [1, 1, 0.82], "size": [0.1, 0.06, 0.04]}}],
                              "relations": [{"source": "mouse", "target": "desk", "type": "support"}]})
    put("scene_graph", "valid.json", g.to_json().encode())

    put("config", "laser_map.yaml", b"\x01" + LaserMapConfig().to_yaml().encode())
    put("config", "laser_map.json", b"\x03" + LaserMapConfig().to_json().encode())
    put("config", "street.yaml", b"\x00" + StreetConfig().to_yaml().encode())

    m = OctoMap3D(0.2)
    m.insert_cloud(rng.uniform(-1, 1, (20, 3)), np.zeros(3))
    m.write(tmp / "m.bt")
    put("octomap", "valid.bt", (tmp / "m.bt").read_bytes())

    dets = [Detection("car", 0.8, (10.0, 20.0, 50.0, 40.0)), Detection("pedestrian", 0.4, (5.0, 5.0, 9.0, 25.0))]
    put("detections", "valid.json", detections_to_json(dets).encode())

    for harness, sizes in (("sgm", (64, 700, 3000)), ("grid", (64, 400, 1500)), ("icp", (64, 500, 1600)),
                           ("raycast", (64, 400, 1200)), ("hog", (64, 2000, 8000)), ("vehicle", (64, 1500, 6000))):
        for i, n in enumerate(sizes):
            put(harness, f"random{i}.bin", rng.integers(0, 256, n, dtype=np.uint8).tobytes())
    put("vehicle", "model.bin", b"\x00" * 8 + b"%YAML:1.0\n---\nformat: holoscene.bow_classifier\nversion: 1\n")
    later_formats(tmp, rng)
    seeded = np.random.default_rng(13)  # its own generator: the seeds above stay as they were
    for i, n in enumerate((64, 400, 1500)):
        put("octomap_insert", f"random{i}.bin", seeded.integers(0, 256, n, dtype=np.uint8).tobytes())
    shutil.rmtree(tmp, ignore_errors=True)


def later_formats(tmp: Path, rng: np.random.Generator) -> None:
    """Seeds of the formats and kernels that landed with the context, scene-graph and tracking modules."""
    import holoscene.context as ctx
    from holoscene.context.scenes import LabelledScene as StreetScene, SceneObject, write_scenes as write_street
    from holoscene.scenegraph.priors import learn_priors
    from holoscene.scenegraph.scenes import LabelledObject, LabelledRelation, LabelledScene, write_scenes
    from holoscene.track.io import write_tracks
    from holoscene.track.tracker import Track

    model = json.loads((Path(ctx.__file__).parent / "models" / "street_context.json").read_text())
    put("context_model", "street.json", json.dumps(model, separators=(",", ":")).encode())
    street = [StreetScene("s0", (640, 480), [SceneObject("car", (10.0, 200.0, 120.0, 280.0)),
                                             SceneObject("pedestrian", (300.0, 150.0, 330.0, 260.0))]),
              StreetScene("s1", (640, 480), [])]
    write_street(tmp / "street.json", street)
    put("street_scenes", "valid.json", (tmp / "street.json").read_bytes())
    indoor = [LabelledScene("k0", "kitchen", [LabelledObject("table"), LabelledObject("cup", {"colour": "red"})],
                            [LabelledRelation(1, 0, "support", "on")]),
              LabelledScene("o0", "office", [LabelledObject("desk"), LabelledObject("chair")])]
    write_scenes(tmp / "indoor.json", indoor)
    put("indoor_scenes", "valid.json", (tmp / "indoor.json").read_bytes())
    learn_priors(indoor).save(tmp / "priors.json")
    put("priors", "small.json", (tmp / "priors.json").read_bytes())
    objs = [{"image_id": 1, "objects": [{"object_id": 10, "names": ["table"]},
                                        {"object_id": 11, "names": ["cup"], "attributes": ["red"]},
                                        {"object_id": 12, "name": "oven"}]}]
    rels = [{"image_id": 1, "relationships": [{"predicate": "on", "subject": {"object_id": 11},
                                               "object": {"object_id": 10}}]}]
    attrs = [{"image_id": 1, "attributes": [{"object_id": 10, "names": ["table"], "attributes": ["wooden"]}]}]
    put("visual_genome", "valid.json", b"\0\0".join(json.dumps(x).encode() for x in (objs, rels, attrs)))
    for q in ("the red cup on the desk", "a chair near the table in r0", "mug", "the biggest monitor in the office"):
        put("query", q.replace(" ", "_") + ".txt", q.encode())
    tr = Track(3, "car", (10.0, 20.0, 60.0, 50.0), (12.5, -1.25), (3.0, 0.1),
               np.eye(4).tolist(), 1.2, 5, 0, 0.8, 2, (12.5, -1.25, 0.0, 14.0, 12.4, -1.2))
    write_tracks(tmp / "t.json", 7, 0.7, [tr])
    put("tracks", "valid.json", (tmp / "t.json").read_bytes())
    for harness, sizes in (("context_infer", (64, 400, 1500)), ("cloud_boxes", (64, 2000, 8000)),
                           ("tracker", (64, 600, 2400))):
        for i, n in enumerate(sizes):
            put(harness, f"random{i}.bin", rng.integers(0, 256, n, dtype=np.uint8).tobytes())


if __name__ == "__main__":
    main()

"""Simulated indoor world: grammar data, geometry of the GT relations, noise-free depth on the GT surfaces,
determinism, AprilTags found by the real detector (holoscene.pipelines.indoor_tags), TUM RGB-D output readable."""
import hashlib
import json
import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from holoscene.detect import AprilTagDetector
from holoscene.io.tum_rgbd import read_file_list, read_trajectory, read_tum_rgbd
from holoscene.pipelines.indoor_tags import run_indoor_tags
from holoscene.scenegraph import SceneGraph
from holoscene.sim.indoor import DepthNoise, IndoorConfig, build_world, generate_indoor, generate_indoor_sequence
from holoscene.sim.indoor.grammar import CATEGORIES, SCENE_GRAMMAR, SCENE_TYPES, normalise_scene_type
from holoscene.sim.indoor.render import build_render_world

ROOMS = ["office", "conference_room"]


@pytest.fixture(scope="module")
def clean_seq(tmp_path_factory):
    """A short noise-free-depth sequence (RGB keeps its pixel noise)."""
    out = tmp_path_factory.mktemp("indoor_clean")
    cfg = IndoorConfig(rooms=ROOMS, frames=10, seed=3, depth_noise=DepthNoise(enabled=False))
    summary = generate_indoor_sequence(out, cfg, progress=False)
    return out, cfg, summary


# ---- grammar ---------------------------------------------------------------------------------------
def test_grammar_is_consistent_data():
    assert set(SCENE_GRAMMAR) == set(SCENE_TYPES) and len(SCENE_TYPES) == 7
    for scene, g in SCENE_GRAMMAR.items():
        for cat, rule in g["furniture"].items():
            assert CATEGORIES[cat]["kind"] == "furniture"
            assert 0 <= rule["p"] <= 1 and 1 <= rule["count"][0] <= rule["count"][1]
        for sup, objs in g["objects"].items():
            assert sup in g["furniture"], (scene, sup)
            for cat, rule in objs.items():
                assert CATEGORIES[cat]["kind"] == "small" and 0 <= rule["p"] <= 1
    assert normalise_scene_type("Conference room") == "conference_room"
    assert normalise_scene_type("conference") == "conference_room"
    with pytest.raises(ValueError, match="scene type"):
        normalise_scene_type("garage")


def test_furniture_frequencies_follow_grammar():
    # P(category present in a room) estimated over many sampled worlds is close to the grammar's p
    # (placement failures can only lower it).
    counts, n = {}, 40
    for seed in range(n):
        w = build_world(["bedroom"], seed)
        for cat in {o.category for o in w.objects}:
            counts[cat] = counts.get(cat, 0) + 1
    for cat, rule in SCENE_GRAMMAR["bedroom"]["furniture"].items():
        freq = counts.get(cat, 0) / n
        assert freq <= rule["p"] + 0.15, (cat, freq)
        assert freq >= rule["p"] - 0.3, (cat, freq)
    assert not set(counts) - set(SCENE_GRAMMAR["bedroom"]["furniture"]) - set(CATEGORIES)


def test_small_object_frequencies_per_supporter_follow_grammar():
    # P(small category present on one supporter) over many office desks ~ the grammar's p.
    present, n_desks = {}, 0
    for seed in range(30):
        w = build_world(["office"], seed)
        for desk in (o for o in w.objects if o.category == "desk"):
            n_desks += 1
            for cat in {o.category for o in w.objects if o.supporter == desk.id}:
                present[cat] = present.get(cat, 0) + 1
    assert n_desks >= 30
    rules = SCENE_GRAMMAR["office"]["objects"]["desk"]
    assert set(present) <= set(rules)
    for cat, rule in rules.items():
        freq = present.get(cat, 0) / n_desks
        assert rule["p"] - 0.3 <= freq <= rule["p"] + 0.15, (cat, freq, rule["p"])


# ---- world geometry ---------------------------------------------------------------------------------
def _footprint_poly(box):
    return np.asarray(box.footprint())


def _inside_poly(pts, poly):
    # Convex polygon (counter-clockwise) containment.
    inside = np.ones(len(pts), bool)
    for i in range(4):
        a, b = poly[i], poly[(i + 1) % 4]
        cross = (b[0] - a[0]) * (pts[:, 1] - a[1]) - (b[1] - a[1]) * (pts[:, 0] - a[0])
        inside &= cross >= -1e-9
    return inside


@pytest.mark.parametrize("rooms,seed", [(ROOMS, 0), (ROOMS, 1), (["bedroom", "living_room", "kitchen"], 2),
                                        (["bathroom", "dining_room"], 5)])
def test_every_support_relation_is_geometrically_true(rooms, seed):
    g = SceneGraph.from_json(build_world(rooms, seed).to_scene_graph().to_json())
    supports = [r for r in g.relations if r.type == "support"]
    assert supports
    rng = np.random.default_rng(0)
    for r in supports:
        top, sup = g.objects[r.source], g.objects[r.target]
        surfaces = sup.attributes["support_surfaces_z"]
        gaps = [abs(top.box.bottom - z) for z in surfaces]
        assert min(gaps) <= 0.01, (r, top.box.bottom, surfaces)
        z = surfaces[int(np.argmin(gaps))]
        assert sup.box.bottom - 1e-6 <= z <= sup.box.top + 1e-6
        if r.target and not any(p.type == "parent" and p.source == r.source for p in g.relations):
            assert abs(top.box.bottom - sup.box.top) <= 0.01  # plain "on": on the top face
        # Footprint overlap: the supported footprint lies over the supporter's footprint.
        fp, fs = _footprint_poly(top.box), _footprint_poly(sup.box)
        w = rng.random((200, 4))
        w /= w.sum(1, keepdims=True)
        pts = w @ fp
        assert _inside_poly(pts, fs).mean() > 0.99, r
    # Parent relations come with a support on a board inside the container.
    for r in (r for r in g.relations if r.type == "parent"):
        assert any(s.source == r.source and s.target == r.target for s in supports)


@pytest.mark.parametrize("seed", [0, 4])
def test_furniture_does_not_collide_and_stays_in_rooms(seed):
    w = build_world(["living_room", "office", "kitchen"], seed)
    floor = [o for o in w.objects if o.supporter is None]
    for i, a in enumerate(floor):
        room = next(r for r in w.rooms if r.id == a.room)
        c = a.footprint().corners()
        assert c[:, 0].min() >= room.x0 - 1e-6 and c[:, 0].max() <= room.x1 + 1e-6
        assert c[:, 1].min() >= room.y0 - 1e-6 and c[:, 1].max() <= room.y1 + 1e-6
        assert abs(a.box().bottom) < 1e-9
        for b in floor[i + 1:]:
            assert not a.footprint().overlaps(b.footprint()), (a.id, a.category, b.id, b.category)


def test_world_is_deterministic():
    a = build_world(ROOMS, 9).to_scene_graph().to_json()
    b = build_world(ROOMS, 9).to_scene_graph().to_json()
    c = build_world(ROOMS, 10).to_scene_graph().to_json()
    assert a == b and a != c


# ---- rendered data ----------------------------------------------------------------------------------
def _surface_distance(prim, p):
    """Unsigned distance of world points p (N, 3) to the surface of a primitive (independent of the caster)."""
    T = prim["T_world_prim"]
    loc = (p - T[:3, 3]) @ T[:3, :3]
    kind, par = prim["type"], prim["params"]
    if kind == 0:  # box
        q = np.abs(loc) - par / 2
        outside = np.linalg.norm(np.maximum(q, 0), axis=1)
        return np.abs(outside + np.minimum(q.max(1), 0))
    if kind == 1:  # cylinder, base at z = 0
        r, h = par[0], par[1]
        d = np.column_stack([np.hypot(loc[:, 0], loc[:, 1]) - r, np.abs(loc[:, 2] - h / 2) - h / 2])
        return np.abs(np.minimum(d.max(1), 0) + np.linalg.norm(np.maximum(d, 0), axis=1))
    if kind == 2:  # sphere
        return np.abs(np.linalg.norm(p - T[:3, 3], axis=1) - par[0])
    if kind == 4:  # quad
        out = np.maximum(np.abs(loc[:, :2]) - par[:2] / 2, 0)
        return np.hypot(np.abs(loc[:, 2]), np.linalg.norm(out, axis=1))
    raise AssertionError(kind)


def test_backprojected_gt_depth_lies_on_gt_surfaces(clean_seq):
    out, cfg, _ = clean_seq
    seq = read_tum_rgbd(out)
    assert len(seq) == cfg.frames
    g = SceneGraph.load(out / "gt_graph.json")
    by_instance = {o.attributes["instance"]: o for o in g.objects.values()}
    rw = build_render_world(build_world(cfg.rooms, cfg.seed))
    K = seq.intrinsics.K
    H, W = seq.intrinsics.height, seq.intrinsics.width
    uu, vv = np.meshgrid(np.arange(W), np.arange(H))
    checked_objects = set()
    for i in (0, 4, 9):
        T = seq.frames[i].T_world_cam
        depth = seq.depth(i)
        hits = rw.scene.cast_camera(K, T, W, H)
        inst = cv2.imread(str(out / "gt" / "instances" / (seq.frames[i].rgb_path.stem + ".png")), cv2.IMREAD_UNCHANGED)
        valid = np.isfinite(depth)
        assert valid.mean() > 0.99
        z = depth[valid].astype(np.float64)
        rays = np.column_stack([uu[valid], vv[valid], np.ones(valid.sum())]) @ np.linalg.inv(K).T
        pw = (rays * z[:, None]) @ T[:3, :3].T + T[:3, 3]
        prim = hits.prim_id[valid]
        dist = np.empty(len(pw))
        for pid in np.unique(prim):
            sel = prim == pid
            dist[sel] = _surface_distance(rw.scene.primitive(int(pid)), pw[sel])
        # Depth PNG quantisation is 0.2 mm; everything must be on the hit primitive's surface within 1 mm.
        assert np.quantile(dist, 0.999) < 1e-3 and dist.max() < 3e-3, dist.max()
        # Object pixels lie inside their GT box (inflated by 1 mm).
        ins = inst[valid]
        for k in np.unique(ins[ins > 0]):
            obj = by_instance[int(k)]
            sel = ins == k
            c, s = math.cos(obj.box.yaw), math.sin(obj.box.yaw)
            R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
            loc = (pw[sel] - obj.box.center) @ R
            assert np.all(np.abs(loc) <= np.asarray(obj.box.size) / 2 + 1e-3), obj.id
            checked_objects.add(obj.id)
    assert len(checked_objects) >= 5


def test_same_seed_same_bytes(tmp_path):
    cfg = IndoorConfig(rooms=["office", "kitchen"], frames=3, seed=11, width=160, height=120, fx=131.25, fy=131.25,
                       cx=79.5, cy=59.5)
    digests = []
    for name, seed in (("a", 11), ("b", 11), ("c", 12)):
        generate_indoor_sequence(tmp_path / name, replace(cfg, seed=seed), progress=False)
        files = sorted(p for p in (tmp_path / name).rglob("*") if p.is_file())
        digests.append({str(p.relative_to(tmp_path / name)): hashlib.sha256(p.read_bytes()).hexdigest()
                        for p in files})
    assert digests[0] == digests[1]
    assert len(digests[0]) >= 3 * 6 + 8
    rgb_a = {k: v for k, v in digests[0].items() if k.startswith("rgb/")}
    rgb_c = {k: v for k, v in digests[2].items() if k.startswith("rgb/")}
    assert set(rgb_a.values()) != set(rgb_c.values())


def test_apriltags_detected_in_rendered_frames_with_right_id(clean_seq, tmp_path):
    # The simulator writes no detections; the AprilTag pipeline runs the real detector on its frames.
    out, cfg, _ = clean_seq
    assert not (out / "tags").exists()
    frames_gt = json.loads((out / "gt" / "frames.json").read_text())
    assert all("apriltags" not in f for f in frames_gt)
    res = run_indoor_tags(out, tmp_path)
    seq = read_tum_rgbd(out)
    tags = {t["tag_id"]: t for t in json.loads((out / "gt" / "apriltags.json").read_text())}
    assert res.family == "tag36h11" and res.timestamps == [f["timestamp"] for f in frames_gt]
    det = AprilTagDetector("tag36h11")
    K = seq.intrinsics.K
    matched = 0
    rot_errors = []
    for i, name in enumerate(res.timestamps):
        T = seq.frames[i].T_world_cam
        written = json.loads((tmp_path / "tags" / f"{name}.json").read_text())
        assert [w["id"] for w in written] == [d.id for d in res.detections[i]]
        for d, w in zip(res.detections[i], written):
            assert d.id in tags, d.id  # no made-up ids
            assert w["object_id"] == tags[d.id]["object_id"]
            cw = np.asarray(tags[d.id]["corners_world"])
            pc = (cw - T[:3, 3]) @ T[:3, :3]
            assert np.all(pc[:, 2] > 0)
            uv = (pc @ K.T)[:, :2] / pc[:, 2:3]
            np.testing.assert_allclose(d.corners, uv, atol=4.0)
            np.testing.assert_allclose(w["corners"], d.corners, atol=0.006)
            matched += 1
            # Pose from libapriltag (tag_size 1 m, translation scales with the true black-square side).
            grey = cv2.cvtColor(seq.rgb(i), cv2.COLOR_RGB2GRAY)
            p = det.detect(grey, tag_size=1.0, K=K)
            pd = next(x for x in p if x.id == d.id)
            T_cam_tag = np.linalg.inv(T) @ np.asarray(tags[d.id]["T_world_tag"])
            t_est = pd.T_cam_tag[:3, 3] * 0.8 * tags[d.id]["size"]
            dist = np.linalg.norm(T_cam_tag[:3, 3])
            assert np.linalg.norm(t_est - T_cam_tag[:3, 3]) < 0.03 * dist
            dR = pd.T_cam_tag[:3, :3].T @ T_cam_tag[:3, :3]
            rot_errors.append(np.degrees(np.arccos(np.clip((np.trace(dR) - 1) / 2, -1, 1))))
    assert matched >= 3
    # Planar tags have a rare two-fold pose ambiguity: most estimates must be within 5 degrees.
    assert np.mean(np.asarray(rot_errors) < 5.0) >= 0.8, rot_errors
    # The pipeline's own evaluation against gt/apriltags.json agrees.
    ev = res.evaluation
    summary = json.loads((tmp_path / "tags" / "summary.json").read_text())
    assert summary["evaluation"] == ev and summary["detections"] == matched == res.n_detections
    assert ev["wrong_ids"] == 0 and ev["found"] >= 3 and ev["found"] <= ev["visible"]
    assert ev["recall"] >= 0.5 and ev["corner_error_px"]["max"] < 4.0
    assert len(ev["frames"]) == cfg.frames


def test_tum_files_and_ground_truth_files(clean_seq):
    out, cfg, summary = clean_seq
    intr = json.loads((out / "intrinsics.json").read_text())
    assert intr == {"fx": 525.0, "fy": 525.0, "cx": 319.5, "cy": 239.5, "width": 640, "height": 480,
                    "depth_factor": 5000.0}
    rgb, depth = read_file_list(out / "rgb.txt"), read_file_list(out / "depth.txt")
    assert len(rgb) == len(depth) == cfg.frames
    for (t, name), (t2, name2) in zip(rgb, depth):
        assert t == t2 and name == f"rgb/{t:.6f}.png" and name2 == f"depth/{t:.6f}.png"
        assert (out / name).is_file() and (out / name2).is_file()
    lines = [l for l in (out / "groundtruth.txt").read_text().splitlines() if not l.startswith("#")]
    assert len(lines) == cfg.frames and all(len(l.split()) == 8 for l in lines)
    stamps, poses = read_trajectory(out / "groundtruth.txt")
    assert np.all(np.diff(stamps) > 0)
    for T in poses:
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
    raw = cv2.imread(str(out / depth[0][1]), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.shape == (480, 640)
    # Depth factor 5000: the raw value / 5000 is the ray-cast depth (noise-free sequence).
    rw = build_render_world(build_world(cfg.rooms, cfg.seed))
    hits = rw.scene.cast_camera(np.array([[525, 0, 319.5], [0, 525, 239.5], [0, 0, 1.0]]), poses[0], 640, 480)
    ok = raw > 0
    np.testing.assert_allclose(raw[ok] / 5000.0, hits.depth[ok], atol=1.01e-4)
    # Frames: the camera is inside the frame's room; detections carry no GT fields.
    g = SceneGraph.load(out / "gt_graph.json")
    frames = json.loads((out / "gt" / "frames.json").read_text())
    assert len(frames) == cfg.frames
    for f, T in zip(frames, poses):
        room = g.rooms[f["room"]]
        c, s = np.asarray(room.box.center), np.asarray(room.box.size)
        assert np.all(np.abs(T[:2, 3] - c[:2]) <= s[:2] / 2 + 0.2)
        assert set(f["visible"]) <= set(g.objects)
        dets = json.loads((out / "detections" / f"{f['timestamp']}.json").read_text())
        for d in dets:
            assert set(d) == {"category", "score", "box"}
        ev = json.loads((out / "gt" / "detections_eval" / f"{f['timestamp']}.json").read_text())
        assert len(ev["detections"]) == len(dets)
    assert {f["room"] for f in frames} == set(g.rooms)  # the camera visits every room


def test_noisy_depth_statistics(tmp_path):
    cfg = IndoorConfig(rooms=["office"], frames=2, seed=1)
    generate_indoor_sequence(tmp_path, cfg, progress=False)
    seq = read_tum_rgbd(tmp_path)
    rw = build_render_world(build_world(cfg.rooms, cfg.seed))
    d = seq.depth(1)
    hits = rw.scene.cast_camera(seq.intrinsics.K, seq.frames[1].T_world_cam, 640, 480)
    ok = np.isfinite(d)
    assert 0.85 < ok.mean() < 0.999  # some invalid pixels (edges, grazing, dropouts)
    z = hits.depth[ok].astype(np.float64)
    err = d[ok] - z
    near = (z > 1.5) & (z < 2.5)
    # Axial noise sigma 1.425e-3 z^2 (+ disparity quantisation): ~6-9 mm at 2 m, unbiased.
    assert 0.004 < np.std(err[near]) < 0.02
    assert abs(np.mean(err[near])) < 0.003


def test_generate_indoor_signature_and_validation(tmp_path):
    with pytest.raises(ValueError, match="scene type"):
        generate_indoor(tmp_path / "x", ["garage"], 2, 0, progress=False)
    with pytest.raises(ValueError, match="frames"):
        generate_indoor(tmp_path / "x", ["office"], 0, 0, progress=False)
    s = generate_indoor(tmp_path / "y", ["Office"], 2, 0, progress=False)
    assert s["frames"] == 2 and s["rooms"] == ["office"] and (tmp_path / "y" / "gt_graph.json").is_file()


def test_config_round_trip_through_written_config_json(clean_seq, tmp_path):
    out, cfg, _ = clean_seq
    back = IndoorConfig.load(out / "config.json")
    assert back == cfg
    (tmp_path / "c.yaml").write_text("rooms: [kitchen]\nframes: 5\ndepth_noise: {enabled: false}\n")
    c = IndoorConfig.load(tmp_path / "c.yaml")
    assert c.rooms == ["kitchen"] and c.frames == 5 and not c.depth_noise.enabled
    with pytest.raises(ValueError, match="roms: unknown key .*did you mean rooms"):
        IndoorConfig.from_dict({"roms": ["office"]})


def _turns_deg(poses: np.ndarray) -> np.ndarray:
    z = poses[:, :3, 2]
    return np.degrees(np.arccos(np.clip(np.sum(z[1:] * z[:-1], axis=1), -1, 1)))


@pytest.mark.parametrize("seed,max_step,mode", [(0, None, "furniture"), (5, None, "furniture"), (0, 0.05, "explore"),
                                               (5, 0.05, "explore"), (0, None, "scan"), (5, None, "scan")])
def test_camera_trajectory_is_smooth_and_in_free_space(seed, max_step, mode):
    from holoscene.sim.indoor import camera_trajectory

    w = build_world(ROOMS, seed)
    pos, poses = camera_trajectory(w, 60, np.random.default_rng([seed, 1]), mode=mode, max_step=max_step)
    step = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    if max_step is None:
        assert step.max() < 0.5 and step.max() < 1.2 * np.median(step)  # about constant speed
        assert _turns_deg(poses).max() < 30.0
    else:  # the hand-held pace (0.05 m, 5 deg; the bob adds < 3 mm), walking most of the time
        assert step.max() < 0.053 and _turns_deg(poses).max() < 5.05 and step.sum() > 0.5 * 0.05 * 59
    for T in poses:  # proper rotations, camera upright (image y points down-ish)
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
        assert T[2, 1] < 0
    floor = [o for o in w.objects if o.supporter is None]
    for p in pos:
        assert 1.2 < p[2] < 1.5
        for o in floor:
            fp = o.footprint()
            c, s = math.cos(fp.yaw), math.sin(fp.yaw)
            lx = c * (p[0] - fp.cx) + s * (p[1] - fp.cy)
            ly = -s * (p[0] - fp.cx) + c * (p[1] - fp.cy)
            assert not (abs(lx) < fp.sx / 2 and abs(ly) < fp.sy / 2), (o.category, p)


def _pixels_seen(rw, poses, scale: int = 4) -> dict[int, int]:
    """Object index -> the most pixels it covers in one frame (ray cast at 1/scale of 640x480)."""
    f = 525.0 / scale
    K = np.array([[f, 0, 320 / scale - 0.5], [0, f, 240 / scale - 0.5], [0, 0, 1]])
    seen: dict[int, int] = {}
    for T in poses:
        ids, n = np.unique(rw.scene.cast_camera(K, T, 640 // scale, 480 // scale).object_id, return_counts=True)
        for i, c in zip(ids, n):
            seen[int(i)] = max(seen.get(int(i), 0), int(c))
    return seen


@pytest.mark.parametrize("seed", [7, 11])
def test_explore_trajectory_sees_every_piece_of_furniture_and_door(seed):
    from holoscene.sim.indoor import camera_trajectory

    rooms = ["kitchen", "office", "living_room"]
    w = build_world(rooms, seed)
    rw = build_render_world(w)
    seen, paths = {}, {}
    for mode in ("explore", "furniture"):
        paths[mode] = camera_trajectory(w, 240, np.random.default_rng([seed, 1]), mode=mode)
        seen[mode] = _pixels_seen(rw, paths[mode][1])
    floor = [o for o in w.objects if o.supporter is None]
    assert all(seen["explore"].get(o.index, 0) >= 100 for o in floor), \
        [(o.category, seen["explore"].get(o.index, 0)) for o in floor]
    unseen = {m: [o.category for o in w.objects if s.get(o.index, 0) == 0] for m, s in seen.items()}
    assert len(unseen["explore"]) <= 0.05 * len(w.objects) and len(unseen["explore"]) <= len(unseen["furniture"])
    # A walk, not jumps: bounded steps and turns per frame (240 frames for three rooms).
    pos, poses = paths["explore"]
    step = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert step.max() < 0.3
    z = poses[:, :3, 2]
    assert np.degrees(np.arccos(np.clip(np.sum(z[1:] * z[:-1], axis=1), -1, 1))).max() < 30.0


@pytest.mark.parametrize("seed", [7, 11])
def test_scan_trajectory_faces_all_furniture_at_the_furniture_paths_pace(seed):
    """The scan path (an inward-looking orbit a room) has every piece of furniture, door leaf and chair in view in
    many frames (>= 100 pixels at 1/4 scale in >= 5 frames), at most 5 % of all GT objects out of every frame and
    fewer than the furniture path leaves out, within the same 240 frames and at about that path's pace."""
    from holoscene.sim.indoor import camera_trajectory

    w = build_world(["kitchen", "office", "living_room"], seed)
    rw = build_render_world(w)
    f = 525.0 / 4
    K = np.array([[f, 0, 80 - 0.5], [0, f, 60 - 0.5], [0, 0, 1]])
    frames, unseen = {}, {}
    for mode in ("scan", "furniture"):
        pos, poses = camera_trajectory(w, 240, np.random.default_rng([seed, 1]), mode=mode)
        count: dict[int, int] = {}  # object index -> frames with >= 100 pixels of it
        in_view: set[int] = set()  # >= 1 pixel in some frame
        for T in poses:
            ids, n = np.unique(rw.scene.cast_camera(K, T, 160, 120).object_id, return_counts=True)
            in_view.update(int(i) for i in ids)
            for i in ids[n >= 100]:
                count[int(i)] = count.get(int(i), 0) + 1
        frames[mode] = count
        unseen[mode] = [o.category for o in w.objects if o.index not in in_view]
        if mode == "scan":
            step = np.linalg.norm(np.diff(pos, axis=0), axis=1)
            assert step.max() < 0.1 and step.max() < 1.2 * np.median(step)  # about constant, <= 3 m/s at 30 fps
            assert _turns_deg(poses).max() < 9.5  # the furniture path turns up to 9.1 deg on dev seeds 100-106
    floor = [o for o in w.objects if o.supporter is None]
    assert all(frames["scan"].get(o.index, 0) >= 5 for o in floor), \
        [(o.category, frames["scan"].get(o.index, 0)) for o in floor]
    assert len(unseen["scan"]) <= 0.05 * len(w.objects) and len(unseen["scan"]) < len(unseen["furniture"]), unseen


def test_scan_trajectory_is_deterministic_per_seed():
    from holoscene.sim.indoor import camera_trajectory

    w = build_world(["kitchen", "office", "living_room"], 3)
    a = camera_trajectory(w, 80, np.random.default_rng([3, 1]), mode="scan")[1]
    b = camera_trajectory(build_world(["kitchen", "office", "living_room"], 3), 80, np.random.default_rng([3, 1]),
                          mode="scan")[1]
    np.testing.assert_array_equal(a, b)
    c = camera_trajectory(build_world(["kitchen", "office", "living_room"], 4), 80, np.random.default_rng([4, 1]),
                          mode="scan")[1]
    assert np.abs(a[:, :3, 3] - c[:, :3, 3]).max() > 0.1


@pytest.mark.parametrize("seed", [7, 11])
def test_hand_held_explore_pace_degrades_gracefully(seed):
    """At a hand-held pace (max_step) the walk needs more frames; with them it faces everything, with fewer it
    drops the least informative views (door leaves stay: all of them at half the frames) so coverage grows with
    the frames, and the pace holds whatever the budget."""
    from holoscene.sim.indoor import camera_trajectory, explore_frames_needed

    w = build_world(["kitchen", "office", "living_room"], seed)
    rw = build_render_world(w)
    need = explore_frames_needed(w, np.random.default_rng([seed, 1]), 0.05, 5.0)
    assert 240 < need < 2000  # three rooms: 8-60 s of a 30 fps capture
    paths = {n: camera_trajectory(w, n, np.random.default_rng([seed, 1]), mode="explore", max_step=0.05)
             for n in (need, need // 2, need // 4)}
    seen = {n: _pixels_seen(rw, p[1]) for n, p in paths.items()}
    floor = [o for o in w.objects if o.supporter is None]
    assert all(seen[need].get(o.index, 0) >= 100 for o in floor), \
        [(o.category, seen[need].get(o.index, 0)) for o in floor]
    unseen = {n: sum(s.get(o.index, 0) == 0 for o in w.objects) for n, s in seen.items()}
    assert unseen[need] <= 0.05 * len(w.objects)
    assert unseen[need] <= unseen[need // 2] <= unseen[need // 4] < len(w.objects)
    for pos, poses in paths.values():
        assert np.linalg.norm(np.diff(pos, axis=0), axis=1).max() < 0.053 and _turns_deg(poses).max() < 5.05
    doors = [o for o in w.objects if o.category == "door"]
    assert doors and all(seen[need // 2].get(o.index, 0) >= 100 for o in doors), \
        [(o.room, seen[need // 2].get(o.index, 0)) for o in doors]
    # The cap is the user's: a faster capture needs fewer frames for the same walk.
    assert explore_frames_needed(w, np.random.default_rng([seed, 1]), 0.1, 10.0) < 0.7 * need


def test_trajectory_mode_is_checked():
    from holoscene.sim.indoor import camera_trajectory

    with pytest.raises(ValueError, match="mode"):
        camera_trajectory(build_world(ROOMS, 0), 10, np.random.default_rng(0), mode="spiral")
    with pytest.raises(ValueError, match="max_step"):
        camera_trajectory(build_world(ROOMS, 0), 10, np.random.default_rng(0), mode="explore", max_step=-0.1)
    with pytest.raises(ValueError, match="max_turn_deg"):
        IndoorConfig(max_turn_deg=400.0)
    for bad in (0, -1, 2.5, 10**12):
        with pytest.raises(ValueError, match="n_frames"):
            camera_trajectory(build_world(ROOMS, 0), bad, np.random.default_rng(0), mode="scan")
    with pytest.raises(ValueError, match="max_step"):
        camera_trajectory(build_world(ROOMS, 0), 10, np.random.default_rng(0), mode="explore", max_step=math.inf)


def _sim_office(tmp_path, name, *flags):
    """``holoscene sim indoor`` of a 24-frame office (seed 4) with ``flags``: its config and GT poses."""
    from holoscene.cli import main

    out = tmp_path / name
    assert main(["sim", "indoor", "--rooms", "office", "--frames", "24", "--seed", "4", *flags,
                 "--out", str(out), "--no-progress"]) == 0
    return IndoorConfig.load(out / "config.json"), read_trajectory(out / "groundtruth.txt")[1]


def test_cli_trajectory_flag_sets_the_path(tmp_path):
    from holoscene.sim.indoor import camera_trajectory

    _, old = camera_trajectory(build_world(["office"], 4), 24, np.random.default_rng([4, 1]), mode="furniture")
    for mode in ("explore", "scan"):
        cfg, gt = _sim_office(tmp_path, mode, "--trajectory", mode)
        assert cfg.trajectory == mode
        _, poses = camera_trajectory(build_world(["office"], 4), 24, np.random.default_rng([4, 1]), mode=mode)
        np.testing.assert_allclose(gt[:, :3, 3], poses[:, :3, 3], atol=1e-4)
        assert np.abs(gt[:, :3, 3] - old[:, :3, 3]).max() > 0.1
    cfg, gt = _sim_office(tmp_path, "slow", "--trajectory", "explore", "--max-step", "0.02", "--max-turn", "2")
    assert cfg.max_step == 0.02
    assert np.linalg.norm(np.diff(gt[:, :2, 3], axis=0), axis=1).max() < 0.021 and _turns_deg(gt).max() < 2.05

"""Street simulator: GT disparity vs geometry, matchability (OpenCV StereoSGBM vs GT), CARMEN laser log
vs direct ray casts, labels and occupancy vs object poses, byte-identical reruns."""
from __future__ import annotations

import hashlib
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from holoscene.sim.street import StreetConfig, build_world, generate_street

FRAMES = 3


@pytest.fixture(scope="module")
def seq(tmp_path_factory):
    out = tmp_path_factory.mktemp("street")
    cfg = StreetConfig(frames=FRAMES, seed=3)
    world = generate_street(out, cfg, progress=False)
    return out, cfg, world


# ---- independent readers (do not use the simulator's writers) ----------------------------------------
def read_calib(path: Path) -> dict[str, np.ndarray]:
    out = {}
    for line in path.read_text().splitlines():
        key, _, vals = line.partition(":")
        out[key.strip()] = np.array([float(v) for v in vals.split()])
    return out


def read_tum(path: Path) -> tuple[np.ndarray, list[np.ndarray]]:
    stamps, poses = [], []
    for line in path.read_text().splitlines():
        if line.startswith("#") or not line.strip():
            continue
        t, x, y, z, qx, qy, qz, qw = map(float, line.split())
        R = np.array([[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                      [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                      [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]])
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, (x, y, z)
        stamps.append(t)
        poses.append(T)
    return np.array(stamps), poses


def read_disp(path: Path) -> np.ndarray:
    raw = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert raw.dtype == np.uint16 and raw.ndim == 2
    d = raw.astype(np.float64) / 256.0
    d[raw == 0] = np.nan
    return d


def parse_carmen(path: Path) -> tuple[dict[str, str], list[dict]]:
    params, scans = {}, []
    for line in path.read_text().splitlines():
        tok = line.split()
        if not tok or tok[0].startswith("#"):
            continue
        if tok[0] == "PARAM":
            params[tok[1]] = tok[2]
        elif tok[0] == "FLASER":
            n = int(tok[1])
            r = np.array([float(v) for v in tok[2:2 + n]])
            rest = tok[2 + n:]
            assert len(rest) == 9, f"FLASER tail must have 9 fields, got {len(rest)}"
            scans.append({"ranges": r, "pose": tuple(map(float, rest[0:3])), "odom": tuple(map(float, rest[3:6])),
                          "t": float(rest[6]), "host": rest[7], "logger_t": float(rest[8])})
    return params, scans


# ---- tests --------------------------------------------------------------------------------------------
def test_layout(seq):
    out, cfg, _ = seq
    for sub in ("image_2", "image_3", "disp_gt", "labels"):
        assert sorted(p.name for p in (out / sub).iterdir()) == [
            f"{k:06d}.{'json' if sub == 'labels' else 'png'}" for k in range(FRAMES)]
    for name in ("calib.txt", "laser.carmen.log", "poses.tum", "occupancy_gt.npz"):
        assert (out / name).stat().st_size > 0
    left = cv2.imread(str(out / "image_2" / "000000.png"))
    assert left.shape == (cfg.camera.height, cfg.camera.width, 3)


def test_gt_disparity_equals_fb_over_z_of_the_3d_point(seq):
    """Cast rays independently through pixels (from calib.txt's P2 and camera_poses.tum) and compare the
    written disparity with f * b / z of the hit point."""
    out, cfg, world = seq
    calib = read_calib(out / "calib.txt")
    P2, P3 = calib["P2"].reshape(3, 4), calib["P3"].reshape(3, 4)
    f, b = calib["focal"][0], calib["baseline"][0]
    assert P3[0, 3] == pytest.approx(-f * b)
    K = P2[:, :3]
    stamps, cams = read_tum(out / "camera_poses.tum")
    rng = np.random.default_rng(0)
    for k in range(FRAMES):
        disp = read_disp(out / "disp_gt" / f"{k:06d}.png")
        H, W = disp.shape
        scene = world.scene_at(stamps[k])
        T = cams[k]
        u = rng.integers(0, W, 4000)
        v = rng.integers(0, H, 4000)
        dirs = np.c_[u, v, np.ones_like(u)].astype(np.float64) @ np.linalg.inv(K).T @ T[:3, :3].T
        dist, ids = scene.cast_rays(T[:3, 3], dirs, 1e4)
        hit = ids >= 0
        X = T[:3, 3] + dirs / np.linalg.norm(dirs, axis=1, keepdims=True) * np.where(hit, dist, 0.0)[:, None]
        z = (np.c_[X, np.ones(len(X))] @ np.linalg.inv(T).T)[:, 2]
        expect = np.where(hit, f * b / np.maximum(z, 1e-9), np.inf)
        ok = hit & (expect < 255.0)
        assert ok.sum() > 2500
        np.testing.assert_allclose(disp[v[ok], u[ok]], expect[ok], atol=0.5 / 256 + 1e-6)
        assert np.all(np.isnan(disp[v[~hit], u[~hit]]))  # sky: invalid


def test_disparity_points_at_the_same_surface_in_the_right_camera(seq):
    """Pixel (u, v) with GT disparity d and pixel (u - d, v) of the right camera see the same 3D point
    (wherever it is not occluded in the right view): checks the baseline sign and the rectification."""
    out, cfg, world = seq
    calib = read_calib(out / "calib.txt")
    K = calib["P2"].reshape(3, 4)[:, :3]
    b = calib["baseline"][0]
    stamps, cams = read_tum(out / "camera_poses.tum")
    disp = read_disp(out / "disp_gt" / "000001.png")
    T_left = cams[1]
    T_right = T_left @ np.array([[1, 0, 0, b], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    vv, uu = np.nonzero(np.isfinite(disp))
    sel = np.random.default_rng(1).choice(len(vv), 3000, replace=False)
    u, v = uu[sel].astype(float), vv[sel].astype(float)
    d = disp[vv[sel], uu[sel]]
    Z = K[0, 0] * b / d
    Xc = np.c_[(u - K[0, 2]) * Z / K[0, 0], (v - K[1, 2]) * Z / K[1, 1], Z]
    Xw = Xc @ T_left[:3, :3].T + T_left[:3, 3]
    scene = world.scene_at(stamps[1])
    dirs = np.c_[u - d, v, np.ones_like(u)] @ np.linalg.inv(K).T @ T_right[:3, :3].T
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    dist, ids = scene.cast_rays(T_right[:3, 3], dirs, 1e4)
    Xr = T_right[:3, 3] + dirs * dist[:, None]
    err = np.linalg.norm(Xr - Xw, axis=1)
    tol = 0.01 * Z + 0.02  # 1/256 px quantisation of d
    assert np.mean(err < tol) > 0.9


def test_lead_vehicle_rear_disparity(seq):
    """A known 3D point: the centre of the lead vehicle's rear face, from its pose in the labels."""
    out, cfg, world = seq
    labels = json.loads((out / "labels" / "000000.json").read_text())
    lead = [o for o in world.objects if o.moving and o.cls in ("car", "van", "truck")
            and abs(o.motion(0.0)[1] - (-1.75)) < 1e-9][0]
    box = next(b for b in labels["boxes_3d"] if b["id"] == lead.id)
    yaw = box["yaw_world"]
    c = np.array(box["center_world"])
    l = box["size_lwh"][0]
    rear = c - 0.5 * l * np.array([math.cos(yaw), math.sin(yaw), 0.0])
    calib = read_calib(out / "calib.txt")
    K = calib["P2"].reshape(3, 4)[:, :3]
    f, b = calib["focal"][0], calib["baseline"][0]
    _, cams = read_tum(out / "camera_poses.tum")
    pc = np.linalg.inv(cams[0]) @ np.r_[rear, 1.0]
    uv = K @ pc[:3] / pc[2]
    u, v = int(round(uv[0])), int(round(uv[1]))
    disp = read_disp(out / "disp_gt" / "000000.png")
    assert disp[v, u] == pytest.approx(f * b / pc[2], abs=0.05)
    entry = next(o for o in labels["objects"] if o["id"] == lead.id)
    x0, y0, x1, y1 = entry["box"]
    assert x0 <= u < x1 and y0 <= v < y1


def test_opencv_sgbm_matches_gt(seq):
    """The rendered pair is matchable: OpenCV's StereoSGBM agrees with the GT (bad-2.0 < 10 % on its
    valid pixels, which must cover most of the GT)."""
    out, cfg, _ = seq
    bs = 5
    sgbm = cv2.StereoSGBM_create(minDisparity=0, numDisparities=128, blockSize=bs, P1=8 * bs * bs,
                                 P2=32 * bs * bs, disp12MaxDiff=1, uniquenessRatio=10, speckleWindowSize=100,
                                 speckleRange=2, mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY)
    for k in range(FRAMES):
        left = cv2.imread(str(out / "image_2" / f"{k:06d}.png"), cv2.IMREAD_GRAYSCALE)
        right = cv2.imread(str(out / "image_3" / f"{k:06d}.png"), cv2.IMREAD_GRAYSCALE)
        gt = read_disp(out / "disp_gt" / f"{k:06d}.png")
        est = sgbm.compute(left, right).astype(np.float32) / 16.0
        gt_valid = np.isfinite(gt)
        gt_valid[:, :128] = False  # SGBM cannot match the leftmost numDisparities columns
        valid = gt_valid & (est > 0)
        assert valid.sum() > 0.6 * gt_valid.sum()
        bad2 = np.mean(np.abs(est[valid] - gt[valid]) > 2.0)
        assert bad2 < 0.10, f"frame {k}: bad-2.0 = {bad2:.3f}"


def test_laser_log_matches_direct_cast(seq):
    out, cfg, world = seq
    params, scans = parse_carmen(out / "laser.carmen.log")
    assert len(scans) == FRAMES
    offset = float(params["robot_frontlaser_offset"])
    max_range = float(params["robot_front_laser_max"])
    fov = math.radians(float(params["laser_front_laser_fov"]))
    calib = read_calib(out / "calib.txt")
    T_base_laser = np.r_[calib["T_base_laser"].reshape(3, 4), [[0, 0, 0, 1.0]]]
    assert T_base_laser[0, 3] == pytest.approx(offset)
    stamps, poses = read_tum(out / "poses.tum")
    n_valid = 0
    for k, scan in enumerate(scans):
        r = scan["ranges"]
        assert len(r) == 361
        assert scan["t"] == pytest.approx(stamps[k])
        # FLASER pose = odometry pose + the laser offset along the heading.
        ox, oy, oth = scan["odom"]
        assert scan["pose"][0] == pytest.approx(ox + offset * math.cos(oth), abs=1e-5)
        assert scan["pose"][1] == pytest.approx(oy + offset * math.sin(oth), abs=1e-5)
        T = poses[k] @ T_base_laser
        yaw = math.atan2(T[1, 0], T[0, 0])
        ang = yaw + np.linspace(-fov / 2, fov / 2, len(r))
        dist, ids = world.scene_at(stamps[k]).cast_rays(T[:3, 3], np.c_[np.cos(ang), np.sin(ang), 0 * ang],
                                                        max_range)
        ret = r <= max_range
        hit = np.isfinite(dist)
        # Every return is a real surface within the noise; misses are never reported as returns.
        assert np.all(hit[ret])
        err = np.abs(r[ret] - dist[ret])
        assert np.mean(err < 0.04) > 0.99 and err.max() < 0.1
        # Dropouts are rare.
        assert np.mean(~ret & hit) < 0.05
        n_valid += ret.sum()
    assert n_valid > 100 * FRAMES


def test_labels_and_occupancy_match_object_poses(seq):
    out, cfg, world = seq
    labels = json.loads((out / "labels" / "000002.json").read_text())
    assert len(labels["boxes_3d"]) == len(world.objects)
    classes = {o["class"] for o in labels["objects"]}
    assert {"car", "pedestrian", "building"} <= classes
    for o in labels["objects"]:
        assert 0.0 <= o["occluded"] <= 1.0 and 0.0 <= o["truncated"] <= 1.0
        assert o["visible_pixels"] <= o["pixels"]
        if o["box_visible"] is not None:  # the visible part lies inside the full silhouette box
            a, b = o["box_visible"], o["box"]
            assert a[0] >= b[0] and a[1] >= b[1] and a[2] <= b[2] and a[3] <= b[3]
    occ = np.load(out / "occupancy_gt.npz")
    res, (ox, oy) = float(occ["resolution"]), occ["origin"]
    grid = occ["frames"][2]
    t = labels["timestamp"]
    for ob in world.objects:
        if ob.cls not in ("car", "van", "truck"):
            continue
        T = ob.pose(world.path, t)
        i, j = int((T[1, 3] - oy) // res), int((T[0, 3] - ox) // res)
        if 0 <= i < grid.shape[0] and 0 <= j < grid.shape[1]:
            assert grid[i, j] == 1
    # Static obstacles are in every frame's grid; the ego lane between the ego vehicle and the lead
    # vehicle is free.
    assert np.all(grid >= occ["static"]) and grid.mean() < 0.5
    lead = min((o for o in world.objects if o.moving and abs(o.motion(t)[1] + 1.75) < 1e-9),
               key=lambda o: o.motion(t)[0])
    s_ego = world.ego_s0 + cfg.ego_speed * t
    s_lead = lead.motion(t)[0] - lead.size[0] / 2
    assert s_lead - s_ego > 5
    for s in np.linspace(s_ego + 1.0, s_lead - 1.0, 20):
        x, y, _ = world.path.point(s, -1.75)
        assert grid[int((y - oy) // res), int((x - ox) // res)] == 0


def _digest(d: Path) -> dict[str, str]:
    return {str(p.relative_to(d)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(d.rglob("*")) if p.is_file()}


def test_same_seed_same_bytes(tmp_path):
    cfg = StreetConfig(frames=2, seed=11)
    cfg.camera.width, cfg.camera.height = 320, 180
    import holoscene

    generate_street(tmp_path / "a", cfg, progress=False)
    n_threads = holoscene.get_num_threads()
    try:
        holoscene.set_num_threads(1)  # the thread count must not change a byte either
        generate_street(tmp_path / "b", cfg, progress=False)
    finally:
        holoscene.set_num_threads(n_threads)
    a, b = _digest(tmp_path / "a"), _digest(tmp_path / "b")
    assert len(a) > 10 and a == b
    cfg.seed = 12
    generate_street(tmp_path / "c", cfg, progress=False)
    c = _digest(tmp_path / "c")
    assert c["image_2/000000.png"] != a["image_2/000000.png"]


def test_world_is_deterministic_and_valid():
    a, b = build_world(StreetConfig(seed=5)), build_world(StreetConfig(seed=5))
    assert [o.cls for o in a.objects] == [o.cls for o in b.objects]
    assert {"car", "pedestrian", "tree", "pole", "building"} <= {o.cls for o in a.objects}
    with pytest.raises(ValueError, match="frames"):
        build_world(StreetConfig(frames=0))


def test_cli_sim_street(tmp_path, capsys):
    from holoscene.cli import main

    out = tmp_path / "cli"
    rc = main(["sim", "street", "--frames", "2", "--seed", "4", "--width", "160", "--height", "96",
               "--out", str(out), "--no-progress"])
    assert rc == 0
    assert cv2.imread(str(out / "image_3" / "000001.png")).shape == (96, 160, 3)
    assert len(read_tum(out / "poses.tum")[0]) == 2
    cfg = json.loads((out / "sim_config.json").read_text())
    assert cfg["seed"] == 4 and cfg["camera"]["width"] == 160
    assert main(["sim", "street", "--frames", "0", "--out", str(tmp_path / "bad"), "--no-progress"]) == 2
    # A YAML config round trip through the CLI.
    import yaml

    from holoscene.sim.street import StreetConfig

    conf = StreetConfig(frames=1, seed=9)
    conf.camera.width, conf.camera.height = 96, 64
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(conf.to_dict()))
    assert main(["sim", "street", "--config", str(tmp_path / "c.yaml"), "--out",
                 str(tmp_path / "y"), "--no-progress"]) == 0
    assert cv2.imread(str(tmp_path / "y" / "image_2" / "000000.png")).shape == (64, 96, 3)
    assert StreetConfig.from_dict(json.loads((tmp_path / "y" / "sim_config.json").read_text())) == conf
    (tmp_path / "bad.yaml").write_text("no_such_field: 1\n")
    assert main(["sim", "street", "--config", str(tmp_path / "bad.yaml"), "--out", str(tmp_path / "z"),
                 "--no-progress"]) == 2


def test_corner_rig_robotlaser1_matches_direct_cast(tmp_path):
    """Optional rig of four corner scanners (ROBOTLASER1): ranges agree with casts from the mount poses,
    and enabling it does not change the front log."""
    cfg = StreetConfig(frames=2, seed=2)
    cfg.camera.width, cfg.camera.height = 96, 64
    base = tmp_path / "front"
    generate_street(base, cfg, progress=False)
    cfg.laser.corner_rig = True
    out = tmp_path / "corners"
    world = generate_street(out, cfg, progress=False)
    assert (out / "laser.carmen.log").read_bytes() == (base / "laser.carmen.log").read_bytes()
    msgs = [ln.split() for ln in (out / "laser_corners.carmen.log").read_text().splitlines()
            if ln.startswith("ROBOTLASER1")]
    assert len(msgs) == 4 * 2
    stamps, poses = read_tum(out / "poses.tum")
    for i, tok in enumerate(msgs):
        k, corner = divmod(i, 4)
        start, fov, res, max_range = map(float, tok[2:6])
        n = int(tok[8])
        r = np.array(list(map(float, tok[9:9 + n])))
        assert int(tok[9 + n]) == 0  # no remissions
        tail = tok[10 + n:]
        assert len(tail) == 14
        assert float(tail[11]) == pytest.approx(stamps[k])
        cx, cy, cyaw = cfg.laser.corners[corner]
        T = poses[k] @ np.array([[math.cos(math.radians(cyaw)), -math.sin(math.radians(cyaw)), 0, cx],
                                 [math.sin(math.radians(cyaw)), math.cos(math.radians(cyaw)), 0, cy],
                                 [0, 0, 1, cfg.laser.height], [0, 0, 0, 1]])
        yaw = math.atan2(T[1, 0], T[0, 0])
        ang = yaw + start + res * np.arange(n)
        assert start + res * (n - 1) == pytest.approx(start + fov, abs=1e-6)
        dist, _ = world.scene_at(stamps[k]).cast_rays(T[:3, 3], np.c_[np.cos(ang), np.sin(ang), 0 * ang], max_range)
        ret = r <= max_range
        assert ret.sum() > 20
        assert np.all(np.isfinite(dist[ret])) and np.mean(np.abs(r[ret] - dist[ret]) < 0.04) > 0.98


def test_kitti_3d_fields_enclose_the_2d_silhouette(seq):
    """Rebuild each object's 3D box from the KITTI-style fields (location_cam = bottom centre,
    dimensions_hwl, rotation_y) with the KITTI corner convention, project it with P2: the 2D silhouette box
    lies inside the projection."""
    out, cfg, _ = seq
    P2 = read_calib(out / "calib.txt")["P2"].reshape(3, 4)
    labels = json.loads((out / "labels" / "000001.json").read_text())
    checked = 0
    for o in labels["objects"]:
        h, w, l = o["dimensions_hwl"]
        ry = o["rotation_y"]
        R = np.array([[math.cos(ry), 0, math.sin(ry)], [0, 1, 0], [-math.sin(ry), 0, math.cos(ry)]])
        x = np.array([1, 1, -1, -1, 1, 1, -1, -1]) * l / 2
        y = np.array([0, 0, 0, 0, -h, -h, -h, -h])
        z = np.array([1, -1, -1, 1, 1, -1, -1, 1]) * w / 2
        corners = R @ np.vstack([x, y, z]) + np.array(o["location_cam"])[:, None]
        if corners[2].min() < 0.5:
            continue
        uvw = P2 @ np.vstack([corners, np.ones(8)])
        u, v = uvw[0] / uvw[2], uvw[1] / uvw[2]
        x0, y0, x1, y1 = o["box"]
        assert x0 >= u.min() - 1.5 and x1 <= u.max() + 1.5, o
        assert y0 >= v.min() - 1.5 and y1 <= v.max() + 1.5, o
        # and the silhouette fills a good part of it (the box is tight, not arbitrary)
        if o["truncated"] == 0 and o["class"] in ("car", "van", "truck"):
            assert (x1 - x0) * (y1 - y0) > 0.3 * (u.max() - u.min()) * (v.max() - v.min())
        checked += 1
    assert checked > 10


# ---- pedestrians: articulated people --------------------------------------------------------------------
def _pedestrians(world):
    return [o for o in world.objects if o.cls == "pedestrian"]


def test_pedestrians_are_built_from_limb_parts():
    from holoscene.sim.street import models as W

    heights, children, shirts, skins = [], 0, set(), set()
    for seed in (3, 5, 7):
        world = build_world(StreetConfig(seed=seed, n_pedestrians=20))
        for ob in _pedestrians(world):
            parts = ob.parts_at(0.7)
            names = [p.name for p in parts]
            # 23 body parts in a fixed order, then optional hair (and long hair)
            assert names[:len(W.PEDESTRIAN_PARTS)] == list(W.PEDESTRIAN_PARTS)
            assert len(W.PEDESTRIAN_PARTS) <= len(parts) <= len(W.PEDESTRIAN_PARTS) + 2
            assert set(names[len(W.PEDESTRIAN_PARTS):]) <= {"hair", "long_hair"}
            by = {p.name: p for p in parts}
            assert by["head"].kind == "sphere"
            for side in "lr":
                for limb in ("upper_arm", "forearm", "thigh", "shin"):
                    assert by[f"{side}_{limb}"].kind == "cylinder"
            assert by["chest"].kind == "box" and by["l_foot"].kind == "box"
            # the limbs hang at the sides: left parts at +y, right at -y
            assert by["l_upper_arm"].T_obj_part[1, 3] > 0 > by["r_upper_arm"].T_obj_part[1, 3]
            assert by["l_thigh"].T_obj_part[1, 3] > 0 > by["r_thigh"].T_obj_part[1, 3]
            H = ob.attributes["height"]
            assert ob.size[2] == pytest.approx(H)
            assert (1.0 <= H <= 1.45) if ob.attributes["child"] else (1.5 <= H <= 1.95)
            heights.append(H)
            children += ob.attributes["child"]
            shirts.add(by["chest"].material)
            skins.add(by["head"].material)
    assert children >= 2 and len(heights) - children >= 20
    assert max(heights) - min(heights) > 0.5 and len(shirts) >= 6 and len(skins) >= 3


def test_walking_pedestrian_limb_poses_change_with_the_gait_phase():
    world = build_world(StreetConfig(seed=3, n_pedestrians=20))
    walkers = [o for o in _pedestrians(world) if o.moving]
    standing = [o for o in _pedestrians(world) if not o.moving]
    assert walkers and standing

    def knee_x(ob, t, side):
        by = {p.name: p for p in ob.parts_at(t)}
        return by[f"{side}_knee"].T_obj_part[0, 3], by[f"{side}_hand"].T_obj_part[0, 3]

    for ob in walkers:
        dt = 1.0 / world.config.fps
        xs = [knee_x(ob, k * dt, "l")[0] for k in range(10)]
        assert np.ptp(xs) > 0.05 * ob.attributes["height"]  # the legs swing from frame to frame
        period = ob.attributes["stride"] / ob.attributes["speed"]  # one gait cycle per stride walked
        assert 0.7 < period < 2.0
        for t in (0.0, 0.33, 1.7):
            a = ob.parts_at(t)
            for p, q in zip(a, ob.parts_at(t + period)):
                np.testing.assert_allclose(p.T_obj_part, q.T_obj_part, atol=1e-9)
            # half a cycle later the left and right legs (and arms) have swapped
            lk, lh = knee_x(ob, t, "l")
            rk, rh = knee_x(ob, t + period / 2, "r")
            assert lk == pytest.approx(rk, abs=1e-9) and lh == pytest.approx(rh, abs=1e-9)
            # the arms swing against the legs of their side
            lk, lh = knee_x(ob, t, "l")
            rk, rh = knee_x(ob, t, "r")
            if abs(lk - rk) > 0.05:
                assert (lk - rk) * (lh - rh) < 0
    for ob in standing:
        for p, q in zip(ob.parts_at(0.0), ob.parts_at(2.5)):
            np.testing.assert_array_equal(p.T_obj_part, q.T_obj_part)


def test_pedestrian_3d_box_bounds_every_pose():
    """Every part of every pedestrian at any time lies inside its 3D box (object frame: centred in x, y,
    from the ground to the height) and the stance foot is on the ground."""
    from holoscene.sim.street import models as W

    world = build_world(StreetConfig(seed=4, n_pedestrians=25))
    for ob in _pedestrians(world):
        l, w, h = ob.size
        assert 0.3 < l < 1.2 and 0.3 < w < 0.75
        for t in np.linspace(0.0, 3.0, 37):
            b = np.array([W._part_bounds(p) for p in ob.parts_at(t)])  # (P, 2, 3)
            lo, hi = b[:, 0].min(0), b[:, 1].max(0)
            assert lo[0] >= -l / 2 and hi[0] <= l / 2 and lo[1] >= -w / 2 and hi[1] <= w / 2
            assert lo[2] == pytest.approx(0.0, abs=1e-9) and hi[2] <= h + 1e-9
        # it stands on the surface (its feet on the sidewalk, not sunk into it; on the road when crossing)
        for t in (0.0, 1.0, 3.0):
            _, d, yaw = ob.motion(t)
            z = ob.pose(world.path, t)[2, 3]
            if yaw != math.pi / 2:  # walking along (or standing on) the sidewalk
                assert z == W.CURB_H
            else:
                assert z == (W.CURB_H if W.CURB_IN <= abs(d) <= W.WALK_OUT else 0.0)


def test_pedestrian_label_boxes_are_their_rendered_pixels(seq):
    """Re-render each frame: a pedestrian's box_visible / visible_pixels are the bbox / count of the pixels
    of its instance id, its box the bbox of its pixels when rendered alone, and both lie inside the
    projection of its 3D box."""
    out, cfg, world = seq
    K = read_calib(out / "calib.txt")["P2"].reshape(3, 4)[:, :3]
    stamps, cams = read_tum(out / "camera_poses.tum")
    W_, H_ = cfg.camera.width, cfg.camera.height
    checked = 0
    for k in range(FRAMES):
        labels = json.loads((out / "labels" / f"{k:06d}.json").read_text())
        ids = world.scene_at(stamps[k]).cast_camera(K, cams[k], W_, H_).object_id
        for o in labels["objects"]:
            if o["class"] != "pedestrian":
                continue
            ys, xs = np.nonzero(ids == o["id"])
            assert len(xs) == o["visible_pixels"]
            if len(xs):
                assert o["box_visible"] == [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]
            alone = world.scene_at(stamps[k], only=o["id"]).cast_camera(K, cams[k], W_, H_).object_id == o["id"]
            ys, xs = np.nonzero(alone)
            assert abs(len(xs) - o["pixels"]) <= max(2, 0.002 * o["pixels"])
            assert np.abs(np.array(o["box"]) - [xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]).max() <= 1
            if o["occluded"] == 0:
                assert o["box"] == o["box_visible"]
            # the 3D box (KITTI fields) projects around every silhouette pixel
            h, w, l = o["dimensions_hwl"]
            ry = o["rotation_y"]
            R = np.array([[math.cos(ry), 0, math.sin(ry)], [0, 1, 0], [-math.sin(ry), 0, math.cos(ry)]])
            c = R @ np.vstack([np.array([1, 1, -1, -1, 1, 1, -1, -1]) * l / 2, [0, 0, 0, 0, -h, -h, -h, -h],
                               np.array([1, -1, -1, 1, 1, -1, -1, 1]) * w / 2]) + np.array(o["location_cam"])[:, None]
            uv = K @ c
            u, v = uv[0] / uv[2], uv[1] / uv[2]
            assert xs.min() >= u.min() - 1 and xs.max() <= u.max() + 1
            assert ys.min() >= v.min() - 1 and ys.max() <= v.max() + 1
            checked += 1
    assert checked >= 3


def test_pedestrians_are_deterministic_for_a_seed():
    a, b = build_world(StreetConfig(seed=8)), build_world(StreetConfig(seed=8))
    for pa, pb in zip(_pedestrians(a), _pedestrians(b)):
        assert pa.size == pb.size and pa.attributes == pb.attributes
        for p, q in zip(pa.parts_at(1.3), pb.parts_at(1.3)):
            assert (p.kind, p.params, p.material, p.name) == (q.kind, q.params, q.material, q.name)
            np.testing.assert_array_equal(p.T_obj_part, q.T_obj_part)

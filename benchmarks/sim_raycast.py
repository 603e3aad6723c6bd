"""Ray caster benchmark: holoscene.sim (C++, SAH BVH, OpenMP) vs a vectorised numpy brute-force caster
(every ray against every primitive) on the same scene, plus the street simulator's per-frame cost.

    python3 benchmarks/sim_raycast.py [--repeats 5]

Prints median wall times and the agreement of the two casters (fraction of pixels with the same
primitive id, max depth difference)."""
from __future__ import annotations

import argparse
import time

import numpy as np

import holoscene
from holoscene.sim.render import Scene

R_WORLD_CAM = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)


def make_scene(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    sc = Scene()
    prims = [("plane", np.array([0.0, 0, 0]), np.array([0.0, 0, 1]))]
    sc.add_plane([0, 0, 0], [0, 0, 1], 0)
    for i in range(n):
        c = np.array([rng.uniform(4, 80), rng.uniform(-15, 15), rng.uniform(0, 3)])
        if i % 2 == 0:
            a = rng.uniform(-np.pi, np.pi)
            T = np.eye(4)
            T[:3, :3] = [[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]]
            T[:3, 3] = c
            size = rng.uniform(0.5, 4, 3)
            sc.add_box(T, size, 1)
            prims.append(("box", T, size))
        else:
            r = rng.uniform(0.3, 1.5)
            sc.add_sphere(c, r, 2)
            prims.append(("sphere", c, r))
    return sc, prims


def numpy_cast(prims, origin, dirs):
    """Brute force: closest hit of every ray against every primitive (vectorised over rays)."""
    n = len(dirs)
    best = np.full(n, np.inf)
    ids = np.full(n, -1, np.int32)
    for pid, p in enumerate(prims):
        if p[0] == "plane":
            _, pt, nrm = p
            den = dirs @ nrm
            with np.errstate(divide="ignore", invalid="ignore"):
                t = ((pt - origin) @ nrm) / den
            t[~(t > 0)] = np.inf
        elif p[0] == "sphere":
            _, c, r = p
            oc = origin - c
            b = dirs @ oc
            disc = b * b - (oc @ oc - r * r)
            sq = np.sqrt(np.maximum(disc, 0))
            t = -b - sq
            t = np.where(t > 0, t, -b + sq)
            t[(disc < 0) | ~(t > 0)] = np.inf
        else:
            _, T, size = p
            R, c = T[:3, :3], T[:3, 3]
            o = R.T @ (origin - c)
            d = dirs @ R
            half = size / 2
            with np.errstate(divide="ignore", invalid="ignore"):
                t1 = (-half - o) / d
                t2 = (half - o) / d
            tn = np.nanmax(np.minimum(t1, t2), axis=1)
            tf = np.nanmin(np.maximum(t1, t2), axis=1)
            t = np.where(tn > 0, tn, tf)
            t[(tn > tf) | ~(t > 0)] = np.inf
        closer = t < best
        best[closer] = t[closer]
        ids[closer] = pid
    return best, ids


def median_time(f, repeats):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    W, H = 640, 480
    K = np.array([[500.0, 0, (W - 1) / 2], [0, 500.0, (H - 1) / 2], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = R_WORLD_CAM
    T[:3, 3] = [0, 0, 1.3]
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    dirs = np.stack([u.ravel(), v.ravel(), np.ones(u.size)], 1) @ np.linalg.inv(K).T @ T[:3, :3].T
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    print(f"camera {W}x{H} ({W * H} rays), median of {args.repeats} runs, hardware threads "
          f"{holoscene.hardware_threads()}")
    print(f"{'primitives':>10} | {'holoscene 1 thr':>15} | {'holoscene 2 thr':>15} | {'numpy brute force':>17} | "
          f"{'speed-up (1 thr)':>16} | {'same id':>7} | {'max |dt|':>9}")
    for n in (30, 300, 1000):
        sc, prims = make_scene(n)
        sc.build()
        res = {}
        for th in (1, 2):
            holoscene.set_num_threads(th)
            res[th] = median_time(lambda: sc.cast_camera(K, T, W, H), args.repeats)
        h = sc.cast_camera(K, T, W, H)
        reps = 1 if n >= 1000 else (max(1, args.repeats // 2) if n >= 300 else args.repeats)
        t_np = median_time(lambda: numpy_cast(prims, T[:3, 3], dirs), reps)
        best, ids = numpy_cast(prims, T[:3, 3], dirs)
        same = np.mean(ids == h.prim_id.ravel())
        both = np.isfinite(best) & np.isfinite(h.distance.ravel())
        dt = np.max(np.abs(best[both] - h.distance.ravel()[both])) if both.any() else 0.0
        print(f"{n + 1:>10} | {res[1] * 1e3:>12.1f} ms | {res[2] * 1e3:>12.1f} ms | {t_np * 1e3:>14.1f} ms | "
              f"{t_np / res[1]:>15.1f}x | {same:>7.4f} | {dt:>9.2e}")

    # Street simulator cost per frame (both views, shading, shadows, laser, labels, files).
    import tempfile

    from holoscene.sim.street import StreetConfig, generate_street

    holoscene.set_num_threads(0)
    with tempfile.TemporaryDirectory() as tmp:
        frames = 10
        t = time.perf_counter()
        generate_street(tmp, StreetConfig(frames=frames), progress=False)
        dt = time.perf_counter() - t
    print(f"\nstreet simulator, 640x360 stereo + laser + labels, {frames} frames, all threads: "
          f"{dt / frames:.2f} s/frame ({dt:.1f} s)")


if __name__ == "__main__":
    main()

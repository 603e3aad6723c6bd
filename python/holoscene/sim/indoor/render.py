"""Rendering of the indoor world with the ray caster (:mod:`holoscene.sim.render`): shaded, textured RGB
(AprilTag quads textured from the real family bitmaps through the hit's primitive-local coordinates), RGB-D
depth with a Kinect-like noise model, instance masks and per-object 2D ground truth (modal box, occlusion,
truncation)."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...detect.apriltag import apriltag_bitmap
from ..render import Scene
from .config import DepthNoise
from .models import Part
from .world import TAG_FAMILY, IndoorWorld

__all__ = ["RenderedWorld", "build_render_world"]

TEXTURES = ("plain", "wood", "floor", "tiles", "carpet", "wall", "screen", "fabric", "foliage", "tag")

def _hash01(a: np.ndarray, b: np.ndarray, c: np.ndarray | int = 0) -> np.ndarray:
    h = (a.astype(np.int64) * 73856093) ^ (b.astype(np.int64) * 19349663) ^ (np.asarray(c, np.int64) * 83492791)
    h = (h ^ (h >> 13)) * 1274126177
    return ((h >> 8) & 0xFFFF).astype(np.float32) / 65535.0


@dataclass
class RenderedWorld:
    """The world as a ray-casting scene plus per-material shading data."""

    world: IndoorWorld
    scene: Scene
    colors: np.ndarray            # (M, 3) float32 base colour per material
    texture: np.ndarray           # (M,) int texture code (index in TEXTURES)
    tag_of_material: np.ndarray   # (M,) tag id or -1
    tag_size: np.ndarray          # (M,) tag side length (m) or 0
    object_scenes: dict = field(default_factory=dict)  # object index -> Scene with that object only
    tag_bitmaps: dict = field(default_factory=dict)

    def room_lights(self) -> np.ndarray:
        """(R, 3) light positions: the centre of each room, 0.2 m below the ceiling."""
        return np.array([[(r.x0 + r.x1) / 2, (r.y0 + r.y1) / 2, r.height - 0.2] for r in self.world.rooms])

    # ---- RGB ------------------------------------------------------------------------------------------
    def shade(self, hits, T_world_cam: np.ndarray, rng: np.random.Generator | None = None,
              pixel_noise: float = 2.0, shadows: bool = True) -> np.ndarray:
        """(H, W, 3) uint8 RGB: textured base colour x (ambient + Lambert from the room's ceiling light, with
        cast shadows traced to that light when ``shadows``)."""
        valid = hits.prim_id >= 0
        mat = np.where(valid, hits.material, 0)
        base = self.colors[mat].copy()
        tex = self.texture[mat]
        if valid.all():
            P, L = hits.point, hits.local
        else:
            P = np.where(valid[..., None], hits.point, 0.0)
            L = np.where(valid[..., None], hits.local, 0.0)
        f = np.ones(mat.shape, np.float32)
        code = {n: i for i, n in enumerate(TEXTURES)}
        m = tex == code["wood"]
        if m.any():
            u = L[..., 0][m] + L[..., 1][m] * 0.3
            f[m] = 0.95 + 0.05 * np.sin(160.0 * u + 3.0 * np.sin(9.0 * (L[..., 2][m] + L[..., 1][m])))
        m = tex == code["floor"]
        if m.any():
            plank = np.floor(P[..., 1][m] / 0.18)
            seg = np.floor((P[..., 0][m] + 0.37 * plank) / 1.2)
            f[m] = (0.82 + 0.3 * _hash01(plank, seg)) * (0.95 + 0.05 * np.sin(70 * P[..., 0][m]))
            edge = (np.abs(P[..., 1][m] / 0.18 - np.round(P[..., 1][m] / 0.18)) < 0.03)
            f[m] = np.where(edge, 0.6, f[m])
        m = tex == code["tiles"]
        if m.any():
            gx = np.abs(P[..., 0][m] / 0.3 - np.round(P[..., 0][m] / 0.3)) < 0.04
            gy = np.abs(P[..., 1][m] / 0.3 - np.round(P[..., 1][m] / 0.3)) < 0.04
            f[m] = np.where(gx | gy, 0.65, 0.95 + 0.08 * _hash01(np.floor(P[..., 0][m] / 0.3),
                                                                 np.floor(P[..., 1][m] / 0.3)))
        m = tex == code["carpet"]
        if m.any():
            f[m] = 0.88 + 0.12 * _hash01(np.floor(P[..., 0][m] / 0.01), np.floor(P[..., 1][m] / 0.01))
        m = tex == code["wall"]
        if m.any():
            f[m] = 0.96 + 0.04 * np.sin(2.3 * P[..., 0][m] + 1.7 * P[..., 1][m]) * np.sin(1.9 * P[..., 2][m])
        m = tex == code["fabric"]
        if m.any():
            f[m] = 0.96 + 0.04 * np.sin(250 * L[..., 0][m]) * np.sin(250 * (L[..., 1][m] + L[..., 2][m]))
        m = tex == code["foliage"]
        if m.any():
            q = np.floor(L[m] / 0.02)
            f[m] = 0.6 + 0.6 * _hash01(q[:, 0], q[:, 1], q[:, 2])
        m = tex == code["screen"]
        if m.any():
            base[m] = np.array([20, 24, 32], np.float32) + 25 * np.clip(L[..., 2][m] * 3, 0, 1)[:, None]
        m = tex == code["tag"]
        if m.any():
            mats = mat[m]
            vals = np.empty(mats.shape, np.float32)
            for mid in np.unique(mats):
                sel = mats == mid
                bmp = self.tag_bitmaps[int(self.tag_of_material[mid])]
                S = bmp.shape[0]
                size = self.tag_size[mid]
                lx, ly = L[..., 0][m][sel], L[..., 1][m][sel]
                col = np.clip(np.floor((lx / size + 0.5) * S), 0, S - 1).astype(int)
                row = np.clip(np.floor((ly / size + 0.5) * S), 0, S - 1).astype(int)
                vals[sel] = np.where(bmp[row, col] > 127, 235.0, 22.0)
            base[m] = vals[:, None]
        base *= f[..., None]
        # Lighting: ceiling light of the room the point is in.
        lights = self.room_lights()
        x_edges = np.array([r.x1 for r in self.world.rooms[:-1]])
        # Room of each point, decided 1 cm off the surface towards the camera (wall faces lie on room edges).
        room_idx = np.searchsorted(x_edges, P[..., 0] + 0.01 * hits.normal[..., 0])
        Lp = lights[room_idx] - P
        dist = np.linalg.norm(Lp, axis=-1) + 1e-9
        cos = np.clip(np.sum(hits.normal * Lp, axis=-1) / dist, 0.0, None)  # normals face the camera
        if shadows:
            # Cast from each room light towards its lit points: shadowed where something is hit first.
            lit = valid & (cos > 0)
            for k in range(len(lights)):
                sel = lit & (room_idx == k)
                if not sel.any():
                    continue
                dirs = -Lp[sel]
                hit_d, _ = self.scene.cast_rays(lights[k], dirs, 100.0)
                shadowed = hit_d < dist[sel] - 0.01  # 1 cm: no acne on faces grazing or touching a wall
                cos[np.flatnonzero(sel.ravel())[shadowed] // cos.shape[1],
                    np.flatnonzero(sel.ravel())[shadowed] % cos.shape[1]] *= 0.15
        light = 0.42 + 0.7 * cos / (1.0 + 0.06 * dist ** 2)
        img = base * light[..., None]
        if rng is not None and pixel_noise > 0:
            img += rng.normal(0.0, pixel_noise, img.shape)
        img[~valid] = 0
        return np.clip(np.rint(img), 0, 255).astype(np.uint8)

    # ---- depth ----------------------------------------------------------------------------------------
    def sensor_depth(self, hits, T_world_cam: np.ndarray, K: np.ndarray, noise: DepthNoise,
                     rng: np.random.Generator) -> np.ndarray:
        """(H, W) float32 depth in metres, NaN = no measurement."""
        z = hits.depth.astype(np.float64)
        valid = np.isfinite(z)
        if not noise.enabled:
            return np.where(valid, z, np.nan).astype(np.float32)
        ray = np.where(valid[..., None], hits.point, 0.0) - T_world_cam[:3, 3]
        ray /= np.linalg.norm(ray, axis=-1, keepdims=True) + 1e-12
        cos = np.abs(np.sum(ray * hits.normal, axis=-1))
        zz = np.where(valid, z, 0.0)
        valid &= (zz >= noise.min_range) & (zz <= noise.max_range) & (cos >= noise.min_cos_incidence)
        jump = np.zeros(z.shape, bool)
        zf = np.where(np.isfinite(z), z, 1e3)
        for axis in (0, 1):
            d = np.abs(np.diff(zf, axis=axis)) > noise.edge_threshold * np.minimum(
                np.delete(zf, -1, axis=axis), np.delete(zf, 0, axis=axis))
            if axis == 0:
                jump[:-1] |= d
                jump[1:] |= d
            else:
                jump[:, :-1] |= d
                jump[:, 1:] |= d
        u = rng.random(z.shape)
        valid &= ~(jump & (u < noise.edge_dropout))
        valid &= rng.random(z.shape) >= noise.dropout
        zn = zz + rng.normal(0.0, 1.0, z.shape) * noise.sigma_coeff * zz ** 2
        if noise.disparity_step > 0:
            fb = K[0, 0] * noise.baseline
            disp = fb / np.maximum(zn, 1e-6)
            disp = np.round(disp / noise.disparity_step) * noise.disparity_step
            zn = fb / np.maximum(disp, 1e-9)
        return np.where(valid, zn, np.nan).astype(np.float32)

    # ---- 2D ground truth ------------------------------------------------------------------------------
    def ground_truth_2d(self, hits, T_world_cam: np.ndarray, K: np.ndarray, min_pixels: int = 20,
                        exclude: tuple[str, ...] = ("door",), samples: int = 40) -> list[dict]:
        """Per visible object: gt_id, category, modal box (visible pixels), visible_pixels, occlusion
        (hidden fraction of the object's own silhouette inside the image) and truncation (fraction of the
        silhouette outside the image), measured by casting the object alone on a sample grid."""
        H, W = hits.prim_id.shape
        inst = hits.object_id
        out = []
        ids, counts = np.unique(inst[inst >= 0], return_counts=True)
        R, t = T_world_cam[:3, :3], T_world_cam[:3, 3]
        Kinv = np.linalg.inv(K)
        for oid, cnt in zip(ids, counts):
            obj = self.world.objects[int(oid)]
            if obj.category in exclude or cnt < min_pixels:
                continue
            vs, us = np.nonzero(inst == oid)
            box = [float(us.min()), float(vs.min()), float(us.max() + 1), float(vs.max() + 1)]
            if box[2] - box[0] < 3 or box[3] - box[1] < 3:
                continue
            corners = obj.box().corners()
            pc = (corners - t) @ R
            if np.all(pc[:, 2] > 0.05):
                uv = (pc @ K.T)[:, :2] / pc[:, 2:3]
                u0, v0 = np.floor(uv.min(0))
                u1, v1 = np.ceil(uv.max(0))
                u0, u1 = max(u0, -W), min(u1, 2 * W)
                v0, v1 = max(v0, -H), min(v1, 2 * H)
            else:
                u0, v0, u1, v1 = -W / 2, -H / 2, 1.5 * W, 1.5 * H
            step = max(1, int(math.ceil(max(u1 - u0, v1 - v0) / samples)))
            gu, gv = np.meshgrid(np.arange(u0, u1 + 1, step), np.arange(v0, v1 + 1, step))
            gu, gv = gu.ravel(), gv.ravel()
            d = np.column_stack([gu, gv, np.ones_like(gu)]) @ Kinv.T @ R.T
            dist, _ = self.object_scenes[int(oid)].cast_rays(t, d, 50.0)
            self_hit = np.isfinite(dist)
            inside = (gu >= 0) & (gu < W) & (gv >= 0) & (gv < H)
            n_self, n_in = int(self_hit.sum()), int((self_hit & inside).sum())
            if n_in:
                gi = gv[self_hit & inside].astype(int), gu[self_hit & inside].astype(int)
                vis = int((inst[gi] == oid).sum())
                occlusion = 1.0 - vis / n_in
            else:
                occlusion = 0.0
            truncation = 1.0 - n_in / n_self if n_self else 0.0
            out.append({"gt_id": obj.id, "category": obj.category, "box": box, "visible_pixels": int(cnt),
                        "occlusion": round(float(np.clip(occlusion, 0, 1)), 4),
                        "truncation": round(float(np.clip(truncation, 0, 1)), 4)})
        return out

    def implausible_mask(self, hits, min_height: float = 1.9) -> np.ndarray:
        """Pixels seeing the ceiling or a wall above ``min_height``: where a small object would float."""
        structure = (hits.prim_id >= 0) & (hits.object_id < 0)
        return structure & (np.nan_to_num(hits.point[..., 2]) > min_height)


def _add_part(scene: Scene, part: Part, T_world_obj: np.ndarray, material: int, object_id: int) -> int:
    T = T_world_obj @ part.T
    if part.shape == "box":
        return scene.add_box(T, part.params, material, object_id)
    if part.shape == "cylinder":
        return scene.add_cylinder(T, part.params[0], part.params[1], material, object_id)
    if part.shape == "sphere":
        return scene.add_sphere(T[:3, 3], part.params[0], material, object_id)
    if part.shape == "quad":
        return scene.add_quad(T, part.params[0], part.params[1], material, object_id)
    raise ValueError(f"unknown part shape {part.shape!r}")


def build_render_world(world: IndoorWorld) -> RenderedWorld:
    """Turn the world into a ray-casting scene (one material per part) plus one scene per object."""
    scene = Scene()
    colors, texture, tag_of, tag_size = [], [], [], []
    code = {n: i for i, n in enumerate(TEXTURES)}

    def material(part: Part) -> int:
        colors.append(part.color)
        texture.append(code.get(part.texture, 0))
        tag_of.append(-1 if part.tag_id is None else part.tag_id)
        tag_size.append(part.params[0] if part.shape == "quad" else 0.0)
        return len(colors) - 1

    eye = np.eye(4)
    for part, _room in world.structure:
        _add_part(scene, part, eye, material(part), -1)
    object_scenes = {}
    for obj in world.objects:
        T = obj.T_world_obj
        own = Scene()
        for part in obj.parts:
            m = material(part)
            _add_part(scene, part, T, m, obj.index)
            _add_part(own, part, T, m, obj.index)
        own.build()
        object_scenes[obj.index] = own
    scene.build()
    bitmaps = {tag.tag_id: apriltag_bitmap(TAG_FAMILY, tag.tag_id) for tag in world.tags}
    return RenderedWorld(world, scene, np.asarray(colors, np.float32), np.asarray(texture, np.int32),
                         np.asarray(tag_of, np.int32), np.asarray(tag_size, np.float64), object_scenes, bitmaps)

"""Sub-pixel refinement of an AprilTag detection and its pose (OpenCV).

libapriltag fits its quad's four edge lines to the segmented boundary, so its corners carry ~0.2-0.4 px of
error, and four corners of a 20-50 px square leave the tilt of a near-frontal tag ill-conditioned (0.2 px is
~4 deg at 52 px). Here the whole tag takes part:

1. the tag's known bitmap is aligned to the image by OpenCV's ECC (``findTransformECC``, a homography that
   maximises the correlation of every template pixel, started at libapriltag's homography). The template is
   drawn in the image's own black and white levels and carries a ring (1.5 cells) of the background measured
   just outside the printed tag, so the blur of the tag's outer edge is modelled rather than mistaken for a
   dim border (which made foreshortened tags too small: 1-2 % too far at 70-78 deg); where that background is
   not uniform or leaves the image, the outermost half cell is cropped instead;
2. the refined homography gives the quad's corners and every cell-grid corner of the quad (81 points for
   tag36h11) as correspondences;
3. ``solvePnPGeneric(SOLVEPNP_IPPE_SQUARE)`` on the four corners gives IPPE's two candidate poses (the
   frontal-plane tilt ambiguity), each polished by ``solvePnPRefineLM`` on all grid points; the one with the
   lower reprojection error wins.

When ECC fails to converge or wanders off (mean corner shift above half a cell), libapriltag's homography is
kept and only steps 2-3 run.
"""
from __future__ import annotations

from dataclasses import dataclass

import operator

import cv2
import numpy as np

from .._validation import number

__all__ = ["RefinedTag", "refine_tag", "pose_candidates"]

_IDEAL = np.array([[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]])  # libapriltag's corner order
_RING_CELLS = 1.5            # background ring of the template, in cells beyond the printed tag
_MAX_BACKGROUND_SPREAD = 0.1  # ring's median absolute deviation, as a fraction of the white-black contrast
_MAX_QUAD_CELLS = 256        # pose_candidates: bound of a quad's cell index (families have ~10)


@dataclass
class RefinedTag:
    """Result of :func:`refine_tag`: homography (ideal tag coordinates [-1, 1]^2 -> pixels), the four
    corners, whether ECC converged, and (with a tag size and K) ``T_cam_tag`` and the RMS reprojection error
    in pixels of the grid points under that pose."""

    homography: np.ndarray
    corners: np.ndarray
    aligned: bool
    T_cam_tag: np.ndarray | None = None
    reprojection_px: float | None = None


def _project(H: np.ndarray, xy: np.ndarray) -> np.ndarray:
    p = np.c_[xy, np.ones(len(xy))] @ H.T
    return p[:, :2] / p[:, 2:3]


def _sample(grey: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Bilinear grey values at pixel points (N, 2); NaN outside the image."""
    x, y = pts[:, 0].astype(np.float32), pts[:, 1].astype(np.float32)
    v = cv2.remap(grey.astype(np.float32), x[:, None], y[:, None], cv2.INTER_LINEAR).ravel()
    h, w = grey.shape
    return np.where((x >= 0) & (y >= 0) & (x <= w - 1) & (y <= h - 1), v, np.nan)


def _levels(grey: np.ndarray, bitmap: np.ndarray, to_image: np.ndarray, ring: float):
    """(black, white, background) grey levels of the tag under ``to_image`` (bitmap cell coordinates ->
    pixels): medians at the cell centres and on a line ``ring / 2`` cells outside the printed tag; None when
    that line leaves the image or the background along it is not uniform (an edge, a texture)."""
    n = bitmap.shape[0]
    cells = np.stack(np.meshgrid(np.arange(n) + 0.5, np.arange(n) + 0.5), -1).reshape(-1, 2)
    vals = _sample(grey, _project(to_image, cells))
    white = bitmap.reshape(-1) >= 128
    if not np.all(np.isfinite(vals)):
        return None
    kb, kw = float(np.median(vals[~white])), float(np.median(vals[white]))
    t = np.linspace(-0.5 * ring, n + 0.5 * ring, 8 * n + 1)
    a, b = np.full_like(t, -0.5 * ring), np.full_like(t, n + 0.5 * ring)
    bg = _sample(grey, _project(to_image, np.r_[np.c_[t, a], np.c_[t, b], np.c_[a, t], np.c_[b, t]]))
    if kw - kb <= 0 or not np.all(np.isfinite(bg)):
        return None
    med = float(np.median(bg))
    if np.median(np.abs(bg - med)) > _MAX_BACKGROUND_SPREAD * (kw - kb):
        return None
    return kb, kw, med


def _align(grey: np.ndarray, bitmap: np.ndarray, quad: tuple[int, int], H0: np.ndarray) -> np.ndarray | None:
    """ECC homography of the bitmap template onto ``grey``, as ideal tag coordinates -> pixels; None if it fails."""
    first, last = quad
    mid, half = (first + last) / 2.0, (last - first) / 2.0
    side = np.mean(np.linalg.norm(np.diff(_project(H0, np.vstack([_IDEAL, _IDEAL[:1]])), axis=0), axis=1))
    # Template sampled about as finely as the image sees the tag (2-16 px per cell), unblurred: ECC's own
    # smoothing is off, so the template edges stay as sharp as a camera's.
    ppc = int(np.clip(round(side / (last - first)), 2, 16))
    n = bitmap.shape[0]
    to_ideal = np.array([[1 / half, 0, -mid / half], [0, 1 / half, -mid / half], [0, 0, 1.0]])
    levels = _levels(grey, bitmap, H0 @ to_ideal, _RING_CELLS)
    if levels is not None:
        # The printed tag's outer edge meets the background; blur and interpolation mix the two over ~1 px,
        # which on a foreshortened axis is a whole cell. A template that ends inside the white border takes
        # that mix for a dimmer border and shrinks the tag (too far by 1-2 % at 70-78 deg). So the template
        # carries a ring of the measured background beyond the border, in the image's own grey levels.
        # (Measured cost: near-frontal tags come out ~0.05 % too near, 0.1 cm at 2 m.)
        kb, kw, bg = levels
        m = -int(round(_RING_CELLS * ppc))
        lv = np.where(bitmap >= 128, kw, kb).astype(np.float32)
        tmpl = cv2.resize(lv, (n * ppc, n * ppc), interpolation=cv2.INTER_NEAREST)
        tmpl = cv2.copyMakeBorder(tmpl, -m, -m, -m, -m, cv2.BORDER_CONSTANT, value=bg)
    else:
        # Background unknown (textured, or off the image): the outermost half cell is cropped instead.
        m = ppc // 2
        tmpl = cv2.resize(bitmap.astype(np.float32), (n * ppc, n * ppc), interpolation=cv2.INTER_NEAREST)[m:-m, m:-m]
    # template pixel centre -> cell coordinates -> ideal tag coordinates
    to_cells = np.array([[1 / ppc, 0, (m + 0.5) / ppc], [0, 1 / ppc, (m + 0.5) / ppc], [0, 0, 1.0]])
    A = to_ideal @ to_cells
    W0 = H0 @ A
    W0 = (W0 / W0[2, 2]).astype(np.float32)
    try:
        _, W = cv2.findTransformECC(tmpl, grey.astype(np.float32), W0, cv2.MOTION_HOMOGRAPHY,
                                    (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-6), None, 1)
    except cv2.error:  # did not converge / degenerate correlation
        return None
    H = W.astype(np.float64) @ np.linalg.inv(A)
    return H / H[2, 2] if np.all(np.isfinite(H)) else None


def refine_tag(grey: np.ndarray, bitmap: np.ndarray, quad: tuple[int, int], homography: np.ndarray,
               tag_size: float | None = None, K: np.ndarray | None = None) -> RefinedTag:
    """Refine one detection on the (H, W) uint8 image ``grey``: ``bitmap`` is the tag's
    :func:`~holoscene.detect.apriltag_bitmap`, ``quad`` its :func:`~holoscene.detect.tag_quad_cells`,
    ``homography`` libapriltag's (ideal coordinates -> pixels, OpenCV pixel centres). With ``tag_size`` (m, the
    quad's side) and ``K`` also the pose (tag frame x right, y down, z into the tag, as libapriltag's)."""
    first, last = quad
    H0 = np.asarray(homography, np.float64)
    corners0 = _project(H0, _IDEAL)
    H = _align(grey, bitmap, quad, H0)
    cell_px = np.mean(np.linalg.norm(corners0 - np.roll(corners0, 1, axis=0), axis=1)) / (last - first)
    if H is not None and np.mean(np.linalg.norm(_project(H, _IDEAL) - corners0, axis=1)) > 0.5 * cell_px:
        H = None  # locked onto something else: keep libapriltag's fit
    aligned = H is not None
    H = H if aligned else H0
    out = RefinedTag(H, _project(H, _IDEAL), aligned)
    if tag_size is None or K is None:
        return out
    cands = pose_candidates(H, quad, tag_size, K)
    if cands:
        out.T_cam_tag, out.reprojection_px = cands[0]
    return out


def pose_candidates(homography: np.ndarray, quad: tuple[int, int], tag_size: float,
                    K: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """IPPE_SQUARE's two poses of the quad under ``homography`` (ideal coordinates -> pixels), each polished by
    LM on every cell-grid corner, as (T_cam_tag, RMS reprojection px), lowest error first. ValueError naming
    ``homography``, ``quad``, ``tag_size`` or ``K`` when one is malformed."""
    H = np.asarray(homography, np.float64)
    if H.shape != (3, 3) or not np.all(np.isfinite(H)):
        raise ValueError(f"homography must be a finite (3, 3) array, got shape {H.shape}")
    try:
        first, last = (operator.index(v) for v in quad)
    except (TypeError, ValueError):
        raise ValueError(f"quad must be two integers (first, last) cell, got {quad!r}") from None
    if not 0 <= first < last <= _MAX_QUAD_CELLS:
        raise ValueError(f"quad must be cells 0 <= first < last <= {_MAX_QUAD_CELLS}, got {(first, last)}")
    if not number(tag_size, "tag_size") > 0:
        raise ValueError(f"tag_size must be > 0 (m), got {tag_size}")
    K = np.asarray(K, np.float64)
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise ValueError(f"K must be a finite (3, 3) camera matrix with fx, fy > 0, got {K.tolist()}")
    half_cells = (last - first) / 2.0
    grid = np.stack(np.meshgrid(np.arange(first, last + 1), np.arange(first, last + 1)), -1).reshape(-1, 2)
    ideal = (grid - (first + last) / 2.0) / half_cells
    image_pts = _project(H, ideal)
    obj = np.c_[ideal * tag_size / 2.0, np.zeros(len(ideal))]
    square = np.c_[_IDEAL * tag_size / 2.0, np.zeros(4)]
    _, rvecs, tvecs, _ = cv2.solvePnPGeneric(square, _project(H, _IDEAL), K, None, flags=cv2.SOLVEPNP_IPPE_SQUARE)
    out = []
    for rv, tv in zip(rvecs, tvecs):
        rv, tv = cv2.solvePnPRefineLM(obj, image_pts, K, None, rv.copy(), tv.copy())
        proj = cv2.projectPoints(obj, rv, tv, K, None)[0].reshape(-1, 2)
        T = np.eye(4)
        T[:3, :3] = cv2.Rodrigues(rv)[0]
        T[:3, 3] = tv.ravel()
        out.append((T, float(np.sqrt(np.mean(np.sum((proj - image_pts) ** 2, axis=1))))))
    return sorted(out, key=lambda c: c[1])

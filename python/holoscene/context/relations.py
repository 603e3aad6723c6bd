"""Box states and discrete spatial relations (definitions in docs/equations.md, "Context model").

A box [x0, y0, x1, y1] in an image of size (W, H) has the state x = (cu, cv, log h, log b): centre
u / W, centre v / H, log(height / H), log(width / W). Relations of box A to box B, exclusive, tested in this
order: **inside** (at least 80 % of A's area lies in B and A is not larger than B), **around** (the same
with A and B swapped), **above** (A's centre is above B's top edge), **below** (A's centre is below B's
bottom edge), else **beside**. The C++ kernels use the same definition (``_core.context.relation_of_boxes``).
"""
from __future__ import annotations

import numpy as np

__all__ = ["RELATIONS", "CONTAIN", "box_states", "relations"]

RELATIONS = ("inside", "around", "above", "below", "beside")
CONTAIN = 0.8


def box_states(boxes, image_size) -> np.ndarray:
    """(N, 4) states of (N, 4) boxes [x0, y0, x1, y1] in an image of ``image_size`` = (W, H)."""
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    w, h = float(image_size[0]), float(image_size[1])
    if not (w > 0 and h > 0):
        raise ValueError(f"image_size must be (width, height) > 0, got {tuple(image_size)}")
    bw = np.maximum(b[:, 2] - b[:, 0], 1e-3)
    bh = np.maximum(b[:, 3] - b[:, 1], 1e-3)
    return np.stack([(b[:, 0] + b[:, 2]) / (2 * w), (b[:, 1] + b[:, 3]) / (2 * h), np.log(bh / h), np.log(bw / w)],
                    axis=1)


def relations(a, b, contain: float = CONTAIN) -> np.ndarray:
    """(Na, Nb) int relation index (into :data:`RELATIONS`) of each box of ``a`` to each box of ``b``."""
    A = np.asarray(a, np.float64).reshape(-1, 4)[:, None, :]
    B = np.asarray(b, np.float64).reshape(-1, 4)[None, :, :]
    area_a = np.clip(A[..., 2] - A[..., 0], 0, None) * np.clip(A[..., 3] - A[..., 1], 0, None)
    area_b = np.clip(B[..., 2] - B[..., 0], 0, None) * np.clip(B[..., 3] - B[..., 1], 0, None)
    ix = np.clip(np.minimum(A[..., 2], B[..., 2]) - np.maximum(A[..., 0], B[..., 0]), 0, None)
    iy = np.clip(np.minimum(A[..., 3], B[..., 3]) - np.maximum(A[..., 1], B[..., 1]), 0, None)
    inter = ix * iy
    cv = 0.5 * (A[..., 1] + A[..., 3])
    out = np.full(inter.shape, 4, np.int64)
    out = np.where(cv > B[..., 3], 3, out)
    out = np.where(cv < B[..., 1], 2, out)
    out = np.where((area_b > 0) & (inter >= contain * area_b) & (area_b < area_a), 1, out)
    out = np.where((area_a > 0) & (inter >= contain * area_a) & (area_a <= area_b), 0, out)
    return out

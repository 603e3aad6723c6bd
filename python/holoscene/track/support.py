"""Track-level evidence for the context model: how much a detection is backed by a track over time.

``track_support`` gives every detection of every frame a value in [0, 1]:

* its track was (or, online, is) confirmed: ``n / (n + 1)`` with ``n`` the track's hits (3 hits: 0.75, 10: 0.91),
  so a detection that continues a confident track keeps its weight;
* its track never reached ``birth_hits`` hits: ``0.5 * n / birth_hits`` (a one-frame flicker with the default
  M = 3: 0.17), so a flicker loses weight;
* the tracker did not use it (no depth, an untracked class or score, a duplicate of a tracked object):
  ``prior`` (0.5, no evidence either way).

``offline=True`` (the default) judges each detection by its track's fate over the whole sequence (a smoother:
the first detections of a real object are backed as soon as the object is confirmed later); ``offline=False``
uses only the frames up to the detection (causal: a new real object starts as low as a flicker).

Hook for the context model (``holoscene.context``, levels 2-4, may import this level-1 module): fuse each
detection's score with its support before inference (:func:`fuse_support`, naive Bayes on the odds) or use
the support as an extra unary factor; the ablation "context with / without track support" runs the same
sequences twice. ``holoscene eval track`` reports the detection AP with raw and with fused scores.
"""
from __future__ import annotations

import numpy as np

from .tracker import FrameTracks

__all__ = ["track_support", "fuse_support"]


def track_support(frames: list[FrameTracks], birth_hits: int = 3, offline: bool = True,
                  prior: float = 0.5) -> list[np.ndarray]:
    """Per frame, the support (len = that frame's detections) of each detection (module docstring)."""
    if birth_hits < 1:
        raise ValueError(f"birth_hits must be >= 1, got {birth_hits}")
    if not 0.0 <= prior <= 1.0:
        raise ValueError(f"prior must be in [0, 1], got {prior}")
    total: dict[int, int] = {}
    confirmed: set[int] = set()
    if offline:
        for f in frames:
            for u in f.assignment[f.assignment >= 0].tolist():
                total[u] = total.get(u, 0) + 1
            confirmed.update(f.uid_to_id)
    out = []
    for f in frames:
        s = np.full(len(f.assignment), prior, np.float64)
        for j, u in enumerate(f.assignment.tolist()):
            if u < 0:
                continue
            n = total[u] if offline else int(f.hits[j])
            is_conf = (u in confirmed) if offline else bool(f.confirmed[j])
            s[j] = n / (n + 1.0) if is_conf else 0.5 * min(n, birth_hits) / birth_hits
        out.append(s)
    return out


def fuse_support(score: float, support: float, weight: float = 1.0) -> float:
    """A detection score re-weighted by its track support as independent evidence (naive Bayes on the odds, as
    the grid fusion does): ``odds' = odds(score) * odds(support) ** weight``; support 0.5 leaves it unchanged."""
    s = min(max(float(score), 1e-6), 1.0 - 1e-6)
    q = min(max(float(support), 1e-6), 1.0 - 1e-6)
    o = s / (1.0 - s) * (q / (1.0 - q)) ** weight
    return o / (1.0 + o)

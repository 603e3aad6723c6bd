"""The ADAS context NBP on indoor detections (the indoor pipeline's ``context`` stage and the ``map_context`` /
``full_context`` rows of ``holoscene eval scenegraph``).

Every frame's detections are re-weighted by :meth:`holoscene.context.ContextModel.infer`, the same tree model
and particle NBP as the ADAS pipeline, here with potentials learned from the indoor simulator's labelled
frames (``gt/boxes2d``; ``holoscene learn-context INDOOR_DIR...``, the shipped model in
``context/models/indoor_context.json``, see docs/indoor.md). Frame k of the sequence uses NBP seed
``seed + k``, so a frame's result does not depend on which other frames are processed. The rescored
detections are written as per-frame files into a scratch folder that the scene-graph stage then reads in
place of the sequence's own: the scores the context changed feed extraction, MAP and the keyframe filter.

By default the context may only lower a score: the MAP parse graph after it already weighs
every object by the S-AOG co-occurrence priors, so the NBP's reward for a detection that fits the scene counts
that evidence a second time, while its penalty for a detection at an implausible image position (a bed on the
ceiling) is what MAP, which sees no image geometry, cannot know. On development sequences the two-sided update
added confident duplicate objects (chairs round a table) to the graph; ``raise_scores`` (config
``context_raise``) gives the engine's full update. BENCHMARKS.md has both.
"""
from __future__ import annotations

import time
from pathlib import Path

from ..context import ContextModel
from ..detect.detection import read_detections, write_detections
from ..io.tum_rgbd import read_tum_rgbd

__all__ = ["DEFAULT_INDOOR_CONTEXT_MODEL", "load_indoor_context_model", "rescore_sequence"]

#: the indoor context model shipped with the package (docs/indoor.md gives the command and seeds that made it)
DEFAULT_INDOOR_CONTEXT_MODEL = Path(__file__).resolve().parent.parent / "context" / "models" / "indoor_context.json"


def load_indoor_context_model(path: str | None) -> tuple[ContextModel, Path]:
    """The context model at ``path`` (None: the shipped indoor model) and its path; errors name context_model."""
    p = Path(path) if path else DEFAULT_INDOOR_CONTEXT_MODEL
    if not p.is_file():
        raise OSError(f"context_model: {str(p)!r} is not a file (a model of holoscene learn-context)")
    try:
        return ContextModel.load(p), p
    except ValueError as exc:
        raise ValueError(f"context_model: {exc}") from None


def rescore_sequence(sequence: str | Path, det_dir: str | Path, out_dir: str | Path, model: ContextModel,
                     seed: int = 0, max_frames: int | None = None, raise_scores: bool = False) -> dict:
    """Write ``out_dir/<t>.json``: the detections ``det_dir/<t>.json`` of the sequence's frames re-weighted by
    ``model`` (image size from the sequence's intrinsics; without ``raise_scores`` a score is only ever lowered,
    see the module docstring). A detections file that cannot be read is copied
    unchanged (the scene-graph stage reports it). Returns the stage's counts for the summary."""
    seq = read_tum_rgbd(sequence)
    size = (seq.intrinsics.width, seq.intrinsics.height)
    det_dir, out = Path(det_dir), Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    if max_frames is not None and (isinstance(max_frames, bool) or not isinstance(max_frames, int) or max_frames < 1):
        raise ValueError(f"max_frames must be None or an integer >= 1, got {max_frames!r}")
    frames = seq.frames[:max_frames] if max_frames else seq.frames
    n_frames = n_dets = n_known = 0
    raw_sum = ctx_sum = 0.0
    unknown: set[str] = set()
    t0 = time.perf_counter()
    for k, fr in enumerate(frames):
        name = fr.rgb_path.stem
        src = det_dir / f"{name}.json"
        if not src.is_file():
            continue
        try:
            dets = read_detections(src)
        except (OSError, ValueError):
            (out / src.name).write_bytes(src.read_bytes())
            continue
        res = model.infer(dets, size, seed=seed + k)
        if not raise_scores:
            for d, r in zip(dets, res.detections):
                r.score = min(r.score, d.score)
        write_detections(out / src.name, res.detections)
        unknown.update(res.unknown)
        n_frames += 1
        n_dets += len(dets)
        for d, r in zip(dets, res.detections):
            if d.category not in res.unknown:
                n_known += 1
                raw_sum += d.score
                ctx_sum += r.score
    ms = 1000 * (time.perf_counter() - t0) / max(n_frames, 1)
    return {"frames": n_frames, "detections": n_dets, "rescored": n_known,
            "mean_score_raw": round(raw_sum / n_known, 4) if n_known else None,
            "mean_score_context": round(ctx_sum / n_known, 4) if n_known else None,
            "unknown_categories": sorted(unknown), "ms_per_frame": round(ms, 2)}


def context_stage(sequence: Path, det_dir: Path, scratch: Path, model_path: str | None, seed: int,
                  max_frames: int | None, raise_scores: bool = False) -> tuple[Path, float, dict]:
    """The indoor pipeline's ``context`` stage: (folder of the rescored detections, seconds, summary)."""
    t0 = time.perf_counter()
    model, path = load_indoor_context_model(model_path)
    out = scratch / "context"
    stats = rescore_sequence(sequence, det_dir, out, model, seed, max_frames, raise_scores)
    return out, time.perf_counter() - t0, {"model": str(path), "raise_scores": raise_scores, **stats}

"""Fit a context model to one detector: its per-class score calibration and box model, learned from that
detector's own detections on the labelled training sequence (the sequence whose labels gave the potentials).
``holoscene eval context`` fits them this way before testing; ``holoscene learn-context SEQ --calibrate-with
ADAS_OUT`` does it with the detections of a ``holoscene adas`` run on SEQ, which is how the shipped street
model is made (docs/adas.md, "The shipped context model").
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Sequence

from ..context import ContextModel
from ..context.scenes import STREET_CLASS_MAP, LabelledScene
from ..detect.detection import Detection
from ..detect.evaluate import GroundTruthBox
from ..io.jsonfile import read_json

__all__ = ["cross_fitted_models", "fit_to_detector", "adas_training_frames"]


def cross_fitted_models(model: ContextModel, scenes: list[LabelledScene], n: int) -> list[ContextModel] | None:
    """Per training frame, the model (same tree) with potentials learned from the other half of the
    training scenes: the calibration then sees likelihood ratios as reliable as on new data, not the
    optimistic in-sample ones. None (in-sample) when the scenes are not the n frames or too few."""
    from ..context import learn_potentials
    from ..context.geometry import learn_geometry

    if len(scenes) != n or n < 4:
        return None
    half = n // 2
    out = []
    for part in (scenes[half:], scenes[:half]):  # frames of the first half get the model of the second
        try:
            P = learn_potentials(part, model.classes, tuple(model.config.quantiles))
        except ValueError:
            return None
        out.append(ContextModel(P, model.tree, model.config, model.image_size,
                                geometry=learn_geometry(part, model.classes, max(model.config.sigma[2], 1e-3))
                                if model.geometry else None))
    return [out[0]] * half + [out[1]] * (n - half)


def fit_to_detector(model: ContextModel, scenes: list[LabelledScene], frames: Sequence[Sequence[Detection]],
                    ground_truth: Sequence[Sequence[GroundTruthBox]], image_size: tuple[int, int], *,
                    calibrate: bool = True, boxes: bool = True, iou: float = 0.5, seed: int = 0,
                    l2: float = 1.0, splits: bool = False, proposals: bool = False) -> ContextModel:
    """``model`` with the box model (:meth:`ContextModel.fit_boxes`, when ``boxes``) and then the score
    calibration (:meth:`ContextModel.calibrate`, cross-fitted likelihood ratios, when ``calibrate``) learned
    from one detector's detections on the training frames and their ground truth (frame k of ``frames`` is
    scene k of ``scenes``). The calibration is fitted on the detector's boxes, as inference computes the
    factors on them before moving the boxes. ``splits``: then the split hypotheses
    (:meth:`ContextModel.fit_splits`), learned on that calibrated, refined output; ``proposals``: then the
    context proposals (:meth:`ContextModel.fit_proposals`, learned on the rescored detections without the
    splits). The same steps, in the same order, as ``holoscene eval context`` fits its models."""
    frames, ground_truth = [list(f) for f in frames], [list(g) for g in ground_truth]
    if boxes:
        model = model.fit_boxes(frames, ground_truth, image_size)
    if calibrate:
        model = model.calibrate(frames, ground_truth, image_size, iou, seed, l2,
                                cross_fitted_models(model, scenes, len(frames)))
    if splits:
        model = model.fit_splits(frames, ground_truth, image_size, seed)
    if proposals:
        model = model.fit_proposals(frames, ground_truth, image_size, seed)
    return model


def adas_training_frames(adas_dir: str | os.PathLike, seq_dir: str | os.PathLike
                         ) -> tuple[list[list[Detection]], list[list[GroundTruthBox]], tuple[int, int], dict]:
    """The detections of a ``holoscene adas`` run on the labelled street sequence ``seq_dir`` (its
    ``frames/NNNNNN.json``, scored by ``score_raw``: the detectors', before context and feedback; categories
    mapped to the context classes), per labelled frame, with the ground truth the pipeline's evaluation scores
    them against (:func:`holoscene.pipelines.adas_eval.evaluate_adas`), the image size, and the run's
    ``summary.json``. OSError / ValueError naming ``adas_dir`` when the folder is not such a run of this
    sequence: no summary or frames, another sequence, another image size, or a labelled frame it did not
    process (e.g. run with --max-frames)."""
    from ..sim.detector import DetectorConfig
    from .eval_context import _context_gt, _label_files
    from .eval_context_real import read_frame_detections

    a, seq = Path(adas_dir), Path(seq_dir)
    summary_path = a / "summary.json"
    if not summary_path.is_file() or not (a / "frames").is_dir():
        raise OSError(f"adas_dir: {a} is not a holoscene adas output folder (needs summary.json and frames/)")
    try:
        summary = json.loads(summary_path.read_text())
        ran_on, size = Path(summary["sequence"]), tuple(int(v) for v in summary["image_size"])
        if len(size) != 2 or min(size) <= 0:
            raise ValueError(f"image_size must be [width, height] > 0, got {summary['image_size']!r}")
    except (ValueError, KeyError, TypeError, OverflowError) as exc:
        raise ValueError(f"adas_dir: {summary_path} is not a holoscene adas summary ({exc})") from None
    # a relative path in the summary is the run's working directory's: then the folder names must agree
    same = ran_on.resolve() == seq.resolve() or (not ran_on.is_absolute() and ran_on.name == seq.resolve().name)
    if not same:
        raise ValueError(f"adas_dir: {a} is the pipeline's run on {ran_on}, not on the training sequence {seq}")
    files = _label_files(seq, None)
    missing = [f.stem for f in files if not (a / "frames" / f"{f.stem}.json").is_file()]
    if missing:
        raise ValueError(f"adas_dir: {a} has no detections for {len(missing)} of the {len(files)} labelled frames "
                         f"of {seq} (first: {missing[0]}); run holoscene adas on the whole sequence "
                         f"(without --max-frames)")
    extra = sorted({p.stem for p in (a / "frames").glob("[0-9]*.json")} - {f.stem for f in files})
    if extra:
        raise ValueError(f"adas_dir: {a} has detections of frames {seq} has no labels for (first: {extra[0]}): "
                         f"not a run on this sequence")
    frames, gts = [], []
    for f in files:
        lab = read_json(f, "labels")
        try:
            lab_size = tuple(int(v) for v in lab["image_size"])
        except (KeyError, TypeError, ValueError, OverflowError):
            raise ValueError(f"labels {f}: needs 'image_size': [width, height]") from None
        if lab_size != size:
            raise ValueError(f"adas_dir: {a} ran on {size[0]}x{size[1]} images, {f} is "
                             f"{lab['image_size'][0]}x{lab['image_size'][1]}")
        dets = read_frame_detections(a / "frames" / f"{f.stem}.json")
        frames.append([Detection(STREET_CLASS_MAP.get(d.category, d.category), d.score, d.box, source=d.source)
                       for d in dets])
        gts.append(_context_gt(lab, DetectorConfig(), 2.0))
    return frames, gts, size, summary

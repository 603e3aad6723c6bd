""":class:`ContextModel`: learn the context model from labelled scenes, save / load it (versioned JSON),
and re-weight the detections of a frame by the particle NBP (:mod:`holoscene.context.nbp`).

Model file::

    {"format": "holoscene.context_model", "version": 2, "config": {...ContextConfig},
     "image_size": [W, H] | null, "potentials": {...Potentials.to_dict()}, "tree": {...ContextTree.to_dict()},
     "geometry": {...GeometryModel.to_dict()},    # optional (version 2; absent: no geometry / containment factors)
     "calibration": {class: [a, b, c] | [a, b, c, d, e]},   # optional (ContextModel.calibrate; absent = none)
     "boxes": {...BoxModel.to_dict()},   # optional (ContextModel.fit_boxes; used with config refine_boxes)
     "splits": {"version": 1, ...SplitModel.to_dict()},   # optional (ContextModel.fit_splits; config split_boxes)
     "proposals": {...ProposalModel.to_dict()}}   # optional, own version (ContextModel.fit_proposals; config propose)

Version 1 files (no geometry, three calibration numbers) load as they are and infer as before.
"""
from __future__ import annotations

import copy
import dataclasses
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Literal, Sequence

import numpy as np

from .. import _core
from ..config import Config, ConfigError, option
from ..detect.detection import Detection
from ..detect.evaluate import GroundTruthBox
from ..io.atomic import atomic_write_bytes
from ..io.jsonfile import read_json
from .boxes import BoxModel, box_evidence, fit_box_model, refine_boxes
from .calibration import context_evidence, context_guard, fit_score_model, match_detections, raw_score_model
from .geometry import GeometryModel, geometry_factors, learn_geometry
from .nbp import NBPResult, run_nbp
from .potentials import Potentials, learn_potentials, mutual_information
from .proposals import PLACES, ProposalModel, context_features, propose
from .proposals_fit import fit_proposal_model
from .relations import box_states
from .scenes import LabelledScene
from .splits import SplitModel, fit_split_model, with_splits
from .tree import ContextTree, chow_liu_tree, learn_tree

__all__ = ["ContextConfig", "ContextModel", "InferenceResult", "MODEL_FORMAT", "MODEL_VERSION"]

MODEL_FORMAT = "holoscene.context_model"
MODEL_VERSION = 2
#: model file versions :meth:`ContextModel.load` reads
READABLE_VERSIONS = (1, 2)


@dataclass
class ContextConfig(Config):
    """Learning and inference settings of :class:`ContextModel`."""

    structure: Literal["alg41", "chow_liu"] = option("alg41", doc="tree structure: Algorithm 4.1 or Chow-Liu")
    quantiles: tuple[float, float] = option((0.02, 0.98), ge=0, le=1,
                                            doc="offset interval [a, b] = these quantiles of the learned offsets")
    particles: int = option(100, ge=1, doc="L: particles kept per belief")
    votes: int = option(8, ge=1, doc="k: positions a particle votes for the linked class")
    sigma: tuple[float, float, float, float] = option((0.02, 0.02, 0.1, 0.1), ge=0,
                                                      doc="leaf belief std of (cu, cv, log h, log b)")
    exact: bool = option(False, doc="exact message products (all pairs) instead of importance sampling")
    proposals: int = option(400, ge=1, doc="pairs drawn per sampled product")
    outlier: float = option(0.2, ge=0, le=1, doc="eps: probability that a pair violates its learned relation")
    context_weight: float = option(0.5, ge=0, doc="beta: exponent of the context likelihood ratio")
    geometry: bool = option(True, doc="the horizon / height factor (holoscene.context.geometry)")
    containment: bool = option(True, doc="the factor of a detection inside a higher-scoring one of its class")
    refine_boxes: bool = option(True, doc="move each box by its class's learned correction when the model has "
                                          "one (ContextModel.fit_boxes; holoscene.context.boxes); scores are "
                                          "unchanged by it")
    split_boxes: bool = option(True, doc="add the learned split hypotheses of boxes that cover several objects "
                                         "when the model has them (ContextModel.fit_splits; "
                                         "holoscene.context.splits), after the detections")
    propose: bool = option(True, doc="add context proposals where the learned layout expects an object of a "
                                      "class and no detection explains it, when the model has a proposal model "
                                      "(ContextModel.fit_proposals; holoscene.context.proposals; source 'context')")
    propose_per_class: int = option(4, ge=1, le=4, doc="most proposals per class and frame (at most 4: a "
                                                       "proposal is a prediction, not a flood of boxes); the "
                                                       "guard keeps per class those ranks whose held-back "
                                                       "proposals were predictions (holoscene.context.proposals)")
    propose_more_places: bool = option(False, doc="the proposals' guard chooses per class between the place sets "
                                                  "(most templates / relations) of holoscene.context.proposals."
                                                  "PLACES; off: the first only (on doubles the proposals' fit "
                                                  "time; no gain on the dev or held-out streets, BENCHMARKS.md)")
    evidence_context: bool = option(False, doc="keep a class's calibrated context terms only when the held-back "
                                               "frames of the training street bound their AP loss within 1 point "
                                               "(paired-frame jackknife, holoscene.context.evidence); otherwise its "
                                               "raw ranking (off: held-back gains did not predict the test street's)")
    evidence_boxes: bool = option(False, doc="refine a class's boxes only when, besides the net-hit guard, the "
                                             "held-back frames bound the refinement's AP loss within 1 point "
                                             "(holoscene.context.evidence)")
    seed: int = 0

    def check(self) -> None:
        if not self.quantiles[0] < self.quantiles[1]:
            raise ConfigError("quantiles", f"must satisfy lo < hi, got {list(self.quantiles)}")


@dataclass
class InferenceResult:
    """Rescored detections (input order, then any split hypotheses, source "split", then any proposals,
    source "context"), the root configuration (class -> box of the most consistent scene), the per-detection
    context factors (the product of the NBP, geometry and containment ratios to the power beta, or to the
    calibrated exponents; 1 for unknown classes and added boxes), the categories the model does not know, and
    the inferred horizon row (normalised by the image height; None without a geometry model)."""

    detections: list[Detection]
    configuration: dict[str, tuple[float, float, float, float]]
    ratios: list[float]
    unknown: list[str]
    horizon: float | None = None
    #: per proposal (the detections with source "context", appended last) its model reason
    proposals: list[dict] = field(default_factory=list)

    def __iter__(self):  # ``rescored, configuration = model.infer(dets)``
        return iter((self.detections, self.configuration))


class ContextModel:
    """Learned tree-structured context model over object classes."""

    def __init__(self, potentials: Potentials, tree: ContextTree, config: ContextConfig | None = None,
                 image_size: tuple[int, int] | None = None,
                 calibration: dict[str, tuple[float, ...]] | None = None,
                 geometry: GeometryModel | None = None, box_model: BoxModel | None = None) -> None:
        self.potentials, self.tree, self.geometry = potentials, tree, geometry
        #: per-class box corrections (:mod:`holoscene.context.boxes`), applied when config.refine_boxes
        self.box_model = box_model
        #: per class the cross-fitted guard's net count of boxes brought to IoU 0.5 (set by fit_boxes)
        self.box_guard: dict[str, int] = {}
        #: missed-object proposals (:mod:`holoscene.context.proposals`), added when config.propose
        self.proposal_model: ProposalModel | None = None
        #: per class (a, b, c[, d, e]): logit s' = a + b logit s + c log LR + d log f_geo + e log f_cont
        #: (:mod:`holoscene.context.calibration`; d = e = 0 when only three are given)
        self.calibration = {str(k): tuple(float(x) for x in v) for k, v in (calibration or {}).items()}
        self.config = (config or ContextConfig()).validate()
        self.image_size = None if image_size is None else (int(image_size[0]), int(image_size[1]))
        self._cache: dict = {}
        #: per-class split hypotheses (:mod:`holoscene.context.splits`), added when config.split_boxes
        self.split_model: SplitModel | None = None
        #: per class the split guard's held-back AP gains and placement (set by fit_splits)
        self.split_guard: dict[str, dict] = {}
        #: per class the calibration guard's held-back AP gains of the context terms, two halves (calibrate)
        self.context_guard: dict[str, list[float]] = {}
        #: per step ("context", "boxes") and class the held-back Evidence (config evidence_context / evidence_boxes)
        self.evidence: dict[str, dict] = {}

    @property
    def classes(self) -> list[str]:
        """The object classes of the model, in the potentials' order."""
        return list(self.potentials.classes)

    @classmethod
    def fit(cls, scenes: Iterable[LabelledScene], config: ContextConfig | None = None,
            classes: list[str] | None = None) -> "ContextModel":
        """Learn potentials and the tree from labelled scenes."""
        cfg = (config or ContextConfig()).validate()
        scenes = list(scenes)
        P = learn_potentials(scenes, classes, tuple(cfg.quantiles))
        if cfg.structure == "chow_liu":
            tree = chow_liu_tree(mutual_information(P), P.classes)
        else:
            tree = learn_tree(P.cooccurrence, P.classes, link_tiebreak=P.information())
        sizes = {tuple(s.image_size) for s in scenes}
        return cls(P, tree, cfg, next(iter(sizes)) if len(sizes) == 1 else None,
                   geometry=learn_geometry(scenes, P.classes, max(cfg.sigma[2], 1e-3)))

    # ---- persistence -------------------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The model as the versioned JSON document (module docstring)."""
        return {"format": MODEL_FORMAT, "version": MODEL_VERSION, "config": self.config.to_dict(),
                "image_size": list(self.image_size) if self.image_size else None,
                "potentials": self.potentials.to_dict(), "tree": self.tree.to_dict(),
                **({"geometry": self.geometry.to_dict()} if self.geometry is not None else {}),
                **({"calibration": {c: list(v) for c, v in self.calibration.items()}} if self.calibration else {}),
                **({"boxes": self.box_model.to_dict()} if self.box_model is not None else {}),
                **({"splits": self.split_model.to_dict()} if self.split_model is not None else {}),
                **({"proposals": self.proposal_model.to_dict()} if self.proposal_model is not None else {})}

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model JSON to ``path`` (atomically); returns the path."""
        atomic_write_bytes(path, (json.dumps(self.to_dict(), indent=1) + "\n").encode())
        return Path(path)

    @classmethod
    def load(cls, path: str | os.PathLike) -> "ContextModel":
        """Read a model JSON; ValueError naming the file for a wrong format, version or field."""
        p = Path(path)
        d = read_json(p, "context model")
        if not isinstance(d, dict) or d.get("format") != MODEL_FORMAT:
            raise ValueError(f"context model {p}: 'format' must be {MODEL_FORMAT!r}")
        if d.get("version") not in READABLE_VERSIONS:
            raise ValueError(f"context model {p}: unsupported version {d.get('version')!r} "
                             f"(reads {list(READABLE_VERSIONS)})")
        try:
            P = Potentials.from_dict(d["potentials"])
            tree = ContextTree.from_dict(d["tree"])
            geo = GeometryModel.from_dict(d["geometry"]) if d.get("geometry") is not None else None
            boxes = BoxModel.from_dict(d["boxes"]) if d.get("boxes") is not None else None
            splits = SplitModel.from_dict(d["splits"]) if d.get("splits") is not None else None
            props = ProposalModel.from_dict(d["proposals"]) if d.get("proposals") is not None else None
        except (KeyError, TypeError, AttributeError, OverflowError) as exc:  # OverflowError: a count > int64
            raise ValueError(f"context model {p}: missing or malformed field {exc}") from None
        except ValueError as exc:
            raise ValueError(f"context model {p}: {exc}") from None
        try:
            calib = {str(c): tuple(float(x) for x in v) for c, v in d.get("calibration", {}).items()}
        except (TypeError, ValueError, AttributeError):
            calib = None
        if calib is None or any(len(v) not in (3, 5) or not all(math.isfinite(x) for x in v) for v in calib.values()):
            raise ValueError(f"context model {p}: 'calibration' must map classes to three or five finite numbers "
                             "[a, b, c(, d, e)]")
        if sorted(tree.classes) != sorted(P.classes):
            raise ValueError(f"context model {p}: tree classes {tree.classes} differ from potentials {P.classes}")
        model = cls(P, tree, ContextConfig.from_dict(d.get("config", {})), d.get("image_size"), calib, geo, boxes)
        model.split_model = splits
        model.proposal_model = props
        return model

    # ---- inference -------------------------------------------------------------------------------------
    def _log_ratios(self, dets: list[Detection], size, seed):
        """Per known class: the detection indices, their log factors (n_c, 3) = (NBP likelihood ratio,
        geometry, containment; beta not applied; 0 for a factor the model lacks or the config turns off), the
        NBP result, the horizon row (None without geometry) and the geometry / containment factors (n,)."""
        known = set(self.potentials.classes)
        rows: dict[str, list[int]] = {}
        for i, d in enumerate(dets):
            if d.category in known:
                rows.setdefault(d.category, []).append(i)
        cfg = self.config
        states = {c: box_states([dets[i].box for i in r], size) for c, r in rows.items()}
        scores = {c: np.array([dets[i].score for i in r]) for c, r in rows.items()}
        res: NBPResult = run_nbp(self.tree, self.potentials, states, scores, particles=cfg.particles,
                                 votes=cfg.votes, sigma=cfg.sigma, exact=cfg.exact, proposals=cfg.proposals,
                                 outlier=cfg.outlier, seed=cfg.seed if seed is None else seed,
                                 potential_cache=self._cache)
        n = len(dets)
        fg, fc, horizon = np.ones(n), np.ones(n), None
        if self.geometry is not None and (cfg.geometry or cfg.containment) and n:
            fg, fc, horizon = geometry_factors(self.geometry, np.array([d.box for d in dets], np.float64),
                                               [d.category for d in dets], np.array([d.score for d in dets]),
                                               float(size[1]), cfg.outlier)
            fg = fg if cfg.geometry else np.ones(n)
            fc = fc if cfg.containment else np.ones(n)
        lg, lc = np.log(fg), np.log(fc)
        feats = {c: np.stack([np.log(np.clip(np.nan_to_num(res.ratio[c], nan=1.0, posinf=1e12), 1e-12, 1e12)),
                              lg[r], lc[r]], axis=1) for c, r in rows.items()}
        return rows, feats, res, horizon, (fg, fc)

    def _size(self, image_size):
        size = image_size or self.image_size
        if size is None:
            raise ValueError("image_size must be given: the model was trained on scenes of several sizes")
        if not (size[0] > 0 and size[1] > 0):
            raise ValueError(f"image_size must be (width, height) > 0, got {tuple(size)}")
        return size

    def infer(self, detections: Iterable[Detection], image_size: tuple[int, int] | None = None,
              seed: int | None = None) -> InferenceResult:
        """Re-weight one frame's detections (``image_size`` = (W, H); default: the training scenes' size)."""
        dets = list(detections)
        size = self._size(image_size)
        unknown = sorted({d.category for d in dets if d.category not in set(self.potentials.classes)})
        rows, _, res, horizon, (fg, fc) = self._log_ratios(dets, size, seed)
        out = list(dets)
        ratios = [1.0] * len(dets)
        idx = [i for r in rows.values() for i in r]
        if idx:
            # per detection its class's score model; the rule (calibrated logit, else Bayes' rule on the odds
            # with every factor to the power beta) is the C++ core's, as in the C++ example (examples/cpp)
            cal = [self.calibration.get(c) for c, r in rows.items() for _ in r]
            params = np.array([(tuple(p) + (0.0, 0.0))[:5] if p is not None else (0.0,) * 5 for p in cal],
                              np.float64).reshape(-1, 5)
            lr = np.concatenate([res.ratio[c] for c in rows]).astype(np.float64)
            new, ratio = _core.context.rescore(np.array([dets[i].score for i in idx], np.float64), lr,
                                               fg[idx], fc[idx], [p is not None for p in cal], params,
                                               float(self.config.context_weight))
            for k, i in enumerate(idx):
                d = copy.copy(dets[i])  # a shallow copy: re-validating the box (dataclasses.replace) is not needed
                d.score = float(new[k])
                out[i] = d
                ratios[i] = float(ratio[k])
        if self.config.refine_boxes and self.box_model is not None and self.box_model.coef and out:
            # after the scores: the factors were computed, and the score models fitted, on the detector's boxes
            new_boxes = refine_boxes(self.box_model, [d.box for d in out], [d.category for d in out], size)
            for i, d in enumerate(out):
                if d.category in self.box_model.coef:
                    d = copy.copy(d) if d is dets[i] else d
                    d.box = tuple(new_boxes[i].tolist())
                    out[i] = d
        rescored = list(out)
        if self.config.split_boxes and self.split_model is not None and self.split_model.classes and out:
            # extra hypotheses after the detections, from the detector's boxes (holoscene.context.splits)
            out = with_splits(self.split_model, out, [d.box for d in dets], size)
        config = {c: tuple(float(v) for v in dets[rows[c][k]].box) for c, k in res.configuration.items()}
        why: list[dict] = []
        if self.config.propose and self.proposal_model is not None and self.proposal_model.classes:
            pm = self.proposal_model
            if pm.per_class != self.config.propose_per_class:
                pm = copy.copy(pm)
                pm.per_class = self.config.propose_per_class
            # from the rescored detections alone: learned that way, independent of the split hypotheses
            extra, why = propose(pm, rescored, size, horizon, self._candidate_geometry(size))
            out = out + extra
        ratios += [1.0] * (len(out) - len(dets))  # the added boxes carry no context factor
        return InferenceResult(out, config, ratios, unknown, horizon, why)

    def _candidate_geometry(self, size):
        """The context features of candidate boxes given a frame's detections (proposals.ContextFn): their
        geometry factors (the candidates enter at score 0, so they move neither the horizon nor the
        detections' factors; 1 without geometry) and the potentials' relation / offset support."""
        use_geo = self.geometry is not None and self.config.geometry

        def fn(boxes, classes, dets):
            out = np.ones((len(boxes), 4))
            if use_geo:
                b = np.concatenate([np.array([d.box for d in dets], np.float64).reshape(-1, 4), boxes])
                cats = [d.category for d in dets] + list(classes)
                s = np.concatenate([np.array([d.score for d in dets], np.float64), np.zeros(len(boxes))])
                out[:, 0] = geometry_factors(self.geometry, b, cats, s, float(size[1]),
                                             self.config.outlier)[0][len(dets):]
            out[:, 0] = np.log(np.clip(out[:, 0], 1e-6, 1e6))
            out[:, 1:] = context_features(self.potentials, boxes, classes, dets, size)
            return out
        return fn

    def fit_proposals(self, frames: Sequence[Sequence[Detection]],
                      ground_truth: Sequence[Sequence[GroundTruthBox]], image_size: tuple[int, int] | None = None,
                      seed: int = 0) -> "ContextModel":
        """A copy of the model with a proposal model learned from labelled frames (one detector's detections
        and their ground truth; frame k is rescored by this model with seed + k, as at inference;
        :func:`holoscene.context.proposals_fit.fit_proposal_model`, cross-fitted guard per class). Used by
        :meth:`infer` when ``config.propose``; fit it after :meth:`calibrate` / :meth:`fit_boxes`."""
        frames, ground_truth = list(frames), list(ground_truth)
        if len(frames) != len(ground_truth):
            raise ValueError(f"ground_truth: {len(ground_truth)} frames for {len(frames)} detection frames")
        size = self._size(image_size)
        plain = copy.copy(self)
        plain.config = dataclasses.replace(self.config, propose=False, split_boxes=False)  # independent steps
        res = [plain.infer(d, size, seed=seed + k) for k, d in enumerate(frames)]
        out = copy.copy(self)
        out._cache = {}
        out.proposal_model = fit_proposal_model([r.detections for r in res], ground_truth,
                                                [r.horizon for r in res], size, self.classes,
                                                self._candidate_geometry(size), self.config.propose_per_class,
                                                places=PLACES if self.config.propose_more_places else PLACES[:1])
        return out

    def fit_boxes(self, frames: Sequence[Sequence[Detection]], ground_truth: Sequence[Sequence[GroundTruthBox]],
                  image_size: tuple[int, int] | None = None) -> "ContextModel":
        """A copy of the model with per-class box corrections learned from labelled frames (one detector's
        detections and their ground truth; :func:`holoscene.context.boxes.fit_box_model`, cross-fitted guard:
        a class whose corrected boxes do not match more labelled boxes on held-back training frames keeps its
        boxes). Used by :meth:`infer` when ``config.refine_boxes``; the guard's counts are in ``box_guard``."""
        size = self._size(image_size)
        boxes, net = fit_box_model(frames, ground_truth, size, self.classes)
        evidence = dict(self.evidence)
        if self.config.evidence_boxes:  # and the held-back AP must bound the refinement's loss
            ev = box_evidence(frames, ground_truth, size, boxes.classes)
            boxes = BoxModel({c: v for c, v in boxes.coef.items() if ev[c].keep})
            evidence["boxes"] = ev
        m = ContextModel(self.potentials, self.tree, self.config, self.image_size, self.calibration, self.geometry,
                         boxes)
        m.box_guard, m.evidence = net, evidence
        m.split_model, m.split_guard = self.split_model, dict(self.split_guard)
        m.proposal_model = self.proposal_model
        return m

    def fit_splits(self, frames: Sequence[Sequence[Detection]], ground_truth: Sequence[Sequence[GroundTruthBox]],
                   image_size: tuple[int, int] | None = None, seed: int = 0) -> "ContextModel":
        """A copy of the model with split hypotheses learned from labelled frames (one detector's detections
        and their ground truth; frame k inferred with seed + k by this model, calibration and refinement
        included: fit them first), kept for the classes that pass the cross-fitted guard
        (:func:`holoscene.context.splits.fit_split_model`; figures in ``split_guard``). Added by :meth:`infer`
        when ``config.split_boxes``."""
        frames, ground_truth = [list(f) for f in frames], list(ground_truth)
        size = self._size(image_size)
        plain = copy.copy(self)
        plain.config = dataclasses.replace(self.config, split_boxes=False, propose=False)  # independent steps
        outs = [plain.infer(f, size, seed=seed + k).detections for k, f in enumerate(frames)]
        splits, guard = fit_split_model([[d.box for d in f] for f in frames], outs, ground_truth, size, self.classes)
        m = copy.copy(self)
        m.split_model, m.split_guard = splits, guard
        return m

    def calibrate(self, frames: Sequence[Sequence[Detection]], ground_truth: Sequence[Sequence[GroundTruthBox]],
                  image_size: tuple[int, int] | None = None, iou: float = 0.5, seed: int = 0,
                  l2: float = 1.0, ratio_models: Sequence["ContextModel"] | None = None,
                  guard_context: bool = False) -> "ContextModel":
        """A copy of the model with per-class score models fitted on labelled frames (their detections and
        ground truth; frame k runs the NBP with seed + k); a class without enough correct and wrong
        detections of its own keeps its detector's score (0, 1, 0): no evidence that the context helps it
        (:mod:`holoscene.context.calibration`). ``ratio_models`` (one per frame, default this model): the
        models whose NBP gives each frame's likelihood ratios, e.g. models learned without that frame's
        labels, so that the ratios are as reliable as on new data (cross-fitting). ``guard_context`` (off by default: on held-out
        streets its 20-frame halves dropped context that transferred): a class keeps its context terms only if
        they raised its held-back AP on both halves of the frames
        (:func:`holoscene.context.calibration.context_guard`; gains in ``context_guard``)."""
        frames, ground_truth = list(frames), list(ground_truth)
        if len(frames) != len(ground_truth):
            raise ValueError(f"ground_truth: {len(ground_truth)} frames for {len(frames)} detection frames")
        lr_models = list(ratio_models) if ratio_models is not None else [self] * len(frames)
        if len(lr_models) != len(frames):
            raise ValueError(f"ratio_models: {len(lr_models)} models for {len(frames)} frames")
        size = self._size(image_size)
        data: dict[str, list[list[float]]] = {}
        per_frame: list[dict] = []
        for k, (dets, gts) in enumerate(zip(frames, ground_truth)):
            dets = list(dets)
            y = match_detections(dets, list(gts), iou)
            rows, feats, _, _, _ = lr_models[k]._log_ratios(dets, size, seed + k)
            per_frame.append({c: (list(r), np.asarray(feats[c], np.float64).reshape(-1, 3)) for c, r in rows.items()})
            for c, r in rows.items():
                for j, i in enumerate(r):
                    if y[i] >= 0:
                        data.setdefault(c, []).append([dets[i].score, *feats[c][j], float(y[i])])
        calib, beta = {}, self.config.context_weight
        guard = context_guard(frames, ground_truth, per_frame, self.classes, beta, l2, iou) if guard_context else {}
        ev = context_evidence(frames, ground_truth, per_frame, self.classes, beta, l2, iou) \
            if self.config.evidence_context else None
        for c in self.potentials.classes:
            arr = np.asarray(data.get(c, np.zeros((0, 5))))
            p = fit_score_model(arr[:, 0], arr[:, 1:4], arr[:, 4], beta, l2) if len(arr) else None
            if p is not None and guard_context and not (c in guard and min(guard[c]) > 0):
                p = raw_score_model(arr[:, 0], arr[:, 4], beta, l2)  # the context did not help both halves
            if p is not None and ev is not None and not (c in ev and ev[c].keep):
                p = raw_score_model(arr[:, 0], arr[:, 4], beta, l2)  # its held-back loss is not bounded
            calib[c] = p if p is not None else (0.0, 1.0, 0.0, 0.0, 0.0)  # too few of its own: its score as it is
        out = ContextModel(self.potentials, self.tree, self.config, self.image_size, calib, self.geometry,
                           self.box_model)
        out.box_guard = dict(self.box_guard)
        out.split_model, out.split_guard = self.split_model, dict(self.split_guard)
        out.proposal_model = self.proposal_model
        out.context_guard = guard
        out.evidence = {**self.evidence, **({"context": ev} if ev is not None else {})}
        return out

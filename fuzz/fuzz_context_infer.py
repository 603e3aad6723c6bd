"""Fuzz harness: context inference (ContextModel.infer, the NBP kernel) on fuzzed detections with the shipped
street model."""
from pathlib import Path

import numpy as np

from _common import floats, main, rejected

import holoscene.context as _ctx
from holoscene.context import ContextModel
from holoscene.detect.detection import Detection

MODEL = ContextModel.load(Path(_ctx.__file__).parent / "models" / "street_context.json")
NAMES = MODEL.classes + ["unknown", ""]


def test_one_input(data: bytes) -> None:
    import atheris

    fdp = atheris.FuzzedDataProvider(data)
    dets = []
    for _ in range(fdp.ConsumeIntInRange(0, 12)):
        v = floats(fdp, 5, -50, 700, 0.03)
        d = rejected(lambda: Detection(fdp.PickValueInList(NAMES), v[0] / 700, tuple(v[1:])))
        if d is not None:
            dets.append(d)
    size = tuple(fdp.PickValueInList([640, 1242, 1, 0, -5, 10**7]) for _ in range(2))
    r = rejected(lambda: MODEL.infer(dets, image_size=size, seed=fdp.ConsumeIntInRange(0, 2**31)))
    if r is not None:
        # the input detections in order, then the model's split hypotheses (source "split"), then its
        # context proposals (source "context")
        assert len(r.detections) >= len(dets) and len(r.ratios) == len(r.detections)
        added = [d.source for d in r.detections[len(dets):]]
        assert added == sorted(added, key=lambda s: ("split", "context").index(s)), added
        assert all(0.0 <= d.score <= 1.0 for d in r.detections), [d.score for d in r.detections]
        assert np.all(np.isfinite(r.ratios) | np.isinf(r.ratios))


if __name__ == "__main__":
    main(test_one_input)

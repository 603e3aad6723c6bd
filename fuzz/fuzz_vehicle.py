"""Fuzz harness: vehicle classifier entries (detect.VehicleClassifier: score/verify boxes, model file load)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.detect import VehicleClassifier

_CLF = []


def test_one_input(data: bytes) -> None:
    import atheris

    fdp = atheris.FuzzedDataProvider(data)
    if fdp.ConsumeProbability() < 0.2:  # the model file parser (OpenCV FileStorage YAML)
        feed_file(fdp.ConsumeBytes(fdp.remaining_bytes()), "m.yml", VehicleClassifier.load)
        return
    if not _CLF:
        _CLF.append(VehicleClassifier.default())
    clf = _CLF[0]
    h, w = fdp.ConsumeIntInRange(0, 64), fdp.ConsumeIntInRange(0, 64)
    ch = fdp.PickValueInList([1, 3])
    raw = fdp.ConsumeBytes(h * w * ch).ljust(h * w * ch, b"\0")
    img = np.frombuffer(raw, np.uint8).reshape((h, w) if ch == 1 else (h, w, 3))
    n = fdp.ConsumeIntInRange(0, 4)
    boxes = np.array(floats(fdp, 4 * n, -10, 80)).reshape(n, 4)
    s = rejected(lambda: clf.score(img, boxes))
    if s is not None:
        assert s.shape == (n,) and np.all((s >= 0) & (s <= 1))


if __name__ == "__main__":
    main(test_one_input)

"""Fuzz harness: HOG pedestrian detector entries (detect.HOGPedestrianDetector: detect, score_windows, detect_around)."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401

from holoscene.detect import HOGPedestrianDetector

_DET = {}


def test_one_input(data: bytes) -> None:
    import atheris

    fdp = atheris.FuzzedDataProvider(data)
    key = (fdp.PickValueInList([1.0, 2.0, 0.5, -1.0]), fdp.PickValueInList([1.05, 1.3, 1.0]),
           fdp.PickValueInList([8, 16, 7]))
    if key not in _DET:
        _DET[key] = rejected(lambda: HOGPedestrianDetector(upscale=key[0], scale_step=key[1], stride=key[2]))
    det = _DET[key]
    if det is None:
        return
    h, w = fdp.ConsumeIntInRange(0, 80), fdp.ConsumeIntInRange(0, 80)
    ch = fdp.PickValueInList([1, 3])
    raw = fdp.ConsumeBytes(h * w * ch).ljust(h * w * ch, b"\0")
    img = np.frombuffer(raw, np.uint8).reshape((h, w) if ch == 1 else (h, w, 3))
    n = fdp.ConsumeIntInRange(0, 6)
    boxes = np.array(floats(fdp, 4 * n, -20, 100)).reshape(n, 4)
    op = fdp.ConsumeIntInRange(0, 2)
    if op == 0 and h * w <= 48 * 48:
        dets = rejected(lambda: det.detect(img))
    elif op == 1:
        dets = rejected(lambda: det.detect_windows(img, boxes))
    else:
        dets = rejected(lambda: det.detect_around(img, boxes))
    for d in dets or []:
        assert 0.0 <= d.score <= 1.0


if __name__ == "__main__":
    main(test_one_input)

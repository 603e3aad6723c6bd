"""Fuzz harness: SGM entry (stereo.SGM: config + compute) on small fuzzed images and parameters."""
import sys

import numpy as np  # noqa: F401

from _common import feed_file, floats, main, rejected, scratch  # noqa: F401


from holoscene.stereo import SGM


def test_one_input(data: bytes) -> None:
    import atheris

    fdp = atheris.FuzzedDataProvider(data)
    h, w = fdp.ConsumeIntInRange(0, 40), fdp.ConsumeIntInRange(0, 64)
    params = dict(max_disparity=fdp.ConsumeIntInRange(-8, 80), min_disparity=fdp.ConsumeIntInRange(-40, 40),
                  paths=fdp.PickValueInList([4, 8, 6]), p1=fdp.ConsumeIntInRange(-1, 50),
                  p2=fdp.ConsumeIntInRange(0, 5000), census_width=fdp.ConsumeIntInRange(-1, 17),
                  census_height=fdp.ConsumeIntInRange(-1, 9), uniqueness=fdp.ConsumeIntInRange(-1, 100),
                  lr_max_diff=fdp.ConsumeIntInRange(-2, 3), median=fdp.PickValueInList([0, 1, 3, 5, 7]),
                  speckle_size=fdp.ConsumeIntInRange(-1, 200), fill=fdp.ConsumeBool(),
                  subpixel=fdp.ConsumeBool(), p2_gamma=floats(fdp, 1, -5, 50)[0],
                  speckle_range=floats(fdp, 1, -1, 5)[0], lr_support=fdp.ConsumeIntInRange(-1, 9))
    channels = fdp.PickValueInList([1, 3])
    raw = np.frombuffer(fdp.ConsumeBytes(2 * h * w * channels).ljust(2 * h * w * channels, b"\0"), np.uint8)
    shape = (h, w) if channels == 1 else (h, w, 3)
    left = raw[:h * w * channels].reshape(shape)
    right = raw[h * w * channels:].reshape(shape)
    sgm = rejected(lambda: SGM(**params))
    if sgm is None:
        return
    d = rejected(lambda: sgm.compute(left, right))
    if d is not None:
        assert d.shape == (h, w) and d.dtype == np.float32
        v = d[~np.isnan(d)]
        assert v.size == 0 or (v.min() >= params["min_disparity"] - 1 and v.max() <= params["max_disparity"])


if __name__ == "__main__":
    main(test_one_input)

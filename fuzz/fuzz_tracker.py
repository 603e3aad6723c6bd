"""Fuzz harness: the multi-object tracker (track.MultiObjectTracker.update) over a few frames of fuzzed
detections, positions, covariances and timestamps."""
import numpy as np

from _common import floats, main, rejected

from holoscene.detect.detection import Detection
from holoscene.track.lift import LiftedDetections
from holoscene.track.tracker import MultiObjectTracker

CATS = ["car", "pedestrian", "cyclist", "truck", "other"]


def test_one_input(data: bytes) -> None:
    import atheris

    fdp = atheris.FuzzedDataProvider(data)
    tr = MultiObjectTracker()
    t = 0.0
    for _ in range(fdp.ConsumeIntInRange(1, 6)):
        dets, pos, cov = [], [], []
        for _ in range(fdp.ConsumeIntInRange(0, 8)):
            v = floats(fdp, 5, 0, 500, 0.03)
            d = rejected(lambda: Detection(fdp.PickValueInList(CATS), min(abs(v[0]) / 500, 1.0),
                                           (v[1], v[2], v[1] + abs(v[3]) + 1, v[2] + abs(v[4]) + 1)))
            if d is not None:
                dets.append(d)
                pos.append(floats(fdp, 2, -60, 60, 0.03))
                c = floats(fdp, 3, -1, 4, 0.03)
                cov.append([[c[0], c[1]], [c[1], c[2]]])
        lifted = rejected(lambda: LiftedDetections.from_positions(dets, np.array(pos).reshape(-1, 2),
                                                                  np.array(cov).reshape(-1, 2, 2)))
        if lifted is None:
            continue
        t += floats(fdp, 1, -0.05, 0.5, 0.05)[0]
        r = rejected(lambda: tr.update(lifted, t))
        if r is not None:
            for k in r.tracks:
                assert all(np.isfinite(k.position)), k


if __name__ == "__main__":
    main(test_one_input)

"""Fuzz harness: context model JSON (context.ContextModel.load); a model that loads also infers."""
from _common import feed_file, main, rejected

from holoscene.context import ContextModel
from holoscene.detect.detection import Detection


def test_one_input(data: bytes) -> None:
    m = feed_file(data, "model.json", ContextModel.load)
    if m is not None and m.classes:  # a loaded model must infer (or reject) a frame, never crash
        dets = [Detection(m.classes[0], 0.7, (10.0, 20.0, 60.0, 50.0))]
        rejected(lambda: m.infer(dets, image_size=(320, 240)))


if __name__ == "__main__":
    main(test_one_input)

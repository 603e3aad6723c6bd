"""Fuzz harness: labelled indoor scenes JSON (scenegraph.scenes.read_scenes), and priors learnt from them."""
from _common import feed_file, main, scratch

from holoscene.scenegraph.priors import learn_priors
from holoscene.scenegraph.scenes import read_scenes, write_scenes


def test_one_input(data: bytes) -> None:
    scenes = feed_file(data, "scenes.json", read_scenes)
    if scenes is not None:
        write_scenes(scratch("again.json"), scenes)
        assert read_scenes(scratch("again.json")) == scenes
        learn_priors(scenes)


if __name__ == "__main__":
    main(test_one_input)

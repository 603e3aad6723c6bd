"""Fuzz harness: labelled street scenes JSON (context.scenes.load_scenes)."""
from _common import feed_file, main, scratch

from holoscene.context.scenes import load_scenes, write_scenes


def test_one_input(data: bytes) -> None:
    scenes = feed_file(data, "scenes.json", load_scenes)
    if scenes is not None:  # written scenes read back as written (the writer rounds boxes: compare after one round)
        p = write_scenes(scratch("again.json"), scenes)
        once = [s.to_dict() for s in load_scenes(p)]
        assert [s.to_dict() for s in load_scenes(write_scenes(p, load_scenes(p)))] == once


if __name__ == "__main__":
    main(test_one_input)

"""Fuzz harness: per-frame tracks JSON (track.io.read_tracks)."""
from _common import feed_file, main, scratch

from holoscene.track.io import read_tracks, write_tracks


def test_one_input(data: bytes) -> None:
    r = feed_file(data, "tracks.json", read_tracks)
    if r is not None:  # writing is a fixed point after one round (the writer rounds)
        frame, t, tracks = r
        p = write_tracks(scratch("again.json"), frame, t, tracks)
        text = p.read_bytes()
        f2, t2, tr2 = read_tracks(p)
        assert write_tracks(p, f2, t2, tr2).read_bytes() == text


if __name__ == "__main__":
    main(test_one_input)

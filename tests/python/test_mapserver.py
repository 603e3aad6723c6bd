"""map_server output: P5 PGM header and pixels (row 0 = top = max y), YAML fields, read back, OpenCV as peer."""
from __future__ import annotations

import cv2
import numpy as np
import pytest
import yaml

from holoscene.grid import probabilities_to_trinary
from holoscene.io.mapserver import FREE, OCCUPIED, UNKNOWN, map_image, read_map_server, read_pgm, write_map_server


def parse_pgm(data: bytes):
    """Minimal independent P5 parser (no comments inside the numbers)."""
    fields, i = [], 0
    while len(fields) < 4:
        while data[i:i + 1].isspace():
            i += 1
        if data[i:i + 1] == b"#":
            i = data.index(b"\n", i) + 1
            continue
        j = i
        while not data[j:j + 1].isspace():
            j += 1
        fields.append(data[i:j])
        i = j
    magic, w, h, maxval = fields[0], int(fields[1]), int(fields[2]), int(fields[3])
    return magic, w, h, maxval, np.frombuffer(data[i + 1:], np.uint8).reshape(h, w)


def test_trinary_thresholds():
    p = np.array([[0.1, 0.5, 0.9], [0.195, 0.66, np.nan]])
    cells = probabilities_to_trinary(p)
    np.testing.assert_array_equal(cells, [[0, -1, 1], [0, 1, -1]])  # grid orientation, NaN unknown
    img = map_image(cells)
    # row 0 of the image is the last grid row (top = max y)
    np.testing.assert_array_equal(img, [[FREE, OCCUPIED, UNKNOWN], [FREE, UNKNOWN, OCCUPIED]])
    obs = np.array([[True, True, False], [True, True, True]])
    np.testing.assert_array_equal(map_image(probabilities_to_trinary(p, observed=obs))[1], [FREE, UNKNOWN, UNKNOWN])


def test_write_and_read_back(tmp_path):
    H, W = 40, 60
    prob = np.full((H, W), 0.5)
    prob[5:10, :] = 0.05  # free band near the bottom (low y)
    prob[30, 10:20] = 0.95  # occupied wall near the top
    paths = write_map_server(tmp_path, probabilities_to_trinary(prob), 0.05, (-1.5, 2.0))
    assert set(paths) == {"pgm", "yaml", "png"}
    magic, w, h, maxval, px = parse_pgm(paths["pgm"].read_bytes())
    assert (magic, w, h, maxval) == (b"P5", W, H, 255)
    assert set(np.unique(px)) == {FREE, OCCUPIED, UNKNOWN}
    # grid row r is image row H - 1 - r
    assert (px[H - 1 - 7] == FREE).all() and (px[H - 1 - 30, 10:20] == OCCUPIED).all()
    assert px[0, 0] == UNKNOWN
    meta = yaml.safe_load(paths["yaml"].read_text())
    assert meta["image"] == "map.pgm"
    assert meta["resolution"] == pytest.approx(0.05)
    assert meta["origin"] == pytest.approx([-1.5, 2.0, 0.0])
    assert meta["negate"] == 0 and meta["mode"] == "trinary"
    assert meta["occupied_thresh"] == pytest.approx(0.65) and meta["free_thresh"] == pytest.approx(0.196)
    # OpenCV reads the same pixels from the PGM and the PNG
    np.testing.assert_array_equal(cv2.imread(str(paths["pgm"]), cv2.IMREAD_UNCHANGED), px)
    np.testing.assert_array_equal(cv2.imread(str(paths["png"]), cv2.IMREAD_UNCHANGED), px)
    m = read_map_server(paths["yaml"])
    np.testing.assert_array_equal(m.image, px)
    occ = m.occupancy()  # back in grid orientation, thresholded like map_server
    np.testing.assert_array_equal(occ == 1, prob > 0.65)
    np.testing.assert_array_equal(occ == 0, prob < 0.196)
    assert m.origin == pytest.approx((-1.5, 2.0, 0.0))


def test_read_pgm_with_comment_and_errors(tmp_path):
    p = tmp_path / "a.pgm"
    p.write_bytes(b"P5\n# hello\n3 2\n255\n" + bytes([0, 1, 2, 3, 4, 5]))
    np.testing.assert_array_equal(read_pgm(p), [[0, 1, 2], [3, 4, 5]])
    p.write_bytes(b"P2\n3 2\n255\n0 1 2 3 4 5")
    with pytest.raises(ValueError, match="not a binary PGM"):
        read_pgm(p)
    p.write_bytes(b"P5\n3 2\n255\n" + bytes([0, 1]))
    with pytest.raises(ValueError, match="pixel bytes"):
        read_pgm(p)
    with pytest.raises(OSError):
        read_pgm(tmp_path / "missing.pgm")


def test_bad_arguments(tmp_path):
    with pytest.raises(ValueError, match="cells must be"):
        write_map_server(tmp_path, np.zeros(5, np.int8), 0.05, (0, 0))
    with pytest.raises(ValueError, match="cells must be"):
        write_map_server(tmp_path, np.full((2, 2), 0.5), 0.05, (0, 0))  # probabilities: classify them first
    with pytest.raises(ValueError, match="resolution"):
        write_map_server(tmp_path, np.zeros((2, 2), np.int8), 0.0, (0, 0))
    with pytest.raises(OSError, match="out_dir"):
        write_map_server(tmp_path / "nope", np.zeros((2, 2), np.int8), 0.05, (0, 0))

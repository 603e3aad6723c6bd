"""ROS map_server maps: P5 PGM image + YAML (trinary mode), plus PNG.

Pixel values: 254 free, 0 occupied, 205 unknown. Image row 0 is the top of the map (max y); ``origin`` is the
world pose [x, y, yaw] of the lower-left pixel's corner. With ``negate: 0`` map_server reads occupancy
p = (255 - pixel) / 255; p > occupied_thresh is occupied, p < free_thresh is free, anything else unknown.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .atomic import atomic_write, atomic_write_bytes

__all__ = ["FREE", "OCCUPIED", "UNKNOWN", "MapServerMap", "map_image", "write_map_server",
           "read_map_server", "read_pgm", "encode_pgm"]

FREE, OCCUPIED, UNKNOWN = 254, 0, 205  #: map_server pixel values (negate: 0)


@dataclass
class MapServerMap:
    """A map_server map as read back: ``image`` (H, W) uint8 with row 0 = top, and the YAML fields."""

    image: np.ndarray
    resolution: float
    origin: tuple[float, float, float]
    negate: int
    occupied_thresh: float
    free_thresh: float
    mode: str
    image_path: Path

    def occupancy(self) -> np.ndarray:
        """(H, W) int8 in grid orientation (row 0 = lowest y): 1 occupied, 0 free, -1 unknown, thresholded
        the way map_server does."""
        px = self.image.astype(np.float64)
        p = px / 255.0 if self.negate else (255.0 - px) / 255.0
        out = np.full(self.image.shape, -1, dtype=np.int8)
        out[p > self.occupied_thresh] = 1
        out[p < self.free_thresh] = 0
        return out[::-1].copy()


def map_image(cells) -> np.ndarray:
    """Trinary cells (H, W) in grid orientation (row 0 = lowest y; 1 occupied, 0 free, -1 unknown, as
    :func:`holoscene.grid.probabilities_to_trinary` gives) -> map_server image (H, W) uint8 with row 0 = top."""
    c = np.asarray(cells)
    if c.ndim != 2 or c.size == 0 or c.dtype.kind not in "iu":
        raise ValueError(f"cells must be a non-empty (H, W) integer array of 1/0/-1, got {c.dtype} {c.shape}")
    img = np.full(c.shape, UNKNOWN, dtype=np.uint8)
    img[c == 1] = OCCUPIED
    img[c == 0] = FREE
    return np.ascontiguousarray(img[::-1])


def encode_pgm(image: np.ndarray) -> bytes:
    """Binary P5 PGM bytes of an (H, W) uint8 image."""
    img = np.ascontiguousarray(np.asarray(image))
    if img.dtype != np.uint8 or img.ndim != 2:
        raise ValueError(f"image must be (H, W) uint8, got {img.dtype} {img.shape}")
    h, w = img.shape
    return f"P5\n# CREATOR: holoscene\n{w} {h}\n255\n".encode("ascii") + img.tobytes()


def read_pgm(path: str | os.PathLike) -> np.ndarray:
    """Read a binary P5 PGM with maxval <= 255 (comments allowed) as (H, W) uint8."""
    p = Path(path)
    if not p.is_file():
        raise OSError(f"path: PGM {str(p)!r} does not exist")
    data = p.read_bytes()
    tokens: list[bytes] = []
    i = 0
    while len(tokens) < 4:
        while i < len(data) and data[i:i + 1].isspace():
            i += 1
        if i < len(data) and data[i:i + 1] == b"#":
            while i < len(data) and data[i:i + 1] not in (b"\n", b"\r"):
                i += 1
            continue
        j = i
        while j < len(data) and not data[j:j + 1].isspace():
            j += 1
        if j == i:
            raise ValueError(f"{p}: truncated PGM header")
        tokens.append(data[i:j])
        i = j
    i += 1  # the single whitespace after maxval
    if tokens[0] != b"P5":
        raise ValueError(f"{p}: not a binary PGM (magic {tokens[0]!r}, expected b'P5')")
    try:
        w, h, maxval = int(tokens[1]), int(tokens[2]), int(tokens[3])
    except ValueError:
        raise ValueError(f"{p}: malformed PGM header {tokens!r}") from None
    if maxval > 255 or maxval <= 0:
        raise ValueError(f"{p}: maxval must be in 1..255, got {maxval}")
    if w <= 0 or h <= 0:  # "-1 10" read as a 10 x 2 image, "0 0" as an empty map
        raise ValueError(f"{p}: width and height must be positive, got {w} x {h}")
    if len(data) - i < w * h:
        raise ValueError(f"{p}: expected {w * h} pixel bytes, got {len(data) - i}")
    return np.frombuffer(data, dtype=np.uint8, count=w * h, offset=i).reshape(h, w).copy()


def write_map_server(out_dir: str | os.PathLike, cells, resolution: float, origin, *, name: str = "map",
                     occupied_thresh: float = 0.65, free_thresh: float = 0.196, png: bool = True) -> dict[str, Path]:
    """Write ``<name>.pgm``, ``<name>.yaml`` (and ``<name>.png``) into ``out_dir`` atomically.

    ``cells``: (H, W) trinary grid (1 occupied, 0 free, -1 unknown; e.g. ``OccupancyGrid.trinary()``), row 0
    at ``origin``'s y (grid orientation); ``origin``: (x0, y0) world position of the grid's lower-left corner;
    the thresholds are written into the YAML for map_server's reader. Returns the paths written.
    """
    d = Path(out_dir)
    if not d.is_dir():
        raise OSError(f"out_dir: {str(d)!r} is not a directory")
    if not (float(resolution) > 0):
        raise ValueError(f"resolution must be > 0, got {resolution}")
    o = np.asarray(origin, dtype=np.float64).reshape(-1)
    if o.size not in (2, 3) or not np.all(np.isfinite(o)):
        raise ValueError(f"origin must be (x0, y0) or (x0, y0, yaw), got {origin!r}")
    yaw = float(o[2]) if o.size == 3 else 0.0
    img = map_image(cells)
    paths = {"pgm": d / f"{name}.pgm", "yaml": d / f"{name}.yaml"}
    atomic_write_bytes(paths["pgm"], encode_pgm(img))
    if png:
        import cv2

        ok, buf = cv2.imencode(".png", img)
        if not ok:
            raise OSError("could not encode the PNG map")
        paths["png"] = d / f"{name}.png"
        atomic_write_bytes(paths["png"], buf.tobytes())
    yaml_text = (
        f"image: {name}.pgm\n"
        f"resolution: {float(resolution):.6f}\n"
        f"origin: [{float(o[0]):.6f}, {float(o[1]):.6f}, {yaw:.6f}]\n"
        f"negate: 0\n"
        f"occupied_thresh: {occupied_thresh}\n"
        f"free_thresh: {free_thresh}\n"
        f"mode: trinary\n"
    )
    with atomic_write(paths["yaml"], "w") as fh:
        fh.write(yaml_text)
    return paths


def _field(meta: dict, key: str, p: Path, default=None, *, kind=float):
    """One YAML field as ``kind`` (float: finite number; int; str), ValueError naming the file and the key."""
    v = meta.get(key, default)
    if kind is str:
        if not isinstance(v, str) or not v.strip():
            raise ValueError(f"{p}: {key} must be a non-empty string, got {v!r}")
        return v
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ValueError(f"{p}: {key} must be a number, got {v!r}")
    if kind is int:
        if v != int(v):
            raise ValueError(f"{p}: {key} must be an integer, got {v!r}")
        return int(v)
    v = float(v)
    if not np.isfinite(v):
        raise ValueError(f"{p}: {key} must be finite, got {v!r}")
    return v


def read_map_server(yaml_path: str | os.PathLike) -> MapServerMap:
    """Read a map_server YAML and its image (PGM, or PNG through OpenCV). ValueError naming the file and
    the field for anything map_server would not load (resolution <= 0, thresholds outside [0, 1] or
    inverted, ``negate`` not 0/1, a malformed origin or image)."""
    import yaml

    p = Path(yaml_path)
    if not p.is_file():
        raise OSError(f"yaml_path: {str(p)!r} does not exist")
    try:
        meta = yaml.safe_load(p.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError(f"{p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        raise ValueError(f"{p}: not valid YAML{at}: {getattr(exc, 'problem', None) or exc}") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{p}: not a YAML mapping")
    for key in ("image", "resolution", "origin"):
        if key not in meta:
            raise ValueError(f"{p}: missing field {key!r}")
    image_name = _field(meta, "image", p, kind=str)
    resolution = _field(meta, "resolution", p)
    if resolution <= 0:
        raise ValueError(f"{p}: resolution must be > 0, got {resolution!r}")
    raw_origin = meta["origin"]
    if (not isinstance(raw_origin, (list, tuple)) or len(raw_origin) != 3
            or any(isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) for v in raw_origin)):
        raise ValueError(f"{p}: origin must be [x, y, yaw] of finite numbers, got {raw_origin!r}")
    origin = tuple(float(v) for v in raw_origin)
    negate = _field(meta, "negate", p, 0, kind=int)
    if negate not in (0, 1):
        raise ValueError(f"{p}: negate must be 0 or 1, got {negate!r}")
    occupied = _field(meta, "occupied_thresh", p, 0.65)
    free = _field(meta, "free_thresh", p, 0.196)
    if not (0.0 <= free < occupied <= 1.0):
        raise ValueError(f"{p}: thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1, got "
                         f"free_thresh {free!r}, occupied_thresh {occupied!r}")
    mode = _field(meta, "mode", p, "trinary", kind=str)
    if mode not in ("trinary", "scale", "raw"):
        raise ValueError(f"{p}: mode must be trinary, scale or raw, got {mode!r}")
    img_path = Path(image_name)
    if not img_path.is_absolute():
        img_path = p.parent / img_path
    if img_path.suffix.lower() == ".pgm":
        image = read_pgm(img_path)
    else:
        from .images import read_image

        image = read_image(img_path, mode="grey")
    return MapServerMap(image=image, resolution=resolution, origin=origin, negate=negate,
                        occupied_thresh=occupied, free_thresh=free, mode=mode, image_path=img_path)

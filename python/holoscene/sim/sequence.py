"""What the street and indoor sequence generators share: the output directory with its subfolders, the frame
loop (with an optional progress bar) and deterministic JSON files, written atomically."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Iterable

from ..io.atomic import atomic_write_bytes

__all__ = ["prepare_output", "frame_range", "write_json"]


def prepare_output(out_dir: str | os.PathLike, subdirs: Iterable[str] = ()) -> Path:
    """Create ``out_dir`` and its ``subdirs`` (nested paths allowed); returns ``out_dir`` as a Path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for sub in subdirs:
        (out / sub).mkdir(parents=True, exist_ok=True)
    return out


def frame_range(n: int, desc: str, progress: bool) -> Iterable[int]:
    """``range(n)``, shown as a tqdm progress bar (``desc``, unit frame) when ``progress``."""
    if not progress:
        return range(n)
    from tqdm import tqdm

    return tqdm(range(n), desc=desc, unit="frame")


def write_json(path: str | os.PathLike, obj, *, indent: int | None = None, sort_keys: bool = True,
               newline: bool = True) -> None:
    """JSON file, atomically: one compact line (no spaces) when ``indent`` is None, else indented;
    keys sorted unless ``sort_keys`` is False; a final newline unless ``newline`` is False."""
    text = json.dumps(obj, indent=indent, sort_keys=sort_keys, separators=(",", ":") if indent is None else None)
    atomic_write_bytes(path, (text + ("\n" if newline else "")).encode())

"""Reading a JSON file with the errors every holoscene reader gives: OSError naming the file when it cannot be
read, ValueError naming it when the bytes are not UTF-8 JSON (including nesting too deep for the parser)."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

__all__ = ["read_json"]


def read_json(path: str | os.PathLike, what: str) -> Any:
    """The parsed content of the JSON file ``path``; ``what`` names the kind of file in the errors
    ("context model", "labelled scenes", ...)."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise OSError(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    try:
        return json.loads(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {p}: not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise ValueError(f"{what} {p}: not valid JSON ({exc})") from None
    except RecursionError:
        raise ValueError(f"{what} {p}: not valid JSON (nested too deeply)") from None

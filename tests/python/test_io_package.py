"""holoscene.io: the package exports its main readers/writers lazily and imports nothing above it."""
import ast
import importlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import holoscene.io as hio

IO_DIR = Path(hio.__file__).parent
DOMAIN = {"grid", "sim", "stereo", "registration", "detect", "cloud", "context", "scenegraph", "pipelines",
          "viz", "commands", "cli"}


@pytest.mark.parametrize("name", [n for n in hio.__all__ if n not in ("atomic_write", "atomic_write_bytes")])
def test_lazy_exports_are_the_module_objects(name):
    module = importlib.import_module(f"holoscene.io.{hio._LAZY[name]}")
    assert getattr(hio, name) is getattr(module, name)
    assert name in dir(hio)


def test_unknown_attribute_raises_attribute_error():
    with pytest.raises(AttributeError, match="no_such_reader"):
        hio.no_such_reader  # noqa: B018


def test_import_is_cheap_and_pulls_no_domain_package():
    """A fresh interpreter importing holoscene.io loads neither OpenCV nor any domain subpackage."""
    code = ("import json, sys, holoscene.io; "
            "print(json.dumps(sorted(m for m in sys.modules if m == 'cv2' or m.startswith('holoscene.'))))")
    env = dict(os.environ, PYTHONPATH=str(IO_DIR.parents[1]))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    loaded = json.loads(out.stdout)
    assert "cv2" not in loaded
    assert not [m for m in loaded if m.split(".")[1] in DOMAIN], loaded


def test_io_sources_do_not_import_domain_packages():
    for path in IO_DIR.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level >= 2:
                top = (node.module or "").split(".")[0]
                assert top not in DOMAIN, f"{path.name} imports ..{node.module}"
            if isinstance(node, ast.ImportFrom) and node.level == 0 and (node.module or "").startswith("holoscene."):
                assert node.module.split(".")[1] not in DOMAIN, f"{path.name} imports {node.module}"

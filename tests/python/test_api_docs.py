"""The API reference (docs/api, made by scripts/gen-api-docs.py) is up to date with the code, names every
public name, and every public function, class, method and property has a docstring."""
import dataclasses
import importlib
import importlib.util
import inspect
import pkgutil

import holoscene
from conftest import ROOT


def _generator():
    spec = importlib.util.spec_from_file_location("gen_api_docs", ROOT / "scripts" / "gen-api-docs.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


GEN = _generator()
API = ROOT / "docs" / "api"


def _documented_modules():
    """(page, module) of every module the pages cover."""
    out = [("holoscene.md", holoscene)] + [("holoscene.md", importlib.import_module(f"holoscene.{m}"))
                                           for m in GEN.TOP_MODULES]
    for sub in GEN.SUBPACKAGES:
        pkg = importlib.import_module(f"holoscene.{sub}")
        out += [(f"{sub}.md", m) for m in [pkg] + GEN._submodules(pkg)]
    return out


def test_committed_pages_equal_a_fresh_generation():
    pages = GEN.generate()
    stale = sorted(f for f, text in pages.items() if not (API / f).exists() or (API / f).read_text() != text)
    extra = sorted(p.name for p in API.glob("*.md") if p.name not in pages)
    assert not stale and not extra, (f"docs/api out of date: {stale} differ, {extra} not generated; run "
                                     "`PYTHONPATH=python python3 scripts/gen-api-docs.py`")


def test_every_public_subpackage_has_a_page():
    subs = {m.name for m in pkgutil.iter_modules(holoscene.__path__) if m.ispkg and not m.name.startswith("_")}
    assert subs - {"commands"} == set(GEN.SUBPACKAGES)  # commands/ is the CLI (its --help is the reference)
    index = (API / "README.md").read_text()
    for f in GEN.generate():
        if f != "README.md":
            assert f"]({f})" in index, f


def test_every_name_of_every_all_is_on_its_page():
    missing = []
    for page, mod in _documented_modules():
        text = (API / page).read_text()
        missing += [f"{page}: {mod.__name__}.{n}" for n in getattr(mod, "__all__", [])
                    if f"### `{mod.__name__}.{n}`" not in text]
    assert not missing, missing


def test_every_public_function_class_method_and_property_has_a_docstring():
    missing, seen = [], set()
    for _, mod in _documented_modules():
        if getattr(mod, "__all__", None) and not GEN.own_doc(mod):
            missing.append(mod.__name__)
        for name in getattr(mod, "__all__", []):
            obj = getattr(mod, name)
            if id(obj) in seen or not (isinstance(obj, type) or inspect.isroutine(obj)):
                continue
            seen.add(id(obj))
            if not GEN.own_doc(obj):
                missing.append(f"{mod.__name__}.{name}")
            if isinstance(obj, type):
                missing += [f"{obj.__module__}.{obj.__qualname__}.{m}" for m, v in GEN.public_members(obj)
                            if not GEN.member_doc(obj, m, v)]
    assert not missing, f"{len(missing)} without a docstring: {missing}"


def test_the_docstring_check_sees_what_is_missing():
    # the dataclass-made "Name(field: type)" text and an inherited class docstring are not docstrings
    @dataclasses.dataclass
    class Bare:
        x: int = 0

        def method(self):
            return self.x

        @property
        def prop(self):
            return self.x

    class Child(Bare):
        pass

    assert GEN.own_doc(Bare) is None and GEN.own_doc(Child) is None
    assert [m for m, v in GEN.public_members(Bare) if not GEN.member_doc(Bare, m, v)] == ["method", "prop"]
    assert "*(no docstring)*" in "\n".join(GEN._entry("x.Bare", Bare))
    assert GEN.own_doc(GEN.own_doc) and GEN.member_doc(holoscene.stereo.SGM, "compute", holoscene.stereo.SGM.compute)

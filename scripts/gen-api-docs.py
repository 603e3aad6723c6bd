"""Generate the Python API reference, docs/api/*.md, from the docstrings (``inspect``; no other dependency).

    PYTHONPATH=python python3 scripts/gen-api-docs.py [--out docs/api] [--check]

One page per public subpackage (and ``holoscene.md`` for the package itself and its top-level modules): the
package's docstring, then every name of its ``__all__`` (signature, docstring, a config's fields with their
defaults and help, a class's public methods and properties), then each public submodule's own ``__all__`` (names
the package already shows are linked, not repeated). ``--check`` writes nothing and exits 1 when a page would
change (tests/python/test_api_docs.py runs the same comparison); rerun this script after changing a docstring.
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib
import inspect
import pkgutil
import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# The subpackages with a page (commands/ is the CLI: `holoscene <command> --help` is its reference).
SUBPACKAGES = ("stereo", "grid", "registration", "detect", "context", "scenegraph", "track", "sim", "io",
               "evaluation", "pipelines", "cloud", "rgbd", "viz")
TOP_MODULES = ("config", "data")  # top-level modules shown on holoscene.md


def _plain(text: str) -> str:
    """reST roles and double backticks as Markdown code; the checkout's path never appears."""
    text = re.sub(r":\w+:`~[\w.]*?\.?(\w+)`", r"`\1`", text)
    text = re.sub(r":\w+:`([^`]+)`", r"`\1`", text)
    text = text.replace("``", "`")
    return _scrub(text)


def _scrub(text: str) -> str:
    """No memory addresses or absolute paths (the pages must not depend on the machine)."""
    import holoscene  # wherever it is imported from: the checkout, site-packages (``make test``)

    text = re.sub(r" at 0x[0-9a-fA-F]+", "", text)
    for base in (Path(holoscene.__file__).resolve().parent.parent, ROOT / "python", ROOT):
        text = text.replace(str(base) + "/", "")
    return text


def _repr(value) -> str:
    """repr with sets sorted (their order changes with the hash seed) and nothing machine-specific."""
    if isinstance(value, (set, frozenset)):
        items = ", ".join(sorted(_repr(v) for v in value))
        return f"{type(value).__name__}({{{items}}})" if items else f"{type(value).__name__}()"
    if isinstance(value, (list, tuple)) and any(isinstance(v, (set, frozenset)) for v in value):
        items = ", ".join(_repr(v) for v in value)
        return f"[{items}]" if isinstance(value, list) else f"({items}{',' if len(value) == 1 else ''})"
    if isinstance(value, dict) and any(isinstance(v, (set, frozenset)) for v in value.values()):
        return "{" + ", ".join(f"{k!r}: {_repr(v)}" for k, v in value.items()) + "}"
    return _scrub(repr(value))


def own_doc(obj) -> str | None:
    """The docstring written for ``obj`` itself (not inherited, not the one dataclasses make up)."""
    doc = obj.__dict__.get("__doc__") if inspect.isclass(obj) else getattr(obj, "__doc__", None)
    if isinstance(obj, property):
        doc = obj.fget.__doc__ if obj.fget else None
    if not doc or not doc.strip():
        return None
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj) and doc.startswith(obj.__name__ + "("):
        return None
    return inspect.cleandoc(doc)


def _annotation(a) -> str:
    return a if isinstance(a, str) else inspect.formatannotation(a)


def member_doc(cls, name: str, v) -> str | None:
    """A method's or property's docstring; an override without one has its base class's (inspect.getdoc)."""
    if isinstance(v, property):
        return own_doc(v) or next((own_doc(b.__dict__[name]) for b in cls.__mro__[1:]
                                   if isinstance(b.__dict__.get(name), property)), None)
    doc = inspect.getdoc(getattr(cls, name))
    return doc.strip() if doc and doc.strip() else None


def _signature(obj) -> str:
    """``(a: int, b: str = 'x') -> float``, annotations as written (postponed annotations are strings)."""
    try:
        sig = inspect.signature(obj)
    except (TypeError, ValueError):
        return "(...)"
    parts, star = [], False
    for p in sig.parameters.values():
        if p.kind is p.KEYWORD_ONLY and not star:
            parts.append("*")
            star = True
        if p.kind is p.VAR_POSITIONAL:
            star = True
        text = {p.VAR_POSITIONAL: "*", p.VAR_KEYWORD: "**"}.get(p.kind, "") + p.name
        if p.annotation is not p.empty:
            text += f": {_annotation(p.annotation)}"
        if p.default is not p.empty:
            text += f" = {_repr(p.default)}" if p.annotation is not p.empty else f"={_repr(p.default)}"
        parts.append(text)
    ret = "" if sig.return_annotation is sig.empty else f" -> {_annotation(sig.return_annotation)}"
    return _scrub(f"({', '.join(parts)}){ret}")


def public_members(cls) -> list[tuple[str, object]]:
    """Public methods and properties defined by ``cls`` itself, in definition order."""
    out = []
    for name, v in cls.__dict__.items():
        if name.startswith("_"):
            continue
        f = v.__func__ if isinstance(v, (staticmethod, classmethod)) else v
        if inspect.isfunction(f) or isinstance(v, property):
            out.append((name, v))
    return out


def _fields_table(cls) -> list[str]:
    rows = ["| field | type | default | meaning |", "|---|---|---|---|"]
    for f in dataclasses.fields(cls):
        if f.default is not dataclasses.MISSING:
            default = f"`{_repr(f.default)}`"
        elif f.default_factory is not dataclasses.MISSING:
            value = f.default_factory()
            default = f"`{type(value).__name__}()`" if dataclasses.is_dataclass(value) else f"`{_repr(value)}`"
        else:
            default = "required"
        doc, default = (t.replace("|", "\\|") for t in (f.metadata.get("doc", ""), default))
        tp = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", f.type)
        rows.append(f"| `{f.name}` | `{tp}` | {default} | {_plain(doc)} |")
    return rows


def _entry(qual: str, obj) -> list[str]:
    name = qual.rsplit(".", 1)[1]
    lines = [f"### `{qual}`", ""]
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj):  # its fields are the table below
        bases = ", ".join(b.__name__ for b in obj.__bases__ if b is not object)
        lines += ["```python", f"class {name}{f'({bases})' if bases else ''}", "```", ""]
    elif inspect.isclass(obj):
        sig = _signature(obj).removesuffix(" -> None")  # the constructor's
        lines += ["```python", f"class {name}{sig}", "```", ""]
    elif inspect.isroutine(obj):
        lines += ["```python", f"def {name}{_signature(obj)}", "```", ""]
    else:
        text = _repr(obj)
        lines += [f"Constant: `{text if len(text) <= 100 else type(obj).__name__ + ' (' + str(len(obj)) + ' items)'}`", ""]
        return lines
    doc = own_doc(obj)
    lines += [_plain(doc) if doc else "*(no docstring)*", ""]
    if inspect.isclass(obj):
        if dataclasses.is_dataclass(obj):
            lines += _fields_table(obj) + [""]
        for m, v in public_members(obj):
            f = v.fget if isinstance(v, property) else (v.__func__ if isinstance(v, (staticmethod, classmethod)) else v)
            sig = "" if isinstance(v, property) else _signature(f if not isinstance(v, classmethod) else getattr(obj, m))
            md = member_doc(obj, m, v)
            first = _plain(md.split("\n\n")[0]).replace("\n", " ") if md else "*(no docstring)*"
            lines.append(f"- `{m}{sig}`{' (property)' if isinstance(v, property) else ''}: {first}")
        lines.append("")
    return lines


def _section(mod, seen: dict[int, str]) -> list[str]:
    """The names of ``mod.__all__`` (those not shown earlier on the page are documented here)."""
    lines = []
    for name in getattr(mod, "__all__", []):
        obj = getattr(mod, name)
        qual = f"{mod.__name__}.{name}"
        scalar = isinstance(obj, (int, float, str, bool, type(None)))  # equal scalars may share one object
        shown = None if scalar else seen.get(id(obj))
        if shown:
            lines += [f"### `{qual}`", "", f"The same object as [`{shown}`](#{_anchor(shown)}).", ""]
            continue
        seen[id(obj)] = qual
        lines += _entry(qual, obj)
    return lines


def _anchor(qual: str) -> str:
    return re.sub(r"[^a-z0-9_-]", "", qual.lower())


def _submodules(pkg) -> list:
    if not hasattr(pkg, "__path__"):
        return []
    names = [m.name for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + ".")
             if not any(p.startswith("_") for p in m.name.split(".")[1:])]
    return [importlib.import_module(n) for n in sorted(names)]


def page(pkg_name: str, extra_modules=()) -> str:
    pkg = importlib.import_module(pkg_name)
    doc = own_doc(pkg) or ""
    lines = [f"# `{pkg_name}`", "", "*Generated by `scripts/gen-api-docs.py` from the docstrings; do not edit.*", "",
             _plain(doc), ""]
    seen: dict[int, str] = {}
    mods = [pkg] + [importlib.import_module(m) for m in extra_modules] + (_submodules(pkg) if not extra_modules else [])
    toc = [f"- [`{m.__name__}`](#{_anchor(m.__name__)})" for m in mods if getattr(m, "__all__", None)]
    lines += ["Modules on this page:", ""] + toc + [""]
    for m in mods:
        if not getattr(m, "__all__", None):
            continue
        lines += [f"## `{m.__name__}`", ""]
        if m is not pkg and own_doc(m):
            lines += [_plain(own_doc(m)).split("\n\n")[0], ""]
        lines += _section(m, seen)
    return "\n".join(lines).rstrip() + "\n"


def index(pages: dict[str, str]) -> str:
    lines = ["# Python API reference", "", "*Generated by `scripts/gen-api-docs.py` from the docstrings; do not edit.*",
             "", "| page | module |", "|---|---|"]
    for fname in pages:
        mod = importlib.import_module("holoscene" if fname == "holoscene.md" else f"holoscene.{fname[:-3]}")
        first = (own_doc(mod) or "").split("\n\n")[0].replace("\n", " ").replace("|", "\\|")
        lines.append(f"| [{fname[:-3]}]({fname}) | {_plain(first)} |")
    return "\n".join(lines) + "\n"


def generate() -> dict[str, str]:
    """File name -> Markdown text of every page and the index."""
    pages = {"holoscene.md": page("holoscene", [f"holoscene.{m}" for m in TOP_MODULES])}
    for sub in SUBPACKAGES:
        pages[f"{sub}.md"] = page(f"holoscene.{sub}")
    pages["README.md"] = index(dict(pages))
    return pages


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "api"), help="folder of the pages (default docs/api)")
    ap.add_argument("--check", action="store_true", help="write nothing; exit 1 if a page is out of date")
    a = ap.parse_args(argv)
    out = Path(a.out)
    pages = generate()
    stale = [f for f, text in pages.items() if not (out / f).exists() or (out / f).read_text() != text]
    extra = sorted(p.name for p in out.glob("*.md") if p.name not in pages) if out.exists() else []
    if a.check:
        for f in stale + extra:
            print(f"{out / f}: out of date (run python3 scripts/gen-api-docs.py)", file=sys.stderr)
        return 1 if stale or extra else 0
    out.mkdir(parents=True, exist_ok=True)
    for f in extra:
        (out / f).unlink()
    for f in stale:
        (out / f).write_text(pages[f])
    print(f"{len(stale)} of {len(pages)} pages written to {out}" + (f", {len(extra)} removed" if extra else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())

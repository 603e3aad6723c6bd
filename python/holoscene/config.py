"""One typed config mechanism for the whole package.

Every config is a ``@dataclass`` that derives from :class:`Config`. The field annotations are the schema:
``bool``, ``int``, ``float``, ``str``, ``Literal[...]``, ``Optional[...]``, ``tuple[...]``, ``list[...]`` and
nested :class:`Config` dataclasses. Range rules sit beside the field (:func:`option`), rules across fields in
:meth:`Config.check`. One implementation loads and dumps all of them::

    cfg = LaserMapConfig.from_dict({"odometry": {"icp": {"max_iterations": 20}}})
    cfg = LaserMapConfig.load("run.yaml")            # YAML or JSON, by extension
    cfg = cfg.updated({"odometry.icp.max_iterations": 30, "resolution": 0.1})   # dotted overrides
    cfg.dump("out/laser_map_config.yaml")             # atomic write; the dump loads back to an equal config
    print(cfg.to_yaml())

Errors are :class:`ConfigError` (a ``ValueError``) whose message starts with the dotted key path::

    odometry.icp.max_iter: unknown key
    resolution: must be > 0, got -1.0
    mode: must be one of 'scan_to_map', 'scan_to_scan', got 'fast'

A config validates when it is built (by its constructor, :meth:`~Config.from_dict` or :meth:`~Config.load`);
code that mutates fields afterwards calls :meth:`~Config.validate`.
"""
from __future__ import annotations

import dataclasses
import difflib
import json
import math
import os
import re
import types
import typing
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable, Literal, Mapping, TypeVar, Union

import numpy as np

_UNIONS = (Union, types.UnionType)
__all__ = ["Config", "ConfigError", "option"]

C = TypeVar("C", bound="Config")
_NONE_TYPE = type(None)


class ConfigError(ValueError):
    """A config value or key that is not allowed. ``key`` is the dotted path (empty for the whole config),
    ``source`` the file it came from, if any."""

    def __init__(self, key: str, message: str, source: str | None = None) -> None:
        self.key, self.reason, self.source = key, message, source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{key}: {message}" if key else f"{where}{message}")

    def within(self, prefix: str | None = None, source: str | None = None) -> "ConfigError":
        """The same error one level up (``prefix.key``) or read from ``source``."""
        key = f"{prefix}.{self.key}" if prefix and self.key else (prefix or self.key)
        return ConfigError(key, self.reason, source or self.source)


def option(default: Any = dataclasses.MISSING, *, default_factory: Any = dataclasses.MISSING, doc: str = "",
           ge: float | None = None, gt: float | None = None, le: float | None = None,
           lt: float | None = None, allow_inf: bool = False) -> Any:
    """A config field with a docstring and range bounds (``ge``/``gt``/``le``/``lt``, checked on numbers and
    on each number of a tuple/list; ``None`` is exempt). Floats must be finite unless ``allow_inf``.
    ``doc`` becomes the CLI flag's help."""
    meta = {"doc": doc, "allow_inf": allow_inf,
            "bounds": {k: v for k, v in (("ge", ge), ("gt", gt), ("le", le), ("lt", lt)) if v is not None}}
    return dataclasses.field(default=default, default_factory=default_factory, metadata=meta)


_BOUND_TEXT = {"ge": ">=", "gt": ">", "le": "<=", "lt": "<"}
_BOUND_OK = {"ge": lambda v, b: v >= b, "gt": lambda v, b: v > b, "le": lambda v, b: v <= b,
             "lt": lambda v, b: v < b}


def _fmt(value: Any) -> str:
    return repr(value) if not isinstance(value, float) else f"{value:g}"


def _coerce(value: Any, tp: Any, key: str, allow_inf: bool = False) -> Any:
    """``value`` as type ``tp`` (no lossy conversion: 1 is a valid float, 1.5 is no int, "1" is neither)."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if tp is Any:
        return value
    if origin in _UNIONS:
        if value is None:
            if _NONE_TYPE in args:
                return None
            raise ConfigError(key, f"must not be null (expected {_type_name(tp)})")
        errors = []
        for alt in (a for a in args if a is not _NONE_TYPE):
            try:
                return _coerce(value, alt, key, allow_inf)
            except ConfigError as exc:
                errors.append(exc)
        raise errors[0] if len(errors) == 1 else ConfigError(key, f"expected {_type_name(tp)}, got {value!r}")
    if origin is Literal:
        for choice in args:
            if value == choice and type(value) is type(choice):
                return choice
        raise ConfigError(key, f"must be one of {', '.join(map(repr, args))}, got {value!r}")
    if isinstance(tp, type) and issubclass(tp, Config):
        if isinstance(value, tp):
            try:
                return value.validate()
            except ConfigError as exc:
                raise exc.within(key) from None
        return tp.from_dict(value, _prefix=key)
    if tp is bool:
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        raise ConfigError(key, f"expected true or false, got {value!r}")
    if tp is int:
        if isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_)):
            return int(value)
        raise ConfigError(key, f"expected an integer, got {value!r}")
    if tp is float:
        if isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_)):
            v = float(value)
            if math.isnan(v) or (math.isinf(v) and not allow_inf):
                raise ConfigError(key, f"must be finite, got {v}")
            return v
        raise ConfigError(key, f"expected a number, got {value!r}")
    if tp is str:
        if isinstance(value, str):
            return value
        raise ConfigError(key, f"expected a string, got {value!r}")
    if origin is dict:
        if not isinstance(value, Mapping):
            raise ConfigError(key, f"expected a mapping, got {value!r}")
        kt, vt = typing.get_args(tp) or (Any, Any)
        return {_coerce(k, kt, key, allow_inf): _coerce(v, vt, f"{key}.{k}", allow_inf) for k, v in value.items()}
    if origin in (tuple, list):
        if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, (list, tuple, np.ndarray)):
            raise ConfigError(key, f"expected a list ({_type_name(tp)}), got {value!r}")
        items = list(value)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(items) != len(args):
                raise ConfigError(key, f"expected {len(args)} items, got {len(items)}: {value!r}")
            item_types = list(args)
        else:
            item_types = [args[0] if args else Any] * len(items)
        out = [_coerce(v, t, f"{key}[{i}]", allow_inf) for i, (v, t) in enumerate(zip(items, item_types))]
        return tuple(out) if origin is tuple else out
    raise TypeError(f"config field {key}: unsupported annotation {tp!r}")


def _type_name(tp: Any) -> str:
    if typing.get_origin(tp) in _UNIONS:
        return " or ".join(_type_name(a) for a in typing.get_args(tp))
    if tp is _NONE_TYPE:
        return "null"
    return getattr(tp, "__name__", str(tp))


def _check_bounds(value: Any, bounds: Mapping[str, float], key: str) -> None:
    if value is None or not bounds:
        return
    numbers = (list(value.values()) if isinstance(value, dict)
               else value if isinstance(value, (tuple, list)) else [value])
    for v in numbers:
        if isinstance(v, (tuple, list)):  # nested sequences: bounds apply to the leaves
            _check_bounds(v, bounds, key)
            continue
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            for name, b in bounds.items():
                if not _BOUND_OK[name](v, b):
                    raise ConfigError(key, f"must be {_BOUND_TEXT[name]} {_fmt(b)}, got {_fmt(value)}")


@lru_cache(maxsize=None)
def _schema(cls: type) -> tuple[tuple[dataclasses.Field, Any], ...]:
    hints = typing.get_type_hints(cls)
    return tuple((f, hints[f.name]) for f in dataclasses.fields(cls) if f.init)


def _fast(tp: Any, allow_inf: bool) -> Callable[[Any, str], Any]:
    """A converter that returns values already of the exact type at once (configs are validated on every
    construction, some in hot loops) and leaves everything else to :func:`_coerce`."""
    if tp is float:
        def conv(v: Any, key: str) -> Any:
            if type(v) is float and (v - v == 0.0 or (allow_inf and v == v)):
                return v
            return _coerce(v, tp, key, allow_inf)
        return conv
    if tp in (int, bool, str):
        return lambda v, key: v if type(v) is tp else _coerce(v, tp, key, allow_inf)
    if typing.get_origin(tp) is Literal:
        choices = {(type(c), c) for c in typing.get_args(tp)}
        return lambda v, key: v if (type(v), v) in choices else _coerce(v, tp, key, allow_inf)
    args = typing.get_args(tp)
    if typing.get_origin(tp) in _UNIONS and len(args) == 2 and _NONE_TYPE in args:  # X | None
        inner = _fast(args[0] if args[1] is _NONE_TYPE else args[1], allow_inf)
        return lambda v, key: None if v is None else inner(v, key)
    return lambda v, key: _coerce(v, tp, key, allow_inf)


@lru_cache(maxsize=None)
def _validators(cls: type) -> tuple[tuple[str, Callable[[Any, str], Any], Mapping[str, float]], ...]:
    """(name, converter, bounds) of every field of ``cls``."""
    return tuple((f.name, _fast(tp, f.metadata.get("allow_inf", False)), f.metadata.get("bounds", {}))
                 for f, tp in _schema(cls))


class Config:
    """Base of every holoscene config dataclass (see the module docstring)."""

    def __post_init__(self) -> None:
        self.validate()

    def check(self) -> None:
        """Rules across fields; override and raise :class:`ConfigError` naming the key."""

    def validate(self: C) -> C:
        """Coerce every field to its annotated type, check its bounds, then :meth:`check`; returns self."""
        for name, conv, bounds in _validators(type(self)):
            old = getattr(self, name)
            value = conv(old, name)
            if bounds:
                _check_bounds(value, bounds, name)
            if value is not old:
                object.__setattr__(self, name, value)
        try:
            self.check()
        except ConfigError:
            raise
        except ValueError as exc:  # a rule owned by the C++ core: "<field> must ..." names the field
            text = str(exc)
            m = re.match(r"(\w+) (must .*)", text, re.S)
            if m and m.group(1) in {f.name for f, _ in _schema(type(self))}:
                raise ConfigError(m.group(1), m.group(2)) from None
            raise ConfigError("", text) from None
        return self

    # --- dicts -----------------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls: type[C], data: Any, *, _prefix: str = "") -> C:
        """Config from a mapping; missing keys keep their defaults, unknown keys raise :class:`ConfigError`."""
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise ConfigError(_prefix, f"expected a mapping of {cls.__name__} fields, got {data!r}")
        fields = {f.name: (f, tp) for f, tp in _schema(cls)}
        kwargs = {}
        for k, v in data.items():
            path = f"{_prefix}.{k}" if _prefix else str(k)
            if k not in fields:
                near = difflib.get_close_matches(str(k), list(fields), n=1)
                hint = f"did you mean {near[0]}?" if near else f"{cls.__name__} has {', '.join(fields)}"
                raise ConfigError(path, f"unknown key (value {v!r}; {hint})")
            f, tp = fields[k]
            kwargs[k] = _coerce(v, tp, path, f.metadata.get("allow_inf", False))
        for name, (f, _) in fields.items():
            if name not in kwargs and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ConfigError(f"{_prefix}.{name}" if _prefix else name, "missing key (no default)")
        try:
            return cls(**kwargs)
        except ConfigError as exc:
            raise exc.within(_prefix) from None

    def to_dict(self) -> dict:
        """Plain dict (YAML/JSON types only: tuples become lists), nested configs included."""
        def plain(v: Any) -> Any:
            if isinstance(v, Config):
                return v.to_dict()
            if isinstance(v, (list, tuple)):
                return [plain(x) for x in v]
            if isinstance(v, dict):
                return {k: plain(x) for k, x in v.items()}
            return v
        return {f.name: plain(getattr(self, f.name)) for f, _ in _schema(type(self))}

    def updated(self: C, overrides: Mapping[str, Any]) -> C:
        """A new config with dotted-key overrides applied (``{"odometry.icp.max_iterations": 30}``)."""
        data = self.to_dict()
        for dotted, value in overrides.items():
            node, parts = data, dotted.split(".")
            for i, part in enumerate(parts[:-1]):
                if not isinstance(node.get(part), dict):
                    raise ConfigError(".".join(parts[:i + 1]), "unknown key" if part not in node else "not a section")
                node = node[part]
            if parts[-1] not in node:
                raise ConfigError(dotted, "unknown key")
            node[parts[-1]] = value
        return type(self).from_dict(data)

    # --- files -----------------------------------------------------------------------------------------
    @classmethod
    def load(cls: type[C], path: str | os.PathLike) -> C:
        """Config from a YAML (``.yaml``/``.yml``) or JSON file. OSError if unreadable; ConfigError (naming the
        file and the key) if a key or value is wrong."""
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            raise OSError(f"cannot read config {str(path)!r}: {getattr(exc, 'strerror', None) or exc}") from None
        try:
            if p.suffix.lower() == ".json":
                data = json.loads(text)
            else:
                import yaml

                data = yaml.load(text, Loader=_yaml_loader())
        except ValueError as exc:
            raise ConfigError("", f"not valid JSON: {exc}", str(path)) from None
        except Exception as exc:  # yaml.YAMLError: one line with the position
            mark = getattr(exc, "problem_mark", None)
            at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
            raise ConfigError("", f"not valid YAML{at}: {getattr(exc, 'problem', None) or exc}",
                              str(path)) from None
        try:
            return cls.from_dict(data)
        except ConfigError as exc:
            raise exc.within(source=str(path)) from None

    def to_yaml(self) -> str:
        """The fields as YAML text (what ``dump`` writes to a .yaml file)."""
        import yaml

        return yaml.safe_dump(self.to_dict(), sort_keys=False, default_flow_style=False)

    def to_json(self) -> str:
        """The fields as indented JSON text."""
        return json.dumps(self.to_dict(), indent=2) + "\n"

    def dump(self, path: str | os.PathLike) -> Path:
        """Write the config atomically as YAML, or JSON for a ``.json`` path; returns the path."""
        from .io.atomic import atomic_write_bytes

        p = Path(path)
        text = self.to_json() if p.suffix.lower() == ".json" else self.to_yaml()
        atomic_write_bytes(p, text.encode("utf-8"))
        return p


def fill_core(struct: Any, values: Iterable[tuple[str, Any]]) -> Any:
    """Set the fields of a C++ (pybind11) config struct; a value its C++ type cannot hold (an int beyond 32
    bits: ``max_disparity = 20000000000``) is a :class:`ConfigError` naming the key, not pybind's TypeError."""
    for key, value in values:
        try:
            setattr(struct, key, value)
        except TypeError:
            raise ConfigError(key, f"does not fit the C++ field (32-bit integer range is "
                                   f"-2147483648..2147483647), got {_fmt(value)}") from None
    return struct


@lru_cache(maxsize=None)
def _yaml_loader() -> type:
    import yaml

    class Loader(yaml.SafeLoader):
        """SafeLoader that also reads ``1e-4`` as a float (YAML 1.1 wants ``1.0e-4``)."""

    Loader.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |\.[0-9_]+(?:[eE][-+][0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X),
        list("-+0123456789."))
    return Loader

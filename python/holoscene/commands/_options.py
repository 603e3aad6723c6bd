"""Config-backed command-line options: a subcommand's flags write into its config object.

Each subcommand builds its parser with :class:`ConfigOptions`, which adds ``--config FILE.yaml`` and one
flag per config key the command exposes (type, choices and default shown are taken from the config field).
``options.config(args)`` then loads the file (if any) and applies the flags given on the command line on
top of it, so a flag always wins over the file and the file over the defaults. Every instance registers
itself under its command path for ``holoscene config dump COMMAND``.
"""
from __future__ import annotations

import argparse
import dataclasses
import types
import typing
from typing import Any, Callable, Literal, Union

from ..config import Config, ConfigError

#: command path ("laser-map", "sim street") -> its options; filled while the parser is built.
_UNIONS = (Union, types.UnionType)
REGISTRY: dict[str, "ConfigOptions"] = {}

_DEST = "cfg:"


def _field(cls: type, dotted: str) -> tuple[dataclasses.Field, Any, Any]:
    """(field, annotation, default value) of a dotted key of config class ``cls``."""
    default_obj: Any = cls() if _constructible(cls) else None
    f = tp = None
    for part in dotted.split("."):
        hints = typing.get_type_hints(cls)
        fields = {f.name: f for f in dataclasses.fields(cls)}
        if part not in fields:
            raise KeyError(f"{dotted}: no such config key in {cls.__name__}")
        f, tp = fields[part], hints[part]
        default_obj = getattr(default_obj, part, None) if default_obj is not None else None
        cls = tp if isinstance(tp, type) else cls
    return f, tp, default_obj


def _constructible(cls: type) -> bool:
    try:
        cls()
        return True
    except (TypeError, ValueError):
        return False


def _scalar(tp: Any) -> Any:
    """The scalar type behind Optional[...]."""
    if typing.get_origin(tp) in _UNIONS:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        return args[0] if len(args) == 1 else str
    return tp


class ConfigOptions:
    """The ``--config`` option and the config-backed flags of one subcommand parser."""

    def __init__(self, parser: argparse.ArgumentParser, config_cls: type[Config], path: str) -> None:
        self.parser, self.config_cls, self.path = parser, config_cls, path
        self.flags: dict[str, str] = {}  # dotted key -> flag
        parser.add_argument("--config", metavar="FILE.yaml", default=None,
                            help=f"YAML/JSON config (`holoscene config dump {path}` prints the defaults); "
                                 "flags given here override it")
        parser.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                            help="show a traceback on errors")
        REGISTRY[path] = self

    def add(self, flag: str, key: str, help: str, *, parse: Callable[[str], Any] | None = None,
            metavar: str | None = None, default_text: str | None = None) -> None:
        """Flag ``flag`` that sets config key ``key`` (dotted). Booleans become switches: ``--no-x`` sets
        False, any other name sets True. ``parse`` converts the flag's text (default: the field's type)."""
        _, tp, default = _field(self.config_cls, key)
        self.flags[key] = flag
        shown = default_text if default_text is not None else default
        kw: dict[str, Any] = {"dest": _DEST + key, "default": argparse.SUPPRESS}
        scalar = _scalar(tp)
        if scalar is bool:
            kw["action"] = "store_false" if flag.startswith("--no-") else "store_true"
            self.parser.add_argument(flag, help=help, **kw)
            return
        if typing.get_origin(scalar) is Literal:
            choices = typing.get_args(scalar)
            kw["choices"] = choices
            kw["type"] = parse or type(choices[0])
        else:
            kw["type"] = parse or scalar
        metavar = metavar or flag.lstrip("-").upper().replace("-", "_")
        if "choices" in kw:
            metavar = None  # argparse shows {a,b}
        self.parser.add_argument(flag, help=f"{help} (default: {shown})", metavar=metavar, **kw)

    def config(self, args: argparse.Namespace) -> Config:
        """The config of this run: defaults <- ``--config`` file <- flags."""
        cfg = self.config_cls.load(args.config) if args.config else self.config_cls()
        overrides = {k[len(_DEST):]: v for k, v in vars(args).items() if k.startswith(_DEST)}
        if not overrides:
            return cfg
        try:
            return cfg.updated(overrides)
        except ConfigError as exc:
            flag = self.flags.get(exc.key)
            if flag is None:
                raise
            raise ConfigError("", f"{flag}: {exc.reason}") from None


def comma_list(text: str) -> list[str]:
    """``a,b, c`` -> ["a", "b", "c"] (empty items dropped)."""
    return [t.strip() for t in text.split(",") if t.strip()]

"""``holoscene config dump COMMAND``: the full default config of a subcommand as YAML (what ``--config``
takes; edit it and pass it back with ``holoscene COMMAND --config FILE.yaml``)."""
from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("config", help="print the default config of a subcommand (YAML)",
                       description=__doc__.splitlines()[0].replace("``", ""))
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    d = actions.add_parser("dump", help="print the full default config of COMMAND as YAML")
    d.add_argument("target", nargs="+", metavar="COMMAND", help="subcommand, e.g. laser-map or sim street")
    d.set_defaults(func=run_dump)


def run_dump(args) -> int:
    from ._options import REGISTRY

    path = " ".join(args.target)
    if path not in REGISTRY:
        raise ValueError(f"COMMAND must be one of {', '.join(sorted(REGISTRY))}, got {path!r}")
    cls = REGISTRY[path].config_cls
    print(f"# holoscene {path}: default config (holoscene {path} --config FILE.yaml)")
    print(cls().to_yaml(), end="")
    return 0

"""``holoscene info``: versions of holoscene and of every linked C++ library."""
from __future__ import annotations


def register(sub) -> None:
    p = sub.add_parser("info", help="show versions of holoscene and its linked C++ libraries")
    p.set_defaults(func=run)


def run(args) -> int:
    from .. import __version__, build_info, get_num_threads

    print(f"holoscene {__version__} ({get_num_threads()} threads)")
    ok = True
    for dep in build_info():
        ok &= dep["call_ok"]
        print(f"  {dep['name']:<9} {dep['version']:<10} {'ok' if dep['call_ok'] else 'FAIL'}  {dep['detail']}")
    return 0 if ok else 1

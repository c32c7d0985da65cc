"""``flexflock cache``: where the per-user cache is, what it holds, and clearing it."""
from __future__ import annotations

from . import cache
from .commandline import STDOUT, add_json, emit_json, json_target, refuse


def add_arguments(p) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--info", action="store_true", help="print the location and the entries per namespace (default)")
    g.add_argument("--clear", nargs="?", const="", metavar="NAMESPACE",
                   help="remove the whole cache, or one namespace (equations, ledger, compiled, ...)")
    add_json(p, "the info (location, entries per namespace)")


def run(args) -> int:
    target = json_target(args.json)
    if args.clear is not None:
        if target is not None:
            raise refuse("--json", "the JSON is the info; with --clear it would not be written")
        n = cache.clear(args.clear or None)
        print(f"removed {n} files from {cache.cache_root() / (args.clear or '')}")
        return 0
    info = cache.info()
    emit_json(info, target)  # nothing without --json; with a PATH the table below is printed as well
    if target == STDOUT:
        return 0
    print(f"cache: {info['root']}  (set FLEXFLOCK_CACHE to move it)")
    for name, s in info["namespaces"].items():
        print(f"  {name:<12} {s['entries']:>6} entries  {s['bytes'] / 1e6:9.2f} MB")
    if not info["namespaces"]:
        print("  (empty)")
    return 0

"""``flexflock cache``: where the per-user cache is, what it holds, and clearing it."""
from __future__ import annotations

import json

from . import cache


def add_arguments(p) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--info", action="store_true", help="print the location and the entries per namespace (default)")
    g.add_argument("--clear", nargs="?", const="", metavar="NAMESPACE",
                   help="remove the whole cache, or one namespace (equations, ledger, compiled, ...)")
    p.add_argument("--json", action="store_true", help="print the info as JSON")


def run(args) -> int:
    if args.clear is not None:
        n = cache.clear(args.clear or None)
        print(f"removed {n} files from {cache.cache_root() / (args.clear or '')}")
        return 0
    info = cache.info()
    if args.json:
        print(json.dumps(info, indent=2, sort_keys=True))
        return 0
    print(f"cache: {info['root']}  (set FLEXFLOCK_CACHE to move it)")
    for name, s in info["namespaces"].items():
        print(f"  {name:<12} {s['entries']:>6} entries  {s['bytes'] / 1e6:9.2f} MB")
    if not info["namespaces"]:
        print("  (empty)")
    return 0

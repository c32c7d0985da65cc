"""``flexflock verify``: run the claims ledger, print the table, write the JSON ledger + manifest."""
from __future__ import annotations

import shlex
import sys
from pathlib import Path

from flexflock_base import cache
from flexflock_base.errors import InputError

from .artifacts import save_artifacts
from .checkers import RunContext
from .claims import CLAIMS
from .ledger import run_ledger


def add_arguments(p) -> None:
    p.add_argument("--profile", default="quick", choices=["quick", "full"])
    p.add_argument("--claims", default=None, help="comma-separated claim ids (default: all)")
    p.add_argument("--json", default=None, help="write the JSON ledger here (atomically)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out", help="directory for witnesses")
    p.add_argument("--scheduler", default=None, help="dask scheduler address for campaigns")
    p.add_argument("--no-campaigns", action="store_true", help="skip the falsification campaigns")
    p.add_argument("--no-cache", action="store_true", help="recompute even if an identical run is cached")


def _shorten(s: str, n: int) -> str:
    return s if len(s) <= n else s[: n - 1] + "…"


def print_table(ledger: dict, file=None) -> None:
    file = sys.stdout if file is None else file  # looked up at call time: tests and callers redirect it
    print(f"{'claim':34s} {'parameters':44s} {'verdict':12s} evidence", file=file)
    for c in ledger["claims"]:
        for r in c["results"]:
            p = ",".join(f"{k}={v}" for k, v in r["params"].items())
            print(f"{_shorten(c['id'], 34):34s} {_shorten(p, 44):44s} {r['verdict']:12s} {_shorten(r['summary'], 90)}",
                  file=file)
    s = ledger["summary"]
    print("\n" + "  ".join(f"{k}: {v}" for k, v in s.items()), file=file)


def run(args) -> int:
    ids = None
    if args.claims:
        ids = [c.strip() for c in args.claims.split(",") if c.strip()]
        unknown = [c for c in ids if c not in CLAIMS]
        if unknown:
            raise InputError(f"unknown claim id(s) {unknown}; see the ledger for the list", field="--claims")
    ctx = RunContext(profile=args.profile, seed=args.seed, out_dir=Path(args.out), scheduler=args.scheduler)
    command = "flexflock verify " + " ".join(shlex.quote(a) for a in _argv_of(args))
    progress = (lambda m: print(m, file=sys.stderr)) if sys.stderr.isatty() else None
    key = _run_key(args)
    ledger = None if args.no_cache else cache.get("ledger", key)
    if ledger is not None:
        print(f"(identical inputs: ledger reused from cache {key}; --no-cache recomputes)")
    else:
        ledger = run_ledger(ctx, ids, command=command, progress=progress,
                            skip=("campaigns",) if args.no_campaigns else ())
        cache.put("ledger", key, ledger)
    if args.json:  # the trajectories the report draws, saved beside the ledger (the report simulates nothing)
        ledger = dict(ledger, artifacts=save_artifacts(ledger, Path(args.json).parent, progress=progress))
    print_table(ledger)
    if args.json:
        import json

        from flexflock_base.atomic import write_text
        text = json.dumps(ledger, indent=2, sort_keys=True, default=str) + "\n"
        target = Path(args.json)
        if target.exists() and target.read_text() == text:  # unchanged: keep the mtime so make skips the report
            print(f"ledger unchanged: {args.json}")
        else:
            write_text(target, text)
            print(f"ledger written to {args.json}")
    return 0


def _run_key(args) -> str:
    """Content hash of everything a ledger run depends on: all source files, the scenarios, the options."""
    import hashlib
    root = Path(__file__).resolve().parent.parent
    h = hashlib.sha256()
    for pkg in ("analysis", "flexflock_ref", "proofs_numeric"):
        for f in sorted((root / pkg).rglob("*")):
            if f.suffix in (".py", ".toml") and "__pycache__" not in f.parts:
                h.update(str(f.relative_to(root)).encode())
                h.update(f.read_bytes())
    h.update(repr((args.profile, args.seed, args.claims, args.no_campaigns, args.scheduler, args.out)).encode())
    return h.hexdigest()[:24]


def _argv_of(args) -> list[str]:
    out = ["--profile", args.profile, "--seed", str(args.seed), "--out", args.out]
    if args.claims:
        out += ["--claims", args.claims]
    if args.json:
        out += ["--json", args.json]
    if args.no_campaigns:
        out.append("--no-campaigns")
    return out

"""``flexflock verify [--json LEDGER.json] [-o/--out DIR]``: run the claims ledger, print the table, write the JSON
ledger + manifest. Every flag is checked before the ledger runs (:mod:`proofs_numeric.cli.args`)."""
from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

from flexflock_base import cache, provenance
from flexflock_base.atomic import write_text
from flexflock_base.commandline import SRC, STDOUT, json_target, out_dir
from flexflock_base.errors import InputError
from proofs_numeric.artifacts import early_witnesses, figure_artifacts, missing_witness_files, save_artifacts
from proofs_numeric.checkers import CHECKERS, RunContext
from proofs_numeric.cli.args import claim_list, scheduler_address, seed
from proofs_numeric.ledger import run_ledger
from proofs_numeric.model.claims import CLAIMS


def add_arguments(p) -> None:
    p.add_argument("--profile", default="quick", choices=["quick", "full"])
    p.add_argument("--claims", default=None, help="comma-separated claim ids (default: all)")
    p.add_argument("--json", nargs="?", const=STDOUT, default=None, metavar="LEDGER.json",
                   help="write the JSON ledger here (atomically; the trajectories the report draws go to "
                        "artifacts/ beside it); without a path or with '-' print it on stdout instead of the table")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("-o", "--out", default="out", help="directory for witnesses (default: out)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address [tcp://]HOST:PORT for campaigns and the scale runs")
    p.add_argument("--no-campaigns", action="store_true",
                   help="skip the falsification campaigns and the Theorem-2 runs at scale (the Dask work)")
    p.add_argument("--no-cache", action="store_true", help="recompute even if an identical run is cached")


def _shorten(s: str, n: int) -> str:
    return s if len(s) <= n else s[: n - 1] + "…"


def print_table(ledger: dict, file=None) -> None:
    file = sys.stdout if file is None else file  # looked up at call time (a captured or replaced stdout)
    print(f"{'claim':34s} {'parameters':44s} {'verdict':12s} evidence", file=file)
    for c in ledger["claims"]:
        for r in c["results"]:
            p = ",".join(f"{k}={v}" for k, v in r["params"].items())
            print(f"{_shorten(c['id'], 34):34s} {_shorten(p, 44):44s} {r['verdict']:12s} {_shorten(r['summary'], 90)}",
                  file=file)
    s = ledger["summary"]
    print("\n" + "  ".join(f"{k}: {v}" for k, v in s.items()), file=file)


def _check(args):
    """Every flag, before any work: the claim ids, the seed, the scheduler, the output locations."""
    ids = None
    if args.claims is not None:
        ids = claim_list("--claims", [c.strip() for c in args.claims.split(",") if c.strip()], CLAIMS)
    seed("--seed", args.seed)
    scheduler_address("--scheduler", args.scheduler)
    if args.scheduler and args.no_campaigns:
        raise InputError("the scheduler runs the campaigns; with --no-campaigns it would be ignored", source=SRC,
                         field="--scheduler")
    out_dir("--out", args.out)
    return ids, json_target(args.json)


def run(args) -> int:
    ids, target = _check(args)
    ctx = RunContext.named(args.profile, seed=args.seed, out_dir=Path(args.out), scheduler=args.scheduler)
    command = "flexflock verify " + " ".join(shlex.quote(a) for a in _argv_of(args))
    progress = (lambda m: print(m, file=sys.stderr)) if sys.stderr.isatty() else None
    key = _run_key(args)
    ledger = None if args.no_cache else cache.get("ledger", key)
    early: dict = {}  # the figure trajectories, when simulated during the run
    if ledger is not None and target not in (None, STDOUT):
        missing = missing_witness_files(ledger, target.parent)
        if missing:  # written by the cached ledger's own run, in another checkout: recompute, or they are lost
            print(f"(the cached ledger {key} names {len(missing)} witness file(s) missing here, e.g. {missing[0]}; "
                  "recomputing)")
            ledger = None
    if ledger is not None:
        print(f"(identical inputs: ledger reused from cache {key}; --no-cache recomputes)")
    else:
        meanwhile = ()
        if target not in (None, STDOUT):
            def early_artifacts(verdicts):
                # the figure trajectories depend on no verdict, the witnesses of verdicts already FALSIFIED on
                # nothing to come: simulated while the campaigns run
                early["done"] = figure_artifacts(target.parent)
                early_witnesses(early["done"], verdicts)
            meanwhile = (early_artifacts,)
        ledger = run_ledger(ctx, ids, command=command, progress=progress,
                            skip=_dask_rows() if args.no_campaigns else (), meanwhile=meanwhile)
        cache.put("ledger", key, ledger)
    if target == STDOUT:  # the ledger itself is the output; no folder to save the trajectories into
        print(json.dumps(ledger, indent=2, sort_keys=True, default=str))
        return 0
    if target is not None:  # the trajectories the report draws, saved beside the ledger (the report simulates nothing)
        ledger = dict(ledger, artifacts=save_artifacts(ledger, target.parent, progress=progress,
                                                       done=early.get("done")))
        ledger["trapping_classes"] = _trapping(ledger, target.parent)
    print_table(ledger)
    if target is not None:
        text = json.dumps(ledger, indent=2, sort_keys=True, default=str) + "\n"
        if target.is_file() and target.read_text(errors="replace") == text:  # unchanged: keep the mtime (make)
            print(f"ledger unchanged: {args.json}")
        else:
            write_text(target, text)
            print(f"ledger written to {args.json}")
    return 0


def _dask_rows() -> tuple:
    """What ``--no-campaigns`` skips: the rows of the checker table whose work runs on Dask (campaigns, scale)."""
    return tuple(name for name, row in CHECKERS.items() if row.background)


def _trapping(ledger: dict, folder: Path) -> list:
    """The trapping classes of the witnesses, from the trajectories just saved (proofs_numeric.equilibria)."""
    from proofs_numeric.trapping_section import trapping_section
    try:
        sec = trapping_section(ledger, folder)
    except Exception as exc:  # noqa: BLE001  (the section is an analysis of saved runs: its failure is a note)
        sec = {"classes": [], "notes": [f"trapping classes not computed: {type(exc).__name__}: {exc}"]}
    ledger["trapping_notes"] = sec["notes"]
    from proofs_numeric.proofs.threshold_claims import relate_classes
    relate_classes(ledger.get("thresholds"), sec["classes"])  # where each class ends against each bracket
    return sec["classes"]


def _run_key(args) -> str:
    """Content hash of everything a ledger run depends on: all source files, the scenarios, the options, the
    versions of the libraries that compute it (CasADi, SciPy, numpy, python-flint, cvxpy, Clarabel, ...) and,
    as it runs compiled code, the machine's identity (:func:`flexflock_base.provenance.machine_identity`)."""
    root = Path(__file__).resolve().parents[2]
    files = [f for pkg in ("flexflock_base", "analysis", "flexflock_ref", "proofs_numeric")
             for f in sorted((root / pkg).rglob("*"))
             if f.suffix in (".py", ".toml") and "__pycache__" not in f.parts]
    files += sorted((root / "docs" / "results").glob("thresholds_*.json"))  # saved threshold runs (full profile)
    options = (args.profile, args.seed, args.claims, args.no_campaigns, args.scheduler, args.out)
    return cache.key(cache.files_hash(files, root=root), repr(options), provenance.versions(),
                     provenance.machine_identity())


def _argv_of(args) -> list[str]:
    out = ["--profile", args.profile, "--seed", str(args.seed), "--out", args.out]
    if args.claims:
        out += ["--claims", args.claims]
    if args.json:
        out += ["--json", args.json]
    if args.no_campaigns:
        out.append("--no-campaigns")
    return out

"""``flexflock thresholds [--profile quick|full] [--theorem 1|2|both] [--cases 4:quadratic,5:cubic] [--seed S]
[--scheduler ADDRESS | --workers K | --serial] [--json PATH] [--into LEDGER.json]``: the ledger's thresholds
section on its own.

One Dask task per (theorem, N, field) case (:mod:`proofs_numeric.searches.threshold_run`): Theorem 1's repair on
K_N, Theorem 2's rational-barrier repair on the switching radius graph. The ``--json`` file records the commit
and the code hash it ran on (:mod:`proofs_numeric.searches.threshold_provenance`). ``--json`` is rewritten
(atomically) after every finished case and kept by an interrupt, so a run stopped early keeps what it finished
(the interrupt's one line names the file and how many cases it holds); ``--into`` puts the entries into that
ledger's ``"thresholds"`` key when the run ends (the report's phase diagram reads them).
"""
from __future__ import annotations

import json
import shlex
import sys
import time
from pathlib import Path

from flexflock_base.atomic import keep_on_interrupt, write_json
from flexflock_base.commandline import SRC, STDOUT, integer, json_target
from flexflock_base.errors import InputError
from flexflock_base.interrupts import report_kept
from flexflock_base.provenance import git_revision
from proofs_numeric.cli.args import scheduler_address, seed
from proofs_numeric.core.profiles import PROFILES, profile_named
from proofs_numeric.searches.section import THRESHOLD_PROFILES
from proofs_numeric.searches.threshold_provenance import assess_saved_run, thresholds_code_hash
from proofs_numeric.searches.threshold_run import FIELDS, into_ledger, plan_thresholds, run_thresholds

#: ``--theorem`` -> the theorems run, in that order
THEOREM_CHOICES = {"1": (1,), "2": (2,), "both": (1, 2)}


def add_arguments(parser) -> None:
    parser.add_argument("--profile", choices=tuple(PROFILES), default="quick")
    parser.add_argument("--theorem", choices=tuple(THEOREM_CHOICES), default="1",
                        help="1: Theorem 1 on K_N; 2: Theorem 2 (rational barrier, switching graph); both (default 1)")
    parser.add_argument("--cases", default=None,
                        help="comma-separated N:field cases, e.g. 4:quadratic,5:cubic (default: the profile's, "
                             "per theorem)")
    parser.add_argument("--seed", type=int, default=None, help="base seed (default: the profile's)")
    parser.add_argument("--scheduler", default=None, help="address of an existing Dask scheduler")
    parser.add_argument("--workers", type=int, default=2, help="LocalCluster worker processes, 1..8 (default 2)")
    parser.add_argument("--serial", action="store_true", help="run in this process, no Dask")
    parser.add_argument("--json", default=None, metavar="PATH",
                        help="write the entries here, after every finished case (default out/thresholds_PROFILE.json)")
    parser.add_argument("--into", default=None, metavar="LEDGER.json",
                        help="at the end, put the entries into this ledger's \"thresholds\" (in place of the same cases)")
    parser.add_argument("--from", dest="source", default=None, metavar="THRESHOLDS.json",
                        help="run nothing: take the entries of an earlier run's --json file (finished cases only; "
                             "with --into)")


def _cases(text: str | None):
    """``"4:quadratic,5:cubic"`` -> ((4, "quadratic"), (5, "cubic")); integers and field names only."""
    if text is None:
        return None
    out = []
    for item in (s.strip() for s in text.split(",")):
        n, sep, f = item.partition(":")
        n = n.strip()
        if not sep or not (n.isascii() and n.isdigit() and len(n) <= 2) or f.strip() not in FIELDS:
            raise InputError(f"bad case {item!r} (expected N:field with N in 3..12 and a field in {FIELDS})",
                             source=SRC, field="--cases")
        integer("--cases", int(n), 3, 12, why="complete graphs K_3 ... K_12")
        out.append((int(n), f.strip()))
    if len(set(out)) != len(out):
        raise InputError("a case is listed twice", source=SRC, field="--cases")
    return tuple(out)


def _read(path: Path, what: str, flag: str, key: str) -> dict:
    try:
        obj = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read {what}: {exc}", source=str(path), field=flag) from None
    if not isinstance(obj, dict) or key not in obj:
        raise InputError(f"not {what} (no \"{key}\")", source=str(path), field=flag)
    return obj


def _entries(path: Path) -> list:
    got = _read(path, "a thresholds file", "--from", "thresholds")["thresholds"]
    if not isinstance(got, list) or not all(isinstance(e, dict) and {"n", "field", "lambda_c_lo", "lambda_c_hi"} <= set(e)
                                            for e in got):
        raise InputError("\"thresholds\" must be a list of entries with n, field, lambda_c_lo, lambda_c_hi",
                         source=str(path), field="--from")
    return got


def _saved_run(path: Path, profile: str):
    """How the run file ``path`` relates to this checkout's code and ``profile`` (a ledger given to --from has
    no code hash: "unknown")."""
    obj = json.loads(path.read_text())
    settings = json.loads(json.dumps(THRESHOLD_PROFILES[obj.get("profile", profile)].to_dict(), default=str)) \
        if obj.get("profile", profile) in THRESHOLD_PROFILES else {}
    return assess_saved_run(obj, path=str(path), profile=obj.get("profile", profile), settings=settings)


def _check(args):
    """Every flag, before any work."""
    cases = _cases(args.cases)
    seed("--seed", args.seed)
    scheduler_address("--scheduler", args.scheduler)
    integer("--workers", args.workers, 1, 8, why="processes of a LocalCluster")
    if args.serial and args.scheduler:
        raise InputError("--serial runs in this process; a scheduler would be ignored", source=SRC, field="--scheduler")
    target = json_target(args.json or f"out/thresholds_{args.profile}.json")
    if target == STDOUT:
        raise InputError("needs a file (it is rewritten after every case)", source=SRC, field="--json")
    ledger = None if args.into is None else _read(Path(args.into), "a ledger", "--into", "claims")
    if args.source is not None and ledger is None:
        raise InputError("--from only feeds --into (nothing is run)", source=SRC, field="--from")
    return cases, target, ledger


def _identity(path: Path):
    """(inode, mtime) of ``path``, or None: an atomic rewrite gives it a new one."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_ino, st.st_mtime_ns


def _kept_cases(target, before):
    """What an interrupt keeps of this run: the ``--json`` file if this run wrote it (its identity is no longer
    ``before``), with the cases it holds; None while no case has finished (an earlier file stays as it was)."""
    path = Path(target)

    def describe():
        if _identity(path) in (None, before):
            return None
        obj = json.loads(path.read_text())
        return f"{target} ({obj['finished']} of {obj['cases']} cases finished)"
    return describe


def run(args) -> int:
    cases, target, ledger = _check(args)
    if args.source is not None:
        entries = _entries(Path(args.source))
        merged = into_ledger(ledger, entries, command=f"flexflock thresholds --from {args.source} --into {args.into}")
        saved = _saved_run(Path(args.source), args.profile)
        merged["manifest"]["thresholds_run"]["source"] = saved.provenance()  # never silently of other code
        write_json(Path(args.into), merged)
        print(f"{len(entries)} thresholds from {args.source} put into {args.into} ({saved.status}: {saved.reason})")
        return 0
    tasks = plan_thresholds(profile_named(args.profile), THRESHOLD_PROFILES[args.profile], cases, args.seed,
                            theorems=THEOREM_CHOICES[args.theorem])
    flags = {"--profile": args.profile, "--theorem": args.theorem, "--cases": args.cases, "--seed": args.seed, "--scheduler": args.scheduler,
             "--workers": None if args.serial else args.workers, "--json": str(target), "--into": args.into}
    command = " ".join(["flexflock thresholds", *(f"{k} {shlex.quote(str(v))}" for k, v in flags.items() if v is not None),
                        *(["--serial"] if args.serial else [])])
    done: dict = {}
    commit, code = git_revision(), thresholds_code_hash()
    t0 = time.perf_counter()
    # the finished cases survive a Ctrl-C / SIGTERM (an interrupt otherwise puts back what this command replaced)
    kept = Path(target).resolve()
    keep_on_interrupt(lambda p: kept == Path(p).resolve() or Path(p).resolve() in kept.parents)
    report_kept(_kept_cases(target, _identity(kept)))

    def save(i, entry):
        done[i] = entry
        write_json(target, {"profile": args.profile, "command": command, "settings": THRESHOLD_PROFILES[args.profile].to_dict(),
                            "theorems": list(THEOREM_CHOICES[args.theorem]), "commit": commit, "code_hash": code,
                            "finished": len(done), "cases": len(tasks), "elapsed_s": round(time.perf_counter() - t0, 1),
                            "thresholds": [done[k] for k in sorted(done)]})
        print(f"{entry['claim']} N = {entry['n']} {entry['field']}: {entry['status']} [{entry['lambda_c_lo']:.5g}, "
              f"{entry['lambda_c_hi']:.5g}], {entry['simulations']} simulations, {entry['wall_s']:.0f} s "
              f"({len(done)}/{len(tasks)})", flush=True)

    entries = run_thresholds(tasks, scheduler=args.scheduler, serial=args.serial, n_workers=args.workers,
                             on_entry=save, progress=sys.stderr.isatty())
    print(f"thresholds written to {target}")
    if ledger is not None:
        write_json(Path(args.into), into_ledger(ledger, entries, command=command))
        print(f"thresholds put into {args.into}")
    return 0

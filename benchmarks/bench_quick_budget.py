"""Issue 22's budget: a cold quick ledger on this checkout against the pre-issue-22 main, measured in one run.

Run: ``python benchmarks/bench_quick_budget.py [--base 65c1123] [--head HEAD] [--rounds 2] [--nice]``
(each run is a whole cold ``flexflock verify --profile quick``: minutes of CPU; ``--nice`` runs them under
``nice -n 19``).

Both commits are checked out into temporary git worktrees (removed at the end, also after a Ctrl-C), and each
run is the same command, ``python -m flexflock verify --profile quick --json LEDGER`` in that worktree, with its
code first on ``PYTHONPATH`` (the interpreter and libraries of this checkout's venv for both, so only the
toolkit's code differs; a module the old tree lacks would come from the venv's editable install of this
checkout, but the old code imports none: the ledger's ``git`` is checked to be the commit run) and a new empty
``FLEXFLOCK_CACHE`` (cold: every native library compiled, every
derivation recomputed). The runs alternate base, head, head, base, ... so that a change of load during the
benchmark falls on both. Per run: wall seconds, CPU seconds (user + sys of the whole process tree:
``os.wait4`` on the command, which includes every descendant it waited for, i.e. the Dask workers and the
compilers), the ledger's ``elapsed_s`` and ``checker_seconds`` (wall seconds per checker; the background rows
overlap the others); then the medians per commit, the difference and the ratio head / base. On a machine
shared with other work the CPU seconds are the figure to compare (wall depends on the load); nothing here
asserts a time. The budget (issue 22): the quick profile adds at most 45 s to a cold ``make verify`` on
2 cores.

The base default is the main before issue 22's first merge (``fb06434`` "thresholds lambda_c by bisection"):
its first parent, ``65c1123`` (session 21's main after the ROS 2 bag merge). Session 21 measured 121 s cold
on ``de78b2a``, the commit before that merge (``--base de78b2a`` repeats that one).
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: the main before issue 22's first merge (fb06434^1)
PRE_ISSUE_22 = "65c1123"
#: the command each run executes inside its worktree (the ledger path appended)
COMMAND = ("-m", "flexflock", "verify", "--profile", "quick", "--json")


def _git(*args: str, cwd: Path = ROOT) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


def _run(tree: Path, out: Path, *, nice: bool) -> dict:
    """One cold quick verify in ``tree``: wall, CPU (process tree), the ledger's timings."""
    cache = Path(tempfile.mkdtemp(prefix="ff-bench-cache-"))
    env = dict(os.environ, FLEXFLOCK_CACHE=str(cache), PYTHONPATH=str(tree))
    env.pop("PYTHONWARNINGS", None)
    ledger = out / "ledger.json"
    cmd = [*(["nice", "-n", "19"] if nice else []), sys.executable, *COMMAND, str(ledger)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=tree, env=env, stdout=subprocess.DEVNULL, stderr=(out / "stderr.txt").open("w"),
                            start_new_session=True)
    try:
        _pid, status, ru = os.wait4(proc.pid, 0)
    except BaseException:
        os.killpg(proc.pid, signal.SIGTERM)  # the command ends its own tree on SIGTERM
        proc.wait()
        raise
    finally:
        shutil.rmtree(cache, ignore_errors=True)
    proc.returncode = os.waitstatus_to_exitcode(status)
    wall = time.perf_counter() - t0
    if proc.returncode != 0 or not ledger.exists():
        raise SystemExit(f"{tree}: exit {proc.returncode}; see {out / 'stderr.txt'}")
    man = json.loads(ledger.read_text())["manifest"]
    return {"wall_s": round(wall, 1), "cpu_s": round(ru.ru_utime + ru.ru_stime, 1), "user_s": round(ru.ru_utime, 1),
            "sys_s": round(ru.ru_stime, 1), "elapsed_s": man.get("elapsed_s"), "git": man.get("git"),
            "checker_seconds": man.get("checker_seconds", {})}


def _median(runs: list, key: str) -> float:
    return statistics.median(r[key] for r in runs)


def _report(label: dict, runs: dict) -> dict:
    names = sorted({c for rs in runs.values() for r in rs for c in r["checker_seconds"]})
    print(f"{'run':>4s} {'commit':10s} {'wall s':>8s} {'CPU s':>8s} {'user':>7s} {'sys':>6s} {'ledger s':>9s}")
    for i, (which, r) in enumerate(sorted(((w, r) for w, rs in runs.items() for r in rs), key=lambda x: x[1]["order"])):
        print(f"{i + 1:4d} {label[which]:10s} {r['wall_s']:8.1f} {r['cpu_s']:8.1f} {r['user_s']:7.1f} {r['sys_s']:6.1f} "
              f"{r['elapsed_s']:9.1f}")
    med = {w: {k: _median(rs, k) for k in ("wall_s", "cpu_s", "elapsed_s")} for w, rs in runs.items()}
    print("\nchecker_seconds (median, wall s; background rows overlap the rest):")
    print(f"{'checker':22s} {label['base']:>10s} {label['head']:>10s} {'diff':>8s}")
    per = {}
    for c in names:
        b = [r["checker_seconds"].get(c) for r in runs["base"] if c in r["checker_seconds"]]
        h = [r["checker_seconds"].get(c) for r in runs["head"] if c in r["checker_seconds"]]
        mb, mh = (statistics.median(b) if b else None), (statistics.median(h) if h else None)
        per[c] = {"base": mb, "head": mh}
        print(f"{c:22s} {'-' if mb is None else f'{mb:.1f}':>10s} {'-' if mh is None else f'{mh:.1f}':>10s} "
              f"{(mh or 0) - (mb or 0):8.1f}")
    print("\nmedians:")
    for k in ("wall_s", "cpu_s", "elapsed_s"):
        b, h = med["base"][k], med["head"][k]
        print(f"  {k:10s} base {b:8.1f}  head {h:8.1f}  diff {h - b:+8.1f}  ratio {h / b:.2f}")
    return {"medians": med, "checker_seconds": per}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", default=PRE_ISSUE_22, help=f"the commit to compare against (default {PRE_ISSUE_22})")
    ap.add_argument("--head", default="HEAD", help="the commit measured (default HEAD of this checkout)")
    ap.add_argument("--rounds", type=int, default=1, help="runs of each commit (order alternating; default 1)")
    ap.add_argument("--nice", action="store_true", help="run the commands under nice -n 19")
    ap.add_argument("--json", default=None, metavar="PATH", help="write every run and the medians here")
    a = ap.parse_args(argv)
    if a.rounds < 1:
        ap.error("--rounds must be at least 1")
    commits = {"base": _git("rev-parse", a.base), "head": _git("rev-parse", a.head)}
    label = {w: c[:9] for w, c in commits.items()}
    work = Path(tempfile.mkdtemp(prefix="ff-bench-budget-"))
    trees = {}
    try:
        for w, c in commits.items():
            trees[w] = work / f"tree-{w}"
            _git("worktree", "add", "--detach", str(trees[w]), c)
        runs: dict = {"base": [], "head": []}
        order = 0
        for r in range(a.rounds):
            for w in (("base", "head") if r % 2 == 0 else ("head", "base")):
                out = work / f"out-{w}-{r}"
                out.mkdir()
                print(f"run {order + 1}: {w} {label[w]} ...", file=sys.stderr, flush=True)
                res = _run(trees[w], out, nice=a.nice)
                if not res["git"] or not commits[w].startswith(res["git"].removesuffix("-dirty")):
                    raise SystemExit(f"run {order + 1} ran code of {res['git']}, not {label[w]} (PYTHONPATH?)")
                res["order"] = order
                runs[w].append(res)
                order += 1
                print(f"run {order}: {w} {label[w]}: wall {res['wall_s']} s, CPU {res['cpu_s']} s, ledger "
                      f"{res['elapsed_s']} s", file=sys.stderr, flush=True)
        print(f"cold quick ledger, {a.rounds} run(s) each, {'nice -n 19' if a.nice else 'nice 0'}, "
              f"load average at the end {os.getloadavg()[0]:.2f}")
        summary = _report(label, runs)
        if a.json:
            from flexflock_base.atomic import write_json
            write_json(Path(a.json), {"commits": commits, "nice": a.nice, "rounds": a.rounds,
                                      "command": " ".join(("python", *COMMAND, "LEDGER")), "runs": runs, **summary})
    finally:
        for t in trees.values():
            subprocess.run(["git", "worktree", "remove", "--force", str(t)], cwd=ROOT, check=False,
                           capture_output=True)
        shutil.rmtree(work, ignore_errors=True)
        subprocess.run(["git", "worktree", "prune"], cwd=ROOT, check=False, capture_output=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

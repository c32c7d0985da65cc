"""Where the CPU seconds of a cold quick ledger go: ``flexflock verify`` run in this process, with CPU clocks on
its parts (a measurement for issue 22's budget; see ``bench_quick_budget.py`` for the comparison with the
pre-issue-22 main).

Run: ``FLEXFLOCK_CACHE=$(mktemp -d) python benchmarks/quick_cpu_split.py out/split/ledger.json [--json SPLIT.json]``
(a whole cold quick verify: minutes of CPU).

Printed: the CPU seconds of this process's main thread in each checker that runs here and in each section the
ledger computes beside them (derivations, the verdict-free theorem sections, each threshold case, the theorem
sections, the repairs, the shrunk repair witnesses, the proposals, the scale section), the rest of the main
thread, the other threads of this process (the Dask scheduler and client, the background checkers' threads),
and the child processes (Dask workers: campaigns and scale; the compilers). ``time.thread_time`` per part,
``resource.getrusage`` for the process and its children. The checkers marked background only submit work
here: their CPU is the workers'. Nothing asserts a time.
"""
from __future__ import annotations

import argparse
import json
import resource
import sys
import threading
import time
from pathlib import Path

_PARTS: dict = {}
_LOCK = threading.Lock()


def _clocked(name_of, fn):
    def wrapper(*args, **kwargs):
        t0 = time.thread_time()
        try:
            return fn(*args, **kwargs)
        finally:
            if threading.current_thread() is threading.main_thread():
                with _LOCK:
                    key = name_of(args, kwargs)
                    _PARTS[key] = _PARTS.get(key, 0.0) + time.thread_time() - t0
    return wrapper


#: (module, attribute, the part's name from the call's arguments); a part the checked-out code does not have is
#: skipped (an older commit: the pre-issue-22 main has no thresholds sections and its checkers are functions)
PARTS = (
    ("proofs_numeric.checkers", "Checker.run", lambda a, k: f"checker {a[0].name}"),
    *(("proofs_numeric.ledger", n, lambda a, k, n=n: f"section {n.strip('_')}")
      for n in ("_derivations", "verdict_free_sections", "theorem_sections", "add_repairs", "_shrunk_repair_witnesses")),
    ("proofs_numeric.searches.section", "threshold_entry", lambda a, k: f"thresholds thm1 N={a[0]} {a[1]}"),
    ("proofs_numeric.searches.switching_section", "switching_entry", lambda a, k: f"thresholds thm2 N={a[0]} {a[1]}"),
    ("proofs_numeric.proofs.surviving", "proposal_section", lambda a, k: "section proposal_section"),
    ("proofs_numeric.sampling.scale", "scale_section", lambda a, k: "section scale_section"),
)


def _patch() -> list:
    """Clock every part of :data:`PARTS` the code has; the names of those it has not."""
    import importlib

    import proofs_numeric
    root = Path(proofs_numeric.__file__).resolve().parent.parent
    missing = []
    for module, attr, name_of in PARTS:
        # only modules of the checked-out tree (an editable install would supply the ones an old tree lacks)
        if not (root / (module.replace(".", "/") + ".py")).exists():
            missing.append(f"{module}.{attr}")
            continue
        try:
            owner = importlib.import_module(module)
            *path, leaf = attr.split(".")
            for p in path:
                owner = getattr(owner, p)
            setattr(owner, leaf, _clocked(name_of, getattr(owner, leaf)))
        except (ImportError, AttributeError):
            missing.append(f"{module}.{attr}")
    return missing


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ledger", help="where verify writes the ledger (its artifacts go beside it)")
    ap.add_argument("--json", default=None, metavar="PATH", help="write the split here")
    a = ap.parse_args(argv)
    missing = _patch()
    if missing:
        print("not in this code (not clocked): " + ", ".join(missing), file=sys.stderr)
    from flexflock.cli import main as flexflock
    t0, c0 = time.perf_counter(), time.thread_time()
    rc = flexflock(["verify", "--profile", "quick", "--json", a.ledger])
    main_thread = time.thread_time() - c0
    me, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    own, children = me.ru_utime + me.ru_stime, kids.ru_utime + kids.ru_stime
    parts = dict(sorted(_PARTS.items(), key=lambda kv: -kv[1]))
    rows = {**parts, "main thread, the rest": main_thread - sum(parts.values()),
            "other threads of this process": own - main_thread, "child processes (workers, compilers)": children}
    for k, v in rows.items():
        print(f"{k:45s} {v:8.1f}")
    print(f"{'total CPU s':45s} {own + children:8.1f}   wall {time.perf_counter() - t0:.1f} s, exit {rc}")
    if a.json:
        Path(a.json).write_text(json.dumps({"cpu_s": rows, "total_cpu_s": own + children}, indent=2) + "\n")
    return rc


if __name__ == "__main__":
    sys.exit(main())

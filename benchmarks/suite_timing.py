"""The test suite's cost: wall time, CPU seconds (user + system of pytest and every process it starts) and the
slowest tests, from one run of the suite as ``make test`` runs it (issue 23 item 7).

Run: ``python benchmarks/suite_timing.py [--top 15] [--json out/suite_timing.json] [-- PYTEST ARGS]`` (or
``make test-timing``). Arguments after ``--`` replace ``make test``'s options and ``tests`` (e.g.
``-- -q -n auto --dist loadscope --no-loadscope-reorder tests/reports``).

On a machine shared with other work the wall time includes waiting for a core and is not comparable between
runs; the CPU seconds and the per-test durations are. The target is stated against the old suite's idle wall
time (616 s on 2 cores: at most 308 s), so the table prints ``cpu / cores`` beside it: the wall time an idle
machine would need if the workers were never idle, a lower bound. Nothing here asserts a time.

The schedule line replays tests/conftest.py's order (units longest first, each to the worker free first) on the
run's own module seconds: the busiest worker's sum is the critical path of the tests themselves, and the wall time
minus it is what lies outside them (workers starting and collecting, the end's idle core).

Each line of the durations table is pytest's own (``--durations=0``): ``call``, ``setup`` and ``teardown``
phases separately; the totals sum them per phase.

``--schedule tests/module_seconds.json`` also writes the seconds of each test module (all its phases summed):
the table tests/conftest.py hands the modules out by, longest first (refresh it when the suite changes much; a
module missing from it is estimated from its tests).
"""
from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: ``make test``'s options (kept in step with the Makefile's ``test`` target)
PYTEST = ["-q", "-n", "auto", "--dist", "loadscope", "--no-loadscope-reorder"]
#: the old suite's idle wall time on 2 cores (issue 23 item 7's "before") and the target's fraction of it
BEFORE_WALL_S, TARGET_FRACTION = 616.0, 0.5
_DURATION = re.compile(r"^\s*(\d+(?:\.\d+)?)s\s+(call|setup|teardown)\s+(\S.*)$")
_SUMMARY = re.compile(r"^=* ?(\d+ (?:passed|failed|errors?)\b.*?) in [\d.]+s", re.MULTILINE)


def parse_durations(text: str) -> list[tuple[float, str, str]]:
    """(seconds, phase, node id) for every line of pytest's ``--durations`` table, longest first."""
    rows = [(float(m[1]), m[2], m[3].strip()) for m in map(_DURATION.match, text.splitlines()) if m]
    return sorted(rows, key=lambda r: -r[0])


def _workers(args: list[str]) -> int:
    """The pytest-xdist workers ``args`` ask for (``-n auto``: one per core; no ``-n``: 1)."""
    n = args[args.index("-n") + 1] if "-n" in args[:-1] else "1"
    return (os.cpu_count() or 1) if n in ("auto", "logical") else int(n)


def run(args: list[str]) -> dict:
    """Run pytest with ``args`` and ``--durations=0``; its wall time, CPU seconds and durations table."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    env = dict(os.environ, HYPOTHESIS_PROFILE=os.environ.get("HYPOTHESIS_PROFILE", "ci"))
    proc = subprocess.run([sys.executable, "-m", "pytest", *args, "--durations=0"], cwd=ROOT, env=env,
                          capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    rows = parse_durations(proc.stdout)
    summary = _SUMMARY.findall(proc.stdout)
    return {"wall_s": wall, "user_s": after.ru_utime - before.ru_utime, "sys_s": after.ru_stime - before.ru_stime,
            "exit_code": proc.returncode, "summary": summary[-1] if summary else "",
            "cores": os.cpu_count() or 1, "load_avg_1min": os.getloadavg()[0],
            "phase_totals_s": {p: sum(r[0] for r in rows if r[1] == p) for p in ("setup", "call", "teardown")},
            "durations": [{"seconds": s, "phase": p, "test": t} for s, p, t in rows],
            "schedule": simulated_schedule(module_seconds([{"seconds": s, "phase": p, "test": t} for s, p, t in rows]),
                                           _workers(args)),
            "tail": proc.stdout[-3000:] if proc.returncode else ""}


def module_seconds(durations: list[dict]) -> dict[str, float]:
    """Seconds per test module (every phase of its tests summed), longest first."""
    total: dict[str, float] = {}
    for d in durations:
        module = d["test"].split("::", 1)[0]
        total[module] = total.get(module, 0.0) + d["seconds"]
    return {m: round(s, 2) for m, s in sorted(total.items(), key=lambda kv: -kv[1])}


def simulated_schedule(seconds: dict[str, float], workers: int) -> dict:
    """The schedule tests/conftest.py asks for, replayed on ``seconds`` (per module): units (a module, or a shared
    group) longest first, each to the worker that is free first. Its busiest worker's seconds are the run's
    critical path apart from start-up; the spread between the workers is the end's idle time."""
    sys.path.insert(0, str(ROOT))
    from tests.conftest import _unit
    units: dict[str, float] = {}
    for module, s in seconds.items():
        units[_unit(module)] = units.get(_unit(module), 0.0) + s
    load = [0.0] * max(1, workers)
    for s in sorted(units.values(), reverse=True):
        load[load.index(min(load))] += s
    longest = max(units, key=units.get) if units else ""
    return {"workers_s": sorted((round(x, 1) for x in load), reverse=True), "longest_unit": longest,
            "longest_unit_s": round(units.get(longest, 0.0), 1)}


def report(res: dict, top: int) -> str:
    cpu = res["user_s"] + res["sys_s"]
    target = BEFORE_WALL_S * TARGET_FRACTION
    lines = [f"suite: {res['summary'] or '(no summary)'}  exit {res['exit_code']}",
             (f"wall {res['wall_s']:.0f} s   cpu {cpu:.0f} s (user {res['user_s']:.0f} + sys {res['sys_s']:.0f})"
              f"   cpu/cores {cpu / res['cores']:.0f} s on {res['cores']} cores   load (1 min) {res['load_avg_1min']:.1f}"),
             (f"target: idle wall <= {TARGET_FRACTION} x {BEFORE_WALL_S:.0f} s = {target:.0f} s"
              f" (cpu/cores is its lower bound: {cpu / res['cores'] / BEFORE_WALL_S:.2f} x before)"),
             "per phase: " + ", ".join(f"{p} {s:.0f} s" for p, s in res["phase_totals_s"].items()),
             (f"schedule replayed on these module seconds: workers {res['schedule']['workers_s']} s (the busiest is"
              f" the critical path; wall minus it: start-up, collection, waiting), longest unit"
              f" {res['schedule']['longest_unit']} {res['schedule']['longest_unit_s']} s"),
             f"the {top} slowest phases:"]
    lines += [f"  {d['seconds']:7.2f}s {d['phase']:<8} {d['test']}" for d in res["durations"][:top]]
    if res["exit_code"]:
        lines += ["pytest failed; the end of its output:", res["tail"]]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--top", type=int, default=15, help="how many of the slowest phases to print")
    ap.add_argument("--json", type=Path, help="also write the whole table (every test's phases) here")
    ap.add_argument("--schedule", type=Path,
                    help="also write the seconds per test module here (tests/module_seconds.json: the order "
                         "tests/conftest.py hands the modules out)")
    ap.add_argument("pytest_args", nargs="*", help="after --: pytest's options and paths (default: make test's)")
    ns = ap.parse_args(argv)
    res = run(ns.pytest_args or [*PYTEST, "tests"])
    print(report(res, ns.top))
    if ns.json:
        from flexflock_base.atomic import write_json
        write_json(ns.json, res)
        print(f"table: {ns.json}")
    if ns.schedule and res["exit_code"] == 0:   # a failed or cut-short run would misstate the modules
        from flexflock_base.atomic import write_json
        write_json(ns.schedule, {"source": "benchmarks/suite_timing.py --schedule (wall seconds per module, "
                                           "all phases, one whole run)",
                                 "seconds": module_seconds(res["durations"])})
        print(f"module seconds: {ns.schedule}")
    return res["exit_code"]


if __name__ == "__main__":
    sys.exit(main())

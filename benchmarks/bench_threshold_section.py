"""Benchmark of the quick ledger's thresholds section (issue 22's budget): before-style against after-style.

Run: ``nice -n 19 python benchmarks/bench_threshold_section.py [--repeat 1]`` (about a minute of CPU).

Before-style is the quick thresholds profile as it was (Theorem 1 at N = 4, 5 and Theorem 2 at N = 4, 5); after-style
is today's (:data:`proofs_numeric.searches.section.THRESHOLD_PROFILES` "quick": Theorem 2's N = 5 is in the full
profile only). Both run in this process, one after the other, with the same compiled loops (built before timing),
so the ratio is measured in one run; each style runs ``--repeat`` times in alternating order and its cheapest run
counts (the first run in a process builds the integrators and maps, which favours whatever runs second). Printed per case: CPU seconds (``time.process_time``: the section runs in one
process), simulations, the bracket and its status; then the totals and the ratio after / before. The cases both
styles run must take the same decisions (same lambdas, hits, brackets, simulation counts): the benchmark checks
that and says so. Nothing here asserts a time.
"""
from __future__ import annotations

import argparse
import time
from dataclasses import replace

from proofs_numeric.core.profiles import PROFILES
from proofs_numeric.searches import section, switching_section
from proofs_numeric.searches.problems import StaticProblem
from proofs_numeric.searches.switching_problem import SwitchingProblem

#: the quick profile's Theorem 2 cases before the budget cut (same rules: N = 4 has its own, N = 5 the default)
BEFORE_SWITCHING = ((4, "quadratic"), (5, "quadratic"))


def _profiles():
    after = section.THRESHOLD_PROFILES["quick"]
    before = replace(after, switching=replace(after.switching, cases=BEFORE_SWITCHING))
    return before, after


def _run(tp, horizon) -> dict:
    """{(theorem, N): (entry, cpu seconds)} of every case of ``tp`` (the section's own entry functions)."""
    out = {}
    for n, f in tp.cases:
        c0 = time.process_time()
        out[("thm1", n)] = (section.threshold_entry(n, f, tp, horizon), time.process_time() - c0)
    for n, f in tp.switching.cases:
        c0 = time.process_time()
        out[("thm2", n)] = (switching_section.switching_entry(n, f, tp.switching, horizon), time.process_time() - c0)
    return out


def _decisions(e: dict) -> tuple:
    return (e["status"], e["lambda_c_lo"], e["lambda_c_hi"], e["simulations"],
            tuple((s["lam"], s["hit"], s["n_undecided"], s["simulations"]) for s in e["steps"]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2,
                    help="runs of each style, the order alternating (the smallest CPU time counts: the first run of "
                         "a process pays for building integrators and maps, which would favour the style run second)")
    a = ap.parse_args(argv)
    prof = PROFILES["quick"]
    horizon = prof.campaigns.horizon("static")
    before, after = _profiles()
    for n, f in before.cases:                      # build and compile every loop before timing
        _ = StaticProblem(n, f, horizon).batch.loop
    for n, f in before.switching.cases:
        _ = SwitchingProblem(n, f, horizon).batch.loop
    runs = {"before": [], "after": []}
    for r in range(a.repeat):
        for name, tp in (("before", before), ("after", after))[::1 if r % 2 == 0 else -1]:
            runs[name].append(_run(tp, horizon))
    best = {name: min(rs, key=lambda r: sum(c for _e, c in r.values())) for name, rs in runs.items()}
    same = all(_decisions(best["before"][k][0]) == _decisions(e) for k, (e, _c) in best["after"].items())
    print(f"{'case':10s} {'style':7s} {'cpu s':>8s} {'sims':>6s}  bracket")
    for name in ("before", "after"):
        for (thm, n), (e, c) in best[name].items():
            print(f"{thm} N={n:<4d} {name:7s} {c:8.2f} {e['simulations']:6d}  [{e['lambda_c_lo']:.5f}, "
                  f"{e['lambda_c_hi']:.5f}] {e['status']}")
    tot = {name: sum(c for _e, c in r.values()) for name, r in best.items()}
    sims = {name: sum(e["simulations"] for e, _c in r.values()) for name, r in best.items()}
    moved = sorted(set(best["before"]) - set(best["after"]))
    print(f"total before: {tot['before']:.2f} CPU s, {sims['before']} simulations; after: {tot['after']:.2f} CPU s, "
          f"{sims['after']} simulations")
    print(f"ratio after / before (CPU): {tot['after'] / tot['before']:.2f}; moved to the full profile: "
          f"{', '.join(f'{t} N = {n}' for t, n in moved) or 'none'}")
    print("the cases both styles run take the same decisions: " + ("yes" if same else "NO"))
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())

"""Replay the class-confirmed witnesses of a thresholds run far beyond the rule's long replay (evidence, no rule).

For every step of the chosen case whose witness was confirmed by a trapping class (``"confirmed_by": "class"``,
:mod:`proofs_numeric.searches.class_confirm`), the witness is replayed by the reference simulator at the rule's
tight tolerances (rtol / 100, atol / 100) on [0, factor T] and sampled at 13 geometrically spaced times: max|e|
and the distance (max over the class's edges of |mu - mu*|, under the witness's relabelling) to the class's member
at the witness's lambda. A run that stays on a certified attracting member keeps max|e| at its e* and the
distance small for ten times the horizon the rule judged it on.

    nice -n 19 .venv/bin/python benchmarks/class_witness_replays.py docs/results/theorem1_n5_class_end.json \\
        --field quadratic --factor 3000 --json out/replays_quadratic.json
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
from pathlib import Path

import numpy as np

from flexflock_ref import simulate
from proofs_numeric.core.rules import max_abs_e_series
from proofs_numeric.equilibria.critical import TrapProblem
from proofs_numeric.searches.class_seeded import ClassSeed
from proofs_numeric.searches.problems import StaticProblem
from proofs_numeric.searches.section import THRESHOLD_PROFILES
from proofs_numeric.searches.undecided import KnownClass, end_state


def _known(row: dict) -> KnownClass:
    modes = {(int(i), int(j)): m for name, m in (("upper", 1), ("lower", -1), ("rest", 0))
             for i, j in row["active_bounds"][name]}
    edges = tuple(sorted(modes))
    prob = TrapProblem(int(row["n"]), edges, tuple(modes[e] for e in edges), row["potential"])
    return KnownClass(ClassSeed(row["id"], prob, row["lambda"], tuple(map(tuple, row["critical_point_X"]))),
                      row["lambda_vanish"])


def replays(entry: dict, factor: float, samples: int = 13) -> list:
    n, fld = int(entry["n"]), entry["field"]
    problem = StaticProblem(n, fld, THRESHOLD_PROFILES["full"].horizon)
    T, d_nom = problem.T, problem.batch.base.d_nom
    rows = {c["id"]: c for c in entry["undecided_classes"]}
    index = {e: k for k, e in enumerate(itertools.combinations(range(n), 2))}
    out = []
    for step in entry["steps"]:
        w = step.get("witness") or {}
        if w.get("confirmed_by") != "class":
            continue
        kc, lam = _known(rows[w["class_id"]]), float(step["lam"])
        Xc, edges = kc.at(lam)[1], kc.seed.problem.edges
        perm = w["class_evidence"]["relabelling"]
        ks = [index[tuple(sorted((perm[i], perm[j])))] for i, j in edges]
        mu_c = np.array([math.hypot(*(Xc[i] - Xc[j])) for i, j in edges])
        sc = problem.batch.scenario(np.asarray(step["witness_u"], float), lam)
        times = np.geomspace(T, factor * T, samples)
        tr = simulate(sc.with_overrides(t_end=float(times[-1]), samples=50, rtol=sc.rtol / 100, atol=sc.atol / 100),
                      t_eval=times)
        m = max_abs_e_series(tr)
        rec = []
        for k in range(len(tr.t)):
            _X, mu, _f = end_state(np.r_[tr.x[k], tr.y[k], tr.theta[k], tr.d[k]], n, fld, lam, d_nom)
            rec.append({"t_over_T": float(tr.t[k] / T), "max_abs_e": float(m[k]),
                        "distance_to_member": float(np.max(np.abs(mu[ks] - mu_c)))})
        out.append({"lambda": lam, "class_id": kc.seed.id, "samples": rec})
        print(f"lambda = {lam:.6f}: max|e| {rec[-1]['max_abs_e']:.5f}, distance {rec[-1]['distance_to_member']:.5f} "
              f"at {factor:g} T", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", help="a flexflock thresholds --json file")
    ap.add_argument("--field", default="quadratic")
    ap.add_argument("--n", type=int, default=5)
    ap.add_argument("--factor", type=float, default=3000.0)
    ap.add_argument("--json", default=None)
    a = ap.parse_args()
    entry = next(e for e in json.loads(Path(a.run).read_text(encoding="utf-8"))["thresholds"]
                 if e.get("n") == a.n and e.get("field") == a.field)
    got = replays(entry, a.factor)
    if a.json:
        from flexflock_base.atomic import write_json
        write_json(a.json, got)


if __name__ == "__main__":
    main()

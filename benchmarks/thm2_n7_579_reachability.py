"""Is the 5/7/9 trapping class reachable from Theorem 2's sampled starts at N = 7? (evidence, no rule)

The rational barrier's form of Theorem 1's 5/7/9 class (5 edges with s at e^lambda, 7 at e^-lambda, 9 at rest; end
0.474465) is certified and attracting at 0.45-0.471, far above Theorem 2's N = 7 bracket [0.40418, 0.40525]. This
script checks, for Theorem 2 (rational barrier, switching radius graph r = 10) and, as the control, Theorem 1
(quadratic potential, complete graph), both with the quadratic field at one lambda:

1. ``starts``: the class-seeded starts of the thresholds' search (:func:`~proofs_numeric.searches.class_seeded.
   class_starts`, scale 0.9-1.2, jitter 0.01, the switching problem's box) against the member: max_ij |mu - mu*|
   (rigid-motion invariant, the class's labelling), the best-fit scale and the residual after it;
2. ``direct``: runs from the member itself (its gradient points mapped back to positions at the box centre,
   jitter 1e-3) with several headings and d(0) = d_nom + alpha (d_member - d_nom) (alpha = 0: the sampling's
   reading d(0) = d_nom; 1: the member's own s), on the thresholds' long tight replay (300 T, rtol / 100), judged
   by the trap rule and by :func:`~proofs_numeric.searches.class_confirm.confirm_by_class` (the switching
   problem's ``pair_states``);
3. ``screens``: uniform and class-shaped starts (scale 0.6-1.8, jitter 0.003-0.03) screened like the
   bisection's, their trapped or undecided starts replayed on 300 T (up to ``--replays``) and matched to the class.

    nice -n 19 .venv/bin/python benchmarks/thm2_n7_579_reachability.py --lam 0.468 --starts 1000 \\
        --json docs/results/thm2_n7_579_reachability.json
"""
from __future__ import annotations

import argparse
import itertools
import math
import subprocess
import sys
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np

from flexflock_base.atomic import write_json
from flexflock_ref.graph import gradient_points
from flexflock_ref.scenario import Scenario
from proofs_numeric.core.profiles import Horizon
from proofs_numeric.searches.class_confirm import complete_pair_states, confirm_by_class
from proofs_numeric.searches.class_seeded import ClassSeed, _invert, class_starts
from proofs_numeric.searches.problems import StaticProblem
from proofs_numeric.searches.switching_end_states import SwitchingEnds
from proofs_numeric.searches.switching_problem import SwitchingProblem
from proofs_numeric.searches.switching_section import SWITCHING_PROFILES
from proofs_numeric.searches.trapped_runs import confirm_trapped_path
from proofs_numeric.searches.undecided import KnownClass

N, D_NOM, R = 7, 2.0, 10.0
PAIRS = tuple(itertools.combinations(range(N), 2))
CLASS_ID = "trap-N7-quadratic-8106d910"          # Theorem 1's 5/7/9 class in the saved full run
ALPHAS = (0.0, 0.1, 0.25, 0.5, 1.0)


def classes(saved: Path):
    """(quadratic KnownClass, rational-barrier KnownClass): the saved class and its rational-barrier polish
    (the member's state, s at the bounds, Newton on the rational barrier's critical point; no simulation)."""
    import json
    run = json.loads(saved.read_text())
    e1 = next(e for e in run["thresholds"] if e["n"] == N and e["claim"] == "repair_thm1_feasible"
              and e["field"] == "quadratic")
    c = next(c for c in e1["undecided_classes"] if c["id"] == CLASS_ID)
    kq = KnownClass(ClassSeed.from_ledger(c), c["lambda_vanish"])
    X, lam = np.array(c["critical_point_X"], float), float(c["lambda"])
    modes = dict(zip(kq.seed.problem.edges, kq.seed.problem.modes))
    mu = np.array([math.hypot(*(X[i] - X[j])) for i, j in PAIRS])
    frac = np.array([modes[p] or math.log(mu[k] / D_NOM) / lam for k, p in enumerate(PAIRS)], float)
    d = D_NOM + 2 * np.arctanh(np.clip(frac, -1 + 1e-9, 1 - 1e-9))
    z = np.r_[-X[:, 0] / 2, -X[:, 1] / 2, np.zeros(N), d, np.ones(len(PAIRS))]     # X = -2 p (quadratic field)
    ends = SwitchingEnds(N, "rational_barrier", R, R * (1 - 1e-3))
    kr = next(k for k in ends.discover(z[:, None], N, "quadratic", lam, D_NOM, [], sigma_min=1 / 18000)
              if k.seed.problem.modes.count(1) == 5 and k.seed.problem.modes.count(-1) == 7)
    return kq, kr


def shape(Xa: np.ndarray, Xb: np.ndarray) -> dict:
    I, J = np.array(PAIRS).T
    ma, mb = np.hypot(*(Xa[I] - Xa[J]).T), np.hypot(*(Xb[I] - Xb[J]).T)
    c = float(ma @ mb / (mb @ mb))
    return {"max_dmu": float(np.max(np.abs(ma - mb))), "scale": c, "residual": float(np.max(np.abs(ma - c * mb)))}


def member_d(kc, X: np.ndarray, lam: float) -> np.ndarray:
    modes = dict(zip(kc.seed.problem.edges, kc.seed.problem.modes))
    fr = [modes[p] or math.log(math.hypot(*(X[p[0]] - X[p[1]])) / D_NOM) / lam for p in PAIRS]
    return D_NOM + 2 * np.arctanh(np.clip(fr, -1 + 1e-6, 1 - 1e-6))


class Case:
    """One problem with its class: unit-cube layout, the long replay and the class verdict."""

    def __init__(self, name, prob, kc, by_class, lam):
        self.name, self.prob, self.kc, self.bc, self.lam = name, prob, kc, by_class, lam
        self.long = replace(prob, rule=replace(prob.rule, replay_factor=300.0))
        self.switching = isinstance(prob, SwitchingProblem)
        self.ps = prob.end_states.pair_states if self.switching else complete_pair_states
        self.X = kc.at(lam)[1]

    def unit(self, p: np.ndarray, theta: np.ndarray) -> np.ndarray:
        (xlo, xhi), (ylo, yhi) = self.prob.batch.space.variants[0].box
        tlo, thi = self.prob.batch.space.theta_range
        return np.r_[(p[:, 0] - xlo) / (xhi - xlo), (p[:, 1] - ylo) / (yhi - ylo), (theta - tlo) / (thi - tlo)]

    def verdict(self, a, path) -> str:
        v = confirm_by_class(path, N, "quadratic", self.lam, D_NOM, [self.kc], self.bc,
                             conv_tol=self.prob.rule.conv_tol, pair_states=self.ps)
        return "on 5/7/9" if v.confirmed else a.status

    def direct(self, rng, n_heads: int) -> dict:
        Xc = self.X - self.X.mean(axis=0)
        p = _invert("quadratic", Xc, np.zeros((N, 2))) + 1e-3 * rng.standard_normal((N, 2))
        cen = p - p.mean(axis=0)
        heads = [np.arctan2(cen[:, 1], cen[:, 0]), np.zeros(N)] + [rng.uniform(-np.pi, np.pi, N)
                                                                  for _ in range(n_heads - 2)]
        d_mem = member_d(self.kc, self.X, self.lam)
        state_of = self.prob._state_of() if self.switching else None
        out = {}
        for alpha in ALPHAS:
            row = []
            for th in heads:
                sc = self.prob.batch.scenario(self.unit(p, th), self.lam)
                d = sc.to_dict()
                d["initial"]["d"] = [float(v) for v in D_NOM + alpha * (d_mem - D_NOM)]
                a, path = confirm_trapped_path(Scenario.from_dict(d, f"member, alpha {alpha}"), self.prob.T,
                                               self.long.rule, 5, state_of=state_of)
                row.append(self.verdict(a, path))
            out[str(alpha)] = row
        return out

    def screen(self, U: np.ndarray, n_replays: int) -> dict:
        st_all, cand = Counter(), []
        for b in range(0, len(U), 200):
            _sc, st, _Z, _ends = self.prob.evaluate_ends(self.lam, U[b:b + 200])
            st_all.update(st)
            cand += [b + k for k, s in enumerate(st) if s in ("trapped", "undecided")]
        rep = Counter(self.verdict(*self.long.replay_path(self.lam, U[k], 5)) for k in cand[:n_replays])
        return {"starts": len(U), "screen": dict(st_all), "replayed": min(len(cand), n_replays), "replays": dict(rep)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lam", type=float, default=0.468)
    ap.add_argument("--starts", type=int, default=1000, help="uniform and class-shaped starts per problem")
    ap.add_argument("--replays", type=int, default=60)
    ap.add_argument("--heads", type=int, default=4)
    ap.add_argument("--seed", type=int, default=20261220)
    ap.add_argument("--saved", type=Path, default=Path("docs/results/thresholds_full.json"))
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    t0 = time.process_time()
    rng = np.random.default_rng(a.seed)
    kq, kr = classes(a.saved)
    rule2 = SWITCHING_PROFILES["full"].rule
    hz = Horizon(60.0, 121)
    cases = [Case("theorem2", SwitchingProblem(N, "quadratic", hz), kr, rule2.by_class, a.lam),
             Case("theorem1", StaticProblem(N, "quadratic", hz), kq, rule2.by_class, a.lam)]
    out = {"lam": a.lam, "seed": a.seed, "argv": sys.argv[1:], "classes": {"quadratic": kq.seed.id,
           "rational_barrier": kr.seed.id, "end_quadratic": kq.end, "end_rational": kr.end},
           "members_differ": shape(cases[0].X, cases[1].X)["max_dmu"]}
    try:
        out["commit"] = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                       check=False).stdout.strip()
    except OSError:
        out["commit"] = None
    c2 = cases[0]
    sp, var, bc = c2.prob.batch.space, c2.prob.batch.space.variants[0], rule2.by_class
    U = class_starts(c2.X, var.field, var.box, sp.theta_range, rng, rng.uniform(*bc.seeded_scale, size=128),
                     np.full(128, bc.seeded_jitter))
    dist = [shape(gradient_points("quadratic", np.array(s.x), np.array(s.y)), c2.X)
            for s in (c2.prob.batch.scenario(u, a.lam) for u in U)]
    out["seeded_starts"] = {k: [min(d[k] for d in dist), float(np.median([d[k] for d in dist])),
                                max(d[k] for d in dist)] for k in dist[0]}
    print("seeded starts vs member (min, median, max):", out["seeded_starts"], flush=True)
    for c in cases:
        res = {"direct": c.direct(rng, a.heads)}
        print(c.name, "direct (alpha: verdicts per heading):", res["direct"], flush=True)
        box, th = c.prob.batch.space.variants[0].box, c.prob.batch.space.theta_range
        shaped = class_starts(c.X, "quadratic", box, th, rng, rng.uniform(0.6, 1.8, a.starts),
                              np.exp(rng.uniform(math.log(0.003), math.log(0.03), a.starts)))
        for name, S in (("shaped", shaped), ("uniform", rng.uniform(size=(a.starts, 3 * N)))):
            res[name] = c.screen(S, a.replays)
            print(c.name, name, res[name], flush=True)
        out[c.name] = res
    out["cpu_s"] = round(time.process_time() - t0, 1)
    if a.json:
        write_json(a.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""Scenario families at scale: the deterministic, seeded jittered triangular lattice.

One generator for the benchmarks (``benchmarks/bench_simulate.py``, quadratic potential) and for the
Theorem-2 claims at scale (:func:`theorem2_lattice`: the paper's log barrier, with Theorem 2's hypotheses
checked on the generated state). Scenario families belong to the simulator layer; the claims ledger only
chooses N, the seed and the horizon.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from flexflock_base.errors import InvalidArgument

from .graph import gradient_points, is_connected, pairs_within
from .scenario import Scenario

__all__ = ["LATTICE", "THEOREM2_LATTICE", "LatticeFamily", "lattice_scenario", "theorem2_facts", "theorem2_lattice"]


@dataclass(frozen=True)
class LatticeFamily:
    """The lattice family's fixed settings (quadratic field X = -2 (x, y), so mu = 2 x physical distance).

    Attributes
    ----------
    spacing : float
        Physical lattice spacing: nearest neighbours at mu = 2 spacing (= d_nom for spacing 1).
    jitter : float
        Standard deviation of the Gaussian jitter of each position, as a fraction of ``spacing``.
    r : float
        Sensing radius: 3.8 lies between the second shell (mu = 3.46) and the third (mu = 4): 12
        neighbours inside, no pair near r at t0.
    lam : float
        lambda = 0.5 <= ln(r / d_nom) = 0.642 (Theorem 2's hypothesis).
    d_nom : float
    rtol, atol : float
        Integration tolerances of the family's runs (the claims re-check violations 100x tighter).
    join_margin : float
        Pairs join at mu <= r (1 - join_margin) (the log barrier is infinite at mu = r).
    r_gap : float
        Theorem 2's hypothesis "initial edges strictly inside r", made concrete: at t0 no pair has mu within
        ``r_gap`` x r of r, so the simulator's initial graph (mu < r (1 - join_margin)) is the paper's
        radius graph (mu < r) and no edge starts at the barrier.
    """

    spacing: float = 1.0
    jitter: float = 0.02
    r: float = 3.8
    lam: float = 0.5
    d_nom: float = 2.0
    rtol: float = 1e-6
    atol: float = 1e-8
    join_margin: float = 1e-3
    r_gap: float = 0.02


LATTICE = LatticeFamily()
#: Theorem 2 at scale: half the jitter and r = 3.73, midway between the second shell (mu = 3.46) and the third
#: (mu = 4), so that no pair of a 1000-agent lattice starts within 2 % of r (about 7 jitter deviations away)
THEOREM2_LATTICE = LatticeFamily(jitter=0.01, r=3.73)


def lattice_scenario(n: int, seed: int = 0, potential: str = "quadratic", spacing: float = LATTICE.spacing,
                     r: float = LATTICE.r, lam: float = LATTICE.lam, t_end: float = 10.0,
                     samples: int | None = None, family: LatticeFamily = LATTICE) -> Scenario:
    """Jittered triangular lattice of ``n`` agents (seeded: the same arguments give the same scenario).

    Rows of ceil(sqrt(n)) points, odd rows shifted by half a spacing, cut to ``n`` points, each moved by
    N(0, (jitter spacing)^2) per coordinate; headings U(-pi, pi); d(t0) = d_nom; radius graph.
    ``spacing = 2.6, r = 10, lam = 1`` is a harsher setup (a violent contraction, a switch every few ms).
    """
    if int(n) < 2:
        raise InvalidArgument(f"the lattice needs at least 2 agents, got n = {n}")
    rng = np.random.default_rng(seed)
    side = math.ceil(math.sqrt(n))
    pts = [(spacing * (i + 0.5 * (j % 2)), spacing * math.sqrt(3) / 2 * j) for j in range(side)
           for i in range(side)][:n]
    P = np.array(pts) + rng.normal(0, family.jitter * spacing, (n, 2))
    return Scenario.from_dict({
        "scenario": {"name": f"lattice_{n}" + (f"_seed{seed}" if seed else ""),
                     "description": f"jittered triangular lattice, N = {n}, seed {seed} (flexflock_ref.families)"},
        "model": {"field": "quadratic", "policy": "asp", "potential": potential, "d_nom": family.d_nom,
                  "lambda": lam, "r": r},
        "graph": {"kind": "radius"},
        "initial": {"x": P[:, 0].tolist(), "y": P[:, 1].tolist(), "theta": rng.uniform(-np.pi, np.pi, n).tolist()},
        "run": {"t_end": t_end, "samples": samples or max(2, round(t_end) + 1), "rtol": family.rtol,
                "atol": family.atol, "join_margin": family.join_margin, "on_range_reached": "continue"}})


def theorem2_facts(sc: Scenario, family: LatticeFamily = THEOREM2_LATTICE) -> dict:
    """Theorem 2's hypotheses evaluated on ``sc`` at t0 (computed, for the claim's domain)."""
    X = gradient_points(sc.model, np.array(sc.x), np.array(sc.y))
    edges = pairs_within(X, sc.r)
    mu = np.linalg.norm(X[edges[:, 1]] - X[edges[:, 0]], axis=1) if len(edges) else np.zeros(0)
    near = pairs_within(X, sc.r * (1 + family.r_gap))
    return {"initial_graph_connected": bool(is_connected(sc.n, edges)), "initial_edges": len(edges),
            "max_initial_mu_over_r": float(mu.max() / sc.r) if mu.size else 0.0,
            "pairs_near_r": int(len(near) - int(np.sum(mu < sc.r * (1 - family.r_gap)))),
            "lambda_le_ln_r_over_dnom": bool(0 < sc.lam <= math.log(sc.r / sc.d_nom)),
            "potential": sc.potential}


def theorem2_lattice(n: int, seed: int, t_end: float, samples: int | None = None,
                     family: LatticeFamily = THEOREM2_LATTICE, potential: str = "log_barrier") -> Scenario:
    """The lattice with the paper's log barrier, refused unless Theorem 2's hypotheses hold at t0.

    ``potential``: the paper's log barrier; another one (planted tests) keeps the geometry and the checks of
    the initial graph and lambda, but is outside Theorem 2's hypotheses (the results' params say which).

    Raises
    ------
    InvalidArgument
        The initial radius graph is disconnected, some pair lies within ``r_gap`` x r of r, or lambda is
        outside (0, ln(r / d_nom)].
    """
    sc = lattice_scenario(n, seed, potential, family.spacing, family.r, family.lam, t_end, samples, family)
    f = theorem2_facts(sc, family)
    if not (f["initial_graph_connected"] and f["pairs_near_r"] == 0 and f["lambda_le_ln_r_over_dnom"]):
        raise InvalidArgument(f"lattice N = {n}, seed {seed} violates Theorem 2's hypotheses at t0: {f}")
    return sc

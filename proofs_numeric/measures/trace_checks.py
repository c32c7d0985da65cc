"""Verdicts from simulated trajectories: Theorems 1-2, Lemma 1 and the simulation section's statements.

Domains (all seeded from the run seed):
  Theorem 1: complete graph, ASP, quadratic potential, lambda = 1 (the paper's value), N in {4, 5}, both fields;
    x, y ~ U(-2, 2) (cubic field: y ~ U(0.3, 2.5), one side of y = 0), theta ~ U(-pi, pi), d(t0) = d_nom.
  Theorem 2: radius graph r = 10, log barrier, ASP, lambda in {1, ln 5}, N = 5, both fields; positions drawn
    until the initial graph is connected (quadratic field: x, y ~ U(-4, 4); cubic: x ~ U(-2.5, 2.5), y ~ U(0.3, 2.5)).
A violation is re-simulated at ``REPLAY.tight_factor`` x smaller rtol and atol before it is reported;
convergence failures must also pass the drift rule (:mod:`proofs_numeric.core.rules`) on [T, 3T] of a 3x longer
run, otherwise they are reported as slow (INCONCLUSIVE). Witnesses go through the one writer
(:mod:`proofs_numeric.core.witnesses`).
"""
from __future__ import annotations

import math

import numpy as np

from flexflock_base.errors import InputError
from proofs_numeric.core.rules import CONVERGENCE, DRIFT, REPLAY, SETTLING
from proofs_numeric.core.rules import settling_time as settle_within
from proofs_numeric.core.verdict import Evidence, Kind, Verdict
from proofs_numeric.core.witnesses import write_scenario_witness
from proofs_numeric.measures.invariants import TRACE_TOL, check_trace, convergence

TIGHTEN = REPLAY.tight_factor
HORIZON = REPLAY.confirm_factor


def _scenario(base, **kw):
    return base.with_overrides(**kw)


def _connected(sc):
    """(initial radius graph connected, smallest mu_ij) -- the simulator's own graph helpers."""
    from flexflock_ref.graph import gradient_points, initial_edges, is_connected, min_pair_distance
    X = gradient_points(sc.field, np.array(sc.x), np.array(sc.y))
    return is_connected(sc.n, np.array(initial_edges(sc, X))), min_pair_distance(X)


def draw_initial(rng, n: int, box) -> tuple[list, list, list]:
    """A random initial state of ``n`` agents: x, y uniform in ``box`` = ((x_lo, x_hi), (y_lo, y_hi)), theta
    uniform in [-pi, pi), each rounded to 3 decimals.
    Returns the lists x, y, theta, each of length n."""
    (xl, xh), (yl, yh) = box
    return (np.round(rng.uniform(xl, xh, n), 3).tolist(), np.round(rng.uniform(yl, yh, n), 3).tolist(),
            np.round(rng.uniform(-math.pi, math.pi, n), 3).tolist())


def _run(sc, **kw):
    from flexflock_ref import simulate
    return simulate(sc, progress=False, **kw)


def _longer(sc, factor: float = HORIZON):
    return sc.with_overrides(t_end=factor * sc.t_end, samples=round(factor * (sc.samples - 1)) + 1)


def confirm(sc, name, tol_scale=TIGHTEN):
    """Re-simulate at tighter tolerances; "converged" on a 3x horizon, judged by the drift rule on [T, 3T].

    Returns (still violated, result, trajectory, the scenario that was simulated).
    """
    T = sc.t_end
    if name == "converged":
        sc = _longer(sc)
    tr = _run(sc, rtol=sc.rtol / tol_scale, atol=sc.atol / tol_scale)
    # convergence: the drift rule on [T, 3T] (the same window the campaigns confirm on)
    res = convergence(tr, t0=T) if name == "converged" else check_trace(tr, sc)[name]
    still = (not res.holds) and (name != "converged" or res.where.get("kind") == "drift")
    return still, res, tr, sc


def _thm1_domain(ctx, rng):
    from flexflock_ref import load_scenario
    k = ctx.budget("thm1_sims")
    for field_name in ("quadratic", "cubic"):
        base = load_scenario(f"paper_static_asp_{field_name}")
        for n in (4, 5):
            box = ((-2, 2), (-2, 2)) if field_name == "quadratic" else ((-2, 2), (0.3, 2.5))
            for _ in range(k):
                x, y, th = draw_initial(rng, n, box)
                sc = _scenario(base, name=f"thm1_{field_name}_n{n}", x=x, y=y, theta=th, d=2.0, graph="complete",
                               t_end=150.0, samples=301)
                yield {"field": field_name, "n": n, "graph": "complete", "lambda": 1.0, "potential": "quadratic"}, sc


def _thm2_domain(ctx, rng):
    from flexflock_ref import load_scenario
    base = load_scenario("paper_switching_asp_cubic")
    k = ctx.budget("thm2_sims")
    for field_name in ("quadratic", "cubic"):
        box = ((-4, 4), (-4, 4)) if field_name == "quadratic" else ((-2.5, 2.5), (0.3, 2.5))
        for lam in (1.0, round(math.log(5.0), 6)):
            got = 0
            while got < k:
                x, y, th = draw_initial(rng, 5, box)
                try:
                    sc = _scenario(base, name=f"thm2_{field_name}", field=field_name, x=x, y=y, theta=th, lam=lam,
                                   t_end=60.0, samples=301)
                except InputError:  # coinciding gradients at t0: not a legal start
                    continue
                conn, dmin = _connected(sc)
                if not conn or dmin < 0.05:
                    continue
                got += 1
                yield {"field": field_name, "n": 5, "graph": "radius r=10", "lambda": lam, "potential": "log_barrier"}, sc


_THM1_MAP = {"V_nonincreasing_between": "thm1_V_nonincreasing", "mu_in_range": None, "converged": "thm1_convergence",
             "positions_settled": "thm1_z_bounded", "d_settled": "thm1_full_state_bounded", "s_in_bounds": "sij_range"}
_THM2_MAP = {"V_nonincreasing_between": "thm2_V_nonincreasing_between", "V_nonincreasing_across":
             "thm2_V_nonincreasing_across", "mu_in_range": "thm2_connectivity", "no_edge_lost": "thm2_edges_never_removed",
             "converged": "thm2_convergence", "s_in_bounds": "sij_range"}


def _evaluate(ctx, domain, mapping, label):
    """Simulate every scenario of ``domain``; fold results per (claim, params)."""
    groups: dict = {}
    for params, sc in domain:
        tr = _run(sc)
        res = check_trace(tr, sc)
        extra = {}
        if sc.graph == "radius":
            joins = [ev.time for ev in tr.events if ev.kind == "join"]
            extra["thm2_finite_switches"] = (len(joins), max(joins) if joins else 0.0, sc.t_end)
            extra["lemma1_collision"] = float(np.nanmin(tr.min_mu)) if np.isfinite(tr.min_mu).any() else math.inf
        for name, r in res.items():
            cids = mapping.get(name)
            for cid in ((cids,) if isinstance(cids, str) else (cids or ())):
                key = (cid, tuple(sorted(params.items())))
                groups.setdefault(key, []).append((sc, tr, r))
        for cid, val in extra.items():
            key = (cid, tuple(sorted(params.items())))
            groups.setdefault(key, []).append((sc, tr, val))
    out = []
    for (cid, ptuple), items in groups.items():
        params = dict(ptuple) | {"scope": label}
        out.append(_fold(ctx, cid, params, items))
    return out


def _fold(ctx, cid, params, items):
    n = len(items)
    sc0 = items[0][0]
    tol = {"rtol": sc0.rtol, "atol": sc0.atol, "v_increase_rtol": TRACE_TOL.v_increase_rtol,
           "conv_tol": CONVERGENCE.conv_tol, "drift_fraction": DRIFT.fraction, "drift_agree": DRIFT.agree,
           "decay_tol": DRIFT.decay_tol, "tight_factor": TIGHTEN, "confirm_factor": HORIZON,
           "growth_rate_tol": TRACE_TOL.growth_rate_tol}
    dom = f"{n} simulations, t_end = {sc0.t_end}, seeded initial states (see proofs_numeric.measures.trace_checks)"
    if cid == "thm2_finite_switches":
        late = [(sc, tr, v) for sc, tr, v in items if v[0] and v[1] > 0.5 * v[2]]
        total = sum(v[0] for _, _, v in items)
        if late:
            return Verdict(cid, params, Kind.INCONCLUSIVE, Evidence("simulation (CVODES)", f"a switch after half the "
                           f"horizon in {len(late)} of {n} runs", samples=n, domain=dom, tolerances=tol,
                           reason="a finite horizon cannot show that switching has stopped"), "traces")
        return Verdict(cid, params, Kind.SUPPORTED, Evidence("simulation (CVODES)", f"{total} joins in {n} runs, none "
                       "after half the horizon, no edge left", samples=n, domain=dom, tolerances=tol), "traces")
    if cid == "lemma1_collision":
        worst = min(v for _, _, v in items)
        kind = Kind.SUPPORTED if worst > 0 else Kind.FALSIFIED
        return Verdict(cid, params, kind, Evidence("simulation (CVODES)", f"smallest mu over active edges, times and all "
                       f"{n} runs: {worst:.4g} "
                       f"(non-edges have mu >= r by definition of the radius graph)", samples=n, domain=dom,
                       tolerances=tol), "traces")
    bad = [(sc, tr, r) for sc, tr, r in items if not r.holds]
    margins = [r.margin for _, _, r in items]
    if not bad:
        # the run that carries the smallest margin is the one shown (not an arbitrary example)
        tightest = min(items, key=lambda it: it[2].margin)[2]
        return Verdict(cid, params, Kind.SUPPORTED, Evidence("simulation (CVODES) + trace invariant",
                       f"holds in {n}/{n} runs; smallest margin {min(margins):.3g}, in the run with "
                       f"{tightest.detail[:120]}", samples=n, domain=dom, tolerances=tol), "traces")
    sc, _tr, r = min(bad, key=lambda b: b[2].margin)
    name = r.name
    if name in ("bounded_growth", "positions_settled", "d_settled"):  # finite horizon: growth, never unboundedness
        return Verdict(cid, params, Kind.INCONCLUSIVE, Evidence("simulation (CVODES)", f"{len(bad)}/{n} runs still "
                       f"growing at t_end; worst: {r.detail[:150]}", samples=n, domain=dom, tolerances=tol,
                       reason="growth over a finite horizon does not decide boundedness"), "traces")
    if name == "converged":
        # every unconverged run is a candidate; the drift rule on [T, 3T] (tight) decides, worst first
        for sc_c, _t, _r in sorted(bad, key=lambda b: b[2].margin):
            still, r2, _, longer = confirm(sc_c, "converged")
            if still:
                break
        else:
            return Verdict(cid, params, Kind.INCONCLUSIVE, Evidence("simulation (CVODES)", f"{len(bad)}/{n} runs not "
                           f"converged at t_end; worst: {r.detail[:140]}", samples=n, domain=dom, tolerances=tol,
                           reason="slow: no candidate passed the drift rule on a 3x horizon at tighter tolerances, "
                           "so none is a counterexample"), "traces")
        rec = {"check": "final max|e| >= conv_tol with d drifting at a steady rate", "invariant": "converged",
               "result": r2.detail, "robustness": r2.margin, "params": params}
        w = write_scenario_witness(ctx.out_dir, cid, longer, rec) | rec
        return Verdict(cid, params, Kind.FALSIFIED, Evidence("simulation (CVODES), confirmed at 100x tighter tolerances "
                       "on a 3x horizon", f"{len(bad)}/{n} runs do not converge; {r2.detail[:150]}", samples=n, domain=dom,
                       tolerances=tol, witness=w), "traces")
    still, r2, _, _ = confirm(sc, name)
    if not still:
        return Verdict(cid, params, Kind.INCONCLUSIVE, Evidence("simulation (CVODES)", r.detail[:160], samples=n,
                       domain=dom, tolerances=tol, reason="violation vanished at tighter tolerances"), "traces")
    rec = {"check": name, "invariant": name, "result": r2.detail, "robustness": r2.margin, "where": r2.where,
           "params": params}
    w = write_scenario_witness(ctx.out_dir, cid, sc, rec) | rec
    return Verdict(cid, params, Kind.FALSIFIED, Evidence("simulation (CVODES), confirmed at 100x tighter tolerances",
                   f"{len(bad)}/{n} runs violate it; {r2.detail[:160]}", samples=n, domain=dom, tolerances=tol,
                   witness=w), "traces")


def trace_verdicts(ctx) -> list:
    rng = np.random.default_rng(ctx.seed + 101)
    return (_evaluate(ctx, _thm1_domain(ctx, rng), _THM1_MAP, "random initial states")
            + _evaluate(ctx, _thm2_domain(ctx, rng), _THM2_MAP, "random connected initial radius graphs"))


# ---- the simulation section (Sec. V) --------------------------------------------------------------------

SETTLE_FRACTION = SETTLING.band_excursion  # the curve stays within 2% of its total excursion of its final value
PAPER_E_F, PAPER_E_S = 0.57, 0.33


def settling_time(t, c, fraction: float = SETTLE_FRACTION) -> float:
    """First time after which |c - c(t_end)| stays <= fraction * max|c - c(t_end)|."""
    c = np.asarray(c, dtype=float)
    return settle_within(t, c, fraction * float(np.abs(c - c[-1]).max()))


def _pair(rng, k):
    from flexflock_ref import load_scenario
    flex, std = load_scenario("paper_static_asp_cubic"), load_scenario("paper_static_fixed_cubic")
    yield "built-in", flex, std
    for i in range(k):
        x, y, th = draw_initial(rng, 5, ((-2, 2), (0.3, 2.5)))
        yield f"random {i}", flex.with_overrides(x=x, y=y, theta=th), std.with_overrides(x=x, y=y, theta=th)


def simulation_section_verdicts(ctx) -> list:
    rng = np.random.default_rng(ctx.seed + 202)
    k = ctx.budget("section_sims")
    rows, slower = [], []
    for label, flex, std in _pair(rng, k):
        tf, ts = _run(flex), _run(std)
        row = {"ic": label, "E_f": float(tf.E[-1]), "E_s": float(ts.E[-1]), "E_asp": float(tf.E_asp[-1]),
               "T_asp": settling_time(tf.t, tf.E_asp), "T_f": settling_time(tf.t, tf.E), "T_s": settling_time(ts.t, ts.E)}
        rows.append(row)
        if row["T_asp"] >= row["T_s"]:
            slower.append((row, flex, std))
    n = len(rows)
    ef = [r["E_f"] for r in rows]
    es = [r["E_s"] for r in rows]
    params = {"field": "cubic", "n": 5, "graph": "complete", "lambda": 1.0, "d0_flexible": 0.0}
    dom = f"the built-in initial state and {n - 1} seeded draws x ~ U(-2,2), y ~ U(0.3,2.5)"
    out = [Verdict("sim_E_values", params, Kind.INCONCLUSIVE, Evidence(
        "simulation (CVODES)", f"ours: E_f = {rows[0]['E_f']:.3f}, E_s = {rows[0]['E_s']:.3f} (paper 0.57, 0.33); over "
        f"{n} initial states E_f in [{min(ef):.3f}, {max(ef):.3f}], E_s in [{min(es):.3f}, {max(es):.3f}]",
        samples=n, domain=dom, reason="the paper does not print its initial positions; the final E depends on them",
        details={"rows": rows, "paper_E_f_in_range": min(ef) <= PAPER_E_F <= max(ef),
                 "paper_E_s_in_range": min(es) <= PAPER_E_S <= max(es),
                 "E_f_gt_E_s_fraction": sum(a > b for a, b in zip(ef, es)) / n}), "simulation_section")]
    eps = {"paper_eps_f": math.sqrt(PAPER_E_F) / 2.0, "paper_eps_s": math.sqrt(PAPER_E_S) / 2.0,
           "ours_eps_f": math.sqrt(rows[0]["E_f"]) / 2.0, "ours_eps_s": math.sqrt(rows[0]["E_s"]) / 2.0}
    out.append(Verdict("sim_E_small", params, Kind.INCONCLUSIVE, Evidence(
        "arithmetic on E = eps^2 d_nom^2", f"eps = sqrt(E)/d_nom: paper's own numbers give eps_f = {eps['paper_eps_f']:.3f}, "
        f"eps_s = {eps['paper_eps_s']:.3f}; ours {eps['ours_eps_f']:.3f}, {eps['ours_eps_s']:.3f}",
        reason="'eps << 1' is not quantified; the implied eps is about 0.3-0.4", details=eps), "simulation_section"))
    if not slower:
        out.append(Verdict("sim_faster_convergence", params, Kind.SUPPORTED, Evidence(
            "simulation (CVODES), 2% settling times", f"T_settle(E_asp, flexible) < T_settle(E_s, standard) in {n}/{n} "
            "initial states", samples=n, domain=dom, details={"rows": rows, "settle_fraction": SETTLE_FRACTION}),
            "simulation_section"))
    else:
        row, flex, std = max(slower, key=lambda s: s[0]["T_asp"] - s[0]["T_s"])
        tf = _run(flex, rtol=flex.rtol / TIGHTEN, atol=flex.atol / TIGHTEN)
        ts = _run(std, rtol=std.rtol / TIGHTEN, atol=std.atol / TIGHTEN)
        t_asp, t_s = settling_time(tf.t, tf.E_asp), settling_time(ts.t, ts.E)
        if t_asp >= t_s:
            rec = {"check": "T_settle(E_asp) < T_settle(E_s)", "T_asp": t_asp, "T_s": t_s, "robustness": t_s - t_asp}
            w = write_scenario_witness(ctx.out_dir, "sim_faster_convergence_flexible", flex, rec)
            w["standard_scenario_path"] = write_scenario_witness(ctx.out_dir, "sim_faster_convergence_standard", std,
                                                         rec)["scenario_path"]
            w |= rec
            out.append(Verdict("sim_faster_convergence", params, Kind.FALSIFIED, Evidence(
                "simulation (CVODES), 2% settling times, re-run at 100x tighter tolerances",
                f"flexible slower in {len(slower)}/{n} initial states; worst T_asp = {t_asp:.1f} vs T_s = {t_s:.1f}",
                samples=n, domain=dom, witness=w, details={"rows": rows}), "simulation_section"))
        else:
            out.append(Verdict("sim_faster_convergence", params, Kind.INCONCLUSIVE, Evidence(
                "simulation", "ordering changed at tighter tolerances", samples=n, domain=dom,
                reason="settling-time ordering not robust to tolerances", details={"rows": rows}), "simulation_section"))
    out += _switching_run(ctx)
    return out


def _switching_run(ctx) -> list:
    from flexflock_ref import load_scenario
    from proofs_numeric.core.figure_runs import FIGURE_SCENARIOS, sample_times
    sc = load_scenario(FIGURE_SCENARIOS["fig2_switching"])
    # sampled as the Fig. 2 artifact is: its min / max mu_ij are the numbers the figure shows (one run, one number)
    tr = _run(sc, t_eval=sample_times(sc))
    res = check_trace(tr, sc)
    params = {"field": "cubic", "n": 5, "graph": "radius r=10", "lambda": sc.lam, "potential": "log_barrier",
              "initial": "built-in (paper's positions not printed)"}
    out = []
    safe = res["mu_in_range"].holds and res["no_edge_lost"].holds
    if safe:
        out.append(Verdict("sim_switching_safe", params, Kind.SUPPORTED, Evidence(
            "simulation (CVODES)", f"{res['mu_in_range'].detail}; {res['no_edge_lost'].detail}", samples=1,
            domain="built-in paper_switching_asp_cubic, sampled as the Fig. 2 artifact",
            details=dict(res["mu_in_range"].where)), "simulation_section"))
    else:
        bad = "mu_in_range" if not res["mu_in_range"].holds else "no_edge_lost"
        still, r2, _, _ = confirm(sc, bad)
        kind = Kind.FALSIFIED if still else Kind.INCONCLUSIVE
        out.append(Verdict("sim_switching_safe", params, kind, Evidence(
            "simulation (CVODES)", r2.detail, samples=1, domain="built-in paper_switching_asp_cubic",
            witness=(write_scenario_witness(ctx.out_dir, "sim_switching_safe", sc, {"check": bad, "invariant": bad}) | {"check": bad}) if still else {},
            reason="" if still else "vanished at tighter tolerances"), "simulation_section"))
    conv = res["converged"]
    final_complete = bool(tr.active[-1].all() and tr.active.shape[1] == sc.n * (sc.n - 1) // 2)
    if conv.holds and final_complete:
        out.append(Verdict("sim_switching_converges", params, Kind.SUPPORTED, Evidence(
            "simulation (CVODES)", f"final graph complete; {conv.detail}", samples=1), "simulation_section"))
    elif not conv.holds:
        still, r2, tr2, longer = confirm(sc, "converged")
        if still:
            rec = {"check": "final max|e| >= conv_tol with d drifting at a steady rate", "invariant": "converged",
                   "result": r2.detail, "final_graph_complete": bool(tr2.active[-1].all()),
                   # of the confirming run (3x horizon, tighter tolerances): not the numbers of sim_switching_safe
                   "confirming_run_min_mu": float(np.nanmin(tr2.min_mu)),
                   "confirming_run_max_mu": float(np.nanmax(tr2.max_mu))}
            w = write_scenario_witness(ctx.out_dir, "sim_switching_converges", longer, rec) | rec
            out.append(Verdict("sim_switching_converges", params, Kind.FALSIFIED, Evidence(
                "simulation (CVODES), 3x horizon at 100x tighter tolerances",
                f"final graph complete: {final_complete}; {r2.detail[:170]}", samples=1, witness=w), "simulation_section"))
        else:
            out.append(Verdict("sim_switching_converges", params, Kind.INCONCLUSIVE, Evidence(
                "simulation", conv.detail, samples=1, reason="drift not confirmed on the longer horizon"), "simulation_section"))
    else:
        out.append(Verdict("sim_switching_converges", params, Kind.INCONCLUSIVE, Evidence(
            "simulation", f"final graph complete: {final_complete}; {conv.detail}", samples=1,
            reason="not converged at t_end, but no drift shown (slow?)"), "simulation_section"))
    return out

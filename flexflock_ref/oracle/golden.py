"""The golden-vector suite: versioned, byte-reproducible reference data for other implementations.

``flexflock golden --out DIR`` writes::

    DIR/README.md                     version, layout, tolerances, how to use
    DIR/MANIFEST.json                 version, generator versions, sha256 of every file
    DIR/scenarios/<name>.toml         the (short) scenarios, readable by ``load_scenario``
    DIR/trajectories/<name>.csv       wide CSV: t, x_*, y_*, theta_*, d_<i>_<j> (every pair; nan = no edge)
    DIR/trajectories/<name>.npz       t, x, y, theta, edges, active, d, mu, s, Dstar, e, V, E, E_asp
    DIR/points/<name>.json            point-oracle outputs at seeded random states
    DIR/steps/<name>.json             fixed-step vectors: one Euler / RK4 step at a few dt from seeded states
    DIR/fixed_step/<name>_<scheme>_<dt>.csv   the reference's fixed-step trajectory (a valid --scheme trace)

Determinism: NPZ members are written with fixed zip metadata (date 1980-01-01, fixed attributes,
sorted names, NPY format 1.0); JSON with sorted keys and ``repr`` floats (shortest round trip);
CSV with ``repr`` floats. Regenerating the same version on the same software gives identical bytes.
"""
from __future__ import annotations

import hashlib
import io
import json
import math
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexflock_base import provenance
from flexflock_base.settings import settings_type

from ..scenario import Scenario, load_scenario, scenario_to_toml
from ..simulate import simulate
from .outputs import write_tree
from .pointoracle import PointOracle, random_states, values_to_json, view_of
from .report import CheckOptions
from .schemes import SCHEMES, step_function
from .stepping import reference_rollout

GOLDEN_VERSION = "2"  # 2: fixed-step vectors (steps/, fixed_step/)
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)
NPZ_ARRAYS = ("t", "x", "y", "theta", "edges", "active", "d", "mu", "s", "Dstar", "e", "V", "E", "E_asp")


@settings_type("golden")
@dataclass(frozen=True)
class GoldenOptions:
    """What the suite contains.

    Attributes
    ----------
    t_end, samples : float, int
        Horizon and samples of every golden trajectory (short: generation takes seconds).
    points_per_scenario : int
        Seeded random states per scenario for the pointwise vectors.
    seed : int
        Base seed of the random states (scenario k uses ``seed + k``).
    point_rtol : float
        Documented tolerance of the pointwise vectors: |found - golden| <= point_rtol (1 + |golden|_inf)
        per output vector (double precision, any evaluation order); also of the fixed-step vectors.
    step_schemes, step_dts : tuple
        Fixed-step vectors: one step of each scheme at each dt from the first ``step_points`` seeded
        states (the states of the pointwise vectors, on their explicit graphs).
    rollout_dt : float
        Step of the fixed-step trajectories (the Robotarium's period), one per scheme, over t_end.
    """

    t_end: float = 1.0
    samples: int = 21
    points_per_scenario: int = 40
    seed: int = 20240601
    point_rtol: float = 1e-10
    step_schemes: tuple = ("euler", "rk4")
    step_dts: tuple = (0.001, 0.01, 0.033)
    step_points: int = 8
    rollout_dt: float = 0.033


SETTINGS = GoldenOptions()

#: built-in scenarios in the suite (shortened to the golden horizon)
BUILTINS = ("paper_static_asp_cubic", "paper_static_fixed_cubic", "paper_static_asp_quadratic",
            "paper_static_fixed_quadratic", "paper_switching_asp_cubic")

#: extra scenarios closing the coverage gaps: log barrier on the quadratic field, an explicit edge
#: list, a switching graph with the fixed policy
EXTRA = {
    "golden_path_asp_quadratic_barrier": {
        "scenario": {"name": "golden_path_asp_quadratic_barrier",
                     "description": "path graph 0-1-2-3, ASP, log barrier (r = 8), quadratic field"},
        "model": {"field": "quadratic", "policy": "asp", "potential": "log_barrier", "d_nom": 2.0,
                  "lambda": 0.7, "k_f": 1.0, "r": 8.0},
        "graph": {"kind": "edges", "edges": [[0, 1], [1, 2], [2, 3]]},
        "initial": {"x": [0.0, 1.2, 2.1, 3.4], "y": [0.1, -0.4, 0.5, 0.0], "theta": [0.3, -1.2, 2.0, 0.9]},
    },
    "golden_switching_fixed_quadratic": {
        "scenario": {"name": "golden_switching_fixed_quadratic",
                     "description": "radius graph r = 6, fixed spacing, log barrier, quadratic field, N = 4"},
        "model": {"field": "quadratic", "policy": "fixed", "potential": "log_barrier", "d_nom": 2.0,
                  "lambda": 0.5, "k_f": 1.0, "r": 6.0},
        "graph": {"kind": "radius"},
        "initial": {"x": [0.0, 1.5, 3.2, 0.8], "y": [0.0, 0.4, -0.3, 1.3], "theta": [0.0, 1.0, -2.0, 2.5]},
    },
}


def suite_scenarios(settings: GoldenOptions = SETTINGS) -> list:
    """The golden scenarios (validated :class:`flexflock_ref.Scenario` objects)."""
    out = []
    for name in BUILTINS:
        out.append(load_scenario(name).with_overrides(t_end=settings.t_end, samples=settings.samples,
                                                      name=f"golden_{name}"))
    for name, spec in EXTRA.items():
        spec = {**spec, "run": {"t_end": settings.t_end, "samples": settings.samples}}
        out.append(Scenario.from_dict(spec, source=f"golden:{name}"))
    return out


# ---- deterministic writers ------------------------------------------------------------------------
def npz_bytes(arrays: dict) -> bytes:
    """An NPZ archive whose bytes depend only on the arrays (fixed zip dates and attributes)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name in sorted(arrays):
            member = io.BytesIO()
            np.lib.format.write_array(member, np.ascontiguousarray(arrays[name]), version=(1, 0),
                                      allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            info.create_system = 3
            zf.writestr(info, member.getvalue())
    return buf.getvalue()


def _num(v: float) -> str:
    return repr(float(v))


def trajectory_csv(traj, pairs) -> str:
    n = traj.n
    cols = ["t"] + [f"{q}_{i}" for q in ("x", "y", "theta") for i in range(n)] + [f"d_{i}_{j}" for i, j in pairs]
    col = {tuple(map(int, e)): k for k, e in enumerate(np.asarray(traj.edges).reshape(-1, 2))}
    lines = [",".join(cols)]
    for k in range(len(traj.t)):
        row = [traj.t[k], *traj.x[k], *traj.y[k], *traj.theta[k]]
        row += [traj.d[k, col[e]] if e in col else math.nan for e in pairs]
        lines.append(",".join(_num(v) for v in row))
    return "\n".join(lines) + "\n"


def dumps(obj) -> str:
    """JSON with sorted keys, ``repr`` floats and no NaN (the golden files' one formatting)."""
    return json.dumps(obj, indent=1, sort_keys=True, allow_nan=False) + "\n"


# ---- the suite -------------------------------------------------------------------------------------
def _points(view, k: int, settings: GoldenOptions) -> dict:
    orc = PointOracle(view)
    seed = settings.seed + k
    out = []
    for st in random_states(view, settings.points_per_scenario, seed):
        out.append(values_to_json(view, st, orc.evaluate(st)))
    return {"format": "flexflock-golden-points", "version": GOLDEN_VERSION, "scenario": view.name,
            "seed": seed, "tolerance": {"rtol": settings.point_rtol,
                                        "rule": "|found - golden| <= rtol * (1 + max|golden|) per vector"},
            "points": out}


def _steps(view, k: int, settings: GoldenOptions) -> dict:
    """One step of each scheme at each dt from the first seeded states (the reference's discrete map)."""
    seed = settings.seed + k
    out = []
    for st in random_states(view, settings.points_per_scenario, seed)[: settings.step_points]:
        z = np.concatenate([st.x, st.y, st.theta, st.d])
        for scheme in settings.step_schemes:
            F = step_function(view.model, view.n, st.edges, "reference", scheme)
            for dt in settings.step_dts:
                nxt = np.asarray(F(z, view.params, dt), dtype=float).reshape(-1)
                # null: the step leaves the potential's domain (log barrier: some mu_ij >= r), no vector
                out.append({"state": st.to_json(), "scheme": scheme, "dt": dt, "z": z.tolist(),
                            "z_next": nxt.tolist() if np.all(np.isfinite(nxt)) else None})
    return {"format": "flexflock-golden-steps", "version": GOLDEN_VERSION, "scenario": view.name, "seed": seed,
            "layout": "z = [x_0..x_{N-1}, y_.., theta_.., d per edge of 'state.edges' (sorted)]",
            "schemes": {s: SCHEMES[s].description for s in settings.step_schemes},
            "tolerance": {"rtol": settings.point_rtol,
                          "rule": "|found - golden| <= rtol * (1 + max|golden|) per z_next"},
            "steps": out}


def rollout_csv(view, ro) -> str:
    """Wide CSV of a fixed-step rollout: t, x_*, y_*, theta_*, d_<i>_<j> per pair (nan = not an edge)."""
    n = view.n
    cols = ["t"] + [f"{q}_{i}" for q in ("x", "y", "theta") for i in range(n)] + [f"d_{i}_{j}" for i, j in view.pairs]
    lines = [",".join(cols)]
    for k in range(len(ro.t)):
        lines.append(",".join(_num(v) for v in (ro.t[k], *ro.x[k], *ro.y[k], *ro.theta[k], *ro.d[k])))
    return "\n".join(lines) + "\n"


def write_suite(out, settings: GoldenOptions = SETTINGS) -> list[Path]:
    """Write the whole suite into ``out``; returns the written files (sorted).

    Every file is built in memory first and the set is written with :func:`.outputs.write_tree`: it
    appears all together or not at all (MANIFEST.json last), so a failed or interrupted run leaves
    neither a partial suite nor temporary files.
    """
    out = Path(out)
    files: dict[str, bytes] = {}

    def put(rel: str, data) -> str:
        files[rel] = data if isinstance(data, bytes) else data.encode("utf-8")
        return rel

    index = []
    for k, sc in enumerate(suite_scenarios(settings)):
        view = view_of(sc)
        traj = simulate(sc)
        if traj.status != "ok":
            raise RuntimeError(f"golden scenario {sc.name} did not complete: {traj.status} {traj.message}")
        paths = {"scenario": put(f"scenarios/{sc.name}.toml", scenario_to_toml(sc)),
                 "csv": put(f"trajectories/{sc.name}.csv", trajectory_csv(traj, view.pairs)),
                 "npz": put(f"trajectories/{sc.name}.npz", npz_bytes({a: getattr(traj, a) for a in NPZ_ARRAYS})),
                 "points": put(f"points/{sc.name}.json", dumps(_points(view, k, settings))),
                 "steps": put(f"steps/{sc.name}.json", dumps(_steps(view, k, settings)))}
        count = round(settings.t_end / settings.rollout_dt)
        skipped = []
        for scheme in settings.step_schemes:
            ro = reference_rollout(view, scheme, settings.rollout_dt, 1, count)
            if not np.all(np.isfinite(np.concatenate([ro.x, ro.y, ro.theta], axis=1))):
                # the map leaves the potential's domain (log barrier: a stage with mu >= r): no trajectory
                first = int(np.argmax(~np.all(np.isfinite(ro.x), axis=1)))
                skipped.append({"scheme": scheme, "dt": settings.rollout_dt, "first_nonfinite_step": first})
                continue
            paths[f"fixed_step_{scheme}"] = put(f"fixed_step/{sc.name}_{scheme}_{settings.rollout_dt:g}.csv",
                                                rollout_csv(view, ro))
        index.append({"name": sc.name, "field": sc.field, "policy": sc.policy, "potential": sc.potential,
                      "graph": sc.graph, "n": sc.n, "events": len(traj.events), "model_key": view.model.key,
                      "fixed_step_not_written": skipped, "files": paths})
    tol = CheckOptions()
    put("README.md", _README.format(version=GOLDEN_VERSION, t_end=settings.t_end, samples=settings.samples,
                                    points=settings.points_per_scenario, point_rtol=settings.point_rtol,
                                    rtol=tol.rtol, atol=tol.atol, step_points=settings.step_points,
                                    schemes=", ".join(settings.step_schemes),
                                    dts=", ".join(f"{v:g}" for v in settings.step_dts),
                                    rollout_dt=settings.rollout_dt,
                                    table="\n".join(f"| {e['name']} | {e['field']} | {e['policy']} | "
                                                    f"{e['potential']} | {e['graph']} | {e['n']} | {e['events']} |"
                                                    for e in index)))
    manifest = {"format": "flexflock-golden", "version": GOLDEN_VERSION, "settings": {
        "t_end": settings.t_end, "samples": settings.samples, "points_per_scenario": settings.points_per_scenario,
        "seed": settings.seed, "point_rtol": settings.point_rtol, "step_schemes": list(settings.step_schemes),
        "step_dts": list(settings.step_dts), "step_points": settings.step_points,
        "rollout_dt": settings.rollout_dt}, "generator": provenance.versions(("numpy", "scipy", "casadi")),
        "scenarios": index, "sha256": {rel: hashlib.sha256(files[rel]).hexdigest() for rel in sorted(files)}}
    put("MANIFEST.json", dumps(manifest))
    return write_tree(out, files, last="MANIFEST.json", mode=0o644)  # world-readable: the suite is shared


_README = """# flexflock golden vectors, version {version}

Reference data for checking an implementation of the controller of Li & Jayawardhana, "Flexible
Distributed Flocking Control for Multi-agent Unicycle Systems". Generated by `flexflock golden`
(regenerating version {version} with the same software gives byte-identical files; `MANIFEST.json`
holds their sha256 and the generator's library versions).

| scenario | field | policy | potential | graph | N | events |
| --- | --- | --- | --- | --- | --- | --- |
{table}

## Layout

* `scenarios/NAME.toml`: the scenario (t_end = {t_end}, {samples} samples).
* `trajectories/NAME.csv`: wide CSV `t, x_0.., y_0.., theta_0.., d_<i>_<j>` for every pair that can
  be an edge (`nan`: the pair is not an edge at that sample). Floats are shortest round-trip decimals.
* `trajectories/NAME.npz`: `t` (T,), `x`/`y`/`theta` (T, N), `edges` (M, 2) pairs that were ever edges,
  `active` (T, M), `d`/`mu`/`s`/`Dstar`/`e` (T, M) (NaN where not an edge), `V`/`E`/`E_asp` (T,).
  Load with `numpy.load(path, allow_pickle=False)`.
* `points/NAME.json`: {points} seeded random states, each with the point oracle's output (the
  `flexflock eval` format, documented in docs/oracle.md): per agent v, omega, xdot, ydot, thetadot,
  N_i; per edge d, mu, s, Dstar, e, ddot; V, Vdot (closed form), Vdot_ad (CasADi AD) and f.
* `steps/NAME.json`: fixed-step vectors for robot code: from the first {step_points} of those states,
  one step of each scheme ({schemes}) at dt = {dts}: `z` and `z_next` (the reference's discrete
  map on the state's explicit graph), to unit-test a step function; `z_next` is null where the step
  leaves the potential's domain (log barrier: some mu_ij >= r).
* `fixed_step/NAME_SCHEME_{rollout_dt:g}.csv`: the reference's fixed-step trajectory at dt = {rollout_dt:g}
  from the scenario's initial state (graph re-evaluated at the start of every step); `flexflock check
  FILE --scenario scenarios/NAME.toml --scheme SCHEME` accepts it as the reference map (exit 0).
  Not written where the map leaves the potential's domain within the horizon (MANIFEST.json:
  `fixed_step_not_written`; e.g. RK4 on a log-barrier radius graph, a stage with mu_ij >= r).

## Tolerances

* Pointwise vectors: an implementation evaluating the same equations in double precision should
  satisfy |found - golden| <= {point_rtol:g} * (1 + max|golden|) for each output vector (v, omega,
  f, the edge quantities) at each state. Larger differences mean different equations (or a state
  near a singularity: the cubic field's Hessian is singular on y = 0, the log barrier at mu = r).
  The same tolerance applies to each `z_next` of the fixed-step vectors.
* Trajectories: `flexflock check TRACE --scenario scenarios/NAME.toml` re-simulates and compares with
  |found - expected| <= S_q (atol + rtol), rtol = {rtol:g}, atol = {atol:g}, S_q = L for positions
  (L = max(d_nom, largest initial pairwise distance)), pi for headings (modulo 2 pi), d_nom for d.
  The golden trajectories were integrated by CVODES with the scenario's rtol/atol (1e-9 / 1e-11).
"""

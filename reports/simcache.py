"""Simulations for the report's figures, cached by content hash in ``.flexflock_cache/report/``.

The cache key is the SHA-256 of the scenario's text (or its repr) and of the simulator's source files,
so any change to either re-runs the simulation. Only arrays and JSON are stored (``np.savez`` with
``allow_pickle=False``); a damaged cache entry is ignored and recomputed.
"""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexflock_base.atomic import atomic_path, write_text

#: the Trajectory attributes the figures use (arrays) and their expected ndim
ARRAYS = {"t": 1, "x": 2, "y": 2, "theta": 2, "edges": 2, "active": 2, "d": 2, "mu": 2, "s": 2, "Dstar": 2,
          "e": 2, "V": 1, "E": 1, "E_asp": 1}


@dataclass(frozen=True)
class CachedTrajectory:
    """The arrays of a simulator ``Trajectory`` (shapes as in :data:`ARRAYS`) plus events and parameters."""

    arrays: dict
    events: tuple = ()            #: dicts with time, kind, pair, V_before, V_after
    params: dict = field(default_factory=dict)

    def __getattr__(self, name):
        arrays = object.__getattribute__(self, "arrays")
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)


def simulator():
    """``(load_scenario, simulate, scenario_to_toml)`` from flexflock_ref, or raise ImportError."""
    from flexflock_ref import load_scenario, scenario_to_toml, simulate
    return load_scenario, simulate, scenario_to_toml


def _source_hash() -> str:
    import flexflock_ref
    h = hashlib.sha256()
    root = Path(flexflock_ref.__file__).parent
    for p in sorted(root.rglob("*")):
        if p.suffix in (".py", ".toml") and p.is_file():
            h.update(p.relative_to(root).as_posix().encode())
            h.update(p.read_bytes())
    return h.hexdigest()


def _jsonable(v):
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        return float(v)
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    return v


def _event_dict(ev) -> dict:
    keys = ("time", "kind", "pair", "V_before", "V_after")
    if isinstance(ev, dict):
        return {k: _jsonable(ev.get(k)) for k in keys}
    return {k: _jsonable(getattr(ev, k, None)) for k in keys}


def _scenario_params(scn) -> dict:
    """The scalar settings of a scenario (d_nom, lambda, r, t_end, ...) from its TOML layout."""
    out = {}
    for section in scn.to_dict().values():
        for k, v in section.items():
            if isinstance(v, (int, float, str, bool)):
                out.setdefault(str(k), v)
    return out


def from_trajectory(traj, params: dict) -> CachedTrajectory:
    arrays = {}
    for name, ndim in ARRAYS.items():
        v = getattr(traj, name, None)
        if v is None:
            continue
        a = np.asarray(v)
        if a.ndim == ndim:
            arrays[name] = a
    events = tuple(_event_dict(e) for e in (getattr(traj, "events", None) or ()))
    params = dict(params, status=str(getattr(traj, "status", "ok")), message=str(getattr(traj, "message", "")))
    return CachedTrajectory(arrays, events, params)


def cached_simulation(spec: str, cache_dir: Path, *, text: str | None = None) -> CachedTrajectory:
    """Simulate a scenario (built-in name or path; ``text`` = TOML content to write to a file first).

    Raises
    ------
    ImportError
        The simulator is not available.
    Exception
        Whatever the simulator raises for a bad scenario (the caller turns it into a note).
    """
    load_scenario, simulate, to_toml = simulator()
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    if text is not None:
        tpath = cache_dir / f"scenario-{hashlib.sha256(text.encode()).hexdigest()[:16]}.toml"
        if not tpath.exists():
            write_text(tpath, text)
        spec = str(tpath)
    scn = load_scenario(spec)
    # the resolved scenario's TOML (random draws included) and the simulator's code define the result
    key = hashlib.sha256((to_toml(scn) + "\0" + _source_hash()).encode()).hexdigest()[:24]
    npz, meta = cache_dir / f"{key}.npz", cache_dir / f"{key}.json"
    if npz.exists() and meta.exists():
        try:
            with np.load(npz, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
            m = json.loads(meta.read_text())
            return CachedTrajectory(arrays, tuple(m["events"]), m["params"])
        except (OSError, ValueError, KeyError):
            pass  # damaged entry: recompute below
    traj = from_trajectory(simulate(scn), _scenario_params(scn))
    with atomic_path(npz) as tmp, open(tmp, "wb") as fh:
        np.savez(fh, **traj.arrays)
    write_text(meta, json.dumps({"events": list(traj.events), "params": _jsonable(traj.params)}))
    return traj

"""Trajectories the report draws, simulated once by the ledger run and saved as NPZ beside the ledger.

The report (``reports/``) runs no simulation: ``flexflock verify --json DIR/ledger.json`` calls
:func:`save_artifacts`, which simulates

* the paper's figure scenarios (Fig. 1: static ASP and fixed spacing on the cubic field, on one common
  horizon so that the two laws are compared over the same time; Fig. 2: the switching radius-graph run),
* every simulation witness of a FALSIFIED result, from the scenario TOML recorded in its evidence,

and writes ``DIR/artifacts/*.npz`` (atomically, ``allow_pickle`` never needed: only numeric and unicode
arrays). The ledger JSON gets an ``artifacts`` object (schema ``flexflock-artifacts/1``)::

    {"schema": ..., "simulator_source_hash": str,
     "figures":   {role: Entry},                       # fig1_flexible, fig1_standard, fig2_switching
     "witnesses": [{"claim_id", "params", "checker", "key", **Entry}],   # key: which witness scenario
     "notes":     [str]}                               # what could not be saved, and why
    Entry = {"path": relative to the ledger's folder, "sha256": content_hash of the arrays,
             "scenario": name, "t_end": float, "status": "ok"|"failed"|"stopped", "events": int}

Reading (:func:`load_trajectory`) needs only numpy: the simulator is imported by :func:`save_artifacts`
alone, so a report that reads artifacts never loads it.
"""
from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from flexflock_base.atomic import atomic_path
from flexflock_base.cache import files_hash
from flexflock_base.errors import InputError, InvalidArgument
from proofs_numeric.core.figure_runs import FIGURE_SCENARIOS, GRID, SampleGrid, sample_times

SCHEMA = "flexflock-artifacts/1"
#: trajectory arrays saved (flexflock_ref.Trajectory.ARRAYS) and the event arrays added beside them
TRAJECTORY_ARRAYS = ("t", "x", "y", "theta", "edges", "active", "d", "mu", "s", "Dstar", "e", "V", "E", "E_asp",
                     "lambda2", "min_mu", "max_mu", "min_dist")
EVENT_ARRAYS = ("event_time", "event_kind", "event_pair", "event_V_before", "event_V_after")
#: roles simulated on one common horizon (the longest of the group): compared laws share the time axis
COMMON_HORIZON = (("fig1_flexible", "fig1_standard"),)
#: witness role -> keys that may hold its replayable scenario (TOML text, or a path to one), first present wins
WITNESS_SCENARIO_KEYS = {"scenario": ("scenario_toml", "scenario"), "standard": ("scenario_path_standard",)}




@dataclass(frozen=True)
class SavedTrajectory:
    """One saved run. ``arrays`` holds :data:`TRAJECTORY_ARRAYS` (shapes as in flexflock_ref.Trajectory:
    t (T,), x/y/theta (T, N), edges (M, 2), per-edge (T, M), scalars (T,)); events as parallel tuples."""

    arrays: dict
    meta: dict = field(default_factory=dict)   #: scenario name, scalar parameters, status, message

    def __getattr__(self, name):
        arrays = object.__getattribute__(self, "arrays")
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    @property
    def events(self) -> tuple:
        """``({"time", "kind", "pair", "V_before", "V_after"}, ...)`` in time order."""
        a = self.arrays
        if "event_time" not in a:
            return ()
        return tuple({"time": float(t), "kind": str(k), "pair": (int(p[0]), int(p[1])), "V_before": float(vb),
                      "V_after": float(va)}
                     for t, k, p, vb, va in zip(a["event_time"], a["event_kind"], a["event_pair"],
                                                a["event_V_before"], a["event_V_after"]))

    @property
    def params(self) -> dict:
        return dict(self.meta.get("params", {}))


def content_hash(arrays: dict) -> str:
    """SHA-256 of the arrays (names in sorted order, dtype, shape, bytes): independent of the zip container,
    whose member timestamps make the NPZ bytes differ between identical runs."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(name.encode() + b"\0" + a.dtype.str.encode() + b"\0" + repr(a.shape).encode() + b"\0")
        h.update(a.tobytes())
    return h.hexdigest()


def write_npz(path: Path, arrays: dict, meta: dict) -> str:
    """Write ``arrays`` and ``meta`` (JSON, as a unicode scalar array) atomically; return the content hash."""
    payload = dict(arrays, meta_json=np.array(json.dumps(meta, sort_keys=True)))
    for k, v in payload.items():
        if np.asarray(v).dtype.kind == "O":
            raise InvalidArgument(f"artifact array {k!r} has dtype object (would need pickle)")
    with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **payload)
    return content_hash(payload)


def load_trajectory(path, sha256: str | None = None) -> SavedTrajectory:
    """Read an artifact written by :func:`write_npz` (never unpickles).

    Raises
    ------
    InputError
        Missing file, unreadable NPZ, or content hash different from ``sha256`` (the message says how to
        re-create the artifacts).
    """
    path = Path(path)
    fix = "re-run `flexflock verify --json LEDGER` to save the artifacts again"
    if not path.is_file():
        raise InputError(f"artifact missing ({fix})", source=str(path))
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise InputError(f"unreadable artifact: {exc} ({fix})", source=str(path)) from None
    if sha256 is not None and content_hash(arrays) != sha256:
        raise InputError(f"artifact content differs from the hash in the ledger ({fix})", source=str(path))
    meta = json.loads(str(arrays.pop("meta_json", np.array("{}"))))
    return SavedTrajectory(arrays, meta)


# ---- saving (the ledger run) --------------------------------------------------------------------------------
def _simulator_hash() -> str:
    import flexflock_ref
    root = Path(flexflock_ref.__file__).resolve().parent
    files = sorted(p for p in root.rglob("*") if p.suffix in (".py", ".toml") and "__pycache__" not in p.parts)
    return files_hash(files, root=root)


def _arrays_of(traj) -> dict:
    arrays = {k: np.asarray(v) for k, v in traj.arrays().items() if k in TRAJECTORY_ARRAYS}
    ev = list(traj.events)
    arrays.update(event_time=np.array([e.time for e in ev], float),
                  event_kind=np.array([e.kind for e in ev], dtype="<U16"),
                  event_pair=np.array([list(e.pair) for e in ev], int).reshape(-1, 2),
                  event_V_before=np.array([e.V_before for e in ev], float),
                  event_V_after=np.array([e.V_after for e in ev], float))
    return arrays


def _scalar_params(sc) -> dict:
    """The scalar settings of a scenario (d_nom, lambda, r, t_end, ...) from its TOML layout."""
    out = {}
    for section in sc.to_dict().values():
        for k, v in section.items():
            if isinstance(v, (int, float, str, bool)):
                out.setdefault(str(k), v)
    return out


class _Runner:
    """Simulates scenarios into ``folder``; one file per (scenario TOML, simulator source), reused when present."""

    def __init__(self, folder: Path, ledger_dir: Path, grid: SampleGrid):
        # deferred: this module is also the artifacts' reader, imported by the report, which must not load
        # the simulator (see the module docstring)
        from flexflock_ref import Scenario, load_scenario, scenario_to_toml, simulate
        self.Scenario, self.load, self.to_toml, self.simulate = Scenario, load_scenario, scenario_to_toml, simulate
        self.folder, self.ledger_dir, self.grid = folder, ledger_dir, grid
        self.source = _simulator_hash()
        self.done: dict[str, dict] = {}

    def scenario_from_text(self, text: str, src: str):
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"witness scenario is not valid TOML: {exc}", source=src) from None
        return self.Scenario.from_dict(data, src)

    def run(self, sc, stem: str) -> dict:
        toml = self.to_toml(sc)
        key = hashlib.sha256(json.dumps([toml, self.source, self.grid.__dict__]).encode()).hexdigest()[:12]
        if key in self.done:
            return self.done[key]
        path = self.folder / f"{stem}-{key}.npz"
        entry = self._reuse(path, key)
        if entry is None:
            traj = self.simulate(sc, t_eval=sample_times(sc, self.grid))
            meta = {"run_key": key, "scenario": sc.name, "params": _scalar_params(sc), "status": traj.status,
                    "message": traj.message, "scenario_toml": toml}
            sha = write_npz(path, _arrays_of(traj), meta)
            entry = {"sha256": sha, "status": traj.status, "events": len(traj.events), "t_end": float(traj.t[-1])}
        entry = dict(entry, path=path.relative_to(self.ledger_dir).as_posix(), scenario=sc.name)
        self.done[key] = entry
        return entry

    @staticmethod
    def _reuse(path: Path, key: str) -> dict | None:
        """The entry of an artifact already on disk for the same run key (same scenario and simulator)."""
        if not path.is_file():
            return None
        try:
            tr = load_trajectory(path)
        except InputError:
            return None
        if tr.meta.get("run_key") != key:
            return None
        with np.load(path, allow_pickle=False) as z:
            sha = content_hash({k: z[k] for k in z.files})
        return {"sha256": sha, "status": tr.meta.get("status", ""), "events": len(tr.events),
                "t_end": float(tr.t[-1])}


def _witness_scenarios(ledger: dict):
    """``(claim_id, params, checker, key, TOML text or path)`` of every simulation witness of a FALSIFIED result."""
    for c in ledger.get("claims", []):
        for r in c.get("results", []):
            if r.get("verdict") != "FALSIFIED":
                continue
            for v in r.get("verdicts", []):
                wit = (v.get("evidence") or {}).get("witness") or {}
                if v.get("kind") != "FALSIFIED":
                    continue
                for role, keys in WITNESS_SCENARIO_KEYS.items():
                    spec = next((wit[k] for k in keys if isinstance(wit.get(k), str) and wit[k].strip()), None)
                    if spec is not None:
                        yield c["id"], r.get("params", {}), str(v.get("checker", "")), role, spec


def missing_witness_files(ledger: dict, ledger_dir) -> list[str]:
    """The witness scenario files ``ledger`` names (paths, not TOML texts or built-in names) that exist neither
    as given nor beside the ledger in ``ledger_dir``: a ledger reused from the cache in another checkout
    names files that its own run wrote there, and its witnesses cannot be replayed without them."""
    ledger_dir = Path(ledger_dir)
    return sorted({spec for *_rest, spec in _witness_scenarios(ledger)
                   if "\n" not in spec and (spec.endswith(".toml") or "/" in spec)
                   and not Path(spec).is_file() and not (ledger_dir / spec).is_file()})


def _slug(text: str) -> str:
    return "".join(ch if ch.isalnum() else "-" for ch in text).strip("-").lower()[:40] or "x"


@dataclass(frozen=True)
class FigureArtifacts:
    """The figure scenarios simulated (:func:`figure_artifacts`), for :func:`save_artifacts` to complete."""

    ledger_dir: Path
    grid: SampleGrid
    runner: _Runner
    figures: dict


def figure_artifacts(ledger_dir, *, grid: SampleGrid = GRID, progress=None,
                     figure_scenarios: dict = FIGURE_SCENARIOS) -> FigureArtifacts:
    """Simulate the figure scenarios into ``ledger_dir/artifacts``: they depend on no verdict, so a ledger run
    does this while it waits for its campaigns (:func:`proofs_numeric.ledger.run_ledger`'s ``meanwhile``)."""
    ledger_dir = Path(ledger_dir).resolve()
    run = _Runner(ledger_dir / "artifacts", ledger_dir, grid)
    scenarios = {role: run.load(str(spec)) if isinstance(spec, (str, Path)) else spec
                 for role, spec in figure_scenarios.items()}
    for group in (g for g in COMMON_HORIZON if all(r in scenarios for r in g)):
        t_end = max(scenarios[r].t_end for r in group)
        for r in group:
            sc = scenarios[r]
            dt = sc.t_end / max(sc.samples - 1, 1)
            scenarios[r] = sc.with_overrides(t_end=t_end, samples=round(t_end / dt) + 1)
    figures = {}
    for role, sc in scenarios.items():
        if progress:
            progress(f"artifact {role} ...")
        figures[role] = run.run(sc, role.replace("_", "-"))
    return FigureArtifacts(ledger_dir, grid, run, figures)


def save_artifacts(ledger: dict, ledger_dir, *, grid: SampleGrid = GRID, progress=None,
                   figure_scenarios: dict = FIGURE_SCENARIOS, done: FigureArtifacts | None = None) -> dict:
    """Simulate the figure scenarios and the FALSIFIED results' witness scenarios; return the ``artifacts`` object.

    Parameters
    ----------
    ledger : dict
        The ledger as written by :func:`proofs_numeric.ledger.run_ledger` (not modified).
    ledger_dir : path
        The folder of the ledger JSON; artifacts go to ``ledger_dir/artifacts``, paths are relative to it.
    figure_scenarios : dict
        role -> built-in scenario name, TOML path or ``Scenario`` (tests pass short runs).
    done : FigureArtifacts, optional
        The figure scenarios already simulated for this folder and grid (:func:`figure_artifacts`); otherwise
        they are simulated here.
    """
    ledger_dir = Path(ledger_dir).resolve()
    if done is None or done.ledger_dir != ledger_dir or done.grid != grid:
        done = figure_artifacts(ledger_dir, grid=grid, progress=progress, figure_scenarios=figure_scenarios)
    run, figures = done.runner, dict(done.figures)
    notes: list[str] = []
    witnesses = []
    for cid, params, checker, role, spec in _witness_scenarios(ledger):
        src = f"{cid} witness ({checker})"
        try:
            if progress:
                progress(f"artifact {cid} ({checker}, {role}) ...")
            entry = _run_witness(run, ledger_dir, cid, spec, src)
        except Exception as exc:  # noqa: BLE001  (a witness that cannot be replayed is a note in the ledger)
            notes.append(f"{src}, {role} scenario not saved: {type(exc).__name__}: {str(exc).splitlines()[0][:200]}")
            continue
        witnesses.append({"claim_id": cid, "params": params, "checker": checker, "key": role, **entry})
    return {"schema": SCHEMA, "simulator_source_hash": run.source, "figures": figures, "witnesses": witnesses,
            "notes": notes}


def _run_witness(run: _Runner, ledger_dir: Path, cid: str, spec: str, src: str) -> dict:
    if "\n" in spec:
        sc = run.scenario_from_text(spec, src)
    else:
        # a path (relative to the working folder or to the ledger's) or a built-in scenario name
        beside = ledger_dir / spec
        sc = run.load(str(beside) if not Path(spec).is_file() and beside.is_file() else spec)
    return run.run(sc, _slug(cid))


def early_witnesses(done: FigureArtifacts, verdicts) -> None:
    """Simulate, into ``done``'s folder, the witnesses of the FALSIFIED verdicts known so far (verdict dicts,
    or objects with ``to_dict``): a FALSIFIED verdict makes its result FALSIFIED whatever comes later, so
    :func:`save_artifacts` needs each of them and then finds it made. A witness that fails here is left for
    :func:`save_artifacts` to redo and report."""
    dicts = [v if isinstance(v, dict) else v.to_dict() for v in verdicts]
    partial = {"claims": [{"id": d["claim_id"], "results": [{"params": d.get("params", {}), "verdict": d["kind"],
                                                            "verdicts": [d]}]}
                          for d in dicts if d.get("kind") == "FALSIFIED"]}
    for cid, _params, checker, _role, spec in _witness_scenarios(partial):
        try:
            _run_witness(done.runner, done.ledger_dir, cid, spec, f"{cid} witness ({checker})")
        except Exception:  # noqa: BLE001,S112  (redone, and reported, by save_artifacts)
            continue


__all__ = [
    "FIGURE_SCENARIOS",
    "GRID",
    "SCHEMA",
    "FigureArtifacts",
    "SampleGrid",
    "SavedTrajectory",
    "content_hash",
    "early_witnesses",
    "figure_artifacts",
    "load_trajectory",
    "save_artifacts",
    "write_npz",
]

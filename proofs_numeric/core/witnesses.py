"""The one witness writer: a counterexample as scenario TOML(s) beside a JSON record.

Every checker that finds a simulation counterexample (trace checks, Hypothesis search, campaigns, the
simulation section) writes it through :func:`write_witness`, so every witness on disk has the same shape:
``witnesses/NAME.toml`` (the scenario, replayable with ``flexflock simulate``), optional
``witnesses/NAME_<extra>.toml`` (e.g. the standard-law twin of a comparison), and ``witnesses/NAME.json``
(the record: claim, check, values, seeds, paths). ``flexflock replay NAME.json`` re-runs it.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

from flexflock_base.atomic import write_json, write_text
from flexflock_ref import Scenario, scenario_to_toml

__all__ = ["write_scenario_witness", "write_witness"]


def write_witness(out_dir, name: str, scenario_toml: str, record: dict, *, extras: dict | None = None,
                  unique: bool = False) -> dict:
    """Write ``NAME.toml`` (+ extras) and ``NAME.json``; return the paths and the rerun command.

    Parameters
    ----------
    out_dir : path
        Witnesses go to ``out_dir/witnesses``.
    name : str
        File stem (usually the claim id).
    scenario_toml : str
        The scenario file's text.
    record : dict
        What the JSON record holds besides the paths (claim, check, values, ...).
    extras : dict of str -> str
        Further scenario texts, written as ``NAME_<key>.toml``.
    unique : bool
        Append a content hash to ``name`` (several witnesses of one claim, e.g. per parameter set).
    """
    if unique:
        name = f"{name}_{hashlib.sha256(scenario_toml.encode()).hexdigest()[:10]}"
    base = Path(out_dir) / "witnesses"
    toml = base / f"{name}.toml"
    write_text(toml, scenario_toml)
    paths = {"scenario_path": str(toml), "rerun": f"flexflock simulate {toml} -o {base / name}.npz"}
    for key, text in (extras or {}).items():
        p = base / f"{name}_{key}.toml"
        write_text(p, text)
        paths[f"scenario_path_{key}"] = str(p)
        paths["rerun"] += f" && flexflock simulate {p} -o {base / (name + '_' + key)}.npz"
    js = base / f"{name}.json"
    paths["json_path"] = str(js)
    write_json(js, dict(record) | paths)
    return paths


def write_scenario_witness(out_dir, claim_id: str, sc: Scenario, record: dict) -> dict:
    """A single-scenario witness under a content-addressed name; returns the witness dict of a verdict
    (``scenario_toml``, ``scenario_path``, ``rerun``, ``json_path`` and the record's fields)."""
    text = scenario_to_toml(sc)
    rec = {"claim": claim_id, **record}
    paths = write_witness(out_dir, claim_id, text, rec | {"scenario_toml": text}, unique=True)
    return {"scenario_toml": text, **paths}

"""Writers for a :class:`~flexflock_ref.trajectory.Trajectory`: NPZ (all arrays), wide CSV, JSON metadata.

All writes are atomic (:mod:`flexflock_base.atomic`). The CSV is the wide form other implementations
produce for the trace checker: ``t, x_0..x_{N-1}, y_0..y_{N-1}, theta_0..theta_{N-1}``.
"""
from __future__ import annotations

import io
import math

import numpy as np

from flexflock_base.atomic import atomic_path, write_json, write_text

from .trajectory import Trajectory


def write_npz(path, traj: Trajectory) -> None:
    """Every array of the trajectory (t, x, y, theta, edges, active, d, mu, s, Dstar, e, V, E, ...)."""
    with atomic_path(path, suffix=".npz") as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **traj.arrays(), status=np.array(traj.status))


def csv_text(traj: Trajectory) -> str:
    n = traj.n
    header = ["t"] + [f"x_{i}" for i in range(n)] + [f"y_{i}" for i in range(n)] + [f"theta_{i}" for i in range(n)]
    data = np.column_stack([traj.t, traj.x, traj.y, traj.theta])
    buf = io.StringIO()
    np.savetxt(buf, data, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    return buf.getvalue()


def write_csv(path, traj: Trajectory) -> None:
    write_text(path, csv_text(traj))


def _finite(obj):
    """JSON has no NaN/inf: write them as null."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    return obj


def metadata(traj: Trajectory, rerun: str | None = None) -> dict:
    m = dict(traj.meta)
    m.update(status=traj.status, message=traj.message, events=[e.as_dict() for e in traj.events],
             samples=len(traj.t), t_final=float(traj.t[-1]) if len(traj.t) else None,
             final={"V": float(traj.V[-1]), "E": float(traj.E[-1]), "E_asp": float(traj.E_asp[-1]),
                    "lambda2": float(traj.lambda2[-1])} if len(traj.t) else None)
    if rerun:
        m["rerun"] = rerun
    return _finite(m)


def write_json_meta(path, traj: Trajectory, rerun: str | None = None) -> None:
    write_json(path, metadata(traj, rerun))

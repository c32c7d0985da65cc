"""``flexflock simulate ... --bag OUT``: the reference run as a ROS 2 bag (MCAP storage), to open beside a robot's log.

Topics (the layout ``flexflock check BAG --topic '/robot_{i}/odom'`` reads back):

* ``/robot_{i}/odom`` -- ``nav_msgs/msg/Odometry`` per agent and sample: position (x, y, 0), orientation the
  planar heading's quaternion (0, 0, sin(theta/2), cos(theta/2)), twist in the body frame (linear.x = v_i,
  angular.z = omega_i, from the closed loop's right-hand side at the sample), frame ``world``, child
  ``robot_{i}/base_link``.
* ``/flexflock/edges`` -- ``visualization_msgs/msg/MarkerArray``: one ``LINE_LIST`` marker per sample joining the
  agents of every edge of the graph at that sample.

Stamps are the scenario's time (t = 0 at the initial state), as header stamps and as the bag's receive times.
The bag is written with ``rosbags`` (its writer and ROS 2 type store, imported only here) into a temporary folder
beside ``OUT`` and renamed onto it at the end: an interrupted write leaves no partial bag, and an existing bag at
``OUT`` stays until the new one is complete.
"""
from __future__ import annotations

import math
import os
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from flexflock_base.atomic import new_staging_folder, remove_staging_folder
from flexflock_base.errors import InputError

from .trajectory import Trajectory

TOPIC = "/robot_{i}/odom"
EDGES_TOPIC = "/flexflock/edges"
FRAME = "world"
#: files a bag folder holds (an existing folder with anything else is not replaced)
_BAG_FILES = (".mcap", ".db3", ".yaml", ".zstd")


def check_bag_output(path) -> Path:
    """``--bag OUT``: a new name, or an existing bag folder (replaced); refused otherwise (before any work)."""
    p = Path(path)
    if p.exists():
        if not p.is_dir():
            raise InputError("exists and is not a folder (a bag is a folder)", source=str(path), field="--bag")
        entries = list(p.iterdir())
        if entries and (not (p / "metadata.yaml").exists()
                        or any(e.is_dir() or e.suffix.lower() not in _BAG_FILES for e in entries)):
            raise InputError("exists and is not a bag folder; give a new name", source=str(path), field="--bag")
    return p


@contextmanager
def staged_bag(target):
    """Yield a path to write the bag to; on success it replaces ``target`` (removed on any failure)."""
    target = Path(target)
    tmp = new_staging_folder(target.parent, prefix=f".{target.name}.")  # removed by an interrupt too
    try:
        yield tmp / target.name
        if target.exists():
            os.rename(target, tmp / "previous")
        os.rename(tmp / target.name, target)
    finally:
        remove_staging_folder(tmp)


def _twists(traj: Trajectory, view) -> tuple[np.ndarray, np.ndarray]:
    """(v, omega) (T, N) at every sample, from the closed loop's right-hand side on that sample's graph."""
    from .oracle.pointoracle import rhs_function_of

    n, T = traj.n, len(traj.t)
    v, w = np.full((T, n), np.nan), np.full((T, n), np.nan)
    edges_all = [tuple(int(a) for a in e) for e in traj.edges]
    for k in range(T):
        sel = np.flatnonzero(traj.active[k]) if traj.active.size else np.arange(0)
        f = rhs_function_of(view.model, n, tuple(edges_all[c] for c in sel), "reference")
        z = np.concatenate([traj.x[k], traj.y[k], traj.theta[k], traj.d[k, sel]])
        fz = np.asarray(f(z, view.params), dtype=float).reshape(-1)
        th = traj.theta[k]
        v[k] = fz[:n] * np.cos(th) + fz[n:2 * n] * np.sin(th)
        w[k] = fz[2 * n:3 * n]
    return v, w


def _messages(ts):
    """Constructors of the messages written (rosbags' ROS 2 classes)."""
    T = ts.types

    def time(ns):
        return T["builtin_interfaces/msg/Time"](sec=int(ns // 10**9), nanosec=int(ns % 10**9))

    def header(ns):
        return T["std_msgs/msg/Header"](stamp=time(ns), frame_id=FRAME)

    def point(x, y):
        return T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0)

    def vec(x=0.0, z=0.0):
        return T["geometry_msgs/msg/Vector3"](x=float(x), y=0.0, z=float(z))

    def odom(ns, i, x, y, th, v, w):
        q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2))
        pose = T["geometry_msgs/msg/Pose"](position=point(x, y), orientation=q)
        twist = T["geometry_msgs/msg/Twist"](linear=vec(x=v), angular=vec(z=w))
        return T["nav_msgs/msg/Odometry"](
            header=header(ns), child_frame_id=f"robot_{i}/base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)))

    def edges(ns, segments):
        ident = T["geometry_msgs/msg/Pose"](position=point(0, 0), orientation=T["geometry_msgs/msg/Quaternion"](
            x=0.0, y=0.0, z=0.0, w=1.0))
        marker = T["visualization_msgs/msg/Marker"](
            header=header(ns), ns="edges", id=0, type=5, action=0, pose=ident, scale=vec(x=0.02),
            color=T["std_msgs/msg/ColorRGBA"](r=0.2, g=0.5, b=1.0, a=1.0),
            lifetime=T["builtin_interfaces/msg/Duration"](sec=0, nanosec=0), frame_locked=False,
            points=[point(*p) for p in segments], colors=[], texture_resource="",
            texture=T["sensor_msgs/msg/CompressedImage"](header=header(ns), format="",
                                                         data=np.zeros(0, dtype=np.uint8)),
            uv_coordinates=[], text="", mesh_resource="",
            mesh_file=T["visualization_msgs/msg/MeshFile"](filename="", data=np.zeros(0, dtype=np.uint8)),
            mesh_use_embedded_materials=False)
        return T["visualization_msgs/msg/MarkerArray"](markers=[marker])

    return odom, edges


def write_bag(path, traj: Trajectory, view, *, storage: str = "mcap") -> None:
    """Write ``traj`` (a reference run of the scenario ``view``) as a bag folder at the new path ``path``.

    Parameters
    ----------
    view : flexflock_ref.oracle.view.ScenarioView
        The scenario (its model gives the twists).
    storage : "mcap" or "sqlite3"
    """
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    odom, edges = _messages(ts)
    v, w = _twists(traj, view)
    n = traj.n
    plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}[storage]
    stamps = np.rint(np.asarray(traj.t, dtype=float) * 1e9).astype(np.int64)
    with Writer(path, version=9, storage_plugin=plugin) as wr:
        conns = [wr.add_connection(TOPIC.replace("{i}", str(i)), "nav_msgs/msg/Odometry", typestore=ts)
                 for i in range(n)]
        econn = wr.add_connection(EDGES_TOPIC, "visualization_msgs/msg/MarkerArray", typestore=ts)
        for k, ns in enumerate(stamps):
            x, y, th = traj.x[k], traj.y[k], traj.theta[k]
            for i in range(n):
                msg = odom(ns, i, x[i], y[i], th[i], v[k, i], w[k, i])
                wr.write(conns[i], int(ns), ts.serialize_cdr(msg, "nav_msgs/msg/Odometry"))
            segs = []
            for c in np.flatnonzero(traj.active[k]) if traj.active.size else ():
                a, b = (int(q) for q in traj.edges[c])
                segs += [(x[a], y[a]), (x[b], y[b])]
            wr.write(econn, int(ns), ts.serialize_cdr(edges(ns, segs), "visualization_msgs/msg/MarkerArray"))

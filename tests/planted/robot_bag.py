"""A robot-like client that logs ROS 2 bags: the planted closed loop stepped at a jittered rate, with drops.

No project code: the equations are :mod:`tests.planted.paper`'s (or a planted mistake's), the bag is written
by ``rosbags`` itself. The loop stamps every robot at one tick (integer nanoseconds of the robot's clock,
starting at an epoch time), steps forward Euler with dt = the stamp difference, and the recorder drops each
robot's message independently with probability ``drop``.
"""
from __future__ import annotations

import math

import numpy as np

#: epoch of the robot's clock at its first tick (a wall-clock stamp, as a real robot's)
EPOCH_NS = 1_766_000_000_123_456_789


def jittered_run(sim, *, rate: float = 30.0, jitter: float = 0.003, t_end: float = 3.0, seed: int = 0,
                 scheme: str = "euler"):
    """(stamps (K,) int ns, states (K, nz)): the loop's ticks and its state at each."""
    rng = np.random.default_rng(seed)
    periods = np.rint((1.0 / rate + rng.uniform(-jitter, jitter, int(t_end * rate))) * 1e9).astype(np.int64)
    stamps = EPOCH_NS + np.concatenate([[0], np.cumsum(periods)])
    z = np.concatenate([sim.x0, sim.y0, sim.th0, sim.d0])
    Z = [z]
    for h in np.diff(stamps):
        z = sim.step(z, int(h) / 1e9, scheme)
        Z.append(z)
    return stamps, np.array(Z)


def dropped(k: int, n: int, drop: float, seed: int) -> np.ndarray:
    """(K, n) bool: which robot's message the recorder lost (never the first: the initial state)."""
    out = np.random.default_rng(seed + 1).random((k, n)) < drop
    out[0] = False
    return out


def _store():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_HUMBLE)


def message(ts, msgtype: str, stamp_ns: int, x: float, y: float, th: float):
    """One pose message of ``msgtype`` (the quaternion of a planar heading: (0, 0, sin th/2, cos th/2))."""
    T = ts.types
    hdr = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=int(stamp_ns // 10**9),
                                                                           nanosec=int(stamp_ns % 10**9)),
                                   frame_id="world")
    pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=0.0),
                                       orientation=T["geometry_msgs/msg/Quaternion"](
                                           x=0.0, y=0.0, z=math.sin(th / 2), w=math.cos(th / 2)))
    if msgtype == "nav_msgs/msg/Odometry":
        zero = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        return T[msgtype](header=hdr, child_frame_id="base_link",
                          pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                          twist=T["geometry_msgs/msg/TwistWithCovariance"](
                              twist=T["geometry_msgs/msg/Twist"](linear=zero, angular=zero),
                              covariance=np.zeros(36)))
    if msgtype == "geometry_msgs/msg/PoseStamped":
        return T[msgtype](header=hdr, pose=pose)
    return T["geometry_msgs/msg/Pose2D"](x=float(x), y=float(y), theta=float(th))


def write_bag(path, stamps, Z, n: int, *, lost=None, msgtype: str = "nav_msgs/msg/Odometry",
              storage: str = "mcap", topic: str = "/robot_{i}/odom", receive_delay_ns: int = 2_000_000,
              extra=None):
    """Write the run as a bag (agent i on ``topic`` with {i} replaced), messages in receive-time order.

    ``lost`` (K, n) bool: messages the recorder dropped. ``extra(writer, ts)``: a hook to add more topics.
    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    ts = _store()
    plugin = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}[storage]
    with Writer(path, version=9, storage_plugin=plugin) as w:
        conns = [w.add_connection(topic.replace("{i}", str(i)), msgtype, typestore=ts) for i in range(n)]
        for k, st in enumerate(stamps):
            for i in range(n):
                if lost is not None and lost[k, i]:
                    continue
                msg = message(ts, msgtype, int(st), Z[k, i], Z[k, n + i], Z[k, 2 * n + i])
                w.write(conns[i], int(st) + receive_delay_ns + 1000 * i, ts.serialize_cdr(msg, msgtype))
        if extra is not None:
            extra(w, ts)
    return path

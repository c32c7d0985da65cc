"""Reading a ROS 2 bag (a bag folder, an ``.mcap`` or a ``.db3`` file) as a trace of the closed loop.

One topic per agent (``--topic '/robot_{i}/odom'``, ``{i}`` the 0-based agent index, or a topic-map file),
each of one of the message types of :data:`MESSAGE_TYPES`. The bag is read with ``rosbags`` (imported only
here, when a bag is given). A message type is recognised from the bag's own type definition (the MCAP
schema / the definition stored with the sqlite3 topic): it must name one of the types below and its
definition must be ROS 2's, field for field; the messages are then decoded with rosbags' built-in ROS 2
type store. Nothing from the bag is ever executed: its definitions are parsed (rosbags' message grammar)
and compared, never registered as types (registering generates and runs code).

Times. A sample's time is its header stamp (the robot's clock), not the recorder's receive time;
``geometry_msgs/msg/Pose2D`` has no header, so its time is the receive time the bag logged. Samples of
different agents belong together when their stamps lie within :attr:`BagOptions.align_tol`; a sample that
not every agent has is left out (counted) -- its interval then spans a dropped message. The trace's t = 0 is
the first complete sample (the scenario's initial state), or the stamp ``t0`` of a topic-map file.
Headings from quaternions (yaw) are unwrapped per agent.

Every problem is an :class:`~flexflock_base.errors.InputError` naming the bag and the topic.
"""
from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flexflock_base.errors import InputError
from flexflock_base.inputs import load_json, read_text
from flexflock_base.settings import settings_type

from .periods import PeriodStats, period_stats
from .trace import LIMITS, Trace, validate_trace

#: the placeholder of the agent index in ``--topic``
INDEX = "{i}"


def _yaw(q) -> float:
    """Heading (rotation about z) of a quaternion; the scale-free form, so an unnormalised q is fine."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), q.w * q.w + q.x * q.x - q.y * q.y - q.z * q.z)


def _stamp(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _quat_ok(q) -> bool:
    v = (q.w, q.x, q.y, q.z)
    return all(math.isfinite(c) for c in v) and sum(c * c for c in v) > 1e-18


#: message type -> (has a header, msg -> (x, y, orientation quaternion or None, heading or None, header))
MESSAGE_TYPES = {
    "nav_msgs/msg/Odometry": lambda m: (m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.orientation,
                                        m.header),
    "geometry_msgs/msg/PoseStamped": lambda m: (m.pose.position.x, m.pose.position.y, m.pose.orientation,
                                                m.header),
    "geometry_msgs/msg/Pose2D": lambda m: (m.x, m.y, m.theta, None),
}


@settings_type("bag")
@dataclass(frozen=True)
class BagOptions:
    """How a bag becomes a trace.

    Attributes
    ----------
    align_tol : float
        Stamps of different agents within this many seconds are one sample (a loop that stamps every robot
        at one tick gives equal stamps; the fixed-step replay needs them equal to replay_tol, the continuous
        comparison tolerates a spread far below its band). Must be below half the shortest period.
    store : str
        The rosbags type store whose ROS 2 definitions the bag's must equal.
    """

    align_tol: float = 1e-3
    store: str = "ros2_humble"


DEFAULT_OPTIONS = BagOptions()


@dataclass(frozen=True)
class BagTrace:
    """A bag read as a trace.

    Attributes
    ----------
    trace : Trace
        The aligned samples (the same object the CSV / NPZ readers return).
    periods : PeriodStats
        Distribution of the sample intervals, intervals spanning dropped messages.
    topics : tuple of str
        Agent i's topic.
    types : tuple of str
        Agent i's message type.
    messages : tuple of int
        Messages read per agent.
    partial : int
        Messages left out of the trace: their sample is not on every topic (another agent's message was dropped).
    spread : float
        Largest spread of the stamps within one sample (s).
    """

    trace: Trace
    periods: PeriodStats
    topics: tuple
    types: tuple
    messages: tuple
    partial: int
    spread: float

    def line(self) -> str:
        kinds = ", ".join(sorted(set(self.types)))
        return (f"bag: {len(self.topics)} topics ({kinds}), {sum(self.messages)} messages, "
                f"{self.trace.n_samples} complete samples ({self.partial} messages of samples not on every topic left out), "
                f"largest stamp spread within a sample {self.spread:.3g} s")

    def to_json(self) -> dict:
        return {"topics": list(self.topics), "types": list(self.types), "messages": list(self.messages),
                "messages_left_out": self.partial, "stamp_spread": self.spread, "periods": self.periods.to_json()}


# ---- topics -------------------------------------------------------------------------------------
def topics_from_pattern(pattern: str, n: int) -> tuple:
    """Agent i's topic: ``pattern`` with ``{i}`` replaced by i (plain text replacement, no formatting)."""
    if INDEX not in pattern:
        raise InputError(f"must contain {INDEX} (the agent index, 0-based), got {pattern!r}",
                         source="command line", field="--topic")
    return tuple(pattern.replace(INDEX, str(i)) for i in range(n))


#: keys of a topic-map file
TOPIC_MAP_KEYS = {"topics", "t0", "comment"}


def read_topic_map(path, n: int) -> tuple[tuple, float | None]:
    """(topics, t0) of a topic-map file: TOML (or JSON for a ``.json`` name) with ``topics`` = N strings in
    agent order and optionally ``t0`` = the stamp (s) of the scenario's t = 0."""
    src = str(path)
    text = read_text(path, what="topic map (TOML or JSON)")
    if Path(path).suffix.lower() == ".json":
        data = load_json(text, src)
    else:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"not valid TOML: {exc}", source=src) from None
    if not isinstance(data, dict):
        raise InputError("must be a table / object", source=src)
    unknown = sorted(set(data) - TOPIC_MAP_KEYS)
    if unknown:
        raise InputError(f"unknown key (known: {', '.join(sorted(TOPIC_MAP_KEYS))})", source=src,
                         field=str(unknown[0])[:30])
    topics = data.get("topics")
    if not isinstance(topics, list) or not all(isinstance(x, str) and x for x in topics):
        raise InputError("must be a list of topic names (strings), one per agent", source=src, field="topics")
    if len(topics) != n:
        raise InputError(f"{len(topics)} topics, the scenario has {n} agents", source=src, field="topics")
    if len(set(topics)) != n:
        raise InputError("a topic is listed twice", source=src, field="topics")
    t0 = data.get("t0")
    if t0 is not None and (isinstance(t0, bool) or not isinstance(t0, (int, float)) or not math.isfinite(t0)
                           or not 0 <= t0 <= 1e10):
        raise InputError(f"must be a stamp in seconds in [0, 1e10], got {t0!r}", source=src, field="t0")
    return tuple(topics), None if t0 is None else float(t0)


# ---- reading ------------------------------------------------------------------------------------
def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 160 else text[:157] + "..."


def _check_definition(conn, store, src: str) -> None:
    """The bag's own definition of the topic's type must be ROS 2's (parsed, never registered)."""
    from rosbags.interfaces import MessageDefinitionFormat
    from rosbags.typesys import get_types_from_idl, get_types_from_msg

    fld = f"topic {conn.topic}"
    if conn.msgtype not in MESSAGE_TYPES:
        raise InputError(f"has type {conn.msgtype}, expected one of {', '.join(MESSAGE_TYPES)}", source=src,
                         field=fld)
    fmt, text = conn.msgdef.format, conn.msgdef.data
    if fmt == MessageDefinitionFormat.NONE:  # an old bag without definitions: the type hash, if recorded
        if conn.digest and conn.digest != store.hash_rihs01(conn.msgtype):
            raise InputError(f"the type hash of {conn.msgtype} is not ROS 2's", source=src, field=fld)
        return
    try:
        parsed = (get_types_from_msg(text, conn.msgtype) if fmt == MessageDefinitionFormat.MSG
                  else get_types_from_idl(text.split("\nIDL: ", 1)[-1].split("\n", 1)[-1]))
    except Exception as exc:  # noqa: BLE001  (the grammar's errors: a damaged definition)
        raise InputError(f"the bag's definition of {conn.msgtype} does not parse: {_one_line(exc)}", source=src,
                         field=fld) from None
    for name, fields in parsed.items():
        if name in store.fielddefs and store.fielddefs[name] != fields:
            raise InputError(f"the bag's definition of {name} differs from ROS 2's", source=src, field=fld)
    if conn.msgtype not in parsed:
        raise InputError(f"the bag's definition does not define {conn.msgtype}", source=src, field=fld)


def _read_topics(reader, topics: tuple, store, src: str):
    """Per agent: (stamps ns (K,) int64, x, y, heading (K,), type, count) in the bag's order."""
    by_topic: dict[str, list] = {}
    for c in reader.connections:
        by_topic.setdefault(c.topic, []).append(c)
    conns = []
    for i, topic in enumerate(topics):
        cs = by_topic.get(topic)
        if not cs:
            shown = ", ".join(sorted(by_topic)[:6]) or "none"
            raise InputError(f"agent {i}'s topic is not in the bag (its topics: {shown})", source=src,
                             field=f"topic {topic}")
        if len({c.msgtype for c in cs}) > 1:
            raise InputError(f"recorded with several types ({', '.join(sorted({c.msgtype for c in cs}))})",
                             source=src, field=f"topic {topic}")
        for c in cs:
            _check_definition(c, store, src)
        count = sum(c.msgcount for c in cs)
        if count > LIMITS.max_samples:
            raise InputError(f"{count} messages, above the limit of {LIMITS.max_samples}", source=src,
                             field=f"topic {topic}")
        conns.extend(cs)
    rows = {t: ([], [], [], []) for t in topics}
    seen = {t: 0 for t in topics}
    for conn, logtime, raw in reader.messages(connections=conns):
        k = seen[conn.topic]
        seen[conn.topic] = k + 1
        where = f"topic {conn.topic}, message {k}"
        if k >= LIMITS.max_samples:
            raise InputError(f"more than {LIMITS.max_samples} messages", source=src, field=f"topic {conn.topic}")
        try:
            msg = store.deserialize_cdr(raw, conn.msgtype)
            x, y, heading, header = MESSAGE_TYPES[conn.msgtype](msg)
        except Exception as exc:  # noqa: BLE001  (a truncated or damaged message)
            raise InputError(f"cannot decode: {_one_line(exc)}", source=src, field=where) from None
        if header is not None:
            if not _quat_ok(heading):
                raise InputError("orientation is not a rotation (a zero or non-finite quaternion)", source=src,
                                 field=where)
            heading, stamp = _yaw(heading), _stamp(header)
        else:
            stamp = int(logtime)  # Pose2D has no header: the receive time the bag logged
        st, xs, ys, hs = rows[conn.topic]
        st.append(stamp)
        xs.append(x)
        ys.append(y)
        hs.append(heading)
    out = []
    for i, topic in enumerate(topics):
        st, xs, ys, hs = rows[topic]
        if not st:
            raise InputError(f"agent {i}'s topic has no messages", source=src, field=f"topic {topic}")
        st = np.array(st, dtype=np.int64)
        back = np.flatnonzero(np.diff(st) <= 0)
        if back.size:
            k = int(back[0]) + 1
            how = "repeat" if st[k] == st[k - 1] else "run backwards"
            raise InputError(f"header stamps {how} at message {k} ({st[k] / 1e9!r} s after {st[k - 1] / 1e9!r} s)",
                             source=src, field=f"topic {topic}")
        vals = [np.array(a, dtype=float) for a in (xs, ys, hs)]
        for q, a in zip(("x", "y", "heading"), vals):
            if not np.all(np.isfinite(a)):
                k = int(np.argmax(~np.isfinite(a)))
                raise InputError(f"{q} is not finite", source=src, field=f"topic {topic}, message {k}")
        out.append((st, *vals, by_topic[topic][0].msgtype, len(st)))
    return out


def _align(per_agent, topics: tuple, align_ns: int, src: str):
    """Samples that every agent has: (index of each agent's message (S, N), partial stamps, spread ns)."""
    n = len(per_agent)
    stamps = np.concatenate([a[0] for a in per_agent])
    agent = np.concatenate([np.full(len(a[0]), i) for i, a in enumerate(per_agent)])
    pos = np.concatenate([np.arange(len(a[0])) for a in per_agent])
    order = np.argsort(stamps, kind="stable")
    stamps, agent, pos = stamps[order], agent[order], pos[order]
    start = np.concatenate([[True], np.diff(stamps) > align_ns])  # a new group where the gap exceeds the tolerance
    gid = np.cumsum(start) - 1
    groups = int(gid[-1]) + 1
    first = stamps[start]
    last = np.full(groups, 0, dtype=np.int64)
    last[gid] = stamps  # stamps are sorted: the last write is the group's largest
    if np.any(last - first > align_ns):  # chained stamps: the grouping is ambiguous
        g = int(np.argmax(last - first > align_ns))
        raise InputError(f"stamps near {first[g] / 1e9!r} s chain over more than the alignment tolerance "
                         f"({align_ns / 1e9:g} s): the agents' samples cannot be matched", source=src,
                         field="header stamps")
    counts = np.zeros((groups, n), dtype=int)
    np.add.at(counts, (gid, agent), 1)
    if np.any(counts > 1):
        g, i = (int(v) for v in np.argwhere(counts > 1)[0])
        raise InputError(f"two messages within the alignment tolerance ({align_ns / 1e9:g} s) near "
                         f"{first[g] / 1e9!r} s", source=src, field=f"topic {topics[i]}")
    full = np.all(counts == 1, axis=1)
    idx = np.full((groups, n), -1, dtype=np.int64)
    idx[gid, agent] = pos
    spread = int(np.max((last - first)[full])) if np.any(full) else 0
    partial = int(np.count_nonzero(counts[~full]))
    return idx[full], partial, spread


def read_bag(path, topics: tuple, *, t0: float | None = None,
             options: BagOptions = DEFAULT_OPTIONS) -> BagTrace:
    """Read and validate a bag as a trace of ``len(topics)`` agents (agent i on ``topics[i]``).

    Raises
    ------
    InputError
        Naming the bag and the topic: not a readable bag, a topic missing or empty, of another type or of
        another definition, stamps not increasing, samples that cannot be aligned, a value out of bounds.
    """
    src = str(path)
    p = Path(path)
    if not p.exists():
        raise InputError("no such file or folder", source=src)
    if p.is_file() and p.stat().st_size == 0:
        raise InputError("empty file", source=src)
    if p.is_dir() and not (p / "metadata.yaml").exists():
        raise InputError("a folder without metadata.yaml: not a ROS 2 bag (give the bag's folder or its .mcap / "
                         ".db3 file)", source=src)
    try:  # rosbags only here: a CSV / NPZ check never imports it
        from rosbags.rosbag2 import Reader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise InputError("reading a bag needs the rosbags package (pip install rosbags)", source=src) from None
    store = get_typestore(Stores(options.store))
    try:
        reader = Reader(p)
        reader.open()
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001  (rosbags' ways of saying "not a bag": ReaderError, sqlite3, struct)
        raise InputError(f"not a readable ROS 2 bag: {_one_line(exc)}", source=src) from None
    try:
        per_agent = _read_topics(reader, topics, store, src)
    except InputError:
        raise
    except Exception as exc:  # noqa: BLE001  (a damaged chunk or index found while reading)
        raise InputError(f"not a readable ROS 2 bag: {_one_line(exc)}", source=src) from None
    finally:
        try:
            reader.close()
        except Exception:  # noqa: BLE001, S110  (closing a damaged file may fail again; the first error counts)
            pass
    align_ns = round(options.align_tol * 1e9)
    idx, partial, spread = _align(per_agent, topics, align_ns, src)
    if len(idx) < LIMITS.min_samples:
        raise InputError(f"{len(idx)} sample(s) that every topic has (stamps within {options.align_tol:g} s), need "
                         f"at least {LIMITS.min_samples}", source=src, field="header stamps")
    n = len(topics)
    cols = [np.stack([per_agent[i][q][idx[:, i]] for i in range(n)], axis=1) for q in range(4)]
    st, x, y, th = cols
    base = int(st[0].min()) if t0 is None else round(t0 * 1e9)
    t = (st - base).astype(float).mean(axis=1) / 1e9  # integer offsets first: epoch stamps keep their ns
    if t0 is None:
        t = t - t[0]  # the first sample's mean stamp is t = 0 exactly
    h = np.diff(t)
    if np.any(h <= 2 * options.align_tol):
        k = int(np.argmax(h <= 2 * options.align_tol))
        raise InputError(f"samples {k} and {k + 1} are {float(h[k]):.3g} s apart, not more than twice the alignment "
                         f"tolerance ({options.align_tol:g} s)", source=src, field="header stamps")
    th = np.unwrap(th.astype(float), axis=0)
    tr = Trace(src, t, x.astype(float), y.astype(float), th)
    validate_trace(tr)
    types = tuple(a[4] for a in per_agent)
    return BagTrace(tr, period_stats(t), tuple(topics), types, tuple(a[5] for a in per_agent), partial,
                    spread / 1e9)


def is_bag(path) -> bool:
    """Whether ``path`` is read as a bag: a folder with ``metadata.yaml``, or an ``.mcap`` / ``.db3`` file."""
    p = Path(path)
    return (p.is_dir() and (p / "metadata.yaml").exists()) or p.suffix.lower() in (".mcap", ".db3")




def read_bag_source(path, n: int, *, topic: str | None, topic_map: str | None,
                    options: BagOptions = DEFAULT_OPTIONS) -> BagTrace:
    """``flexflock check BAG --topic PATTERN | --topic-map FILE``: the bag as a trace of ``n`` agents."""
    if (topic is None) == (topic_map is None):
        raise InputError("a bag needs exactly one of --topic PATTERN (with {i}) or --topic-map FILE",
                         source="command line", field="--topic")
    topics, t0 = (topics_from_pattern(topic, n), None) if topic is not None else read_topic_map(topic_map, n)
    return read_bag(path, topics, t0=t0, options=options)

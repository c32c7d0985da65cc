"""ROS 2 bags in ``flexflock check`` and ``flexflock simulate --bag``.

The bags are written by ``rosbags`` itself from a robot-like client (tests/planted/robot_bag.py: the planted
numpy closed loop, forward Euler at 30 Hz with periods jittered by +-3 ms and 2 % of each robot's messages
dropped by the recorder). The correct client must be accepted as the reference's map on its logged periods,
the planted omega-sign mistake named; malformed bags get one line naming the topic and exit 2.
"""
from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as hst

from flexflock_ref.oracle.bag import read_bag, read_topic_map, topics_from_pattern
from flexflock_ref.oracle.periods import period_stats
from tests.planted import correct, omega_sign, robot_bag, scenarios
from tests.planted.cli import run_check

TOPIC = "/robot_{i}/odom"
SEED = 3


@pytest.fixture(scope="module")
def toml(tmp_path_factory):
    return scenarios.write(tmp_path_factory.mktemp("bag"), scenarios.ROBOT_N4, "robot_n4")


@pytest.fixture(scope="module")
def runs(toml):
    """planted name -> (stamps ns, states, lost mask) of the jittered 30 Hz Euler client over 3 s."""
    out = {}
    for name, mod in (("correct", correct), ("omega_sign", omega_sign)):
        sim = mod.Simulator(toml)
        st, Z = robot_bag.jittered_run(sim, t_end=3.0, seed=SEED)
        out[name] = (st, Z, robot_bag.dropped(len(st), sim.n, 0.02, SEED))
    return out


@pytest.fixture(scope="module")
def bags(runs, tmp_path_factory):
    d = tmp_path_factory.mktemp("bags")
    return {name: robot_bag.write_bag(d / name, st, Z, 4, lost=lost) for name, (st, Z, lost) in runs.items()}


def _expected_periods(st, lost):
    """Intervals of the complete samples, in nominal periods (what the reader must find)."""
    keep = st[~lost.any(axis=1)]
    return np.rint(np.diff(keep) / np.median(np.diff(keep))).astype(int)


# ---- the done-when: the robot client, correct and with a planted mistake ----------------------------------
@pytest.mark.slow
def test_correct_robot_bag_is_the_reference_map(bags, runs, toml, tmp_path):
    rc, out, err, rep = run_check(bags["correct"], toml, tmp_path, "--topic", TOPIC, "--scheme", "euler")
    assert rc == 0, (out, err)
    assert "verdict: REFERENCE MAP" in out
    fs = rep["fixed_step"]
    lp = fs["logged_periods"]
    st, _, lost = runs["correct"]
    k = _expected_periods(st, lost)
    assert lp["spanning_drops"] == int(np.count_nonzero(k > 1)) > 0  # the seed drops messages
    assert lp["checked"] == lp["intervals"] == len(k) and lp["unchecked"] == 0
    assert lp["split_solved"] == lp["spanning_drops"]
    assert abs(lp["nominal"] - 1 / 30) < 0.003 and lp["single_periods"]["max"] - lp["single_periods"]["min"] > 0.004
    assert fs["reference_worst_ratio"] < 1e-3  # far inside the 1e-9 band: the splits are solved exactly
    assert rep["bag"]["types"] == ["nav_msgs/msg/Odometry"] * 4
    print(out)


@pytest.mark.slow
def test_planted_omega_sign_robot_bag_is_named(bags, toml, tmp_path):
    rc, out, err, rep = run_check(bags["omega_sign"], toml, tmp_path, "--topic", TOPIC, "--scheme", "euler")
    assert rc == 3, (out, err)
    assert "verdict: KNOWN MISTAKE omega_sign" in out
    assert rep["fixed_step"]["mistake"] == "omega_sign"
    assert rep["fixed_step"]["logged_periods"]["spanning_drops"] > 0
    print(out)


def test_without_solving_the_splits_the_drops_would_not_fit(bags, toml, tmp_path):
    """The split is what makes a drop fit: replaying its periods as equal halves misses by far more than the
    band (so an exact fit of the solved split is evidence, not a tolerance effect)."""
    from flexflock_ref.oracle import splits
    from flexflock_ref.oracle.graphpath import trace_path
    from flexflock_ref.oracle.view import load_view
    view = load_view(str(toml))
    b = read_bag(bags["correct"], topics_from_pattern(TOPIC, 4))
    tr, st = b.trace, b.periods
    k = int(np.flatnonzero(st.periods == 2)[0])
    sim = correct.Simulator(toml)
    stamps, Z = robot_bag.jittered_run(sim, t_end=3.0, seed=SEED)
    j = int(np.argmin(np.abs((stamps - stamps[0]) / 1e9 - tr.t[k])))
    start = (tr.x[k], tr.y[k], tr.theta[k], Z[j, 12:].copy(), trace_path(view, tr).masks[k])
    h = float(tr.t[k + 1] - tr.t[k])
    equal = splits.run_periods(view, "reference", "euler", [h / 2, h / 2], 1, *start)
    solved, lengths = splits.solve_split(view, "reference", "euler", h, 2, 1, start,
                                         (tr.x[k + 1], tr.y[k + 1], tr.theta[k + 1], None))
    def miss(o):
        return float(np.max(np.abs(np.concatenate([o[0] - tr.x[k + 1], o[1] - tr.y[k + 1]]))))
    assert miss(equal) > 1e-7
    assert miss(solved) < 1e-12
    true_inner = (stamps[j + 1] - stamps[j]) / 1e9
    assert abs(lengths[0] - true_inner) < 1e-6


def test_csv_with_logged_periods_is_the_reference_map(runs, toml, tmp_path):
    """The logged-period replay is not bag-specific: the same jittered log as a CSV, with --logged-periods."""
    st, Z, _ = runs["correct"]
    p = tmp_path / "jittered.csv"
    correct.Simulator(toml).write_csv(p, (st - st[0]) / 1e9, Z, with_d=False)
    rc, out, err, _ = run_check(p, toml, tmp_path, "--scheme", "euler")
    assert rc == 2 and "not uniform" in err  # without the flag a jittered CSV is still refused
    rc, out, err, rep = run_check(p, toml, tmp_path, "--scheme", "euler", "--logged-periods")
    assert rc == 0, (out, err)
    assert rep["fixed_step"]["logged_periods"]["spanning_drops"] == 0


def test_a_long_gap_is_left_unchecked_and_counted(runs, toml, tmp_path):
    """Five periods lost in a row: more than max_split_periods, so that interval is not checked; with the
    replay carrying changing d (ASP, no d in a bag) the intervals after it are not either -- all counted."""
    st, Z, _ = runs["correct"]
    lost = np.zeros((len(st), 4), dtype=bool)
    lost[60:64, :] = True  # samples 60..63 gone: one interval of 5 periods
    bag = robot_bag.write_bag(tmp_path / "gap", st, Z, 4, lost=lost)
    rc, out, err, rep = run_check(bag, toml, tmp_path, "--topic", TOPIC, "--scheme", "euler")
    assert rc == 0, (out, err)
    lp = rep["fixed_step"]["logged_periods"]
    assert lp["drops_by_periods"] == {"5": 1}
    assert lp["unchecked"] == lp["intervals"] - 59 and lp["checked"] == 59
    assert "left unchecked" in out


# ---- reading: message types, storages, alignment -----------------------------------------------------------
@pytest.mark.parametrize("msgtype, storage", [("nav_msgs/msg/Odometry", "sqlite3"),
                                              ("geometry_msgs/msg/PoseStamped", "mcap"),
                                              ("geometry_msgs/msg/PoseStamped", "sqlite3"),
                                              ("geometry_msgs/msg/Pose2D", "mcap")])
def test_each_type_and_storage_reads_the_client_exactly(runs, tmp_path, msgtype, storage):
    st, Z, lost = runs["correct"]
    bag = robot_bag.write_bag(tmp_path / "b", st, Z, 4, lost=lost, msgtype=msgtype, storage=storage)
    path = next((tmp_path / "b").glob("*.mcap")) if storage == "mcap" else bag  # a bare .mcap file too
    b = read_bag(path, topics_from_pattern(TOPIC, 4))
    keep = ~lost.any(axis=1)
    tr = b.trace
    assert tr.n_samples == int(keep.sum())
    np.testing.assert_array_equal(tr.x, Z[keep, :4])
    np.testing.assert_array_equal(tr.y, Z[keep, 4:8])
    np.testing.assert_allclose(tr.theta, Z[keep, 8:12], atol=1e-13, rtol=0)  # unwrapped back to the loop's
    # Pose2D has no header: its time is the receive time (a constant delay, agents 1 us apart: the same intervals)
    np.testing.assert_allclose(tr.t, (st[keep] - st[0]) / 1e9, atol=1e-14, rtol=0)
    assert b.spread == (3e-6 if msgtype == "geometry_msgs/msg/Pose2D" else 0.0)
    assert b.partial == int(np.sum(4 - lost[lost.any(axis=1)].sum(axis=1)))  # the other agents' messages
    assert b.periods.n_drops == int(np.count_nonzero(_expected_periods(st, lost) > 1))


def test_headings_are_unwrapped(tmp_path):
    st = robot_bag.EPOCH_NS + np.arange(40, dtype=np.int64) * 33_000_000
    th = np.linspace(0, 6 * np.pi, 40)  # three turns
    Z = np.zeros((40, 12))
    Z[:, 8:12] = th[:, None]
    b = read_bag(robot_bag.write_bag(tmp_path / "b", st, Z, 4), topics_from_pattern(TOPIC, 4))
    np.testing.assert_allclose(b.trace.theta[:, 0], th, atol=1e-12)


def test_period_stats():
    t = np.concatenate([[0.0], np.cumsum([0.033, 0.031, 0.066, 0.035, 0.1, 0.032])])
    s = period_stats(t)
    assert s.periods.tolist() == [1, 1, 2, 1, 3, 1] and s.drop_counts() == {2: 1, 3: 1}
    assert s.single[0] == 0.031 and s.single[4] == 0.035


def test_topic_map(tmp_path, runs):
    st, Z, _ = runs["correct"]
    names = ["/alpha/odom", "/beta/odom", "/gamma/odom", "/delta/odom"]

    d = tmp_path / "named"  # the same run under arbitrary names
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_HUMBLE)
    with Writer(d, version=9) as w:
        conns = [w.add_connection(nm, "nav_msgs/msg/Odometry", typestore=ts) for nm in names]
        for k, s in enumerate(st[:20]):
            for i in range(4):
                m = robot_bag.message(ts, "nav_msgs/msg/Odometry", int(s), Z[k, i], Z[k, 4 + i], Z[k, 8 + i])
                w.write(conns[i], int(s), ts.serialize_cdr(m, "nav_msgs/msg/Odometry"))
    tmap = tmp_path / "map.toml"
    tmap.write_text('topics = ["/alpha/odom", "/beta/odom", "/gamma/odom", "/delta/odom"]\n')
    topics, t0 = read_topic_map(tmap, 4)
    assert topics == tuple(names) and t0 is None
    b = read_bag(d, topics)
    np.testing.assert_array_equal(b.trace.x, Z[:20, :4])
    jmap = tmp_path / "map.json"
    jmap.write_text(json.dumps({"topics": names, "t0": (int(st[0]) - 10**9) / 1e9}))
    topics, t0 = read_topic_map(jmap, 4)
    assert abs(read_bag(d, topics, t0=t0).trace.t[0] - 1.0) < 1e-6  # the first sample one second after t0


# ---- malformed bags and flags: one line naming the topic, exit 2 -------------------------------------------
def _refused(trace, toml, tmp_path, *extra):
    rc, out, err, rep = run_check(trace, toml, tmp_path, *extra)
    assert rc == 2 and rep is None, (rc, out, err)
    assert len(err.strip().splitlines()) == 1, err
    return err


def test_missing_agent(runs, toml, tmp_path):
    st, Z, _ = runs["correct"]
    bag = robot_bag.write_bag(tmp_path / "b", st, Z, 3)  # robots 0..2 only
    err = _refused(bag, toml, tmp_path, "--topic", TOPIC)
    assert "topic /robot_3/odom" in err and "not in the bag" in err


def test_wrong_type(runs, toml, tmp_path):
    st, Z, _ = runs["correct"]

    def imu(w, ts):
        c = w.add_connection("/robot_3/odom", "std_msgs/msg/String", typestore=ts)
        w.write(c, int(st[0]), ts.serialize_cdr(ts.types["std_msgs/msg/String"](data="hi"), "std_msgs/msg/String"))
    bag = robot_bag.write_bag(tmp_path / "b", st, Z, 3, extra=imu)
    err = _refused(bag, toml, tmp_path, "--topic", TOPIC)
    assert "topic /robot_3/odom" in err and "std_msgs/msg/String" in err


def test_a_definition_that_is_not_ros2s(runs, toml, tmp_path):
    """A topic that calls itself Pose2D but whose definition (in the bag) has other fields."""
    from rosbags.rosbag2 import Writer
    with Writer(tmp_path / "b", version=9) as w:
        for i in range(4):
            c = w.add_connection(f"/robot_{i}/odom", "geometry_msgs/msg/Pose2D", msgdef="float32 x\nfloat32 y\n",
                                 rihs01="RIHS01_" + "0" * 64)
            w.write(c, 1, b"\x00\x01\x00\x00" + bytes(8))
    err = _refused(tmp_path / "b", toml, tmp_path, "--topic", TOPIC)
    assert "topic /robot_0/odom" in err and "differs from ROS 2's" in err


def test_backwards_stamps(runs, toml, tmp_path):
    st, Z, _ = runs["correct"]
    st = st.copy()
    st[10], st[11] = st[11], st[10]  # header stamps swapped, written in this order
    from rosbags.rosbag2 import Writer
    ts = robot_bag._store()
    with Writer(tmp_path / "b", version=9) as w:
        conns = [w.add_connection(f"/robot_{i}/odom", "nav_msgs/msg/Odometry", typestore=ts) for i in range(4)]
        for k in range(20):
            for i in range(4):
                m = robot_bag.message(ts, "nav_msgs/msg/Odometry", int(st[k]), Z[k, i], Z[k, 4 + i], Z[k, 8 + i])
                w.write(conns[i], robot_bag.EPOCH_NS + k * 10**7 + i, ts.serialize_cdr(m, "nav_msgs/msg/Odometry"))
    err = _refused(tmp_path / "b", toml, tmp_path, "--topic", TOPIC)
    assert "topic /robot_0/odom" in err and "run backwards at message 11" in err


@pytest.mark.parametrize("content", [b"", b"\x89MCAP0\r\n" + b"\x00" * 50, bytes(range(256)) * 4])
def test_empty_or_corrupt_file(toml, tmp_path, content):
    p = tmp_path / "run.mcap"
    p.write_bytes(content)
    err = _refused(p, toml, tmp_path, "--topic", TOPIC)
    assert "run.mcap" in err


def test_truncated_bag(bags, toml, tmp_path):
    mcap = next(bags["correct"].glob("*.mcap"))
    p = tmp_path / "cut.mcap"
    p.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    err = _refused(p, toml, tmp_path, "--topic", TOPIC)
    assert "cut.mcap" in err


def test_folder_without_metadata(toml, tmp_path):
    (tmp_path / "empty").mkdir()
    _refused(tmp_path / "empty", toml, tmp_path, "--topic", TOPIC)


@pytest.mark.parametrize("flags, expect", [
    (["--topic", "/robot/odom"], "--topic: must contain {i}"),
    ([], "exactly one of --topic"),
    (["--topic", TOPIC, "--topic-map", "x.toml"], "exactly one of --topic"),
])
def test_topic_flags(bags, toml, tmp_path, flags, expect):
    assert expect in _refused(bags["correct"], toml, tmp_path, *flags)


@pytest.mark.parametrize("text, expect", [('topics = ["/a", "/b"]', "2 topics, the scenario has 4"),
                                          ('topics = ["/a", "/a", "/b", "/c"]', "listed twice"),
                                          ('topics = ["/a", "/b", "/c", "/d"]\nrate = 3', "unknown key"),
                                          ('topics = "/a"', "must be a list"),
                                          ('topics = ["/a", "/b", "/c", "/d"]\nt0 = -1', "t0"),
                                          ("topics = [", "not valid TOML")])
def test_malformed_topic_map(bags, toml, tmp_path, text, expect):
    p = tmp_path / "map.toml"
    p.write_text(text)
    err = _refused(bags["correct"], toml, tmp_path, "--topic-map", str(p))
    assert "map.toml" in err and expect in err


# ---- simulate --bag ----------------------------------------------------------------------------------------
def test_simulate_bag_round_trip(toml, tmp_path):
    from flexflock.cli import main
    out = tmp_path / "ref"
    assert main(["simulate", str(toml), "-o", str(tmp_path / "run.npz"), "--bag", str(out), "--no-progress"]) == 0
    assert (out / "metadata.yaml").exists() and list(out.glob("*.mcap"))
    rc, text, err, rep = run_check(out, toml, tmp_path, "--topic", TOPIC)
    assert rc == 0 and rep["verdict"] == "match", (text, err)
    from rosbags.rosbag2 import Reader
    ts = robot_bag._store()
    with Reader(out) as r:
        kinds = {c.topic: c.msgtype for c in r.connections}
        assert kinds["/flexflock/edges"] == "visualization_msgs/msg/MarkerArray"
        first = {}
        for c, _, raw in r.messages():
            first.setdefault(c.topic, ts.deserialize_cdr(raw, c.msgtype))
    assert len(first["/flexflock/edges"].markers[0].points) == 2 * 6  # every edge of the complete graph on 4
    odo = first["/robot_0/odom"]
    assert odo.twist.twist.linear.x != 0.0  # the closed loop's v at t = 0
    # a second run replaces the bag (atomically); a folder that is not a bag is never overwritten
    assert main(["simulate", str(toml), "-o", str(tmp_path / "run.npz"), "--bag", str(out), "--no-progress"]) == 0
    other = tmp_path / "notabag"
    other.mkdir()
    (other / "notes.txt").write_text("mine")
    assert main(["simulate", str(toml), "-o", str(tmp_path / "run.npz"), "--bag", str(other), "--no-progress"]) == 2
    assert (other / "notes.txt").read_text() == "mine"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".ref.")]  # no staging folder left behind


def test_an_interrupted_bag_write_leaves_nothing(tmp_path):
    """staged_bag: an exception (Ctrl-C, SIGTERM as SystemExit) inside the write leaves neither a partial bag nor
    the staging folder, and an existing bag keeps its files."""
    from flexflock_ref.bagout import staged_bag
    target = tmp_path / "ref"
    for exc in (KeyboardInterrupt, SystemExit):
        with pytest.raises(exc), staged_bag(target) as tmp:
            tmp.mkdir()
            (tmp / "metadata.yaml").write_text("partial")
            raise exc()
        assert not target.exists() and list(tmp_path.iterdir()) == []
    target.mkdir()
    (target / "metadata.yaml").write_text("old")
    with pytest.raises(KeyboardInterrupt), staged_bag(target) as tmp:
        tmp.mkdir()
        raise KeyboardInterrupt
    assert (target / "metadata.yaml").read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["ref"]


@settings(deadline=None)
@given(seed=hst.integers(0, 2**31 - 1), drop=hst.sampled_from([0.0, 0.05, 0.2]))
def test_alignment_keeps_exactly_the_complete_samples(tmp_path_factory, seed, drop):
    """Any pattern of lost messages: the trace holds exactly the samples every robot has, at their stamps, and
    the intervals' period counts are the gaps between them."""
    rng = np.random.default_rng(seed)
    k = 24
    stamps = robot_bag.EPOCH_NS + np.concatenate([[0], np.cumsum(rng.integers(30_000_000, 36_000_000, k - 1))])
    Z = rng.normal(size=(k, 12))
    lost = robot_bag.dropped(k, 4, drop, seed)
    keep = ~lost.any(axis=1)
    if keep.sum() < 2:
        return
    d = tmp_path_factory.mktemp("h")
    b = read_bag(robot_bag.write_bag(d / "b", stamps, Z, 4, lost=lost), topics_from_pattern(TOPIC, 4))
    np.testing.assert_array_equal(b.trace.x, Z[keep, :4])
    np.testing.assert_allclose(b.trace.t, (stamps[keep] - stamps[0]) / 1e9, atol=1e-15, rtol=0)
    assert b.periods.periods.tolist() == period_stats(b.trace.t).periods.tolist()
    assert b.partial == int(np.sum(4 - lost[~keep].sum(axis=1)))

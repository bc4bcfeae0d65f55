"""Rosbag recording (ROS 1, ROS 2 mcap and sqlite3) and ``bag analyze``."""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from planner.bag.analysis import analyze_bag
from planner.bag.plot import render_trajectory_png
from planner.bag.record import (
    EPOCH_NS,
    OPTIONAL_TOPICS,
    BagRecorder,
    record_run,
    storage_for,
)
from planner.bag.record import TOPICS as ALL_TOPICS
from planner.cli.bag import add_cli, default_png_path
from planner.cli.common import run_command
from planner.config.params import with_values
from planner.errors import BagError, HybridPlannerError
from planner.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
WALL_GOAL = ROOT / "maps" / "scenarios" / "wall_goal.yaml"
FORMATS = {"ros1": "run.bag", "mcap": "run_mcap", "sqlite3": "run_sqlite"}
HEADERED = {"/scan", "/global_path", "/goal", "/odom", "/map"}


#: What a recording holds by default (the optional /global_costmap: test_bag_costmap.py).
TOPICS = {k: v for k, v in ALL_TOPICS.items() if k not in OPTIONAL_TOPICS}


def _sim(**values: str) -> Any:
    sc = load_scenario(WALL_GOAL)
    return sc.make_simulator(params=with_values(sc.params, values) if values else None)


def _read(path: Path) -> tuple[dict[str, Any], list[tuple[str, int, Any]]]:
    """Connections by topic and all (topic, bag time ns, message) in bag order."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    with AnyReader([path], default_typestore=store) as r:
        conns = {c.topic: c for c in r.connections}
        msgs = [(c.topic, ns, r.deserialize(raw, c.msgtype)) for c, ns, raw in r.messages()]
    return conns, msgs


def _ns(stamp: Any) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """One wall_goal run with periodic replans, recorded into all three formats at once."""
    out = tmp_path_factory.mktemp("bags")
    sim = _sim(**{"astar_global.planner_frequency": "1.0"})
    recorders = {k: BagRecorder(out / name, storage=k) for k, name in FORMATS.items()}
    snaps = [sim.snapshot]
    for rec in recorders.values():
        rec.record(sim.snapshot, sim.grid)
    while not sim.done:
        sim.step()
        snaps.append(sim.snapshot)
        for rec in recorders.values():
            rec.record(sim.snapshot, sim.grid)
    for rec in recorders.values():
        rec.close()
    return {
        "dir": out,
        "sim": sim,
        "snaps": snaps,
        "metrics": sim.metrics(),
        "read": {k: _read(out / name) for k, name in FORMATS.items()},
    }


# ------------------------------------------------------------------------------ recording


@pytest.mark.slow
@pytest.mark.parametrize("fmt", list(FORMATS))
def test_topics_types_and_counts(recorded: dict[str, Any], fmt: str) -> None:
    conns, msgs = recorded["read"][fmt]
    snaps, sim = recorded["snaps"], recorded["sim"]
    assert set(conns) == set(TOPICS)
    assert {t: c.msgtype for t, c in conns.items()} == TOPICS
    counts = {t: sum(1 for m in msgs if m[0] == t) for t in TOPICS}
    steps = len(snaps) - 1
    assert sim.replans >= 5 and sim.status == "reached"
    assert counts == {
        "/scan": steps,
        "/cmd_vel": steps + 1,  # + the start at t = 0
        "/odom": steps + 1,
        "/tf": steps + 1,
        "/global_path": sim.plan_version,
        "/goal": 1,
        "/tf_static": 1,
        "/map": 1,  # the map, once (it does not change)
    }
    if fmt == "ros1":
        assert conns["/tf_static"].ext.latching == 1
        assert conns["/map"].ext.latching == 1
        assert conns["/tf"].ext.latching is None
        # The well-known ROS 1 md5 sums, so ROS 1 tools accept the bag.
        assert conns["/tf"].digest == "94810edda583a504dfda3829e70d7eec"
        assert conns["/odom"].digest == "cd5e73d190d741a2f92e81eda573aca7"
        assert conns["/scan"].digest == "90c7ef2dc6895d81024acba2ac42f369"
    else:
        for latched in ("/tf_static", "/map"):
            qos = conns[latched].ext.offered_qos_profiles
            assert [q.durability.name for q in qos] == ["TRANSIENT_LOCAL"]
        assert [q.durability.name for q in conns["/scan"].ext.offered_qos_profiles] == ["VOLATILE"]


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_timestamps_and_frames(recorded: dict[str, Any], fmt: str) -> None:
    _, msgs = recorded["read"][fmt]
    times = [ns for _, ns, _ in msgs]
    assert times == sorted(times)
    assert times[0] == EPOCH_NS
    for topic, ns, msg in msgs:
        if topic in HEADERED:
            assert _ns(msg.header.stamp) == ns, topic
        if topic in ("/tf", "/tf_static"):
            assert all(_ns(tf.header.stamp) == ns for tf in msg.transforms)
        if topic == "/scan":
            assert msg.header.frame_id == "base_scan"
        elif topic == "/global_path":
            assert msg.header.frame_id == "map"
            assert {p.header.frame_id for p in msg.poses} == {"map"}
            assert all(_ns(p.header.stamp) == ns for p in msg.poses)
        elif topic in ("/goal", "/map"):
            assert msg.header.frame_id == "map"
        elif topic == "/odom":
            assert (msg.header.frame_id, msg.child_frame_id) == ("odom", "base_link")
        elif topic == "/tf":
            pairs = [(tf.header.frame_id, tf.child_frame_id) for tf in msg.transforms]
            assert pairs == [("map", "odom"), ("odom", "base_link")]
            ident = msg.transforms[0].transform
            assert (ident.translation.x, ident.translation.y, ident.rotation.w) == (0, 0, 1)
        elif topic == "/tf_static":
            pairs = [(tf.header.frame_id, tf.child_frame_id) for tf in msg.transforms]
            assert pairs == [("base_link", "base_scan")]
    for per_topic in TOPICS:
        t = [ns for topic, ns, _ in msgs if topic == per_topic]
        assert t == sorted(t)


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_odometry_scans_and_paths_equal_the_simulation(recorded: dict[str, Any], fmt: str) -> None:
    _, msgs = recorded["read"][fmt]
    snaps, sim = recorded["snaps"], recorded["sim"]
    odom = [(ns, m) for topic, ns, m in msgs if topic == "/odom"]
    log = sim.log.view()
    assert len(odom) == len(snaps) == len(log)
    for (ns, m), snap, row in zip(odom, snaps, log, strict=True):
        assert ns == EPOCH_NS + round(snap.t * 1e9)
        pos = m.pose.pose.position
        assert (pos.x, pos.y, pos.z) == (snap.pose.x, snap.pose.y, 0.0)  # float64: exact
        assert (pos.x, pos.y) == (row[1], row[2])
        assert _yaw(m.pose.pose.orientation) == pytest.approx(snap.pose.theta, abs=1e-12)
        assert m.twist.twist.linear.x == snap.twist.v
        assert m.twist.twist.angular.z == snap.twist.w
    tfs = [m for topic, _, m in msgs if topic == "/tf"]
    for m, snap in zip(tfs, snaps, strict=True):
        tr = m.transforms[1].transform.translation
        assert (tr.x, tr.y) == (snap.pose.x, snap.pose.y)
    cmd = [m for topic, _, m in msgs if topic == "/cmd_vel"]
    assert [(c.linear.x, c.angular.z) for c in cmd] == [(s.twist.v, s.twist.w) for s in snaps]

    scans = [(ns, m) for topic, ns, m in msgs if topic == "/scan"]
    assert len(scans) == len(snaps) - 1
    saw_inf = False
    for (ns, m), snap in zip(scans, snaps[1:], strict=True):
        ref = snap.scan
        assert ns == EPOCH_NS + round(ref.stamp * 1e9)
        np.testing.assert_array_equal(m.ranges, ref.ranges.astype(np.float32))
        saw_inf |= bool(np.isinf(m.ranges).any())
        assert m.range_min == np.float32(ref.range_min)
        assert m.range_max == np.float32(ref.range_max)
        assert m.angle_min == np.float32(ref.angle_min)
        assert m.angle_increment == np.float32(ref.angle_increment)
    assert saw_inf

    paths = [(ns, m) for topic, ns, m in msgs if topic == "/global_path"]
    new_plans = [
        s for i, s in enumerate(snaps) if i and s.plan_version != snaps[i - 1].plan_version
    ]
    assert len(paths) == len(new_plans) == sim.plan_version
    for (ns, m), snap in zip(paths, new_plans, strict=True):
        xy = np.array([(p.pose.position.x, p.pose.position.y) for p in m.poses])
        np.testing.assert_array_equal(xy, snap.path)
        assert ns == EPOCH_NS + round(snap.scan.stamp * 1e9)  # planned at the step's start
    goal = next(m for topic, _, m in msgs if topic == "/goal")
    assert (goal.pose.position.x, goal.pose.position.y) == tuple(snaps[0].goal)


@pytest.mark.parametrize("fmt", list(FORMATS))
def test_analyze_matches_the_simulation(recorded: dict[str, Any], fmt: str) -> None:
    snaps, sim, m = recorded["snaps"], recorded["sim"], recorded["metrics"]
    a = analyze_bag(recorded["dir"] / FORMATS[fmt])
    assert a.missing_topics == ()
    assert a.distance == pytest.approx(m.distance, abs=1e-6)
    assert a.path_points == len(snaps[-1].path)
    assert a.replans == sim.replans == m.replans
    # time to goal: from the first plan (t = 0) to the first pose within the goal tolerance,
    # the simulator's own time to goal.
    assert sim.status == "reached" and a.goal_reached is True
    assert m.time_to_goal is not None
    assert a.time_to_goal == pytest.approx(m.time_to_goal, abs=1e-9)
    gx, gy = snaps[-1].goal
    pose = snaps[-1].pose
    assert a.final_goal_distance == pytest.approx(math.hypot(gx - pose.x, gy - pose.y))
    assert a.final_goal_distance <= a.goal_tolerance == 0.1
    valid = [
        r[np.isfinite(r) & (r >= s.scan.range_min) & (r <= s.scan.range_max)]
        for s in snaps[1:]
        for r in [s.scan.ranges.astype(np.float32).astype(np.float64)]
    ]
    assert a.min_obstacle_distance == pytest.approx(float(min(v.min() for v in valid)))
    assert a.odom_frame == "odom" and a.path_frame == "map"
    np.testing.assert_array_equal(a.plot_xy, a.odom_xy)  # map -> odom is the identity
    d = a.to_dict()
    for key in (
        "path_points",
        "distance",
        "time_to_goal",
        "goal_reached",
        "min_obstacle_distance",
        "min_clearance",
        "robot_radius",
        "replans",
    ):
        assert d[key] == getattr(a, key)
    # the recorded map is the simulator's
    assert a.map_data is not None
    np.testing.assert_array_equal(a.map_data, sim.grid.data)
    geometry = (sim.grid.origin[0], sim.grid.origin[1], sim.grid.resolution)
    assert a.map_geometry == pytest.approx(geometry, rel=1e-6)  # resolution: float32


@pytest.mark.slow
def test_record_run_and_goal_changes(tmp_path: Path) -> None:
    sim = _sim()
    out = tmp_path / "short"
    metrics = record_run(sim, out, max_steps=40)
    assert metrics == sim.metrics() and sim.k == 40
    assert sorted(p.name for p in tmp_path.iterdir()) == ["short"]  # no staging left behind
    assert {p.suffix for p in out.iterdir()} == {".yaml", ".mcap"}
    _, msgs = _read(out)
    assert sum(1 for t, _, _ in msgs if t == "/odom") == 41

    sim = _sim()
    with BagRecorder(tmp_path / "goals.bag") as rec:
        rec.record(sim.snapshot)
        for _ in range(20):
            sim.step()
            rec.record(sim.snapshot)
            rec.record(sim.snapshot)  # a repeated snapshot (paused studio) adds nothing
        sim.set_goal((4.0, 3.0))
        rec.record(sim.snapshot)  # goal moved while paused: only a /goal message
        for _ in range(20):
            sim.step()
            rec.record(sim.snapshot)
    assert rec.closed and rec.counts["/odom"] == 41
    _, msgs = _read(tmp_path / "goals.bag")
    goals = [(m.pose.position.x, m.pose.position.y) for t, _, m in msgs if t == "/goal"]
    assert goals == [(5.3, 2.0), (4.0, 3.0)]
    assert sum(1 for t, _, _ in msgs if t == "/global_path") == sim.plan_version == 2
    assert sum(1 for t, _, _ in msgs if t == "/scan") == 40
    times = [ns for _, ns, _ in msgs]
    assert times == sorted(times)


@pytest.mark.slow
def test_reset_keeps_bag_time_increasing(tmp_path: Path) -> None:
    sim = _sim()
    with BagRecorder(tmp_path / "reset", storage="sqlite3") as rec:
        rec.record(sim.snapshot)
        for _ in range(10):
            sim.step()
            rec.record(sim.snapshot)
        sim.reset()
        rec.record(sim.snapshot)
        for _ in range(10):
            sim.step()
            rec.record(sim.snapshot)
    _, msgs = _read(tmp_path / "reset")
    times = [ns for _, ns, _ in msgs]
    assert times == sorted(times)
    assert sum(1 for t, _, _ in msgs if t == "/odom") == 22
    assert sum(1 for t, _, _ in msgs if t == "/global_path") == 2  # re-planned after reset


# ------------------------------------------------------------------------ safety of writes


def test_storage_choice() -> None:
    assert storage_for("a/run.bag") == "ros1"
    assert storage_for("a/run") == "mcap"
    assert storage_for("a/run", "sqlite3") == "sqlite3"
    with pytest.raises(BagError, match="ROS 1"):
        storage_for("run.bag", "sqlite3")
    with pytest.raises(BagError, match="directory"):
        storage_for("run.mcap")
    with pytest.raises(BagError, match="ending in .bag"):
        storage_for("run", "ros1")
    assert storage_for("run.BAG", "ros1") == "ros1"
    with pytest.raises(BagError, match="unknown bag storage"):
        storage_for("run", "zip")
    # one of the named errors: the CLI and the studio catch either root
    assert issubclass(BagError, HybridPlannerError) and issubclass(BagError, ValueError)


@pytest.mark.slow
def test_refuses_to_overwrite(tmp_path: Path) -> None:
    target = tmp_path / "run.bag"
    target.write_bytes(b"precious")
    with pytest.raises(BagError, match=r"run\.bag: already exists; pass overwrite=True"):
        BagRecorder(target)
    with pytest.raises(BagError, match="already exists"):
        record_run(_sim(), target, max_steps=3)
    assert target.read_bytes() == b"precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.bag"]
    # not a bag: never replaced, not even with overwrite=True
    with pytest.raises(BagError, match=r"run\.bag: exists and is a file that is not a ROS 1 bag"):
        record_run(_sim(), target, max_steps=3, overwrite=True)
    assert target.read_bytes() == b"precious"
    target.write_bytes(b"")
    record_run(_sim(), target, max_steps=3, overwrite=True)
    assert target.read_bytes().startswith(b"#ROSBAG V2.0\n")
    record_run(_sim(), target, max_steps=3, overwrite=True)  # a bag replaces a bag
    folder = tmp_path / "dir"
    folder.mkdir()
    (folder / "old.txt").write_text("x")
    with pytest.raises(BagError, match=r"dir: exists and is a folder that is not a ROS 2 bag"):
        record_run(_sim(), folder, max_steps=3, overwrite=True)
    assert (folder / "old.txt").read_text() == "x"
    (folder / "old.txt").unlink()
    record_run(_sim(), folder, max_steps=3, overwrite=True)
    assert (folder / "metadata.yaml").is_file()
    record_run(_sim(), folder, max_steps=3, overwrite=True)  # a bag replaces a bag
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir", "run.bag"]


@pytest.mark.parametrize("name", ["failed.bag", "failed"])
def test_failed_recording_leaves_no_bag(tmp_path: Path, name: str) -> None:
    sim = _sim()
    with pytest.raises(RuntimeError, match="boom"), BagRecorder(tmp_path / name) as rec:
        rec.record(sim.snapshot)
        sim.step()
        rec.record(sim.snapshot)
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(BagError, match="aborted"):
        rec.close()

    def explode(_snap: Any) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        record_run(_sim(), tmp_path / name, on_step=explode)
    assert list(tmp_path.iterdir()) == []


def test_planner_imports_without_rosbags() -> None:
    code = (
        "import sys, planner.bag.record, planner.bag.analysis, planner.bag.plot, planner.cli.bag\n"
        "assert 'rosbags' not in sys.modules, 'rosbags imported eagerly'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


# ---------------------------------------------------------------- analysis of other bags


class _BagWriter:
    """A hand-made bag (no BagRecorder), as another recorder or a real robot would write."""

    def __init__(self, path: Path) -> None:
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        self.ros1 = path.suffix == ".bag"
        if self.ros1:
            from rosbags.rosbag1 import Writer as W1

            self.ts = get_typestore(Stores.ROS1_NOETIC)
            self.ts.register(
                get_types_from_msg(
                    "geometry_msgs/TransformStamped[] transforms\n", "tf2_msgs/msg/TFMessage"
                )
            )
            self.w: Any = W1(path)
        else:
            from rosbags.rosbag2 import Writer as W2

            self.ts = get_typestore(Stores.ROS2_HUMBLE)
            self.w = W2(path, version=9)
        self.w.open()
        self.conns: dict[str, Any] = {}
        self.T = self.ts.types

    def header(self, ns: int, frame: str) -> Any:
        stamp = self.T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        kw = {"seq": 0} if self.ros1 else {}
        return self.T["std_msgs/msg/Header"](stamp=stamp, frame_id=frame, **kw)

    def pose(self, x: float, y: float, yaw: float = 0.0) -> Any:
        T = self.T
        return T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](
                x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
            ),
        )

    def odom(self, ns: int, x: float, y: float, frame: str = "odom") -> Any:
        T = self.T
        v3 = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        return T["nav_msgs/msg/Odometry"](
            header=self.header(ns, frame),
            child_frame_id="base_footprint",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=self.pose(x, y), covariance=np.zeros(36)
            ),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=v3, angular=v3), covariance=np.zeros(36)
            ),
        )

    def write(self, topic: str, msgtype: str, ns: int, msg: Any) -> None:
        if topic not in self.conns:
            self.conns[topic] = self.w.add_connection(topic, msgtype, typestore=self.ts)
        ser = self.ts.serialize_ros1 if self.ros1 else self.ts.serialize_cdr
        self.w.write(self.conns[topic], ns, ser(msg, msgtype))

    def close(self) -> None:
        self.w.close()


T0 = 1_650_000_000 * 10**9


def test_missing_topics_are_reported(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "odom_only"
    w = _BagWriter(bag)
    for i in range(11):  # 1 m along x in 1 s, then it stands still for 0.5 s
        w.write(
            "/odom", "nav_msgs/msg/Odometry", T0 + i * 10**8, w.odom(T0 + i * 10**8, 0.1 * i, 0)
        )
    for i in range(11, 16):
        w.write("/odom", "nav_msgs/msg/Odometry", T0 + i * 10**8, w.odom(T0 + i * 10**8, 1.0, 0))
    w.close()
    a = analyze_bag(bag)
    assert a.missing_topics == ("/global_path", "/scan", "/goal")
    assert (a.path_points, a.replans, a.min_obstacle_distance) == (None, None, None)
    assert a.distance == pytest.approx(1.0)
    # no /goal and no path: there is no goal to time the arrival at
    assert (a.time_to_goal, a.goal_reached, a.final_goal_distance) == (None, None, None)
    rc = _cli(["bag", "analyze", str(bag), "--json", str(tmp_path / "m.json"), "--no-png"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "missing topics" in out and "/global_path, /scan, /goal" in out
    assert "min_obstacle_distance and min_clearance are null" in out
    data = json.loads((tmp_path / "m.json").read_text())
    assert data["path_points"] is None and data["replans"] is None
    assert data["min_obstacle_distance"] is None
    assert data["distance"] == pytest.approx(1.0) and data["time_to_goal"] is None
    assert "no goal in the bag" in out


def test_no_odometry_fails_clearly(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "goal_only.bag"
    w = _BagWriter(bag)
    msg = w.T["geometry_msgs/msg/PoseStamped"](header=w.header(T0, "map"), pose=w.pose(1, 2))
    w.write("/goal", "geometry_msgs/msg/PoseStamped", T0, msg)
    w.close()
    with pytest.raises(BagError, match=r"goal_only\.bag: no /odom topic"):
        analyze_bag(bag)
    assert _cli(["bag", "analyze", str(bag), "--no-png"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "no /odom topic" in err and "/goal" in err
    assert "Traceback" not in err


@pytest.mark.slow
def test_real_robot_style_bag(tmp_path: Path) -> None:
    """ROS 1 names, Nav2's /plan, odometry drifting from the map (map -> odom on /tf),
    invalid scan readings (0, nan, below range_min) and a /map under the plot."""
    bag = tmp_path / "robot.bag"
    w = _BagWriter(bag)
    T = w.T
    grid = np.zeros((40, 60), dtype=np.int8)
    grid[0, :] = grid[-1, :] = 100
    grid[:, 0] = grid[:, -1] = 100
    grid[25, 10:40] = 100  # a wall at y = 1.5 m, beside the path at y = 1
    grid[5:20, 45:50] = -1  # unknown
    info = T["nav_msgs/msg/MapMetaData"](
        map_load_time=T["builtin_interfaces/msg/Time"](sec=0, nanosec=0),
        resolution=0.1,
        width=60,
        height=40,
        origin=w.pose(-1.0, -1.0),
    )
    occ = T["nav_msgs/msg/OccupancyGrid"](header=w.header(T0, "map"), info=info, data=grid.ravel())
    w.write("/map", "nav_msgs/msg/OccupancyGrid", T0, occ)
    for k in range(2):
        ns = T0 + k * 10**9
        poses = [
            T["geometry_msgs/msg/PoseStamped"](header=w.header(ns, "map"), pose=w.pose(x, 1.0))
            for x in np.linspace(1.0 + k, 4.0, 4 - k)
        ]
        w.write(
            "/plan",
            "nav_msgs/msg/Path",
            ns,
            T["nav_msgs/msg/Path"](header=w.header(ns, "map"), poses=poses),
        )
    tf_msg = T["geometry_msgs/msg/TransformStamped"](
        header=w.header(T0, "map"),
        child_frame_id="odom",
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=1.0, y=1.0, z=0.0),
            rotation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        ),
    )
    w.write("/tf", "tf2_msgs/msg/TFMessage", T0, T["tf2_msgs/msg/TFMessage"](transforms=[tf_msg]))
    for i in range(31):
        ns = T0 + i * 10**8
        w.write("/odom", "nav_msgs/msg/Odometry", ns, w.odom(ns, 0.1 * i, 0.0))
        scan = T["sensor_msgs/msg/LaserScan"](
            header=w.header(ns, "laser"),
            angle_min=-1.0,
            angle_max=1.0,
            angle_increment=0.5,
            time_increment=0.0,
            scan_time=0.1,
            range_min=0.15,
            range_max=8.0,
            ranges=np.array([0.0, np.nan, 0.1, np.inf, 2.0 - 0.01 * i], dtype=np.float32),
            intensities=np.zeros(0, dtype=np.float32),
        )
        w.write("/scan", "sensor_msgs/msg/LaserScan", ns, scan)
    w.close()

    a = analyze_bag(bag, path_topic="/plan")
    assert a.kind == "ROS 1"
    assert a.missing_topics == ("/goal",)
    assert a.path_points == 3 and a.replans == 1
    assert a.distance == pytest.approx(3.0)
    # the goal is the end of the last plan, (4, 1) in the map frame; the odometry, moved there
    # by map -> odom, comes within the 0.1 m tolerance at x = 3.9 (2.9 s after the first plan)
    assert a.goal_reached is True and a.goal_xy == (4.0, 1.0)
    assert a.time_to_goal == pytest.approx(2.9)
    assert a.final_goal_distance == pytest.approx(0.0, abs=1e-9)
    assert analyze_bag(bag, path_topic="/plan", goal_tolerance=0.25).time_to_goal == (
        pytest.approx(2.8)
    )
    assert a.min_obstacle_distance == pytest.approx(np.float32(2.0 - 0.3), rel=1e-6)
    np.testing.assert_allclose(a.plot_xy, a.odom_xy + 1.0)  # drawn in the map frame
    assert a.map_data is not None and a.map_data.shape == (40, 60)
    assert a.goal_xy == (4.0, 1.0)
    png = render_trajectory_png(a, tmp_path / "robot.png")
    with Image.open(png) as im:
        assert im.format == "PNG" and im.width >= 640
        pixels = np.asarray(im.convert("RGB"))
    assert np.all(pixels == (95, 95, 95), axis=2).sum() > 1000  # the wall is drawn
    # A ROS 1 bag under another name (rosbags goes by the name) reads the same.
    other = tmp_path / "robot.BAG.orig"
    other.write_bytes(bag.read_bytes())
    assert analyze_bag(other, path_topic="/plan").distance == a.distance
    # Without the expected path topic, the paths are missing and the plot is only odometry.
    b = analyze_bag(bag)
    assert "/global_path" in b.missing_topics and b.path_points is None


# -------------------------------------------------------------------------- corrupt bags


def test_corrupt_bags_raise_bag_error(recorded: dict[str, Any], tmp_path: Path) -> None:
    good_ros1 = (recorded["dir"] / FORMATS["ros1"]).read_bytes()
    cases: dict[str, Path] = {}
    cases["truncated"] = tmp_path / "truncated.bag"
    cases["truncated"].write_bytes(good_ros1[: len(good_ros1) // 2])
    cases["random"] = tmp_path / "random.bag"
    cases["random"].write_bytes(np.random.default_rng(0).bytes(5000))
    garbage = tmp_path / "garbage_mcap"
    garbage.mkdir()
    src = recorded["dir"] / FORMATS["mcap"]
    (garbage / "metadata.yaml").write_text(
        (src / "metadata.yaml").read_text().replace("run_mcap.mcap", "garbage_mcap.mcap")
    )
    (garbage / "garbage_mcap.mcap").write_bytes(np.random.default_rng(1).bytes(5000))
    cases["garbage mcap"] = garbage
    truncated_mcap = tmp_path / "truncated_mcap"
    truncated_mcap.mkdir()
    (truncated_mcap / "metadata.yaml").write_text(
        (src / "metadata.yaml").read_text().replace("run_mcap.mcap", "truncated_mcap.mcap")
    )
    data = (src / "run_mcap.mcap").read_bytes()
    (truncated_mcap / "truncated_mcap.mcap").write_bytes(data[: len(data) // 3])
    cases["truncated mcap"] = truncated_mcap
    cases["no metadata"] = tmp_path / "no_metadata"
    cases["no metadata"].mkdir()
    (cases["no metadata"] / "x.mcap").write_bytes(b"\x89MCAP0\r\n")
    cases["bad yaml"] = tmp_path / "bad_yaml"
    cases["bad yaml"].mkdir()
    (cases["bad yaml"] / "metadata.yaml").write_text("rosbag2_bagfile_information: [oops\n")
    cases["other file"] = tmp_path / "notes.txt"
    cases["other file"].write_text("hello")
    cases["missing"] = tmp_path / "nowhere.bag"
    for what, path in cases.items():
        with pytest.raises(BagError) as info:
            analyze_bag(path)
        assert str(path) in str(info.value), what
        assert isinstance(info.value, HybridPlannerError)
    with pytest.raises(BagError, match="metadata.yaml"):
        analyze_bag(cases["no metadata"])
    with pytest.raises(BagError, match="no such bag"):
        analyze_bag(cases["missing"])


def test_cli_on_corrupt_bag_prints_one_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.bag"
    bad.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 100)
    assert _cli(["bag", "analyze", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {bad}") and err.count("\n") == 1
    assert not (tmp_path / "bad_trajectory.png").exists()


# ------------------------------------------------------------------------------------ CLI


def _cli(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="hybrid-planner")
    sub = ap.add_subparsers(dest="command", required=True)
    add_cli(sub)
    args = ap.parse_args(argv)
    return run_command(args)


@pytest.mark.slow
def test_cli_analyze_writes_json_and_png(
    recorded: dict[str, Any],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    bag = recorded["dir"] / FORMATS["mcap"]
    out_json = tmp_path / "metrics.json"
    out_png = tmp_path / "traj.png"
    assert _cli(["bag", "analyze", str(bag), "--json", str(out_json), "--png", str(out_png)]) == 0
    text = capsys.readouterr().out
    assert "distance" in text and "replans" in text and str(out_png) in text
    data = json.loads(out_json.read_text())
    m = recorded["metrics"]
    assert {"path_points", "distance", "time_to_goal", "min_obstacle_distance", "replans"} <= set(
        data
    )
    assert data["distance"] == pytest.approx(m.distance, abs=1e-6)
    assert data["replans"] == m.replans and data["missing_topics"] == []
    assert data["trajectory_png"] == str(out_png)
    with Image.open(out_png) as im:
        assert im.format == "PNG" and im.size[0] >= 640 and im.size[1] >= 200
        px = np.asarray(im.convert("RGB")).reshape(-1, 3).astype(int)
    for rgb in ((31, 97, 199), (235, 110, 0), (20, 150, 60), (210, 30, 40)):
        assert (np.abs(px - rgb).sum(axis=1) < 40).sum() > 20, rgb  # path, odom, start, goal
    # Default image names: beside a .bag file; in the current folder for a bag directory.
    monkeypatch.chdir(tmp_path)
    assert default_png_path(bag) == tmp_path / "run_mcap_trajectory.png"
    assert default_png_path(tmp_path / "x" / "run.bag") == tmp_path / "x" / "run_trajectory.png"
    assert _cli(["bag", "analyse", str(bag)]) == 0
    assert (tmp_path / "run_mcap_trajectory.png").is_file()
    ros1 = recorded["dir"] / FORMATS["ros1"]
    assert _cli(["bag", "analyze", str(ros1)]) == 0
    assert (recorded["dir"] / "run_trajectory.png").is_file()
    os.remove(recorded["dir"] / "run_trajectory.png")

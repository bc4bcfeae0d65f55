"""Hostile inputs for the rosbag recorder and ``bag analyze`` (issue 16 and our own pass):
interrupted and killed recordings, runs that never arrive, wrong topics and types, broken bags
of each storage, unwritable outputs."""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from planner.bag.analysis import analyze_bag
from planner.bag.plot import render_trajectory_png
from planner.bag.record import BagRecorder, record_run, remove_stale_staging, staging_pattern
from planner.bag.report import format_report
from planner.cli.bag import add_cli, add_record_arguments, record_options
from planner.cli.common import run_command
from planner.errors import BagError
from planner.sim.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[2]
WALL_GOAL = ROOT / "maps" / "scenarios" / "wall_goal.yaml"
OLD = time.time() - 3600.0


def _sim() -> Any:
    return load_scenario(WALL_GOAL).make_simulator()


def _cli(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="hybrid-planner")
    sub = ap.add_subparsers(dest="command", required=True)
    add_cli(sub)
    return run_command(ap.parse_args(argv))


def _stale(folder: Path, name: str) -> Path:
    """A staging folder as a killed recording leaves it: no live lock, an hour old."""
    p = folder / name
    p.mkdir()
    (p / "run.bag").write_bytes(b"#ROSBAG V2.0\n half")
    (p / ".lock").write_bytes(b"")
    os.utime(p, (OLD, OLD))
    return p


@pytest.fixture(scope="module")
def short_bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """40 steps of wall_goal (the goal is not reached) in each storage."""
    out = tmp_path_factory.mktemp("short")
    bags = {"ros1": out / "short.bag", "mcap": out / "short_mcap", "sqlite3": out / "short_db"}
    for storage, p in bags.items():
        record_run(_sim(), p, storage=storage, max_steps=40)
    return bags


# ------------------------------------------------------------ 14: staging folders cleaned


def test_pattern_is_exactly_ours() -> None:
    pat = staging_pattern("run.bag")
    assert pat.fullmatch(".run.bag.a1b2_c3d.partial")
    for other in (
        "run.bag.a1b2c3d4.partial",  # no leading dot
        ".run.bag.a1b2c3.partial",  # 6 random characters
        ".runXbag.a1b2c3d4.partial",  # the dot is literal
        ".run.bag.a1b2c3d4.partial.keep",
        ".other.bag.a1b2c3d4.partial",
        ".run.bag.A1B2C3D4.partial",  # mkdtemp uses lower case
    ):
        assert not pat.fullmatch(other), other


@pytest.mark.slow
def test_stale_staging_removed_and_nothing_else(tmp_path: Path) -> None:
    target = tmp_path / "run.bag"
    stale = [
        _stale(tmp_path, n) for n in (".run.bag.k1ll3d00.partial", ".run.bag.zz_9abcd.partial")
    ]
    unlocked = tmp_path / ".run.bag.n0l0ck00.partial"  # killed before it took its lock
    unlocked.mkdir()
    os.utime(unlocked, (OLD, OLD))
    stale.append(unlocked)
    keep: list[Path] = []
    for name in (
        ".run.bag.short.partial",
        "run.bag.k1ll3d00.partial",
        ".other.bag.k1ll3d00.partial",
        ".run.bag.k1ll3d00.partial.keep",
    ):
        keep.append(_stale(tmp_path, name))
    as_file = tmp_path / ".run.bag.f1lef1le.partial"
    as_file.write_text("a file, not one of our folders")
    keep.append(as_file)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "precious").write_text("x")
    link = tmp_path / ".run.bag.l1nkl1nk.partial"
    link.symlink_to(elsewhere, target_is_directory=True)
    keep.append(link)
    fresh = tmp_path / ".run.bag.fr3sh000.partial"  # no lock yet, just made: being created
    fresh.mkdir()
    keep.append(fresh)
    # a live recording of the same target
    with BagRecorder(tmp_path / "run.bag", overwrite=True) as live:
        live_staging = live._staging
        assert staging_pattern("run.bag").fullmatch(live_staging.name)
        live.record(_sim().snapshot)
        assert all(not p.exists() for p in stale)  # the stale ones went when it opened
        # a second recorder of the same target leaves the live one's folder alone
        with BagRecorder(tmp_path / "run.bag", overwrite=True) as second:
            second.record(_sim().snapshot)
            assert live_staging.is_dir()
            assert remove_stale_staging(target) == []
    assert all(os.path.lexists(p) for p in keep)
    assert (elsewhere / "precious").read_text() == "x"
    assert target.is_file()
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted([p.name for p in keep] + ["elsewhere", "run.bag"])


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT, signal.SIGKILL])
def test_interrupted_cli_run_leaves_no_bag_and_a_rerun_works(tmp_path: Path, sig: int) -> None:
    """``hybrid-planner run --bag`` stopped mid-run: SIGTERM / SIGINT leave nothing; SIGKILL
    leaves a staging folder (nothing can run), which the next recording removes."""
    out = tmp_path / "run.bag"
    code = (
        "import sys, time\n"
        "from planner.cli.main import main\n"
        "import planner.sim.simulator as s\n"
        "step = s.Simulator.step\n"
        "def slow(self):\n"
        "    time.sleep(0.01)\n"
        "    step(self)\n"
        "s.Simulator.step = slow\n"
        f"sys.exit(main(['run', {str(WALL_GOAL)!r}, '--bag', {str(out)!r}]))\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    pattern = staging_pattern(out.name)
    deadline = time.monotonic() + 30
    while not any(pattern.fullmatch(p.name) for p in tmp_path.iterdir()):
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.02)
    time.sleep(0.5)  # well into the run
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=30)
    assert not out.exists()
    left = [p for p in tmp_path.iterdir() if pattern.fullmatch(p.name)]
    if sig == signal.SIGKILL:
        assert proc.returncode == -signal.SIGKILL and len(left) == 1
    else:
        assert proc.returncode == 130, err
        assert b"Traceback" not in err and err.strip().endswith(b"interrupted")
        assert left == []
    # the next run records the bag, and the killed run's folder is gone
    record_run(_sim(), out, max_steps=5)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.bag"]
    assert analyze_bag(out).distance >= 0


# ------------------------------------------------------- 16: time to goal only if reached


@pytest.mark.parametrize("storage", ["ros1", "mcap", "sqlite3"])
def test_no_time_to_goal_when_not_reached(
    short_bags: dict[str, Path], storage: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sim = _sim()
    for _ in range(40):
        sim.step()
    a = analyze_bag(short_bags[storage])
    assert sim.status != "reached"
    assert a.time_to_goal is None and a.goal_reached is False
    expected = math.hypot(sim.goal[0] - sim.robot.pose.x, sim.goal[1] - sim.robot.pose.y)
    assert a.final_goal_distance == pytest.approx(expected)
    assert a.final_goal_distance > a.goal_tolerance
    assert "not reached (ends" in format_report(a)
    out_json = tmp_path / "m.json"
    assert _cli(["bag", "analyze", str(short_bags[storage]), "--json", str(out_json)]) == 0
    text = capsys.readouterr().out
    line = next(x for x in text.splitlines() if x.startswith("time to goal"))
    assert "not reached" in line and f"{expected:.3f} m from the goal" in line
    data = json.loads(out_json.read_text())
    assert data["time_to_goal"] is None and data["goal_reached"] is False
    assert data["final_goal_distance"] == pytest.approx(expected)
    png = Path(data["trajectory_png"])
    assert png.is_file()
    png.unlink()


# ------------------------------------------------------------------- 19: clear messages


def test_overwrite_refusal_names_the_cli_flag(tmp_path: Path) -> None:
    ap = argparse.ArgumentParser()
    add_record_arguments(ap)
    target = tmp_path / "run.bag"
    record_run(_sim(), target, max_steps=1)
    before = target.read_bytes()
    args = ap.parse_args(["--bag", str(target)])
    with pytest.raises(BagError, match=r"already exists; add --bag-overwrite to replace it"):
        record_run(_sim(), args.bag, **record_options(args))
    assert target.read_bytes() == before
    args = ap.parse_args(["--bag", str(target), "--bag-overwrite"])
    record_run(_sim(), args.bag, max_steps=2, **record_options(args))
    assert target.read_bytes().startswith(b"#ROSBAG V2.0\n")


def test_topic_with_the_wrong_type_is_named(
    short_bags: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    bag = short_bags["mcap"]
    a = analyze_bag(bag, scan_topic="/odom")  # /odom is odometry, still used as such
    assert a.missing_topics == ()
    assert a.wrong_type_topics == {"/odom": ("nav_msgs/msg/Odometry", "sensor_msgs/msg/LaserScan")}
    assert a.distance > 0 and a.min_obstacle_distance is None and a.min_clearance is None
    assert _cli(["bag", "analyze", str(bag), "--scan-topic", "/odom", "--no-png"]) == 0
    out = capsys.readouterr().out
    assert "/odom is missing" not in out and "missing topics         none" in out
    assert "/odom is nav_msgs/msg/Odometry, not sensor_msgs/msg/LaserScan" in out
    assert "the scan topic (--scan-topic) must be sensor_msgs/msg/LaserScan" in out
    # the odometry topic with the wrong type: the error says so, not "missing"
    assert _cli(["bag", "analyze", str(bag), "--odom-topic", "/scan", "--no-png"]) == 2
    err = capsys.readouterr().err
    assert "/scan has type sensor_msgs/msg/LaserScan, but the odometry topic must be" in err
    assert _cli(["bag", "analyze", str(bag), "--odom-topic", "/nope", "--no-png"]) == 2
    err = capsys.readouterr().err
    assert "no /nope topic" in err and err.count("\n") == 1


@pytest.mark.parametrize(
    ("name", "data"),
    [
        ("eight.mcap", b"\x89MCAP0\r\n"),  # the magic only
        ("empty.mcap", b""),
        ("magic.bag", b"#ROSBAG V2.0\n"),
        ("empty.bag", b""),
        ("empty.db3", b""),
        ("header.db3", b"SQLite format 3\x00"),
        ("random.db3", bytes(range(256)) * 8),
    ],
)
def test_tiny_and_empty_bag_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], name: str, data: bytes
) -> None:
    p = tmp_path / name
    p.write_bytes(data)
    with pytest.raises(BagError) as info:
        analyze_bag(p)
    msg = str(info.value)
    assert msg.startswith(f"{p}: not a") and "ord()" not in msg, msg
    assert _cli(["bag", "analyze", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {p}: not a") and err.count("\n") == 1
    assert "Traceback" not in err and "ord()" not in err
    assert sorted(x.name for x in tmp_path.iterdir()) == [name]  # no PNG


def test_eight_byte_mcap_says_truncated(tmp_path: Path) -> None:
    p = tmp_path / "eight.mcap"
    p.write_bytes(b"\x89MCAP0\r\n")
    with pytest.raises(BagError, match=r"eight\.mcap: not a valid bag: .*truncated or corrupt"):
        analyze_bag(p)


def _copy_truncated(src: Path, dst: Path, fraction: float) -> Path:
    """A copy of a bag (file or directory) with its data file cut to ``fraction``."""
    if src.is_file():
        data = src.read_bytes()
        dst.write_bytes(data[: int(len(data) * fraction)])
        return dst
    dst.mkdir()
    for f in src.iterdir():
        data = f.read_bytes()
        if f.suffix in (".mcap", ".db3"):
            data = data[: int(len(data) * fraction)]
        (dst / f.name).write_bytes(data)
    return dst


@pytest.mark.parametrize("storage", ["ros1", "mcap", "sqlite3"])
@pytest.mark.parametrize("fraction", [0.0, 0.05, 0.5, 0.97])
def test_truncated_bags_of_each_storage(
    short_bags: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    storage: str,
    fraction: float,
) -> None:
    src = short_bags[storage]
    bag = _copy_truncated(src, tmp_path / src.name, fraction)
    rc = _cli(["bag", "analyze", str(bag), "--no-png"])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    if rc == 2:
        assert captured.err.startswith(f"error: {bag}") and captured.err.count("\n") == 1
    else:  # a reader that recovers what is there: a plain report
        assert rc == 0 and "distance" in captured.out


def test_directory_that_is_not_a_bag(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    d = tmp_path / "photos"
    d.mkdir()
    (d / "cat.jpg").write_bytes(b"\xff\xd8")
    assert _cli(["bag", "analyze", str(d)]) == 2
    err = capsys.readouterr().err
    assert "not a ROS 2 bag" in err and "cat.jpg" in err and err.count("\n") == 1
    # metadata.yaml naming a file that is not there
    e = tmp_path / "lost"
    e.mkdir()
    (e / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 8\n  storage_identifier: mcap\n"
        "  relative_file_paths: [lost_0.mcap]\n"
    )
    assert _cli(["bag", "analyze", str(e)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {e}") and err.count("\n") == 1 and "Traceback" not in err


def test_unwritable_outputs(
    short_bags: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # a recording into a folder that cannot be written: one clear error, nothing left
    ro = tmp_path / "ro"
    ro.mkdir()
    real_access = os.access
    monkeypatch.setattr(
        os, "access", lambda p, m, **kw: False if Path(p) == ro else real_access(p, m, **kw)
    )
    with pytest.raises(BagError, match=r"ro/run\.bag: cannot create the bag here: .*not writable"):
        BagRecorder(ro / "run.bag")
    monkeypatch.undo()
    assert list(ro.iterdir()) == []
    # a file where the folder should be
    (tmp_path / "afile").write_text("x")
    with pytest.raises(BagError, match="cannot create the bag here"):
        BagRecorder(tmp_path / "afile" / "run.bag")
    # bag analyze with a PNG or JSON path that cannot be written
    bag = short_bags["ros1"]
    assert _cli(["bag", "analyze", str(bag), "--png", str(tmp_path / "afile" / "t.png")]) == 2
    err = capsys.readouterr().err
    assert "cannot write the trajectory image" in err and err.count("\n") == 1
    args = ["bag", "analyze", str(bag), "--no-png", "--json", str(tmp_path / "afile" / "m.json")]
    assert _cli(args) == 2
    err = capsys.readouterr().err
    assert "cannot write the JSON" in err and err.count("\n") == 1


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_folder_for_real(tmp_path: Path) -> None:
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(BagError, match="cannot create the bag here"):
            record_run(_sim(), ro / "run", max_steps=2)
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


def test_bad_analysis_options(short_bags: dict[str, Path]) -> None:
    with pytest.raises(BagError, match="goal tolerance must be a finite number"):
        analyze_bag(short_bags["mcap"], goal_tolerance=float("nan"))
    with pytest.raises(BagError, match="robot radius must be a finite number"):
        analyze_bag(short_bags["mcap"], robot_radius=-1.0)


# --------------------------------------------------------- 13: /map and the clearance


def test_map_is_recorded_and_drawn(short_bags: dict[str, Path], tmp_path: Path) -> None:
    sim = _sim()
    for storage, bag in short_bags.items():
        a = analyze_bag(bag)
        assert a.topics["/map"] == ("nav_msgs/msg/OccupancyGrid", 1), storage
        assert a.map_data is not None
        np.testing.assert_array_equal(a.map_data, sim.grid.data)
    png = render_trajectory_png(a, tmp_path / "t.png")
    with Image.open(png) as im:
        pixels = np.asarray(im.convert("RGB"))
    assert np.all(pixels == (95, 95, 95), axis=2).sum() > 500  # the walls


def test_map_change_is_recorded(tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    sim = _sim()
    other = type(sim.grid)(
        np.zeros_like(sim.grid.data), resolution=sim.grid.resolution, origin=sim.grid.origin
    )
    with BagRecorder(tmp_path / "maps") as rec:
        rec.record(sim.snapshot, sim.grid)
        sim.step()
        rec.record(sim.snapshot, sim.grid)  # same map: nothing new
        sim.step()
        rec.record(sim.snapshot, other)  # a new map
    with AnyReader([tmp_path / "maps"]) as r:
        n = sum(1 for c, _, _ in r.messages() if c.topic == "/map")
    assert n == 2 and rec.counts["/map"] == 2


def test_clearance_is_from_the_surface(tmp_path: Path) -> None:
    """A laser 0.2 m ahead of base_link sees a wall 1 m ahead of the laser: 1.2 m from the
    centre, 1.2 - r from the surface (the studio's clearance)."""
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    t0 = 1_650_000_000 * 10**9

    def header(ns: int, frame: str) -> Any:
        st = T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)
        return T["std_msgs/msg/Header"](stamp=st, frame_id=frame)

    v0 = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    q0 = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    bag = tmp_path / "laser_ahead"
    with Writer(bag, version=9) as w:
        conns = {
            t: w.add_connection(t, m, typestore=ts)
            for t, m in (
                ("/odom", "nav_msgs/msg/Odometry"),
                ("/scan", "sensor_msgs/msg/LaserScan"),
                ("/tf_static", "tf2_msgs/msg/TFMessage"),
            )
        }
        tf = T["geometry_msgs/msg/TransformStamped"](
            header=header(t0, "base_link"),
            child_frame_id="laser",
            transform=T["geometry_msgs/msg/Transform"](
                translation=T["geometry_msgs/msg/Vector3"](x=0.2, y=0.0, z=0.1), rotation=q0
            ),
        )
        msg = T["tf2_msgs/msg/TFMessage"](transforms=[tf])
        w.write(conns["/tf_static"], t0, ts.serialize_cdr(msg, "tf2_msgs/msg/TFMessage"))
        for i in range(3):
            ns = t0 + i * 10**8
            odom = T["nav_msgs/msg/Odometry"](
                header=header(ns, "odom"),
                child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](
                    pose=T["geometry_msgs/msg/Pose"](
                        position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=0.0),
                        orientation=q0,
                    ),
                    covariance=np.zeros(36),
                ),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](linear=v0, angular=v0),
                    covariance=np.zeros(36),
                ),
            )
            w.write(conns["/odom"], ns, ts.serialize_cdr(odom, "nav_msgs/msg/Odometry"))
            scan = T["sensor_msgs/msg/LaserScan"](
                header=header(ns, "laser"),
                angle_min=-math.pi / 2,
                angle_max=math.pi / 2,
                angle_increment=math.pi / 2,
                time_increment=0.0,
                scan_time=0.1,
                range_min=0.05,
                range_max=8.0,
                ranges=np.array([1.1, 1.0, 1.1], dtype=np.float32),  # right, ahead, left
                intensities=np.zeros(0, dtype=np.float32),
            )
            w.write(conns["/scan"], ns, ts.serialize_cdr(scan, "sensor_msgs/msg/LaserScan"))
    a = analyze_bag(bag, robot_radius=0.15)
    assert a.min_obstacle_distance == pytest.approx(1.0)  # from the laser
    # sideways points: hypot(0.2, 1.1) = 1.118 from the centre, nearer than 1.2 ahead
    assert a.min_clearance == pytest.approx(math.hypot(0.2, 1.1) - 0.15, abs=1e-6)
    assert a.clearance_from == "surface" and a.robot_radius == 0.15
    d = a.to_dict()
    assert d["min_clearance"] == a.min_clearance and d["robot_radius"] == 0.15
    assert "surface" in d["clearance_definition"]
    text = format_report(a)
    assert "from the robot's surface" in text and "radius 0.15 m" in text
    # the default radius is the stack's robot_radius
    assert analyze_bag(bag).robot_radius == _sim().params.robot.robot_radius


def test_overwrite_never_replaces_what_is_not_a_bag(tmp_path: Path) -> None:
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("years of work")
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    for target in (home, fifo):
        with pytest.raises(BagError, match="refusing to replace it with a bag"):
            record_run(_sim(), target, max_steps=2, overwrite=True)
    assert (home / "thesis.tex").read_text() == "years of work" and fifo.exists()
    # a symbolic link is replaced by the bag; what it pointed to stays
    link = tmp_path / "latest.bag"
    link.symlink_to(home / "thesis.tex")
    record_run(_sim(), link, max_steps=2, overwrite=True)
    assert not link.is_symlink() and link.read_bytes().startswith(b"#ROSBAG V2.0\n")
    assert (home / "thesis.tex").read_text() == "years of work"


def test_fifo_is_not_read_as_a_bag(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo.bag"
    os.mkfifo(fifo)
    with pytest.raises(BagError, match=r"fifo\.bag: not a bag: not a regular file"):
        analyze_bag(fifo)  # used to block forever reading the header


@pytest.mark.slow
@pytest.mark.parametrize("storage", ["ros1", "mcap", "sqlite3"])
def test_bit_flipped_bags_never_traceback(
    short_bags: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str], storage: str
) -> None:
    """Random bytes changed in the data file: a report or one error line, no warnings (this
    suite turns warnings into errors), never a bare Python error text."""
    import random

    rng = random.Random(7)
    src = short_bags[storage]
    for trial in range(8):
        bag = _copy_truncated(src, tmp_path / f"{trial}_{src.name}", 1.0)
        files = [bag] if bag.is_file() else [f for f in bag.iterdir() if f.suffix != ".yaml"]
        data = bytearray(files[0].read_bytes())
        for _ in range(rng.choice([1, 20, 300])):
            data[rng.randrange(len(data))] = rng.randrange(256)
        files[0].write_bytes(bytes(data))
        png = tmp_path / f"{trial}.png"  # never the default beside a bag directory: the cwd
        rc = _cli(
            ["bag", "analyze", str(bag), "--json", str(tmp_path / "m.json"), "--png", str(png)]
        )
        captured = capsys.readouterr()
        assert "Traceback" not in captured.err
        if rc == 2:
            assert captured.err.startswith(f"error: {bag}") and captured.err.count("\n") == 1
        else:
            assert rc == 0
            json.loads((tmp_path / "m.json").read_text())  # strict JSON, also with garbage


def test_non_finite_odometry_is_ignored_and_named(tmp_path: Path) -> None:
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS2_HUMBLE)
    T = ts.types
    v0 = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)

    def odom(x: float) -> Any:
        header = T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=1, nanosec=0), frame_id="odom"
        )
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=x, y=0.0, z=0.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )
        return T["nav_msgs/msg/Odometry"](
            header=header,
            child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=v0, angular=v0),
                covariance=np.zeros(36),
            ),
        )

    bag = tmp_path / "nan_odom"
    with Writer(bag, version=9) as w:
        c = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        for i, x in enumerate([0.0, float("nan"), 1.0, float("inf")]):
            w.write(c, 10**9 + i, ts.serialize_cdr(odom(x), "nav_msgs/msg/Odometry"))
    a = analyze_bag(bag)
    assert a.distance == pytest.approx(1.0) and len(a.odom_xy) == 2
    assert any("2 messages with a non-finite position ignored" in n for n in a.notes)
    render_trajectory_png(a, tmp_path / "t.png")

"""Bags as timelines to replay (planner.bag.playback): our own recordings in both formats,
transforms into the map frame, and bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner.bag.playback import read_playback
from planner.bag.record import record_run
from planner.errors import BagError
from planner.sim.scenario import load_scenario

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module", params=["ros1", "mcap"])
def recorded(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    sc = load_scenario(REPO / "maps" / "scenarios" / "corridor.yaml")
    sim = sc.make_simulator()
    snaps = []
    out = tmp_path_factory.mktemp("pb") / ("run.bag" if request.param == "ros1" else "run")
    record_run(sim, out, storage=request.param, max_steps=120, on_step=snaps.append)
    return out, sc, snaps


def test_poses_scans_paths_and_map_come_back(recorded) -> None:
    path, sc, snaps = recorded
    pb = read_playback(path)
    assert pb.t.size >= 100 and np.all(np.diff(pb.t) >= 0)
    last = snaps[-1]
    x, y, yaw = pb.pose[-1]
    assert math.hypot(x - last.pose.x, y - last.pose.y) < 1e-6
    assert abs(math.remainder(yaw - last.pose.theta, 2 * math.pi)) < 1e-6
    assert pb.scans and pb.scans[-1].ranges.shape == last.scan.ranges.shape
    assert pb.paths and pb.paths[0].shape[1] == 2
    assert pb.goal is not None
    assert math.hypot(pb.goal[0] - last.goal[0], pb.goal[1] - last.goal[1]) < 1e-6
    assert pb.grid is not None and pb.grid.data.shape == sc.map.grid.data.shape
    # lookups at a time
    i = pb.index_at(pb.duration / 2)
    assert pb.t[i] <= pb.duration / 2 + 1e-9
    assert pb.scan_at(-1.0) is None and pb.path_at(pb.duration).shape[1] == 2
    assert pb.distance_to(pb.t.size - 1) == pytest.approx(last.distance, rel=0.02, abs=0.02)


def test_not_a_bag_is_one_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "x.bag"
    bad.write_bytes(b"#ROSBAG V2.0\n" + b"\x00" * 50)
    with pytest.raises(BagError, match="x.bag"):
        read_playback(bad)
    with pytest.raises(BagError):
        read_playback(tmp_path / "missing.mcap")

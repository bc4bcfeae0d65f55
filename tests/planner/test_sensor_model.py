"""The sensor model (issue 11, item 4): field of view, mounting offset, dropout, presets."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner.cli.main import main
from planner.config.params import Params, with_values
from planner.config.sensor_presets import SENSOR_PRESETS, apply_sensor_preset, sensor_preset
from planner.errors import ParameterError, ScenarioError
from planner.sim.lidar import LaserConfig, simulate_scan
from planner.sim.scenario import load_scenario, parse_scenario
from planner.sim.simulator import laser_config
from planner.types import Pose2D
from planner.world.grid import GridGeometry

ROOT = Path(__file__).resolve().parents[2]
GEOM = GridGeometry(60, 60, 0.1)


def _room() -> np.ndarray:
    occ = np.zeros((60, 60), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    occ[20:40, 40] = True  # a wall segment ahead (+x) of the centre
    return occ


def test_presets_are_valid_and_match_their_datasheets() -> None:
    assert set(SENSOR_PRESETS) == {"lds_01", "ust_10"}
    lds = apply_sensor_preset(Params(), "lds_01")
    assert lds == Params()  # the LDS-01 is the tree's default laser
    ust = laser_config(apply_sensor_preset(Params(), "ust_10"))
    assert ust.num_beams == 1081 and ust.range_max == 30.0
    assert math.degrees(ust.angle_max - ust.angle_min) == pytest.approx(270.0)
    assert math.degrees(ust.angle_increment) == pytest.approx(0.25)
    assert not ust.full_circle and ust.angles()[-1] == pytest.approx(ust.angle_max)
    lcfg = laser_config(lds)
    assert lcfg.full_circle and lcfg.num_beams == 360 and lcfg.range_max == 3.5
    # presets describe the sensor, not where a robot mounts it
    for p in SENSOR_PRESETS.values():
        assert not any("offset" in k or "dropout" in k for k in p.values)


def test_unknown_preset_is_one_line_naming_the_known_ones() -> None:
    with pytest.raises(ParameterError, match="did you mean 'ust_10'.*known: lds_01, ust_10"):
        sensor_preset("ust10")
    with pytest.raises(ParameterError) as info:
        sensor_preset(3)  # type: ignore[arg-type]
    assert "\n" not in str(info.value)


@pytest.mark.parametrize("key", ["simulation.angle_min", "simulation.angle_max"])
def test_field_of_view_outside_pi_is_refused_naming_the_key(key: str) -> None:
    with pytest.raises(ParameterError, match=key.replace(".", r"\.")) as info:
        with_values(Params(), {key: 3.5 if key.endswith("max") else -3.5})
    assert "\n" not in str(info.value)
    with pytest.raises(ParameterError, match="angle_min .* must be below .*angle_max"):
        with_values(Params(), {"simulation.angle_min": 1.0, "simulation.angle_max": 0.5})


def test_field_of_view_limits_what_is_seen() -> None:
    occ = _room()
    pose = Pose2D(3.0, 3.0, math.pi)  # facing away from the wall segment at x = 4.0
    full = simulate_scan(occ, GEOM, pose, LaserConfig(noise_std=0.0, range_max=10.0))
    front = LaserConfig(
        noise_std=0.0, range_max=10.0, num_beams=91, angle_min=-math.pi / 4, angle_max=math.pi / 4
    )
    scan = simulate_scan(occ, GEOM, pose, front)
    assert len(scan) == 91 and scan.angle_min == -math.pi / 4
    assert scan.angle_max == pytest.approx(math.pi / 4)
    # every beam of the forward cone hits the west wall (x = 0.1), none the segment behind
    pts = scan.points_world(pose)
    assert pts.shape == (91, 2) and np.allclose(pts[:, 0], 0.1, atol=1e-9)
    assert np.min(full.points_world(pose)[:, 0]) == pytest.approx(0.1)
    assert np.any(np.isclose(full.points_world(pose)[:, 0], 4.0))  # the segment behind


def test_mounting_offset_is_the_scan_from_the_sensor_pose() -> None:
    occ = _room()
    pose = Pose2D(2.5, 3.1, 0.3)
    mounted = LaserConfig(noise_std=0.0, offset_x=0.2, offset_y=-0.1, offset_yaw=math.pi / 2)
    sensor = mounted.sensor_pose(pose)
    c, s = math.cos(0.3), math.sin(0.3)
    assert (sensor.x, sensor.y) == pytest.approx((2.5 + 0.2 * c + 0.1 * s, 3.1 + 0.2 * s - 0.1 * c))
    assert sensor.theta == pytest.approx(0.3 + math.pi / 2)
    a = simulate_scan(occ, GEOM, pose, mounted)
    b = simulate_scan(occ, GEOM, sensor, LaserConfig(noise_std=0.0))
    np.testing.assert_array_equal(a.ranges, b.ranges)
    # the hits, placed from the sensor pose, lie on occupied cells' boundaries
    pts = a.points_world(sensor)
    d = pts - np.array([sensor.x, sensor.y])
    beyond = pts + 1e-6 * d / np.hypot(d[:, 0], d[:, 1])[:, None]
    ij = np.floor(beyond / 0.1).astype(int)
    assert pts.shape[0] > 250 and bool(np.all(occ[ij[:, 1], ij[:, 0]]))
    # from the robot's own pose the same ranges would land elsewhere
    assert not np.allclose(a.points_world(pose), pts)


def test_dropout_reads_nan_and_zero_dropout_keeps_the_random_stream() -> None:
    occ = _room()
    pose = Pose2D(3.0, 3.0, 0.0)
    cfg = LaserConfig(range_max=10.0)
    plain = simulate_scan(occ, GEOM, pose, cfg, rng=np.random.default_rng(5))
    same = simulate_scan(occ, GEOM, pose, LaserConfig(range_max=10.0, dropout=0.0),
                         rng=np.random.default_rng(5))  # fmt: skip
    np.testing.assert_array_equal(plain.ranges, same.ranges)
    dropped = simulate_scan(occ, GEOM, pose, LaserConfig(range_max=10.0, dropout=0.3),
                            rng=np.random.default_rng(5))  # fmt: skip
    nan = np.isnan(dropped.ranges)
    assert 0.2 < nan.mean() < 0.4
    np.testing.assert_array_equal(dropped.ranges[~nan], plain.ranges[~nan])  # same noise
    assert dropped.points_world(pose).shape[0] == int((~nan).sum())


def test_scenario_sensor_key_and_block_override(tmp_path: Path) -> None:
    base = {"map": str(ROOT / "maps" / "house.yaml"), "start": [-3.8, -0.4, 0], "goal": [3.3, -1.8]}
    sc = parse_scenario({**base, "sensor": "ust_10"}, source="s.yaml", base_dir=tmp_path)
    assert sc.params.laser.num_beams == 1081 and sc.params.laser.range_max == 30.0
    sc = parse_scenario(
        {**base, "sensor": "ust_10", "simulation": {"num_beams": 541}},
        source="s.yaml",
        base_dir=tmp_path,
    )
    assert sc.params.laser.num_beams == 541 and sc.params.laser.range_max == 30.0
    with pytest.raises(ScenarioError, match="s.yaml: key 'sensor': unknown sensor preset"):
        parse_scenario({**base, "sensor": "kinect"}, source="s.yaml", base_dir=tmp_path)


def test_house_with_the_hokuyo_mounted_off_centre_reaches_the_goal() -> None:
    sc = load_scenario(ROOT / "maps" / "scenarios" / "house.yaml")
    p = with_values(
        apply_sensor_preset(sc.params, "ust_10"),
        {"simulation.laser_offset_x": 0.08, "simulation.laser_offset_yaw": 0.0},
    )
    sim = sc.make_simulator(params=p)
    m = sim.run()
    assert sim.status == "reached", sim.message
    assert m.collisions == 0 and len(sim.scan.ranges) == 1081  # type: ignore[union-attr]
    snap = sim.snapshot  # what the studio draws the beams from
    assert snap.scan_pose is not None and snap.sensor_pose is not None
    th = snap.scan_pose.theta
    assert snap.sensor_pose.x == pytest.approx(snap.scan_pose.x + 0.08 * math.cos(th))
    assert snap.sensor_pose.y == pytest.approx(snap.scan_pose.y + 0.08 * math.sin(th))


def test_cli_run_sensor_option(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["run", str(ROOT / "maps" / "scenarios" / "corridor.yaml")]
    assert main([*argv, "--sensor", "ust_10"]) == 0
    assert main([*argv, "--sensor", "nope"]) == 2
    err = capsys.readouterr().err
    assert "unknown sensor preset 'nope'" in err and "Traceback" not in err

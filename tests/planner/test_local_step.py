"""The local navigator's one-call step (``planner.navigation.local_step``) must give, bit for
bit, what its separate steps give: the controller's compiled step, the velocity limits, the
collision predictor and the limits again; and the simulator's laser with its hits must be
the scan and ``points_world`` of it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import planner.navigation.local_navigator as ln
from planner.config.params import Params
from planner.config.values import with_values
from planner.control.kinematics import RobotLimits, limit_command, limit_twist
from planner.navigation.clearance import StaticClearance
from planner.navigation.local_navigator import LocalNavigator
from planner.navigation.local_step import CONSTS, STATE
from planner.sim.lidar import (
    LaserConfig,
    PreparedLaser,
    RayCaster,
    simulate_scan,
    simulate_scan_hits,
)
from planner.types import Pose2D, Twist2D
from planner.world.grid import OccupancyGrid


def _bits(a: object) -> object:
    """A comparable image: the bits of floats and arrays, recursively through dataclasses."""
    if a is None or isinstance(a, str | bool | int):
        return a
    if isinstance(a, tuple):
        return tuple(_bits(x) for x in a)
    if dataclasses.is_dataclass(a):
        return tuple((f.name, _bits(getattr(a, f.name))) for f in dataclasses.fields(a))
    return (np.shape(a), np.asarray(a, dtype=np.float64).tobytes())


def test_limit_twist_is_limit_command_bit_for_bit() -> None:
    rng = np.random.default_rng(3)
    special = [math.nan, math.inf, -math.inf, 0.0, -0.0]
    for _ in range(3000):
        lim = RobotLimits(
            radius=0.2,
            min_vel_x=-float(rng.uniform(0.0, 0.5)),
            max_vel_x=float(rng.uniform(0.0, 2.0)),
            max_vel_theta=float(rng.uniform(0.0, 3.0)),
            acc_lim_x=float(rng.uniform(0.1, 3.0)),
            decel_lim_x=float(rng.uniform(0.1, 3.0)),
            acc_lim_theta=float(rng.uniform(0.1, 5.0)),
        )
        vals = [
            float(rng.choice(special)) if rng.random() < 0.1 else float(rng.normal(scale=2.0))
            for _ in range(4)
        ]
        dt = float(rng.choice([0.0, 0.05, float(rng.uniform(0.0, 0.5))]))
        ref = limit_command(Twist2D(vals[0], vals[1]), Twist2D(vals[2], vals[3]), lim, dt)
        got = limit_twist(
            vals[0], vals[1], vals[2], vals[3], lim.min_vel_x, lim.max_vel_x,
            lim.max_vel_theta, lim.acc_lim_x, lim.decel_lim_x, lim.acc_lim_theta, dt,
        )  # fmt: skip
        assert _bits(tuple(float(x) for x in got)) == _bits((ref.v, ref.w)), (vals, dt)


def _room(rng: np.random.Generator) -> OccupancyGrid:
    data = np.zeros((60, 80), dtype=np.int8)
    data[0, :] = data[-1, :] = data[:, 0] = data[:, -1] = 100
    for _ in range(6):
        x, y = int(rng.integers(5, 70)), int(rng.integers(5, 50))
        data[y : y + int(rng.integers(2, 8)), x : x + int(rng.integers(2, 8))] = 100
    return OccupancyGrid(data, resolution=0.05, origin=(0.0, 0.0, 0.0))


def _params(rng: np.random.Generator, polygon: bool) -> Params:
    values: dict[str, object] = {
        "apf_local.visible_lookahead": bool(rng.random() < 0.7),
        "apf_local.adaptive_rho0": bool(rng.random() < 0.7),
        "apf_local.use_pid": bool(rng.random() < 0.7),
        "apf_local.lookahead": float(rng.uniform(0.3, 1.2)),
        "apf_local.collision_rollout": "path" if rng.random() < 0.7 else "twist",
        "apf_local.use_velocity_scaled_lookahead_dist": bool(rng.random() < 0.3),
        "apf_local.visible_lookahead_predicted": bool(rng.random() < 0.5),
    }
    if polygon:
        values["apf_local.footprint"] = "[[0.2, 0.15], [-0.15, 0.15], [-0.15, -0.15], [0.2, -0.15]]"
    return with_values(Params(), values)


@pytest.mark.parametrize("polygon", [False, True])
def test_the_one_call_step_equals_the_separate_steps(
    polygon: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Random plans, poses, speeds and laser points (near and far, with a moving disc now
    and then), steps in sequence so the filters, PID and progress carry: the navigator's
    one-call step and the same navigator taking its separate steps (the controller's
    ``step_inputs`` refused) agree on every command field and every piece of state."""
    rng = np.random.default_rng(11 + polygon)
    calls = [0]
    one_call = ln.local_step

    def counted(*args: object) -> object:
        calls[0] += 1
        return one_call(*args)

    monkeypatch.setattr(ln, "local_step", counted)
    taken = 0
    behaviours: set[str] = set()
    for case in range(25):
        grid = _room(rng)
        p = _params(rng, polygon)
        navs = [
            LocalNavigator(p, clearance=StaticClearance(grid, lethal_threshold=65))
            for _ in range(2)
        ]
        ref = navs[1]
        ref.controller.step_inputs = lambda *a, **k: None  # type: ignore[method-assign]
        n = int(rng.integers(2, 10))
        path = np.array([2.0, 1.5]) + np.cumsum(rng.normal(scale=0.4, size=(n, 2)), axis=0)
        for nav in navs:
            nav.set_goal(path[-1], float(rng.uniform(-3, 3)) if rng.random() < 0.3 else None)
            nav.set_plan(path)
        twist = Twist2D(float(rng.uniform(0.0, 1.0)), float(rng.uniform(-1.0, 1.0)))
        for step in range(12):
            k = int(rng.integers(0, n))
            pose = Pose2D(
                float(path[k, 0] + rng.normal(scale=0.2)),
                float(path[k, 1] + rng.normal(scale=0.2)),
                float(rng.uniform(-math.pi, math.pi)),
            )
            m = int(rng.integers(0, 120))
            hits = np.array([pose.x, pose.y]) + rng.normal(scale=0.7, size=(m, 2))
            if rng.random() < 0.3:  # a small moving cluster the tracker may pick up
                c = np.array([pose.x + 0.8 + 0.05 * step, pose.y])
                a = np.linspace(-1.2, 1.2, 9)
                hits = np.vstack([hits, c + 0.15 * np.stack([-np.cos(a), np.sin(a)], 1)])
            hits = np.ascontiguousarray(hits)
            cmds = [
                nav.compute(pose, twist, None, hits=hits.copy(), t=0.05 * step, dt=0.05)
                for nav in navs
            ]
            where = f"case {case} step {step}"
            assert _bits(cmds[0]) == _bits(cmds[1]), where
            a, b = (nav.controller for nav in navs)
            assert _bits((a.prev, a._f_filt, a.pid.integral, a.pid.prev, a.carrot_distance)) == (
                _bits((b.prev, b._f_filt, b.pid.integral, b.pid.prev, b.carrot_distance))
            ), where
            assert a.tracker is not None and b.tracker is not None
            assert _bits(a.tracker.progress_s) == _bits(b.tracker.progress_s), where
            twist = Twist2D(cmds[0].twist.v, cmds[0].twist.w)
            assert cmds[0].prediction is not None
            behaviours.add(cmds[0].prediction.behaviour)
            taken += 1
    # every step of the first navigator took the one call, the second never did
    assert calls[0] == taken == 25 * 12
    assert {"free", "slowdown", "stop"} <= behaviours, behaviours


def test_the_layouts_name_every_number() -> None:
    p = Params()
    nav = LocalNavigator(p)
    nav.set_goal(np.array([2.0, 0.0]), None)
    nav.set_plan(np.array([[0.0, 0.0], [2.0, 0.0]]))
    inputs = nav.controller.step_inputs(
        Pose2D(0.0, 0.0, 0.0), Twist2D(), dt=0.05, t_now=0.0, goal_checker=None,
        obstacle_points=np.zeros((0, 2)), beam_increment=None, sight_points=None,
    )  # fmt: skip
    assert inputs is not None
    assert len(inputs[0]) + 4 == len(STATE) == len(set(STATE))
    assert nav._step_consts().shape == (len(CONSTS),) and len(set(CONSTS)) == len(CONSTS)


def test_the_simulators_laser_gives_the_scan_and_its_hits() -> None:
    rng = np.random.default_rng(5)
    for case in range(40):
        grid = _room(rng)
        occ = grid.data >= 65
        caster = RayCaster(occ) if case % 2 else None
        cfg = LaserConfig(
            num_beams=int(rng.integers(1, 400)),
            noise_std=float(rng.choice([0.0, 0.01])),
            offset_x=float(rng.choice([0.0, 0.1])),
        )
        pose = Pose2D(float(rng.uniform(0.3, 3.7)), float(rng.uniform(0.3, 2.7)), 1.0 * case)
        xy = np.array([[pose.x + 0.5, pose.y]])
        kw = {"obstacles_xy": xy, "obstacles_r": np.array([0.1]), "stamp": 0.5, "caster": caster}
        ref = simulate_scan(occ, grid.geometry, pose, cfg, rng=np.random.default_rng(case), **kw)
        scan, hits = simulate_scan_hits(
            occ, grid.geometry, pose, cfg, rng=np.random.default_rng(case), **kw
        )
        assert _bits(scan) == _bits(ref)
        assert _bits(hits) == _bits(ref.points_world(cfg.sensor_pose(pose)))


def test_a_prepared_laser_scans_as_simulate_scan_does() -> None:
    """One PreparedLaser, many poses and obstacle sets (one RNG through them all): every scan
    and its hits are simulate_scan's and points_world's, and without hits the same scan."""
    rng = np.random.default_rng(9)
    grid = _room(rng)
    occ = grid.data >= 65
    cfg = LaserConfig(noise_std=0.01, dropout=0.05)
    laser = PreparedLaser(occ, grid.geometry, cfg, caster=RayCaster(occ))
    r1, r2 = np.random.default_rng(1), np.random.default_rng(1)
    for k in range(30):
        pose = Pose2D(float(rng.uniform(0.3, 3.7)), float(rng.uniform(0.3, 2.7)), 0.7 * k)
        xy = rng.uniform(0.0, 4.0, size=(k % 3, 2))
        radii = np.full(k % 3, 0.1)
        ref = simulate_scan(
            occ, grid.geometry, pose, cfg, obstacles_xy=xy, obstacles_r=radii, rng=r1,
            caster=laser.source[4], stamp=0.1 * k,
        )  # fmt: skip
        scan, hits = laser.scan(
            pose, obstacles_xy=xy, obstacles_r=radii, rng=r2, stamp=0.1 * k, with_hits=k % 2 == 0
        )
        assert _bits(scan) == _bits(ref), k
        if k % 2 == 0:
            assert _bits(hits) == _bits(ref.points_world(cfg.sensor_pose(pose))), k
        else:
            assert hits is None
    with pytest.raises(ValueError, match="pose must be finite"):
        laser.scan(Pose2D(math.nan, 0.0, 0.0))
    with pytest.raises(ValueError, match="occupied has shape"):
        PreparedLaser(occ[:-1], grid.geometry, cfg)


def test_the_polyline_test_keeps_its_answers() -> None:
    """The per-segment boxes skip only what the exact test rejects: random points near
    random polylines, radii of both signs (the test compares squares), against a
    brute-force copy of the exact test."""
    from planner.world.geometry import any_point_near_polyline

    def exact(points: np.ndarray, poly: np.ndarray, radius: float) -> bool:
        r2 = radius * radius
        x0, x1 = poly[:, 0].min() - radius, poly[:, 0].max() + radius
        y0, y1 = poly[:, 1].min() - radius, poly[:, 1].max() + radius
        for px, py in points:
            if px < x0 or px > x1 or py < y0 or py > y1:
                continue
            if len(poly) == 1:
                if (px - poly[0, 0]) ** 2 + (py - poly[0, 1]) ** 2 <= r2:
                    return True
                continue
            for (ax, ay), (qx, qy) in zip(poly[:-1], poly[1:], strict=True):
                bx, by = qx - ax, qy - ay
                l2 = bx * bx + by * by
                t = 0.0 if l2 <= 0.0 else ((px - ax) * bx + (py - ay) * by) / l2
                t = min(max(t, 0.0), 1.0)
                if (px - (ax + t * bx)) ** 2 + (py - (ay + t * by)) ** 2 <= r2:
                    return True
        return False

    rng = np.random.default_rng(21)
    for _ in range(400):
        poly = np.cumsum(rng.normal(size=(int(rng.integers(1, 6)), 2)), axis=0)
        pts = poly.mean(axis=0) + rng.normal(scale=2.0, size=(int(rng.integers(0, 20)), 2))
        radius = float(rng.uniform(-0.6, 0.6))
        assert any_point_near_polyline(pts, poly, radius) == exact(pts, poly, radius)
    corner = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]])
    assert any_point_near_polyline(np.array([[9.5, 5.0]]), corner, -0.5)


def test_a_bad_pose_is_named_before_a_bad_grid() -> None:
    grid = _room(np.random.default_rng(0))
    with pytest.raises(ValueError, match="pose must be finite"):
        simulate_scan(
            (grid.data >= 65)[:-1], grid.geometry, Pose2D(math.nan, 0.0, 0.0), LaserConfig()
        )

"""The seed's fixes, each shown on and off on the same scenario and seed, and the hybrid stack
on every bundled scenario and on real ROS maps."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from planner.config.params import with_values
from planner.sim.scenario import load_scenario, scenario_for_map

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "maps" / "scenarios"
ROSMAPS = ROOT.parent / "shared" / "bench-data" / "rosmaps"


def run(name: str, **overrides: object):
    sc = load_scenario(SCENARIOS / f"{name}.yaml")
    params = with_values(sc.params, overrides) if overrides else sc.params
    sim = sc.make_simulator(params=params)
    return sim.run(), sim


#: ``<name>_off.yaml`` shows ``<name>.yaml`` with its fix switched off (the obstacle layer):
#: it need not reach its goal.
FIX_OFF = sorted(p.stem for p in SCENARIOS.glob("*_off.yaml"))


@pytest.mark.parametrize(
    "name", sorted(p.stem for p in SCENARIOS.glob("*.yaml") if p.stem not in FIX_OFF)
)
def test_every_bundled_scenario_reaches_its_goal(name: str) -> None:
    m, sim = run(name)
    assert m.status == "reached", sim.message
    assert m.collisions == 0
    assert m.min_clearance > 0.0


@pytest.mark.parametrize("name", FIX_OFF)
def test_a_fix_off_scenario_runs_to_an_end_without_collision(name: str) -> None:
    assert (SCENARIOS / f"{name.removesuffix('_off')}.yaml").is_file()
    m, sim = run(name)
    assert m.status in ("reached", "stuck", "timeout"), sim.message
    assert m.collisions == 0


def test_fix1_pure_apf_is_trapped_by_the_u_but_the_hybrid_goes_round() -> None:
    hybrid, _ = run("u_trap")
    pure, sim = run("u_trap", **{"apf_local.follow_path": False})
    assert hybrid.status == "reached"
    assert pure.status in ("stuck", "timeout"), sim.message
    assert pure.stuck_events >= 1
    # Trapped inside the U: the pure APF robot never gets past the back bar (x = 5.2 m).
    assert sim.snapshot.trajectory[:, 0].max() < 5.2


def test_fix2_goal_next_to_a_wall_needs_the_goal_factor() -> None:
    off = {
        "apf_local.goal_factor": "off",
        "apf_local.final_approach_radius": 0.0,
        "apf_local.adaptive_rho0": False,
    }
    without, sim = run("wall_goal", **off)
    with_fix, _ = run("wall_goal", **{"apf_local.adaptive_rho0": False})
    assert without.status != "reached", "the wall's repulsion should hold the robot back"
    goal = sim.snapshot.goal
    closest = min(
        ((x - goal[0]) ** 2 + (y - goal[1]) ** 2) ** 0.5 for x, y in sim.snapshot.trajectory
    )
    assert closest > 0.1  # never within xy_goal_tolerance
    assert with_fix.status == "reached"


@pytest.mark.parametrize("factor", ["exp", "ge_cui"])
def test_fix2_each_goal_factor_alone_reaches_the_goal(factor: str) -> None:
    m, sim = run(
        "wall_goal",
        **{
            "apf_local.goal_factor": factor,
            "apf_local.final_approach_radius": 0.0,
            "apf_local.adaptive_rho0": False,
        },
    )
    assert m.status == "reached", sim.message


def test_fix3_inflation_keeps_clearance_above_the_robot_radius() -> None:
    inflated, _ = run("house")
    raw, sim = run("house", **{"inflation_layer.enabled": False})
    radius = sim.params.robot.robot_radius
    assert inflated.status == "reached"
    assert inflated.min_clearance > radius
    assert raw.min_clearance < inflated.min_clearance
    assert raw.status != "reached" or raw.min_clearance < radius


@pytest.mark.slow
def test_fix4_lowpass_and_pid_reduce_oscillation() -> None:
    smooth, _ = run("corridor")
    jerky, _ = run("corridor", **{"apf_local.use_lowpass": False, "apf_local.use_pid": False})
    assert smooth.status == "reached"
    assert jerky.oscillation > 5 * max(smooth.oscillation, 0.1)
    assert jerky.mean_abs_dw > 5 * smooth.mean_abs_dw


@pytest.mark.slow
def test_fix5_throttling_bounds_the_replans() -> None:
    storm, _ = run(
        "dynamic_corridor",
        **{"astar_global.planner_frequency": 10.0, "astar_global.min_replan_interval": 0.0},
    )
    throttled, sim = run("dynamic_corridor", **{"astar_global.planner_frequency": 10.0})
    interval = sim.params.global_planner.min_replan_interval
    assert throttled.status == "reached"
    assert throttled.replans <= throttled.sim_time / interval + 2
    assert storm.replans > 5 * throttled.replans


def test_fix5_default_replans_only_when_blocked() -> None:
    m, sim = run("dynamic_corridor")
    reasons = {e.reason for e in sim.events if e.kind == "replan"}
    assert m.status == "reached"
    assert m.replans >= 1  # the crossing obstacle does block the path
    assert reasons <= {"blocked", "stuck"}
    static, _ = run("corridor")
    assert static.replans == 0  # nothing blocks a static corridor: no replans at all


def test_adaptive_rho0_lets_the_robot_through_narrow_passages() -> None:
    path = ROSMAPS / "turtlebot3_world" / "map.yaml"
    if not path.is_file():
        pytest.skip(f"shared bench-data not present: {path}")
    sc = scenario_for_map(path)
    p = replace(sc.params, simulation=replace(sc.params.simulation, time_limit=120.0))
    on = sc.make_simulator(params=p).run()
    off = sc.make_simulator(params=with_values(p, {"apf_local.adaptive_rho0": False})).run()
    assert on.status == "reached"
    assert off.status != "reached" or off.time_to_goal > on.time_to_goal


ROS_MAPS = [
    "turtlebot3_world/map.yaml",
    "turtlebot3_world/tb3_sandbox.yaml",
    "depot/depot.yaml",
    "lse_arena/lse_arena.yaml",
]


@pytest.mark.slow
@pytest.mark.parametrize("rel", ROS_MAPS)
def test_hybrid_stack_crosses_real_ros_maps(rel: str) -> None:
    path = ROSMAPS / rel
    if not path.is_file():
        pytest.skip("shared bench-data not present")
    sc = scenario_for_map(path)
    dist = ((sc.start.x - sc.goal[0]) ** 2 + (sc.start.y - sc.goal[1]) ** 2) ** 0.5
    assert dist > 3.0  # start and goal far apart
    p = replace(sc.params, simulation=replace(sc.params.simulation, time_limit=400.0))
    sim = sc.make_simulator(params=p)
    m = sim.run()
    assert m.status == "reached", sim.message
    assert m.collisions == 0 and m.min_clearance > 0.0


def test_a_rectangular_robot_turns_to_pass_a_gap_its_circumscribed_disc_cannot() -> None:
    import math

    from planner.navigation.setup import robot_footprint

    poly, sim = run("narrow_gap")
    fp = robot_footprint(sim.params)
    assert fp.is_polygon and fp.inscribed_radius == pytest.approx(0.12)
    assert poly.status == "reached", sim.message
    assert poly.collisions == 0 and poly.min_clearance > 0.0
    hist = sim.history()  # t, x, y, theta, ...
    # it went through the gap (the wall is x in [3.0, 3.2), the gap y in [1.75, 2.25))
    inside = (hist[:, 1] > 2.9) & (hist[:, 1] < 3.3)
    assert inside.any()
    assert np.all((hist[inside, 2] > 1.75) & (hist[inside, 2] < 2.25))
    # ... aligned with the gap's axis (+x): it started facing +y and had to turn
    assert abs(hist[0, 3] - math.pi / 2) < 1e-3
    assert np.all(np.abs(hist[inside, 3]) < 0.5)
    # diagonally (45 deg) in the gap's middle the rectangle would touch the wall
    assert sim.clearance_at(np.array([3.1, 2.0]), math.pi / 4) < 0.0
    assert sim.clearance_at(np.array([3.1, 2.0]), 0.0) > 0.1
    # the disc around the rectangle (its circumscribed radius) does not fit the gap: the
    # planner (inscribed zone = that radius + safety_margin) finds no path at all
    disc, dsim = run(
        "narrow_gap",
        **{"apf_local.footprint": "[]", "apf_local.robot_radius": fp.circumscribed_radius},
    )
    assert disc.status == "no_path", dsim.message
    assert dsim.clearance_at(np.array([3.1, 2.0])) < 0.0

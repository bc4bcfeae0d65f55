"""The bundled world != map scenarios behave as they say (issue 11: 6): the unmapped box is
seen and driven round, the closed door sends the robot through the bedroom, the mapless run
through the clutter reaches its goal; each without a collision."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from planner.sim.scenario import load_scenario
from planner.sim.simulator import Simulator

SCENARIOS = Path(__file__).resolve().parents[2] / "maps" / "scenarios"


def run(name: str) -> Simulator:
    sim = load_scenario(SCENARIOS / f"{name}.yaml").make_simulator()
    sim.run()
    return sim


def test_every_capability_has_its_switch_on_and_off() -> None:
    for name in ("unmapped_box", "door_closed", "mapless_clutter"):
        on = load_scenario(SCENARIOS / f"{name}.yaml")
        off = load_scenario(SCENARIOS / f"{name}_off.yaml")
        assert on.params.obstacle_layer.use_obstacle_layer
        assert not off.params.obstacle_layer.use_obstacle_layer
        assert on.differs and off.differs
        assert on.world_grid().data.tolist() == off.world_grid().data.tolist()


@pytest.mark.slow
def test_the_unmapped_box_is_seen_and_avoided_without_collision() -> None:
    sc = load_scenario(SCENARIOS / "unmapped_box.yaml")
    (box,) = sc.unmapped
    sim = sc.make_simulator()
    first_plans: list[np.ndarray] = []
    while not sim.done:
        sim.step()
        if sim.plan is not None and not first_plans:
            first_plans.append(sim.plan.path.copy())
    assert sim.status == "reached" and sim.collisions == 0 and sim.min_clearance > 0.0
    # the first plan, on the map alone, ran through the box
    assert box.contains(first_plans[0]).any()
    # the laser saw it: a replan on the blocked path, on the obstacle layer
    assert any(e.kind == "replan" and e.reason == "blocked" for e in sim.events)
    assert sim.nav.layered is not None
    # the robot passed over the box (it fills y 0.4..1.2 at x 9.7..10.3)
    traj = sim.history()[:, 1:3]
    beside = traj[np.abs(traj[:, 0] - 10.0) < 0.3]
    assert beside.shape[0] > 0 and beside[:, 1].min() > 1.2


@pytest.mark.slow
def test_the_closed_door_sends_the_robot_through_the_bedroom() -> None:
    sim = run("door_closed")
    assert sim.status == "reached" and sim.collisions == 0
    assert sim.replans >= 1
    traj = sim.history()[:, 1:3]
    # the bedroom is the north-west room: x -4.6..-1, y 0.6..3.6 (the start is in the kitchen)
    in_bedroom = (traj[:, 0] < -1.0) & (traj[:, 1] > 1.0)
    assert in_bedroom.any()
    # never through the closed doorway (x -1.0..-0.9, y -0.6..0.4)
    at_door = (np.abs(traj[:, 0] + 0.95) < 0.2) & (traj[:, 1] < 0.5) & (traj[:, 1] > -0.7)
    assert not at_door.any()


@pytest.mark.slow
def test_the_mapless_run_reaches_the_goal() -> None:
    sc = load_scenario(SCENARIOS / "mapless_clutter.yaml")
    assert sc.mapless and (sc.known_grid().data == -1).all()
    sim = sc.make_simulator()
    sim.run()
    assert sim.status == "reached" and sim.collisions == 0 and sim.min_clearance > 0.0
    assert sim.nav.layered is not None
    seen = sim.nav.layered.layer.data
    assert (seen == 0).sum() > 1000 and (seen == 254).sum() > 100  # it built its own map

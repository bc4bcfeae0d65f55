"""Every key the studio exports has an effect on the robot: each ROS node reads its own.

Two halves of the proof, for every key of the robot's parameter file (``to_yaml``):

1. the node's parameter watcher takes the key from the parameter server into its tree
   (a new value on the server changes the tree's value);
2. the navigation core the node runs (built by the node's own ``make_navigator``) reads it
   while it plans, drives, gets stuck, escapes and takes new parameters: the tree handed to
   it records every attribute read.

The nodes import without ROS (rospy is imported inside their constructors), so this runs in
the unit tier.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from planner.config.params import (
    NODE_GLOBAL,
    NODE_INFLATION,
    NODE_LOCAL,
    NODE_OBSTACLE,
    Params,
    default_params,
    iter_params,
    to_yaml,
)
from planner.control.kinematics import DiffDriveRobot
from planner.navigation.events import ignore_events
from planner.navigation.setup import robot_limits
from planner.ros1.nodes import GlobalPlannerNode, LocalPlannerNode
from planner.ros1.params import ParamWatcher
from planner.sim.lidar import simulate_scan
from planner.sim.scenario import load_scenario
from planner.sim.simulator import laser_config
from planner.types import Pose2D

SCENARIOS = Path(__file__).resolve().parents[2] / "maps" / "scenarios"
#: (section, field) pairs read through a recording tree
Reads = set[tuple[str, str]]
#: properties of the tree and the field they read
DERIVED = {("local_planner", "dt"): ("local_planner", "controller_frequency")}


class _Section:
    def __init__(self, name: str, real: Any, reads: Reads) -> None:
        object.__setattr__(self, "_name", name)
        object.__setattr__(self, "_real", real)
        object.__setattr__(self, "_reads", reads)

    def __getattr__(self, attr: str) -> Any:
        key = (self._name, attr)
        self._reads.add(DERIVED.get(key, key))
        return getattr(self._real, attr)

    def __eq__(self, other: object) -> bool:
        return bool(self._real == getattr(other, "_real", other))

    __hash__ = None  # type: ignore[assignment]


class RecordingParams:
    """Looks like a :class:`Params` to the code it is handed to; remembers what it read."""

    def __init__(self, params: Params, reads: Reads) -> None:
        self._params = params
        self._reads = reads
        self._sections = {
            f.name: _Section(f.name, getattr(params, f.name), reads)
            for f in dataclasses.fields(Params)
        }

    def __getattr__(self, name: str) -> Any:
        if name in self._sections:
            return self._sections[name]
        return getattr(self._params, name)


def belongs(node: str) -> set[tuple[str, str]]:
    return {(i.section, i.name) for i in iter_params() if i.node == node}


def exported_keys() -> dict[str, set[str]]:
    """The keys of the file a robot loads (``hybrid-planner params``, the studio's export)."""
    robot_file = yaml.safe_load(to_yaml(default_params()))
    return {node: set(body) for node, body in robot_file.items()}


def drive(params: Params) -> tuple[Reads, Reads]:
    """Run the two nodes' cores on a scenario, as the ROS graph would: plan, drive, get
    stuck (twice, so the local side escapes and then gives up), replan with traps, and
    take new parameters. Returns what the global and the local core read."""
    g_reads: Reads = set()
    l_reads: Reads = set()
    sc = load_scenario(SCENARIOS / "u_trap.yaml")
    grid = sc.map.grid
    gnav = GlobalPlannerNode.make_navigator(
        grid,
        RecordingParams(params, g_reads),  # type: ignore[arg-type]
        ignore_events,
    )
    lnav = LocalPlannerNode.make_navigator(
        RecordingParams(params, l_reads),  # type: ignore[arg-type]
        ignore_events,
    )
    goal = np.asarray(sc.goal[:2], dtype=np.float64)
    gnav.set_goal(goal, None)
    lnav.set_goal(goal, None)
    robot = DiffDriveRobot(sc.start, limits=robot_limits(params))
    laser = laser_config(params)
    rng = np.random.default_rng(0)
    occupied = grid.data >= params.costmap.lethal_threshold
    dt = params.local_planner.dt
    t = 0.0
    for _ in range(200):
        pose = robot.pose
        scan = simulate_scan(occupied, grid.geometry, pose, laser, rng=rng, stamp=t)
        hits = scan.points_world(pose)
        gnav.observe(scan, pose, pose)  # what the node does with each /scan
        out = gnav.update(t, pose, hits, progress=gnav.track(pose))
        if out is not None and out.plan is not None:
            lnav.set_plan(out.plan.path)
        lnav.check_stuck(t, pose, robot.twist.v)
        lnav.check_progress(t, pose)
        cmd = lnav.compute(pose, robot.twist, scan, hits=hits, t=t)
        robot.step(cmd.twist, dt)
        t += dt
    # the robot stops where it is: stuck, an escape, a replan with the trap marked, gave up
    here = robot.pose
    states = []
    for _ in range(int(params.recovery.stuck_time / dt) * 3):
        states.append(lnav.check_stuck(t, here, 0.0))
        if states[-1] == "stuck":
            gnav.report_stuck(gnav.track(here))
        cmd = lnav.compute(here, robot.twist, scan, hits=hits, t=t)
        gnav.update(t, here, hits, progress=gnav.track(here))
        t += dt
    assert "stuck" in states and "gave_up" in states
    assert lnav.goal_reached(Pose2D(float(goal[0]), float(goal[1]), 0.0))
    changed = dataclasses.replace(
        params, costmap=dataclasses.replace(params.costmap, inflation_radius=0.6)
    )
    gnav.set_params(RecordingParams(changed, g_reads))  # type: ignore[arg-type]
    lnav.set_params(RecordingParams(changed, l_reads))  # type: ignore[arg-type]
    return g_reads, l_reads


def stuck_prone() -> Params:
    p = default_params()
    return dataclasses.replace(
        p,
        recovery=dataclasses.replace(p.recovery, stuck_time=1.0, max_stuck_replans=2),
    )


@pytest.fixture(scope="module")
def reads() -> tuple[Reads, Reads]:
    return drive(stuck_prone())


def test_the_robot_file_has_exactly_the_three_nodes_keys() -> None:
    keys = exported_keys()
    assert set(keys) == {NODE_GLOBAL, NODE_INFLATION, NODE_OBSTACLE, NODE_LOCAL}
    for node, names in keys.items():
        assert names == {name for _, name in belongs(node)}, node


@pytest.mark.parametrize("node", [NODE_GLOBAL, NODE_INFLATION, NODE_OBSTACLE, NODE_LOCAL])
def test_the_parameter_watcher_takes_every_key_of_a_node(node: str) -> None:
    base = default_params()
    for info in iter_params():
        if info.node != node:
            continue
        old = getattr(getattr(base, info.section), info.name)
        if isinstance(old, bool):
            new: Any = not old
        elif info.spec.choices:
            new = next(c for c in info.spec.choices if c != old)
        elif info.spec.parse is not None:  # the footprint: a rectangle instead of the disc
            new = "[[0.2, 0.1], [-0.2, 0.1], [-0.2, -0.1], [0.2, -0.1]]"
        elif isinstance(old, int):
            new = old + 1 if info.spec.max is None or old + 1 <= info.spec.max else old - 1
        else:
            hi = info.spec.max if info.spec.max is not None else old * 2 + 1
            new = (old + hi) / 2 if math.isfinite(hi) and hi != old else old * 0.9
        upd = ParamWatcher(base).update({node: {info.name: new}})
        got = getattr(getattr(upd.params, info.section), info.name)
        assert got == new or upd.rejected, f"{node}/{info.name}: {upd.rejected}"
        if not upd.rejected:
            assert info.section in upd.changed


def test_astar_global_reads_every_key_of_its_nodes(reads: tuple[Reads, Reads]) -> None:
    g_reads, _ = reads
    missing = (belongs(NODE_GLOBAL) | belongs(NODE_INFLATION) | belongs(NODE_OBSTACLE)) - g_reads
    assert not missing, f"astar_global never reads {sorted(missing)}"


def test_apf_local_reads_every_key_of_its_node(reads: tuple[Reads, Reads]) -> None:
    _, l_reads = reads
    missing = belongs(NODE_LOCAL) - l_reads
    assert not missing, f"apf_local never reads {sorted(missing)}"


def test_the_recorder_would_catch_an_unread_key() -> None:
    got: Reads = set()
    rec = RecordingParams(default_params(), got)
    assert rec.local_planner.att_gain == default_params().local_planner.att_gain
    assert rec.local_planner.dt == pytest.approx(0.05)
    assert got == {("local_planner", "att_gain"), ("local_planner", "controller_frequency")}

"""Dynamic benchmark worlds: a robot crossing a room or driving a corridor among moving discs.

Four behaviours (:mod:`planner.world.obstacles`), each a function of a seed (one
``numpy.random.Generator``), obstacles at up to 1 m/s:

* ``crossing``: a 12 x 6 m room; two discs cross the robot's line where and when the robot
  would be there (within +-1 s, at 0.5-1.0 m/s), from either side;
* ``head_on``: a 12 m corridor 2.4 m wide; a disc walks down it towards the robot
  (0.4-1.0 m/s, up to 0.4 m off the centre line);
* ``overtaking``: the same corridor; a disc starts behind the robot and overtakes it
  (0.8-1.0 m/s), and a slow one (0.2-0.3 m/s) walks ahead of it the same way;
* ``crowd``: a 10 x 8 m room; six discs walk loops through random waypoints (0.3-1.0 m/s).

A collision is *robot-caused* when the robot was moving (faster than 0.05 m/s) with any
component of its velocity towards the obstacle at the contact; being run into while stopped,
or from behind while moving away, is the obstacle's (see
:meth:`planner.sim.simulator.Simulator._collision_cause`).

Example::

    w = dynamic_world("crossing", seed=3)
    assert w.grid.width == 240 and len(w.obstacles) == 2
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner.types import Pose2D
from planner.world.grid import OccupancyGrid
from planner.world.obstacles import DynamicObstacleSpec, crossing, crowd, head_on, overtaking

KINDS = ("crossing", "head_on", "overtaking", "crowd")
RES = 0.05


@dataclass(frozen=True)
class DynamicWorld:
    """A map, a start, a goal and moving obstacles."""

    name: str
    grid: OccupancyGrid
    start: Pose2D
    goal: tuple[float, float]
    obstacles: tuple[DynamicObstacleSpec, ...]


def _box(width: float, height: float) -> OccupancyGrid:
    """A walled rectangle ``width`` x ``height`` m (walls 0.1 m thick, inside)."""
    w, h = int(round(width / RES)), int(round(height / RES))
    occ = np.zeros((h, w), dtype=bool)
    occ[:2, :] = occ[-2:, :] = True
    occ[:, :2] = occ[:, -2:] = True
    return OccupancyGrid.from_bool(occ, resolution=RES)


def dynamic_world(kind: str, seed: int, *, robot_speed: float = 0.5) -> DynamicWorld:
    """The world of behaviour ``kind`` (one of :data:`KINDS`) for ``seed``; the obstacle
    timing assumes a robot at ``robot_speed`` (m/s)."""
    rng = np.random.default_rng([seed, KINDS.index(kind) if kind in KINDS else -1])
    if kind == "crossing":
        grid = _box(12.0, 6.0)
        start, goal = (1.0, 3.0), (11.0, 3.0)
        obs = []
        for x in (4.5, 7.5):
            t_meet = (x - start[0]) / robot_speed + float(rng.uniform(-1.0, 1.0))
            side = 1.0 if rng.random() < 0.5 else -1.0
            obs.append(
                crossing(
                    (x, 3.0),
                    side * 0.5 * math.pi,
                    speed=float(rng.uniform(0.5, 1.0)),
                    meet_time=max(t_meet, 0.5),
                    span=2.5,
                )
            )
    elif kind in ("head_on", "overtaking"):
        grid = _box(12.0, 2.4)
        start, goal = (1.0, 1.2), (11.0, 1.2)
        if kind == "head_on":
            obs = [
                head_on(
                    start,
                    (11.5, 1.2),
                    speed=float(rng.uniform(0.4, 1.0)),
                    lateral=float(rng.uniform(-0.4, 0.4)),
                )
            ]
        else:
            obs = [
                overtaking(
                    start,
                    goal,
                    speed=float(rng.uniform(0.8, 1.0)),
                    behind=float(rng.uniform(0.6, 0.9)),
                    lateral=float(rng.uniform(-0.6, 0.6)),
                ),
                DynamicObstacleSpec(
                    0.2,
                    ((3.0, 1.2 + float(rng.uniform(-0.3, 0.3))), (11.8, 1.2)),
                    float(rng.uniform(0.2, 0.3)),
                    loop=False,
                ),
            ]
    elif kind == "crowd":
        grid = _box(10.0, 8.0)
        start, goal = (1.0, 1.0), (9.0, 7.0)
        obs = crowd(
            6,
            (1.0, 1.0, 9.0, 7.0),
            rng=rng,
            speed=(0.3, 1.0),
            keep_out=((start[0], start[1], 1.2), (goal[0], goal[1], 0.6)),
        )
    else:
        raise ValueError(f"unknown dynamic world {kind!r}; expected one of {', '.join(KINDS)}")
    heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    return DynamicWorld(
        f"{kind}_{seed}", grid, Pose2D(start[0], start[1], heading), goal, tuple(obs)
    )

"""Speed regulation: how fast the robot may drive here (ideas of Nav2's Regulated Pure Pursuit).

Three independent limits on the forward speed, each switchable, combined as RPP does
(Macenski et al. 2023, "Regulated Pure Pursuit for Robot Path Tracking", Auton. Robots):

* **curvature** (``use_regulated_linear_velocity_scaling``): the arc from the robot to the
  lookahead point has curvature ``kappa = 2 y_l / (x_l^2 + y_l^2)`` (pure pursuit, the point
  in the robot frame); when its radius ``1 / |kappa|`` is below
  ``regulated_linear_scaling_min_radius`` the speed is scaled by ``radius / min_radius``
  (tight turns are driven slowly);
* **proximity** (``use_cost_regulated_linear_velocity_scaling``): with ``d`` the distance
  from the robot's surface to the nearest obstacle (the laser's, not a costmap's, so it
  also works without a map), below ``cost_scaling_dist`` the speed is scaled by
  ``cost_scaling_gain * d / cost_scaling_dist``;
* the smaller of those two, never below ``regulated_linear_scaling_min_speed`` (a minimum
  useful speed: stopping is the collision predictor's job, :mod:`planner.control.collision`);
* **approach** (``use_approach_linear_velocity_scaling``): once the remaining path is shorter
  than ``approach_velocity_scaling_dist``, the speed is scaled by
  ``d_goal / approach_velocity_scaling_dist`` (``d_goal`` the straight distance to the
  goal), never below ``min_approach_linear_velocity``.

The result is a speed *limit* (m/s) the controller's command is clipped to.

Example::

    lim = regulated_speed_limit(
        1.0, lookahead_xy=(0.5, 0.3), nearest=0.2, remaining=5.0, d_goal=5.0,
        options=RegulationOptions(),
    )
    assert 0.0 < lim.limit < 1.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from planner.control.pymath import py_max, py_min
from planner.kernels import njit


@dataclass(frozen=True)
class RegulationOptions:
    """The regulation parameters (``apf_local``; RPP's names and meanings; m, m/s)."""

    use_curvature: bool = True
    min_radius: float = 0.9
    min_speed: float = 0.25
    use_proximity: bool = True
    cost_scaling_dist: float = 0.6
    cost_scaling_gain: float = 1.0
    use_approach: bool = True
    approach_dist: float = 0.6
    min_approach_speed: float = 0.1

    def kernel_args(self) -> tuple[Any, ...]:
        """The fields in order, as the bool and float types :func:`regulate` (and
        :func:`planner.control.command_step.apf_command`, last) is compiled for."""
        return (
            bool(self.use_curvature),
            float(self.min_radius),
            float(self.min_speed),
            bool(self.use_proximity),
            float(self.cost_scaling_dist),
            float(self.cost_scaling_gain),
            bool(self.use_approach),
            float(self.approach_dist),
            float(self.min_approach_speed),
        )


@dataclass(frozen=True, init=False)
class SpeedLimit:
    """A regulated speed limit and its parts.

    Attributes:
        limit: the forward speed limit, m/s.
        curvature_scale, proximity_scale, approach_scale: the factors applied (1 = none).
        nearest: the obstacle distance the proximity scaling used, m (inf: none seen).
    """

    limit: float
    curvature_scale: float = 1.0
    proximity_scale: float = 1.0
    approach_scale: float = 1.0
    nearest: float = math.inf

    def __init__(
        self,
        limit: float,
        curvature_scale: float = 1.0,
        proximity_scale: float = 1.0,
        approach_scale: float = 1.0,
        nearest: float = math.inf,
    ) -> None:
        # the frozen dataclass's fields, set without object.__setattr__ (one a step;
        # tests/planner/test_frozen_of.py checks this matches the fields)
        d = self.__dict__
        d["limit"] = limit
        d["curvature_scale"] = curvature_scale
        d["proximity_scale"] = proximity_scale
        d["approach_scale"] = approach_scale
        d["nearest"] = nearest


def curvature_to(lookahead_xy: tuple[float, float]) -> float:
    """Curvature (1/m) of the pure-pursuit arc from the robot to a point ``(x, y)`` given in
    the robot's frame: ``2 y / (x^2 + y^2)`` (0 for the robot's own position)."""
    x, y = lookahead_xy
    d2 = x * x + y * y
    return 0.0 if d2 < 1e-12 else 2.0 * y / d2


@njit(cache=True)
def regulate(
    max_speed,
    lx,
    ly,
    nearest,
    remaining,
    d_goal,
    use_curvature,
    min_radius,
    min_speed,
    use_proximity,
    cost_scaling_dist,
    cost_scaling_gain,
    use_approach,
    approach_dist,
    min_approach_speed,
):
    """:func:`regulated_speed_limit` compiled (the same arithmetic, Python's ``min`` /
    ``max``): the lookahead point ``(lx, ly)`` in the robot frame (m) and
    :class:`RegulationOptions`' fields in order. Returns ``(limit, curvature_scale,
    proximity_scale, approach_scale)`` (m/s and factors)."""
    v = max_speed
    cs = 1.0
    ps = 1.0
    if use_curvature and min_radius > 0:
        d2 = lx * lx + ly * ly
        k = abs(0.0 if d2 < 1e-12 else 2.0 * ly / d2)
        radius = math.inf if k < 1e-9 else 1.0 / k
        if radius < min_radius:
            cs = radius / min_radius
    if use_proximity and cost_scaling_dist > 0 and nearest < cost_scaling_dist:
        ps = py_min(1.0, cost_scaling_gain * py_max(nearest, 0.0) / cost_scaling_dist)
    if cs < 1.0 or ps < 1.0:
        v = py_max(py_min(max_speed * cs, max_speed * ps), py_min(min_speed, max_speed))
    scale_a = 1.0
    if use_approach and approach_dist > 0 and remaining < approach_dist:
        scale_a = py_min(1.0, d_goal / approach_dist)
        v = py_min(v, py_max(v * scale_a, py_min(min_approach_speed, v)))
    return v, cs, ps, scale_a


def regulated_speed_limit(
    max_speed: float,
    *,
    lookahead_xy: tuple[float, float],
    nearest: float,
    remaining: float,
    d_goal: float,
    options: RegulationOptions,
) -> SpeedLimit:
    """The speed limit (m/s) at the robot for a top speed ``max_speed`` (m/s).

    Args:
        max_speed: the unregulated limit, m/s.
        lookahead_xy: the lookahead point in the robot frame, m.
        nearest: distance from the robot's surface to the nearest obstacle, m.
        remaining: path length left to the goal, m.
        d_goal: straight distance to the goal, m.
        options: which scalings apply, and their parameters.
    """
    v, cs, ps, scale_a = regulate(
        float(max_speed),
        float(lookahead_xy[0]),
        float(lookahead_xy[1]),
        float(nearest),
        float(remaining),
        float(d_goal),
        *options.kernel_args(),
    )
    return SpeedLimit(float(v), float(cs), float(ps), float(scale_a), nearest)

"""Goal, progress and stuck checkers (Nav2's SimpleGoalChecker / SimpleProgressChecker names).

Example::

    goal = GoalChecker(xy_goal_tolerance=0.1, yaw_goal_tolerance=0.25)
    goal.is_goal_reached(Pose2D(1.0, 2.0, 0.0), np.array([1.05, 2.0]), None)   # True
    stuck = StuckDetector(stuck_speed=0.05, stuck_time=2.0, stuck_progress=0.1)
    stuck.update(t=0.0, pose=Pose2D(0.0, 0.0, 0.0), v=0.0)                   # False
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
from numpy.typing import NDArray

from planner.types import Pose2D, wrap_angle


class GoalChecker:
    """Nav2 SimpleGoalChecker (stateful): xy within tolerance, then yaw if the goal has one."""

    def __init__(self, xy_goal_tolerance: float, yaw_goal_tolerance: float) -> None:
        self.xy_tol = xy_goal_tolerance
        self.yaw_tol = yaw_goal_tolerance
        self.xy_reached = False

    def reset(self) -> None:
        self.xy_reached = False

    def is_goal_reached(
        self, pose: Pose2D, goal: NDArray[np.float64], goal_yaw: float | None
    ) -> bool:
        if not self.xy_reached:
            if math.hypot(goal[0] - pose.x, goal[1] - pose.y) > self.xy_tol:
                return False
            self.xy_reached = True
        if goal_yaw is None:
            return True
        return abs(wrap_angle(goal_yaw - pose.theta)) <= self.yaw_tol


class ProgressChecker:
    """Nav2 SimpleProgressChecker: fail if the robot stays within ``radius`` for ``allowance``."""

    def __init__(self, required_movement_radius: float, movement_time_allowance: float) -> None:
        self.radius = required_movement_radius
        self.allowance = movement_time_allowance
        self.anchor: tuple[float, float, float] | None = None

    def reset(self) -> None:
        self.anchor = None

    def check(self, pose: Pose2D, t: float) -> bool:
        """True while progress is fine."""
        if (
            self.anchor is None
            or math.hypot(pose.x - self.anchor[0], pose.y - self.anchor[1]) > self.radius
        ):
            self.anchor = (pose.x, pose.y, t)
            return True
        return t - self.anchor[2] <= self.allowance


class StuckDetector:
    """Stuck = mean speed below ``stuck_speed`` and less than ``stuck_progress`` metres moved
    over the last ``stuck_time`` seconds (fix 1). Resets after each detection."""

    def __init__(self, stuck_speed: float, stuck_time: float, stuck_progress: float) -> None:
        self.speed = stuck_speed
        self.window = stuck_time
        self.progress = stuck_progress
        self.hist: deque[tuple[float, float, float, float]] = deque()
        self._speed_sum = 0.0

    def reset(self) -> None:
        self.hist.clear()
        self._speed_sum = 0.0

    def update(self, t: float, pose: Pose2D, v: float) -> bool:
        self.hist.append((t, pose.x, pose.y, abs(v)))
        self._speed_sum += abs(v)
        while self.hist and t - self.hist[0][0] > self.window + 1e-9:
            self._speed_sum -= self.hist.popleft()[3]
        if t - self.hist[0][0] < self.window - 1e-9:
            return False
        moved = math.hypot(pose.x - self.hist[0][1], pose.y - self.hist[0][2])
        mean_v = self._speed_sum / len(self.hist)
        if mean_v < self.speed and moved < self.progress:
            self.reset()
            return True
        return False

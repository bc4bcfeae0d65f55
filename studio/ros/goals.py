"""Goals from the ROS studio's scene: a click or the end of a goal-gizmo drag publishes a goal
on ``/move_base_simple/goal`` (heading: towards the goal from the robot, or the Goal tab's
fixed yaw). A goal outside ``/map``, not finite, or without a master is refused with the
reason, and the gizmo goes back to the last goal sent."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from planner.world.grid import OccupancyGrid
from studio import layers as L
from studio.ros.core import RosCore
from studio.ros.panels import RosPanels
from studio.ros.params import RosParams
from studio.ros.scene import RosScene


class RosGoals:
    """Goal sending of one ROS studio; ``panels`` (the Goal tab's heading controls) is set
    once the GUI is built."""

    def __init__(self, core: RosCore, params: RosParams) -> None:
        self.core = core
        self.params = params
        self.panels: RosPanels | None = None
        self.goals_sent = 0

    def wire(self, server: Any, scene: RosScene) -> None:
        """Connect the goal gizmo's drags and the scene's clicks."""

        @scene.goal_gizmo.on_update
        def _(event: Any) -> None:
            p = event.target.position
            self.handle_gizmo(
                getattr(event, "phase", "update"), (float(p[0]), float(p[1])), event.client
            )

        @server.scene.on_click()
        def _(event: Any) -> None:
            self.handle_click_ray(event.ray_origin, event.ray_direction, event.client)

    def handle_gizmo(self, phase: str, xy: tuple[float, float], client: Any = None) -> bool:
        """A goal-gizmo drag event: only the release (``end``) sends a goal, so a drag does
        not flood the planner with goals. Returns True if a goal was sent."""
        core = self.core
        if core.closing:
            return False
        if phase == "start":
            core.dragging = True
            return False
        if phase != "end":
            return False
        core.dragging = False
        return self.send_goal(xy, client)

    def handle_click_ray(self, origin: Any, direction: Any, client: Any = None) -> bool:
        """A click on the scene: the goal goes where the ray meets the ground, at once."""
        if self.core.closing:
            return False
        xy = L.ray_ground_intersection(origin, direction)
        return xy is not None and self.send_goal(xy, client)

    def _goal_yaw(self, x: float, y: float) -> float:
        panels = self.panels
        if panels is None or panels.face_travel.value:
            p = self.core.robot_pose
            if p is not None and math.hypot(x - p.x, y - p.y) > 1e-3:
                return math.atan2(y - p.y, x - p.x)
            return 0.0
        try:
            deg = float(panels.goal_yaw_deg.value)
        except (TypeError, ValueError):
            deg = 0.0
        return math.radians(deg) if math.isfinite(deg) else 0.0

    def send_goal(
        self, xy: tuple[float, float], client: Any = None, yaw: float | None = None
    ) -> bool:
        """Publish a goal at ``xy`` (map frame) on ``/move_base_simple/goal``."""
        core = self.core
        x, y = float(xy[0]), float(xy[1])
        ok = math.isfinite(x) and math.isfinite(y)
        grid = self._shown_map()
        if ok and grid is not None and not bool(grid.geometry.contains_world(np.array([x, y]))):
            core.notify(
                client, "Outside the map", f"({x:.2f}, {y:.2f}) is outside /map", error=True
            )
            self._gizmo_back()
            return False
        if not ok:
            core.notify(client, "Goal not sent", "the goal must be a finite position", error=True)
            self._gizmo_back()
            return False
        if core.state != "connected":
            core.notify(client, "Goal not sent", core.not_connected(), error=True)
            self._gizmo_back()
            return False
        th = self._goal_yaw(x, y) if yaw is None else float(yaw)
        try:
            core.bridge.send_goal(x, y, th)
        except Exception as exc:
            core.notify(client, "Goal not sent", str(exc), error=True)
            self._gizmo_back()
            return False
        core.goal = (x, y, th)
        self.goals_sent += 1
        core.messages.append(f"goal sent: ({x:.2f}, {y:.2f}, {th:.2f} rad)")
        if core.scene is not None:
            tol = float(self.params.params.local_planner.xy_goal_tolerance)
            core.scene.set_goal(x, y, tol)
            core.scene.move_gizmo(x, y)
        return True

    def _gizmo_back(self) -> None:
        scene, goal = self.core.scene, self.core.goal
        if scene is not None and goal is not None:
            scene.move_gizmo(goal[0], goal[1])

    def _shown_map(self) -> OccupancyGrid | None:
        m = self.core.bridge.latest().map
        return m if isinstance(m, OccupancyGrid) else None

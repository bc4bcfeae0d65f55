"""The ROS studio's scene: the shared scene nodes (:class:`studio.scene.SceneNodes`), hidden
until their topics arrive, redrawn only when a topic brings something new."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import viser

from planner.types import Pose2D
from planner.world.footprint import Footprint
from planner.world.grid import OccupancyGrid
from studio import layers as L
from studio.ros.graph import occupancy_to_cost
from studio.scene import Z_COSTMAP, Z_LASER, Z_MAP, SceneNodes


class RosScene(SceneNodes):
    """Scene handles of the ROS studio: the shared nodes, hidden until their topics arrive."""

    def __init__(self, server: viser.ViserServer) -> None:
        super().__init__(server, hidden=True)
        self._map_key: Any = None
        self._cost_key: Any = None
        self._tol = -1.0

    def set_map(self, grid: OccupancyGrid) -> bool:
        """Show ``grid`` if it differs from the map shown; True if the geometry changed."""
        g = grid.geometry
        geom = (g.width, g.height, g.resolution, g.origin_x, g.origin_y)
        key = (geom, grid.data.tobytes())
        if key == self._map_key:
            return False
        old_geom = self._map_key[0] if self._map_key is not None else None
        k = L.upsample_factor(g.height, g.width)
        cx, cy, wm, hm = L.map_extent(g.width, g.height, g.resolution, g.origin_x, g.origin_y)
        with self.server.atomic():
            self.map_image.image = L.upsample(L.occupancy_rgb(grid.data), k)
            self.map_image.render_width = wm
            self.map_image.render_height = hm
            self.map_image.position = (cx, cy, Z_MAP)
            self.map_image.visible = True
            self.goal_gizmo.scale = float(np.clip(0.08 * max(wm, hm), 0.4, 6.0))
        self._map_key = key
        return geom != old_geom

    def set_costmap(self, grid: OccupancyGrid) -> bool:
        """Show a ``/global_costmap`` grid (0..100, -1) if it differs from the one shown."""
        g = grid.geometry
        key = ((g.width, g.height, g.resolution, g.origin_x, g.origin_y), grid.data.tobytes())
        if key == self._cost_key:
            return False
        k = L.upsample_factor(g.height, g.width)
        cx, cy, wm, hm = L.map_extent(g.width, g.height, g.resolution, g.origin_x, g.origin_y)
        rgba = L.costmap_rgba(occupancy_to_cost(grid.data))
        with self.server.atomic():
            self.costmap_image.image = L.upsample(rgba, k)
            self.costmap_image.render_width = wm
            self.costmap_image.render_height = hm
            self.costmap_image.position = (cx, cy, Z_COSTMAP)
        self._cost_key = key
        return True

    @property
    def has_costmap(self) -> bool:
        return self._cost_key is not None

    def set_robot(self, pose: Pose2D, footprint: Footprint) -> None:
        """Show the robot (body and outline following ``footprint``) at ``pose``."""
        self.set_footprint(footprint)
        self.place_robot(pose.x, pose.y, pose.theta)
        self.robot.visible = True
        self.footprint.visible = True

    def set_goal(self, x: float, y: float, tolerance: float) -> None:
        if tolerance != self._tol:
            self.goal_tolerance.points = L.circle_segments((0.0, 0.0), tolerance, Z_LASER)
            self._tol = tolerance
        self.goal.position = (x, y, 0.02)
        self.goal_tolerance.position = (x, y, 0.0)
        self.goal.visible = True
        self.goal_tolerance.visible = True

    def move_gizmo(self, x: float, y: float) -> None:
        if math.isfinite(x) and math.isfinite(y):
            self.goal_gizmo.position = (x, y, 0.05)

"""The ROS studio's scene: the shared scene nodes (:class:`studio.scene.SceneNodes`), hidden
until their topics arrive, redrawn only when a topic brings something new.

World != map, drawn as the simulator studio does: the world's obstacles the robot's map
lacks in teal (``/sim/world`` against ``/map``: :func:`planner.world.unmapped.unmapped_cells`)
and the obstacle layer's marked cells in purple (``/global_costmap/obstacle_layer``), each on
its own grid's placement."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import viser

from planner.types import Pose2D
from planner.world.footprint import Footprint
from planner.world.grid import OccupancyGrid
from planner.world.unmapped import unmapped_cells
from studio import layers as L
from studio.ros.graph import occupancy_to_cost
from studio.scene import Z_COSTMAP, Z_LASER, Z_MAP, SceneNodes

#: occupancy at or above which a world cell is an obstacle (the costmap's default
#: lethal_threshold; the studio does not know the nodes' value for the world)
WORLD_THRESHOLD = 65


class RosScene(SceneNodes):
    """Scene handles of the ROS studio: the shared nodes, hidden until their topics arrive."""

    def __init__(self, server: viser.ViserServer) -> None:
        super().__init__(server, hidden=True)
        self._map_key: Any = None
        self._cost_key: Any = None
        self._layer_key: Any = None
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

    def _place_mask(self, handle: Any, mask: Any, grid: OccupancyGrid, rgb: L.Rgb) -> None:
        """Draw ``mask`` (H, W bool on ``grid``'s cells) in ``rgb`` on ``grid``'s placement;
        an empty mask hides the overlay."""
        if not bool(np.any(mask)):
            handle.visible = False
            return
        g = grid.geometry
        k = L.upsample_factor(g.height, g.width)
        cx, cy, wm, hm = L.map_extent(g.width, g.height, g.resolution, g.origin_x, g.origin_y)
        z = float(handle.position[2])
        with self.server.atomic():
            handle.image = L.upsample(L.mask_rgba(mask, rgb, 0.75), k)
            handle.render_width = wm
            handle.render_height = hm
            handle.position = (cx, cy, z)
            handle.visible = True

    def set_world(self, known: OccupancyGrid | None, world: OccupancyGrid | None) -> bool:
        """Show the world's obstacles the known map lacks (teal): occupied in ``world``
        (``/sim/world``) but not in ``known`` (``/map``), at ``lethal_threshold`` 65 (call when
        either changed). Returns True if both are known."""
        if known is None or world is None:
            return False
        extra = unmapped_cells(known, world, threshold=WORLD_THRESHOLD)
        self._place_mask(self.world_extra_image, extra, world, L.WORLD_EXTRA_RGB)
        return True

    def set_obstacle_layer(self, grid: OccupancyGrid) -> bool:
        """Show the obstacle layer's marked cells (purple): the cells of ``grid``
        (``/global_costmap/obstacle_layer``, costmap_2d's translation) at 100."""
        g = grid.geometry
        key = ((g.width, g.height, g.resolution, g.origin_x, g.origin_y), grid.data.tobytes())
        if key == self._layer_key:
            return False
        self._layer_key = key
        self._place_mask(self.observed_image, grid.data == 100, grid, L.OBSERVED_RGB)
        return True

    @property
    def has_world(self) -> bool:
        return bool(self.world_extra_image.visible)

    @property
    def has_obstacle_layer(self) -> bool:
        return self._layer_key is not None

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

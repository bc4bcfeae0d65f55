"""Moving obstacles drawn by the user: in obstacle mode a click-drag on the map gives the
obstacle's waypoints (the line is drawn while dragging), on release the obstacle is added and
moves back and forth along them. A path whose centre line crosses a wall (or leaves the map)
is refused with a notification naming where. Afterwards an armed Add obstacle returns the
click mode to what it was.

The drag is a viser node drag on the map layers, registered only while the click mode is
"obstacle" (otherwise a drag on the map moves the camera as usual).
"""

from __future__ import annotations

import logging
import math
import threading
from concurrent.futures import Future
from typing import Any

import numpy as np

from planner.sim.simulator import Simulator
from planner.world.obstacles import DynamicObstacleSpec
from planner.world.polyline_check import first_blocked
from studio import layers as L
from studio.core import StudioCore
from studio.goals import MAX_OBSTACLES

log = logging.getLogger(__name__)

#: A new waypoint once the pointer is this far (m) from the last one.
WAYPOINT_SPACING = 0.25
#: At most this many waypoints (a longer drag is thinned).
MAX_WAYPOINTS = 64
#: The drawn obstacle: radius (m) and speed (m/s).
RADIUS = 0.2
SPEED = 0.3
Z_DRAFT = 0.03


def thin(points: list[tuple[float, float]], n: int = MAX_WAYPOINTS) -> list[tuple[float, float]]:
    """At most ``n`` points, the first and last kept."""
    if len(points) <= n:
        return points
    idx = np.unique(np.round(np.linspace(0, len(points) - 1, n)).astype(int))
    return [points[i] for i in idx]


def on_ground(event: Any) -> tuple[float, float] | None:
    """The map point (world m) under the pointer of a drag ``event``.

    viser gives the pointer on a plane through the grab point facing the camera
    (``end_position``): the map plane itself only while the camera looks straight down. The
    point under the pointer is where the camera's ray through ``end_position`` meets the
    map's plane (the height of ``start_position``, the grab point on the map). None when
    the ray does not reach the plane (a pointer at or above the horizon); without a camera
    (no client, or one that has not sent its camera yet) ``end_position`` as it is.
    """
    ex, ey, ez = (float(v) for v in event.end_position)
    grab = getattr(event, "start_position", None)
    z0 = ez if grab is None else float(grab[2])
    client = getattr(event, "client", None)
    if client is None or abs(ez - z0) < 1e-9:
        return ex, ey
    try:
        cx, cy, cz = (float(v) for v in client.camera.position)
    except (AssertionError, AttributeError, TypeError, ValueError):
        return ex, ey  # the client has not sent its camera yet (viser asserts on the read)
    if abs(ez - cz) < 1e-12:
        return None
    t = (z0 - cz) / (ez - cz)
    if not (t > 0.0 and math.isfinite(t)):
        return None
    return cx + t * (ex - cx), cy + t * (ey - cy)


class ObstacleDrag:
    """Click-drag waypoints for moving obstacles (see the module doc)."""

    def __init__(self, core: StudioCore, scene_nodes: list[Any]) -> None:
        self.core = core
        self.nodes = scene_nodes
        self.armed = False
        self._lock = threading.Lock()
        self.points: list[tuple[float, float]] = []
        self.last: Future[str] | None = None
        server = core.server
        assert server is not None
        self.draft = server.scene.add_line_segments(
            "/obstacle_draft",
            np.zeros((0, 2, 3), np.float32),
            L.OBSTACLE_RGB,
            thickness=3.0,
            thickness_units="screen",
        )

    def arm(self, on: bool) -> None:
        """Register (obstacle mode) or remove the drag on the map layers."""
        with self._lock:
            if on == self.armed:
                return
            self.armed = on
            for node in self.nodes:
                if on:
                    node.on_drag(self._on_drag)
                else:
                    node.remove_drag_callback(self._on_drag)

    async def _on_drag(self, event: Any) -> None:
        # async on purpose: viser awaits an async drag callback on its event loop, in the
        # order the browser sent start / update / end; a plain function goes to its thread
        # pool, where under load an "end" could run before its "start" and the drag was lost.
        # Nothing here awaits or blocks (the obstacle is added on the simulation thread).
        if self.core.closing:
            return
        phase = getattr(event, "phase", "update")
        if phase == "start":
            x, y = event.start_position[0], event.start_position[1]
            with self._lock:
                self.points = [(float(x), float(y))]
            self._draw()
            return
        ground = on_ground(event)
        if ground is None and phase != "end":
            return
        with self._lock:
            if not self.points:
                return
            if ground is not None:
                x, y = ground
                px, py = self.points[-1]
                far = math.hypot(x - px, y - py)
                if (far >= WAYPOINT_SPACING or phase == "end") and far > 1e-6:
                    self.points.append((x, y))
            pts = list(self.points)
        self._draw()
        if phase == "end":
            with self._lock:
                self.points = []
            self.last = self.finish(pts, event.client)
            self.draft.points = np.zeros((0, 2, 3), np.float32)

    def _draw(self) -> None:
        with self._lock:
            pts = list(self.points)
        if len(pts) >= 2:
            self.draft.points = L.polyline_segments(np.asarray(pts), Z_DRAFT)

    def finish(self, points: list[tuple[float, float]], client: Any = None) -> Future[str] | None:
        """Add a moving obstacle along ``points`` (world m), or refuse it: too short, or its
        line crosses a wall / leaves the map. The future's result is "" or the reason."""
        core = self.core
        pts = thin(points)
        if (
            len(pts) < 2
            or sum(
                math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in zip(pts[:-1], pts[1:], strict=True)
            )
            < 0.1
        ):
            return None
        if core.panels is not None:
            core.panels.obstacle_placed()
        spec = DynamicObstacleSpec(radius=RADIUS, waypoints=tuple(pts), speed=SPEED, loop=False)

        def fn(s: Simulator) -> str:
            if len(s.obstacles) >= MAX_OBSTACLES:
                return f"at most {MAX_OBSTACLES} dynamic obstacles"
            hit = first_blocked(s.static.occupied, s.world.geometry, pts)
            if hit is not None:
                return (
                    f"its path crosses a wall or leaves the map at ({hit[0]:.2f}, {hit[1]:.2f}); "
                    "draw it through free space"
                )
            s.set_obstacles(s.obstacles.with_added(spec))
            return ""

        fut: Future[str] = core.sim().call(fn)

        def done(f: Future[str]) -> None:
            if f.cancelled():
                return
            msg = str(f.exception()) if f.exception() is not None else f.result()
            if msg:
                core.notify(client, "Obstacle not added", msg, error=True)
            else:
                core.notify(client, "Moving obstacle added", f"{len(pts)} waypoints")

        fut.add_done_callback(done)
        return fut

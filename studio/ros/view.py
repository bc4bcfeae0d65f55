"""The ROS studio's render loop (~20 Hz): polls :meth:`RosBridge.latest`, redraws what a topic
changed (map, costmap, the obstacle layer, the world's unmapped obstacles, path, odometry and
the trajectory it accumulates, laser hits, forces) inside ``server.atomic()``, and refreshes
the status panel."""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.navigation.setup import robot_footprint
from planner.ros1.conversions import compose
from studio import layers as L
from studio.clients import fit_camera
from studio.ros.core import RosCore
from studio.ros.panels import RosPanels
from studio.ros.params import RosParams
from studio.ros.scene import RosScene
from studio.ros.status import RATE_TOPICS, RateMeter, ros_status_markdown
from studio.scene import Z_FORCES, Z_LASER, Z_PATH, Z_TRAJ, show_if

log = logging.getLogger(__name__)

RENDER_HZ = 20.0
STATUS_PERIOD = 0.5
TRAJ_MAX_POINTS = 50_000
TRAJ_SHOWN_POINTS = 4000
TRAJ_MIN_STEP = 0.01  # m between two stored trajectory points


class RosView:
    """What the ROS studio shows, frame by frame. ``on_state(old, new)`` runs (on the render
    thread) when the bridge's connection state changes; ``panels`` is set once the GUI is
    built."""

    def __init__(
        self, core: RosCore, params: RosParams, on_state: Callable[[str, str], None]
    ) -> None:
        self.core = core
        self.params = params
        self._on_state = on_state
        self.panels: RosPanels | None = None
        self.shown_path: NDArray[np.float64] = np.zeros((0, 2))
        self.rates = RateMeter()
        self.frames = 0
        self._trajectory: list[tuple[float, float]] = []
        self._traj_drawn = -1
        self._last_odom_stamp = -math.inf
        self._versions: dict[str, int] = {}
        #: laser hits last drawn, and whether the lookahead sphere has a position yet (empty
        #: nodes stay hidden: studio.scene.show_if)
        self._hits_drawn = 0
        self._lookahead_set = False
        self._camera_set = False
        self._last_status = 0.0
        self._world_map_version = -1

    def loop(self, stop: threading.Event) -> None:
        period = 1.0 / RENDER_HZ
        while not stop.is_set():
            t0 = time.monotonic()
            try:
                self.frame(t0)
            except Exception:
                log.exception("ROS studio frame failed")
            self.frames += 1
            stop.wait(max(0.0, period - (time.monotonic() - t0)))

    def clear_trajectory(self) -> None:
        self._trajectory = []
        self._traj_drawn = -1

    @property
    def trajectory(self) -> NDArray[np.float64]:
        return np.asarray(self._trajectory, dtype=np.float64).reshape(-1, 2)

    def _changed(self, snap: Any, key: str) -> bool:
        v = snap.versions.get(key, 0)
        if v != self._versions.get(key, 0):
            self._versions[key] = v
            return True
        return False

    def frame(self, now: float) -> None:
        core = self.core
        sc = core.scene
        if sc is None:
            return
        snap = core.bridge.latest()
        state = snap.state
        if state != core.state:
            old, core.state = core.state, state
            self._on_state(old, state)
        self.rates.update(now, snap.versions)
        assert core.server is not None
        with core.server.atomic():
            self._draw(sc, snap)
        if now - self._last_status >= STATUS_PERIOD:
            self._last_status = now
            if self.panels is not None:
                self.panels.status.content = self.status_text(now)

    def _draw(self, sc: RosScene, snap: Any) -> None:
        core = self.core
        params = self.params.params
        if self._changed(snap, "map") and snap.map is not None:
            if sc.set_map(snap.map) or not self._camera_set:
                assert core.server is not None
                fit_camera(core.server, snap.map.geometry)
                self._camera_set = True
        map_new = self._versions.get("map", 0)
        if self._changed(snap, "costmap") and snap.costmap is not None:
            sc.set_costmap(snap.costmap.grid)
        # world != map: the obstacle layer live (purple), the world's extra obstacles (teal)
        if self._changed(snap, "obstacle_layer") and snap.obstacle_layer is not None:
            sc.set_obstacle_layer(snap.obstacle_layer.grid)
        if self._changed(snap, "world") or map_new != self._world_map_version:
            self._world_map_version = map_new
            sc.set_world(snap.map, snap.world)
        if self._changed(snap, "path") and snap.path is not None:
            path = np.asarray(snap.path, dtype=np.float64).reshape(-1, 2)
            seg = L.polyline_segments(path, Z_PATH)
            sc.path.points = seg
            show_if(sc.path, True, seg.shape[0])  # created hidden
            self.shown_path = path.copy()
            if core.goal is None and path.shape[0] and not core.dragging:
                gx, gy = float(path[-1, 0]), float(path[-1, 1])
                sc.set_goal(gx, gy, float(params.local_planner.xy_goal_tolerance))
                sc.move_gizmo(gx, gy)
        footprint = robot_footprint(params)
        if self._changed(snap, "odom") and snap.odom is not None:
            od = snap.odom
            frame = core.global_frame
            offset = core.tf.pose(frame, od.frame_id) if core.tf is not None else None
            pose = compose(offset, od.pose) if offset is not None else od.pose
            core.robot_pose = pose
            sc.set_robot(pose, footprint)
            if od.stamp + 1.0 < self._last_odom_stamp:
                self.clear_trajectory()  # the clock went back: a new run
            self._last_odom_stamp = od.stamp
            tr = self._trajectory
            if not tr or math.hypot(pose.x - tr[-1][0], pose.y - tr[-1][1]) >= TRAJ_MIN_STEP:
                tr.append((pose.x, pose.y))
                if len(tr) > TRAJ_MAX_POINTS:
                    del tr[: len(tr) - TRAJ_MAX_POINTS]
        if len(self._trajectory) != self._traj_drawn:
            self._traj_drawn = len(self._trajectory)
            sc.trajectory.points = L.polyline_segments(
                L.decimate_polyline(self.trajectory, TRAJ_SHOWN_POINTS), Z_TRAJ
            )
        if self._changed(snap, "scan") and snap.scan is not None and core.robot_pose is not None:
            frame = core.global_frame
            sensor = core.tf.pose(frame, snap.scan.frame_id) if core.tf is not None else None
            hits, _beams = L.scan_layers(sensor or core.robot_pose, snap.scan, Z_LASER)
            sc.laser_hits.points = hits
            self._hits_drawn = int(hits.shape[0])
        if self._changed(snap, "forces") and snap.forces is not None:
            f = snap.forces
            k = 1.0 / self.params.force_scale
            pts, _ = L.force_arrows(
                f.origin, k * f.attractive, k * f.repulsive, k * f.total, Z_FORCES
            )
            sc.forces.points = pts
            self._lookahead_set = f.lookahead is not None
            if f.lookahead is not None:
                sc.lookahead.position = (float(f.lookahead[0]), float(f.lookahead[1]), Z_LASER)
        self.apply_visibility()

    def apply_visibility(self) -> None:
        sc, panels = self.core.scene, self.panels
        if sc is None or panels is None:
            return
        t = panels.visible()
        sc.costmap_image.visible = t["costmap"] and sc.has_costmap
        # created hidden; shown once they have something to draw (studio.scene.show_if)
        show_if(sc.trajectory, t["trajectory"], self._traj_drawn - 1)  # segments of the points
        show_if(sc.laser_hits, t["laser"], self._hits_drawn)
        forces = show_if(sc.forces, t["forces"], self._versions.get("forces", 0))
        show_if(sc.lookahead, forces, int(self._lookahead_set))

    def status_text(self, now: float) -> str:
        core = self.core
        return ros_status_markdown(
            state=core.state,
            uri=core.master_uri,
            rates={k: self.rates.rate(k) for k in RATE_TOPICS},
            ages={k: self.rates.age(k, now) for k in RATE_TOPICS},
            apf_status=self._latest_str("apf_status"),
            sim_status=self._latest_str("sim_status"),
            goal=core.goal,
            seeded=self.params.seeded,
            messages=list(core.messages),
        )

    def _latest_str(self, key: str) -> str | None:
        try:
            v = getattr(self.core.bridge.latest(), key)
        except Exception:
            return None
        return None if v is None else str(v)

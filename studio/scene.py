"""The 3-D scene: owns every scene handle and updates their properties from snapshots.

Nodes are created once (per map); :meth:`Scene.update` only assigns properties, inside
``server.atomic()``, so a frame reaches the browser as one batch and no node is created per
frame. The costmap image is re-sent only when the simulator's ``costmap_version`` (or the map)
changes; viser drops assignments of unchanged values.
"""

from __future__ import annotations

import logging
import math
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import trimesh
import viser
from numpy.typing import NDArray

from planner.config.params import Params
from planner.navigation.setup import robot_footprint
from planner.sim.simulator import Snapshot
from planner.world.footprint import Footprint
from planner.world.grid import OccupancyGrid
from studio import big_map as BM
from studio import layers as L
from studio.safety_layer import SafetyLayer

log = logging.getLogger(__name__)

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"
ROBOT_MESH_PATH = STATIC_DIR / "robot.glb"

# Heights (m) of the layers above the ground plane, bottom to top.
Z_MAP = 0.0
Z_COSTMAP = 0.002
Z_EXPANDED = 0.004
Z_TRAJ = 0.010
Z_PATH = 0.014
Z_LASER = 0.020
Z_FIELD = 0.030
Z_FORCES = 0.16
TRAJ_MAX_POINTS = 4000
#: Height (m) of a polygon robot's body (an extruded footprint).
POLYGON_ROBOT_HEIGHT = 0.16
#: Colour of a polygon robot's body.
POLYGON_ROBOT_RGB = (70, 75, 85)


def load_robot_mesh(path: Path = ROBOT_MESH_PATH) -> trimesh.Trimesh:
    """The robot model (unit footprint radius, facing +x) from ``static/robot.glb``; a plain
    cylinder if the file is missing or unreadable."""
    try:
        mesh = trimesh.load(str(path), force="mesh")
        if isinstance(mesh, trimesh.Trimesh) and len(mesh.faces):
            return mesh
        log.warning("%s holds no mesh; using a plain cylinder", path)
    except Exception as exc:  # a missing asset must not stop the studio
        log.warning("cannot load %s (%s); using a plain cylinder", path, exc)
    cyl = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=32)
    cyl.apply_translation([0.0, 0.0, 0.5])
    return cyl


@dataclass
class ViewOptions:
    """What to draw (the View tab's toggles)."""

    costmap: bool = True
    expansions: bool = False
    laser_hits: bool = True
    laser_beams: bool = False
    forces: bool = True
    force_field: bool = False
    trajectory: bool = True
    ghost: bool = False


@dataclass
class Extras:
    """Things drawn besides the snapshot (computed elsewhere, all optional)."""

    preview_path: NDArray[np.float64] | None = None
    expanded: NDArray[np.int64] | None = None
    expanded_key: object = None
    ghost: Snapshot | None = None
    field_points: NDArray[np.float64] | None = None
    field_forces: NDArray[np.float64] | None = None
    extra: dict[str, object] = field(default_factory=dict)


def _pose_xyz(x: float, y: float, z: float = 0.0) -> tuple[float, float, float]:
    return (float(x), float(y), float(z))


def show_if(handle: Any, wanted: bool, items: int) -> bool:
    """Show ``handle`` only if it is ``wanted`` and has ``items`` (segments, points, arrows)
    to draw; True if shown. Nodes that start empty are created hidden and shown by this once
    they have content (an empty but visible node still costs a new page's first frame its
    shader programs)."""
    shown = bool(wanted) and items > 0
    handle.visible = shown
    return shown


class SceneNodes:
    """The scene nodes both studios draw (the simulator's and the ROS one): map, costmap,
    trajectory, path, laser hits, forces, robot, footprint, lookahead point, goal and its
    drag gizmo. Created once; afterwards only their properties change.

    The nodes that start empty (trajectory, path, laser hits, forces, lookahead point) are
    created hidden and shown once they have something to draw (:func:`show_if`): a new
    page's first frame then builds only what it draws.

    Args:
        server: the studio's viser server.
        robot_mesh: the robot model (default :func:`load_robot_mesh`).
        hidden: start with the map, costmap, forces, robot and goal hidden (the ROS studio
            shows them once their topics arrive).
    """

    def __init__(
        self,
        server: viser.ViserServer,
        robot_mesh: trimesh.Trimesh | None = None,
        *,
        hidden: bool = False,
    ) -> None:
        self.server = server
        self._mesh = robot_mesh if robot_mesh is not None else load_robot_mesh()
        sc = server.scene
        shown = not hidden
        empty_seg = np.zeros((0, 2, 3), np.float32)
        blank = np.zeros((2, 2, 4), np.uint8)
        self.map_image = sc.add_image(
            "/map/grid",
            blank[..., :3],
            1.0,
            1.0,
            format="png",
            visible=shown,
            cast_shadow=False,
            receive_shadow=False,
        )
        self.costmap_image = sc.add_image(
            "/map/costmap",
            blank,
            1.0,
            1.0,
            position=(0.0, 0.0, Z_COSTMAP),
            format="png",
            visible=shown,
            cast_shadow=False,
            receive_shadow=False,
        )
        # the world's extra obstacles and the obstacle layer's marks (world != map)
        self.world_extra_image = sc.add_image(
            "/map/world_extra",
            blank,
            1.0,
            1.0,
            position=(0.0, 0.0, Z_COSTMAP + 0.002),
            format="png",
            visible=False,
            cast_shadow=False,
            receive_shadow=False,
        )
        self.observed_image = sc.add_image(
            "/map/obstacle_layer",
            blank,
            1.0,
            1.0,
            position=(0.0, 0.0, Z_COSTMAP + 0.004),
            format="png",
            visible=False,
            cast_shadow=False,
            receive_shadow=False,
        )
        self._world_key: object = None
        self._observed_key: object = None
        self.trajectory = sc.add_line_segments(
            "/trajectory",
            empty_seg,
            L.TRAJECTORY_RGB,
            thickness=2.5,
            thickness_units="screen",
            visible=False,
        )
        self.path = sc.add_line_segments(
            "/plan/path",
            empty_seg,
            L.PATH_RGB,
            thickness=4.0,
            thickness_units="screen",
            visible=False,
        )
        self.laser_hits = sc.add_point_cloud(
            "/laser/hits",
            np.zeros((0, 3), np.float32),
            L.LASER_HIT_RGB,
            point_size=0.035,
            point_shape="circle",
            precision="float32",
            visible=False,
        )
        self.forces = sc.add_arrows(
            "/forces/robot",
            np.zeros((3, 2, 3), np.float32),
            np.array([L.ATTRACTIVE_RGB, L.REPULSIVE_RGB, L.TOTAL_RGB], np.uint8),
            shaft_radius=0.022,
            head_radius=0.055,
            head_length=0.1,
            visible=False,
        )
        self.robot: Any = sc.add_mesh_trimesh("/robot", self._mesh, scale=0.105, visible=shown)
        self._fp_key: object = ("disc", 0.105)
        self.footprint = sc.add_line_segments(
            "/footprint",
            L.circle_segments((0.0, 0.0), 1.0, Z_LASER),
            L.FOOTPRINT_RGB,
            thickness=2.0,
            thickness_units="screen",
            visible=shown,
        )
        self.lookahead = sc.add_icosphere(
            "/lookahead", radius=0.035, color=L.LOOKAHEAD_RGB, subdivisions=2, visible=False
        )
        self.goal = sc.add_cylinder(
            "/goal",
            radius=0.07,
            height=0.04,
            color=L.GOAL_RGB,
            position=(0.0, 0.0, 0.02),
            visible=shown,
        )
        self.goal_tolerance = sc.add_line_segments(
            "/goal_tolerance",
            L.circle_segments((0.0, 0.0), 1.0, Z_LASER),
            L.GOAL_RGB,
            thickness=2.0,
            thickness_units="screen",
            visible=shown,
        )
        self.goal_gizmo = sc.add_transform_controls(
            "/goal_gizmo",
            scale=0.8,
            active_axes=(True, True, False),
            disable_rotations=True,
            depth_test=False,
            line_width=3.0,
        )

    def _robot_node(self, name: str, fp: Footprint, old: Any, **style: Any) -> Any:
        """A robot body node for ``fp`` replacing ``old`` (same place, visibility)."""
        pos, wxyz, visible = old.position, old.wxyz, old.visible
        old.remove()
        sc = self.server.scene
        if fp.is_polygon:
            v, f = L.prism_mesh(fp.polygon, POLYGON_ROBOT_HEIGHT)
            color = style.pop("color", POLYGON_ROBOT_RGB)
            return sc.add_mesh_simple(
                name, v, f, color=color, position=pos, wxyz=wxyz, visible=visible, **style
            )
        if style:
            return sc.add_mesh_simple(
                name,
                np.asarray(self._mesh.vertices, np.float32),
                np.asarray(self._mesh.faces, np.uint32),
                scale=fp.radius,
                position=pos,
                wxyz=wxyz,
                visible=visible,
                **style,
            )
        return sc.add_mesh_trimesh(
            name, self._mesh, scale=fp.radius, position=pos, wxyz=wxyz, visible=visible
        )

    def set_footprint(self, fp: Footprint) -> bool:
        """Draw the robot as ``fp``: the outline follows the footprint (polygon or disc) and
        the body is the robot model scaled to a disc's radius, or the polygon extruded.
        True if it changed."""
        key = ("poly", fp.polygon.tobytes()) if fp.is_polygon else ("disc", fp.radius)
        if key == self._fp_key:
            return False
        kind_changed = key[0] != self._fp_key[0] or fp.is_polygon  # type: ignore[index]
        self._fp_key = key
        self.footprint.points = L.polygon_segments(fp.outline(), Z_LASER)
        if kind_changed:
            self.robot = self._robot_node("/robot", fp, self.robot)
        else:
            self.robot.scale = fp.radius
        self._footprint_changed(fp, kind_changed)
        return True

    def _footprint_changed(self, fp: Footprint, kind_changed: bool) -> None:
        """Hook for subclasses drawing more robots (the ghost)."""

    def place_robot(self, x: float, y: float, theta: float) -> None:
        """Put the robot (body and outline) at a pose."""
        wxyz = L.yaw_wxyz(theta)
        self.robot.position = _pose_xyz(x, y)
        self.robot.wxyz = wxyz
        self.footprint.position = _pose_xyz(x, y)
        self.footprint.wxyz = wxyz


class Scene(SceneNodes):
    """Scene handles of one simulator studio server (the shared nodes and the simulator's
    own: search expansions, laser beams, force field, ghost run, start pose, obstacles)."""

    def __init__(self, server: viser.ViserServer, robot_mesh: trimesh.Trimesh | None = None):
        super().__init__(server, robot_mesh)
        self._lock = threading.RLock()
        self._grid: OccupancyGrid | None = None
        self._k = 1
        self._f = 1  # cells per overview texel (studio.big_map)
        self._costmap_key: object = None
        self._expanded_key: object = None
        self._n_obstacles = -1
        self._fp_params: object = None
        self._goal_tol = -1.0
        self._traj_len = -1
        self._traj_segments = 0
        self._ghost_traj_len = -1
        self._create_nodes()
        self.safety = SafetyLayer(server)

    # ------------------------------------------------------------------ construction

    def _create_nodes(self) -> None:
        sc = self.server.scene
        empty_seg = np.zeros((0, 2, 3), np.float32)
        blank = np.zeros((2, 2, 4), np.uint8)
        self.expanded_image = sc.add_image(
            "/map/expanded",
            blank,
            1.0,
            1.0,
            position=(0.0, 0.0, Z_EXPANDED),
            visible=False,
            format="png",
            cast_shadow=False,
            receive_shadow=False,
        )
        self.laser_beams = sc.add_line_segments(
            "/laser/beams",
            empty_seg,
            L.LASER_BEAM_RGB,
            thickness=1.0,
            thickness_units="screen",
            visible=False,
        )
        self.field = sc.add_arrows(
            "/forces/field",
            empty_seg,
            L.FIELD_RGB,
            shaft_radius=0.01,
            head_radius=0.026,
            head_length=0.05,
            visible=False,
        )
        self.ghost_robot: Any = sc.add_mesh_simple(
            "/ghost/robot",
            np.asarray(self._mesh.vertices, np.float32),
            np.asarray(self._mesh.faces, np.uint32),
            color=L.GHOST_RGB,
            opacity=0.45,
            scale=0.105,
            visible=False,
        )
        self.ghost_trajectory = sc.add_line_segments(
            "/ghost/trajectory",
            empty_seg,
            L.GHOST_RGB,
            thickness=2.0,
            thickness_units="screen",
            visible=False,
        )
        self.start = sc.add_cylinder(
            "/start", radius=0.09, height=0.02, color=L.START_RGB, position=(0.0, 0.0, 0.01)
        )
        self.start_heading = sc.add_arrows(
            "/start/heading",
            np.array([[[0.0, 0.0, 0.012], [0.22, 0.0, 0.012]]], np.float32),
            L.START_RGB,
            shaft_radius=0.012,
            head_radius=0.035,
            head_length=0.06,
        )
        self.obstacles: viser.BatchedMeshHandle | None = None

    def _obstacle_node(self, n: int) -> None:
        """(Re)create the dynamic-obstacle discs node for ``n`` discs (only when n changes)."""
        if self.obstacles is not None:
            self.obstacles.remove()
            self.obstacles = None
        if n <= 0:
            return
        disc = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=32)
        disc.apply_translation([0.0, 0.0, 0.5])
        self.obstacles = self.server.scene.add_batched_meshes_simple(
            "/obstacles",
            np.asarray(disc.vertices, np.float32),
            np.asarray(disc.faces, np.uint32),
            batched_wxyzs=np.tile(np.array([1.0, 0.0, 0.0, 0.0], np.float32), (n, 1)),
            batched_positions=np.zeros((n, 3), np.float32),
            batched_scales=np.ones((n, 3), np.float32),
            batched_colors=L.OBSTACLE_RGB,
            lod="off",
        )

    # ------------------------------------------------------------------ map and costmap

    def set_map(self, grid: OccupancyGrid) -> None:
        """Show a new map (rare: on a map switch); the camera is set by the caller."""
        with self._lock:
            self._grid = grid
            g = grid.geometry
            # a big map: a downsampled overview (studio.big_map), detail patches per client
            self._f = BM.overview_factor(g.height, g.width)
            self._k = L.upsample_factor(g.height, g.width) if self._f == 1 else 1
            cx, cy, wm, hm = L.map_extent(g.width, g.height, g.resolution, g.origin_x, g.origin_y)
            img = L.upsample(L.occupancy_rgb(BM.reduce_occupancy(grid.data, self._f)), self._k)
            with self.server.atomic():
                self.map_image.image = img
                self.map_image.render_width = wm
                self.map_image.render_height = hm
                self.map_image.position = (cx, cy, Z_MAP)
                for h in (
                    self.costmap_image,
                    self.expanded_image,
                    self.world_extra_image,
                    self.observed_image,
                ):
                    h.render_width = wm
                    h.render_height = hm
                    h.position = (cx, cy, h.position[2])
                self.goal_gizmo.scale = float(np.clip(0.08 * max(wm, hm), 0.4, 6.0))
            self._costmap_key = None
            self._world_key = None
            self._observed_key = None
            self._expanded_key = None
            self._traj_len = -1
            self._ghost_traj_len = -1

    @property
    def grid(self) -> OccupancyGrid | None:
        """The map shown (None before :meth:`set_map`)."""
        return self._grid

    def costmap_key(self) -> object:
        return self._costmap_key

    def set_costmap(self, cost: NDArray[np.uint8], key: object) -> None:
        """Send the costmap overlay (call only when ``key`` changed)."""
        with self._lock:
            if key == self._costmap_key or self._grid is None:
                return
            if cost.shape != self._grid.data.shape:
                return
            self.costmap_image.image = L.upsample(
                L.costmap_rgba(BM.reduce_cost(cost, self._f)), self._k
            )
            self._costmap_key = key

    def _set_mask(self, handle: Any, mask: NDArray[np.bool_] | None, rgb: L.Rgb) -> None:
        if mask is None or self._grid is None or mask.shape != self._grid.data.shape:
            handle.visible = False
            return
        if not mask.any():
            handle.visible = False
            return
        f = self._f
        if f > 1:  # a big map's overview: a cell of the overview is set if any of its cells is
            h, w = mask.shape
            hh, ww = -(-h // f), -(-w // f)
            pad = np.zeros((hh * f, ww * f), dtype=bool)
            pad[:h, :w] = mask
            mask = np.asarray(pad.reshape(hh, f, ww, f).any(axis=(1, 3)), dtype=bool)
        handle.image = L.upsample(L.mask_rgba(mask, rgb, 0.75), self._k)
        handle.visible = True

    def world_key(self) -> object:
        return self._world_key

    def set_world_extra(self, mask: NDArray[np.bool_] | None, key: object) -> None:
        """The world's obstacles the robot's map lacks, (H, W) bool on the map's cells (None:
        the world is the map)."""
        with self._lock:
            if key == self._world_key:
                return
            self._set_mask(self.world_extra_image, mask, L.WORLD_EXTRA_RGB)
            self._world_key = key

    def set_observed(self, mask: NDArray[np.bool_] | None, key: object) -> None:
        """The obstacle layer's marked cells, (H, W) bool (None: no obstacle layer)."""
        with self._lock:
            if key == self._observed_key:
                return
            self._set_mask(self.observed_image, mask, L.OBSERVED_RGB)
            self._observed_key = key

    def set_expanded(self, expanded: NDArray[np.int64] | None, key: object) -> None:
        with self._lock:
            if key == self._expanded_key or self._grid is None:
                return
            self.expanded_image.image = L.upsample(
                BM.overview_rgba_max(L.expansions_rgba(expanded, self._grid.data.shape), self._f),
                self._k,
            )
            self._expanded_key = key

    # ------------------------------------------------------------------ per-frame update

    def show_path(self, path: NDArray[np.float64]) -> None:
        """Replace the drawn path now (the goal-drag preview calls this off the render loop)."""
        with self._lock:
            seg = L.polyline_segments(path, Z_PATH)
            self.path.points = seg
            show_if(self.path, True, seg.shape[0])

    def _footprint_changed(self, fp: Footprint, kind_changed: bool) -> None:
        if kind_changed:
            self.ghost_robot = self._robot_node(
                "/ghost/robot", fp, self.ghost_robot, color=L.GHOST_RGB, opacity=0.45
            )
        else:
            self.ghost_robot.scale = fp.radius

    def update(
        self, snap: Snapshot, params: Params, view: ViewOptions, extras: Extras | None = None
    ) -> None:
        """Assign every handle's properties from one snapshot (inside ``server.atomic()``)."""
        ex = extras or Extras()
        with self._lock, self.server.atomic():
            self._update_locked(snap, params, view, ex)

    def _update_locked(self, snap: Snapshot, params: Params, view: ViewOptions, ex: Extras) -> None:
        pose = snap.pose
        # robot, footprint, lookahead
        if params.robot != self._fp_params:
            self.set_footprint(robot_footprint(params))
            self._fp_params = params.robot
        self.place_robot(pose.x, pose.y, pose.theta)
        self.safety.update(snap, robot_footprint(params).outline())
        la = snap.lookahead
        self.lookahead.position = _pose_xyz(la[0], la[1], Z_LASER)
        # start / goal
        self.start.position = _pose_xyz(snap.start.x, snap.start.y, 0.01)
        self.start.wxyz = L.yaw_wxyz(snap.start.theta)
        gx, gy = snap.goal
        self.goal.position = _pose_xyz(gx, gy, 0.02)
        tol = float(params.local_planner.xy_goal_tolerance)
        if tol != self._goal_tol:
            self.goal_tolerance.points = L.circle_segments((0.0, 0.0), tol, Z_LASER)
            self._goal_tol = tol
        self.goal_tolerance.position = _pose_xyz(gx, gy)
        # path (a goal-drag preview wins until the simulator has replanned)
        path = ex.preview_path if ex.preview_path is not None else snap.path
        seg = L.polyline_segments(path, Z_PATH)
        self.path.points = seg
        # the lookahead point is the path tracker's: shown with a path to track
        show_if(self.lookahead, show_if(self.path, True, seg.shape[0]), 1)
        # trajectory: only when it grew (or restarted)
        traj = snap.trajectory
        if view.trajectory and traj.shape[0] != self._traj_len:
            seg = L.polyline_segments(L.decimate_polyline(traj, TRAJ_MAX_POINTS), Z_TRAJ)
            self.trajectory.points = seg
            self._traj_len = traj.shape[0]
            self._traj_segments = seg.shape[0]
        show_if(self.trajectory, view.trajectory, self._traj_segments)
        # laser
        self.laser_beams.visible = view.laser_beams
        hits = np.zeros((0, 3), np.float32)
        if view.laser_hits or view.laser_beams:
            # from the laser itself (mounting offset, field of view) where it took the scan
            hits, beams = L.scan_layers(snap.sensor_pose or pose, snap.scan, Z_LASER)
            if view.laser_hits:
                self.laser_hits.points = hits
            if view.laser_beams:
                self.laser_beams.points = beams
        show_if(self.laser_hits, view.laser_hits, hits.shape[0])
        # forces at the robot (shown while one of them is not zero)
        nonzero = 0
        if view.forces:
            f = snap.forces
            pts, _ = L.force_arrows((pose.x, pose.y), f.attractive, f.repulsive, f.total, Z_FORCES)
            self.forces.points = pts
            nonzero = int(np.count_nonzero(np.any(pts[:, 0] != pts[:, 1], axis=1)))
        show_if(self.forces, view.forces, nonzero)
        # force field
        show_field = view.force_field and ex.field_points is not None
        self.field.visible = show_field
        if show_field and ex.field_points is not None and ex.field_forces is not None:
            self.field.points = L.vectors_to_arrows(
                ex.field_points, ex.field_forces, Z_FIELD, max_length=0.17, reference=1.5
            )
        # costmap / expansions visibility (images are sent by set_costmap / set_expanded)
        self.costmap_image.visible = view.costmap
        self.expanded_image.visible = view.expansions and self._expanded_key is not None
        # dynamic obstacles
        n = int(snap.obstacles_xy.shape[0])
        if n != self._n_obstacles:
            self._obstacle_node(n)
            self._n_obstacles = n
        if self.obstacles is not None and n > 0:
            xy = np.asarray(snap.obstacles_xy, np.float32)
            rr = np.asarray(snap.obstacles_r, np.float32)
            self.obstacles.batched_positions = np.concatenate(
                [xy, np.zeros((n, 1), np.float32)], axis=1
            )
            self.obstacles.batched_scales = np.stack([rr, rr, np.full(n, 0.3, np.float32)], 1)
        # ghost
        g = ex.ghost if view.ghost else None
        self.ghost_robot.visible = g is not None
        self.ghost_trajectory.visible = g is not None
        if g is not None:
            self.ghost_robot.position = _pose_xyz(g.pose.x, g.pose.y)
            self.ghost_robot.wxyz = L.yaw_wxyz(g.pose.theta)
            if g.trajectory.shape[0] != self._ghost_traj_len:
                self.ghost_trajectory.points = L.polyline_segments(
                    L.decimate_polyline(g.trajectory, TRAJ_MAX_POINTS), Z_TRAJ
                )
                self._ghost_traj_len = g.trajectory.shape[0]

    def move_goal_gizmo(self, xy: tuple[float, float]) -> None:
        """Put the goal gizmo on the goal (does not fire its on_update)."""
        x, y = float(xy[0]), float(xy[1])
        if math.isfinite(x) and math.isfinite(y):
            self.goal_gizmo.position = (x, y, 0.05)

"""The render loop (~30 Hz): reads the runner's latest snapshot and updates the existing scene
handles inside ``server.atomic()`` (see :mod:`studio.scene`), and the status and plots.

What the simulation thread must compute (the costmap's cost array, the A* expansions, the
pure-APF ghost's lock-step run, the plot history) is queried with ``runner.call``, at most one
query of each kind in flight (:class:`_Slot`); a frame never waits for one.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from concurrent.futures import Future
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.config.params import Params
from planner.errors import PlannerError
from planner.navigation.setup import planner_options
from planner.planning.astar import GlobalPlanner
from planner.sim.simulator import Simulator, Snapshot
from planner.world.unmapped import unmapped_cells
from studio import layers as L
from studio.core import StudioCore, goal_tuple
from studio.goals import Goals
from studio.live_params import LiveParams
from studio.panel_text import status_markdown
from studio.recording import BagRecording
from studio.scene import Extras

log = logging.getLogger(__name__)

RENDER_HZ = 30.0
STATUS_PERIOD = 0.2
PLOT_PERIOD = 0.25
FIELD_PERIOD = 0.1
PLOT_POINTS = 600


def ghost_params(params: Params) -> Params:
    """The pure-APF comparison: same parameters with ``follow_path`` off."""
    return dataclasses.replace(
        params, local_planner=dataclasses.replace(params.local_planner, follow_path=False)
    )


def world_overlays(s: Simulator) -> tuple[NDArray[np.bool_] | None, NDArray[np.bool_] | None]:
    """On the simulation thread: the world's obstacles the robot's map lacks and the obstacle
    layer's marked cells, (H, W) bool on the map's cells (None when there are none to show)."""
    extra = None
    if s.world_differs and s.world.data.shape == s.grid.data.shape:
        extra = unmapped_cells(s.grid, s.world, threshold=s.params.costmap.lethal_threshold)
    marked = None
    if s.nav.layered is not None:
        marked = s.nav.layered.layer.data == 254
    return extra, marked


class _Slot:
    """One in-flight query of the render loop."""

    def __init__(self) -> None:
        self.future: Future[Any] | None = None
        self.tag: Any = None

    @property
    def free(self) -> bool:
        return self.future is None

    def post(self, fut: Future[Any], tag: Any = None) -> None:
        self.future, self.tag = fut, tag

    def take(self) -> tuple[bool, Any, Any]:
        """(done, result or None, tag); the slot frees up once done."""
        f = self.future
        if f is None or not f.done():
            return False, None, None
        self.future = None
        if f.cancelled() or f.exception() is not None:
            if not f.cancelled():
                log.debug("studio query failed: %r", f.exception())
            return True, None, self.tag
        return True, f.result(), self.tag


class RenderLoop:
    """The render loop of one studio, and the view state it keeps between frames."""

    def __init__(
        self, core: StudioCore, goals: Goals, params: LiveParams, recording: BagRecording
    ) -> None:
        self.core = core
        self.goals = goals
        self.params = params
        self.recording = recording
        self._stop_evt = threading.Event()
        self._thread: threading.Thread | None = None
        self._synced_params: Params | None = None
        self._last_version = -1
        self.view_dirty = True
        self._costmap_slot = _Slot()
        self._plot_slot = _Slot()
        self._ghost_slot = _Slot()
        self._expand_slot = _Slot()
        self._expand_key: Any = None
        self._world_pending: object = None
        self.ghost_snap: Snapshot | None = None
        self.ghost_sim: Simulator | None = None  # touched only on the simulation thread
        self._expand_planner: tuple[Any, GlobalPlanner] | None = None  # simulation thread
        self._costmap: tuple[Any, NDArray[np.uint8]] | None = None
        #: (costmap key, id of the scene's map) of the last fetched live costmap: fetched
        #: once per key and map, even when the scene refuses it (a bag's map of another shape)
        self._costmap_fetched: object = None
        self.field: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None
        self._last_status = 0.0
        self._last_plot = 0.0
        self._last_field = 0.0

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> None:
        self._thread = threading.Thread(target=self._loop, name="studio-render", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop_evt.set()
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join(5.0)

    def set_view(self, attr: str, value: bool) -> None:
        """A View-tab toggle."""
        view = self.core.view
        if not hasattr(view, attr):
            return
        setattr(view, attr, bool(value))
        self.view_dirty = True
        if attr == "ghost" and not value and self.core.runner is not None:
            self.core.runner.call(self.drop_ghost)
        if attr == "expansions":
            self._expand_key = None

    def forget_map(self) -> None:
        """A new map or scenario (called under ``core.frame_lock``): drop what was drawn."""
        self._costmap = None
        self._costmap_fetched = None
        self.field = None
        self.ghost_snap = None
        self._expand_key = None
        self._world_pending = None
        self._last_version = -1
        self.view_dirty = True

    # ------------------------------------------------------------------ simulation thread

    def drop_ghost(self, _s: Simulator) -> None:
        self.ghost_sim = None

    def _ghost_step(self, s: Simulator) -> Snapshot | None:
        """Keep the pure-APF ghost in lock-step (same simulated time) with ``s``."""
        g = self.ghost_sim
        gp = ghost_params(s.params)
        if g is None or g.grid is not s.grid or g.world is not s.world:
            g = Simulator(
                s.grid,
                start=s.start,
                goal=goal_tuple(s.goal, s.goal_yaw),
                params=gp,
                obstacles=s.obstacles,
                world=s.world,
            )
            self.ghost_sim = g
        if g.start != s.start:
            g.set_start(s.start)
        if g.params != gp:
            g.set_params(gp)
        if g.obstacles is not s.obstacles:
            g.set_obstacles(s.obstacles)
        if not np.array_equal(g.goal, s.goal) or g.goal_yaw != s.goal_yaw:
            g.set_goal(goal_tuple(s.goal, s.goal_yaw))
        if s.t + 1e-9 < g.t:
            g.reset()
        n = 0
        while g.t + 1e-9 < s.t and not g.done and n < 2000:
            g.step()
            n += 1
        return g.snapshot

    def _expansions(self, s: Simulator) -> Any:
        opts = dataclasses.replace(planner_options(s.params), record_expansions=True)
        key = (id(s.costmap), opts)
        cached = self._expand_planner
        if cached is None or cached[0] != key:
            cached = (key, GlobalPlanner(s.costmap, opts))
            self._expand_planner = cached
        try:
            plan = cached[1].create_plan(s.robot.pose, s.goal)
        except PlannerError:
            return None
        return plan.expanded

    # ------------------------------------------------------------------ the loop

    def _loop(self) -> None:
        stats = self.core.stats
        period = 1.0 / RENDER_HZ
        nxt = time.perf_counter()
        stats.started = nxt
        while not self._stop_evt.is_set():
            t0 = time.perf_counter()
            try:
                with self.core.frame_lock:
                    self.frame(t0)
            except Exception:
                log.exception("studio render frame failed")
            t1 = time.perf_counter()
            stats.frames += 1
            stats.frame_starts.append(t0)
            stats.frame_times.append(t1 - t0)
            nxt += period
            if nxt < t1:
                nxt = t1
            self._stop_evt.wait(max(0.0, nxt - time.perf_counter()))

    def frame(self, now: float) -> None:
        core = self.core
        runner, scene, panels = core.runner, core.scene, core.panels
        if runner is None or scene is None or panels is None:
            return
        view = core.view
        gen = core.generation
        snap = runner.latest()
        version: Any = runner.version
        params = runner.params
        # a replayed frame (studio.replay) is drawn instead of the live one
        live = snap
        rp = core.replay_frame(view) if core.replay_frame is not None else None
        if rp is not None:
            snap, version = rp.snap, ("replay", rp.key)
            view = rp.view if rp.view is not None else view
        # costmap overlay: fetch the live cost array when (map, costmap_version) changed; a
        # replayed bag's own /global_costmap instead, when it has one. A replayed frame's
        # version is not the live one (-1 for a bag), so the live snapshot's decides: the live
        # costmap is fetched once, not every replayed frame.
        want_key = (gen, live.costmap_version)
        own = rp.costmap if rp is not None else None
        if own is not None and scene.costmap_key() != own[0]:
            scene.set_costmap(own[1], own[0])
        done, res, tag = self._costmap_slot.take()
        if done and res is not None and tag[0] == gen and own is None:
            cost, cv = res
            self._costmap = ((gen, cv), cost)
            scene.set_costmap(cost, (gen, cv))
            self._costmap_fetched = ((gen, cv), id(scene.grid))
        if (
            own is None
            and scene.costmap_key() != want_key
            and self._costmap_fetched != (want_key, id(scene.grid))
            and self._costmap_slot.free
        ):
            self._costmap_slot.post(
                runner.call(lambda s: (s.costmap.cost, s.snapshot.costmap_version)), (gen,)
            )
            # the obstacle layer's marks, drawn live with the costmap
            fut = runner.call(lambda s: (world_overlays(s)[1], s.snapshot.costmap_version))

            def observed(f: Future[Any]) -> None:
                if not f.cancelled() and f.exception() is None:
                    mask, cv = f.result()
                    scene.set_observed(mask, (gen, cv))

            fut.add_done_callback(observed)
        # the world's extra obstacles (unmapped, a closed door): on a new world
        wkey = (gen, snap.world_version)
        if scene.world_key() != wkey and wkey != self._world_pending:
            self._world_pending = wkey

            def extra(f: Future[Any], k: object = wkey) -> None:
                if not f.cancelled() and f.exception() is None:
                    scene.set_world_extra(f.result(), k)

            runner.call(lambda s: world_overlays(s)[0]).add_done_callback(extra)
        # parameters -> controls (skipping controls with a change in flight)
        skip, in_force = self.params.in_force(runner)
        skip |= panels.params_busy()
        if in_force is not self._synced_params:
            panels.sync_params(in_force, skip=skip)
            if not skip:
                self._synced_params = in_force
        # goal preview: shown until the simulator has replanned
        pv = self.goals.live_preview(gen, snap.plan_version)
        # A* expansions (on replan / goal change only)
        extras = Extras(preview_path=pv.path if pv is not None else None)
        if view.expansions:
            done, res, tag = self._expand_slot.take()
            if done and tag is not None and tag[0] == gen:
                scene.set_expanded(res, tag)
                self.view_dirty = True
            key = (gen, snap.plan_version, snap.goal, snap.costmap_version)
            if key != self._expand_key and self._expand_slot.free:
                self._expand_key = key
                self._expand_slot.post(runner.call(self._expansions), key)
        # ghost (lock-step on the simulation thread)
        if view.ghost:
            done, res, tag = self._ghost_slot.take()
            if done and tag == gen:
                self.ghost_snap = res
            if self._ghost_slot.free:
                self._ghost_slot.post(runner.call(self._ghost_step), gen)
            extras.ghost = self.ghost_snap
        # force field around the robot
        if view.force_field:
            if now - self._last_field >= FIELD_PERIOD and snap.scan is not None:
                self._last_field = now
                self.field = self._compute_field(snap, gen)
            if self.field is not None:
                extras.field_points, extras.field_forces = self.field
        # take the flag before drawing: a toggle landing during the draw redraws next frame
        dirty, self.view_dirty = self.view_dirty, False
        changed = version != self._last_version or dirty or view.ghost
        if changed or pv is not None or view.force_field:
            scene.update(snap, params, view, extras)
            self._last_version = version
        # goal gizmo follows the goal unless the user is dragging it
        self.goals.follow_goal(scene, snap.goal)
        # status (5 Hz) and plots (4 Hz)
        if now - self._last_status >= STATUS_PERIOD:
            self._last_status = now
            panels.set_status(
                status_markdown(
                    snap,
                    paused=runner.paused,
                    rtf=runner.real_time_factor,
                    steps_per_second=runner.steps_per_second,
                    scenario=core.entry.label,
                    messages=core.notifier.recent(max_age=30.0, n=3),
                    ghost=self.ghost_snap if view.ghost else None,
                    notes=self._status_notes(snap, gen),
                )
            )
            if not panels.speed_busy:
                rtf = float(min(max(runner.real_time_factor, 0.5), 20.0))
                panels.quiet.set(panels.speed, rtf)
        done, res, tag = self._plot_slot.take()
        if done and res is not None and tag == gen:
            t, v, c = L.downsample_series((res[:, 0], res[:, 4], res[:, 6]), PLOT_POINTS)
            panels.set_plots(t, v, c)
        if now - self._last_plot >= PLOT_PERIOD and self._plot_slot.free:
            self._last_plot = now
            self._plot_slot.post(runner.call(lambda s: s.history()), gen)

    def _status_notes(self, snap: Snapshot, gen: int) -> list[str]:
        notes = [self.goals.status_note(snap, gen), self.recording.status_note()]
        return [n for n in notes if n is not None]

    def live_costmap(self) -> tuple[Any, NDArray[np.uint8]] | None:
        """``((generation, costmap_version), cost)`` of the live costmap last drawn, or None
        (cost (H, W) uint8; never written to)."""
        return self._costmap

    def _compute_field(
        self, snap: Snapshot, gen: int
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
        scan = snap.scan
        if scan is None or snap.field is None:
            return None
        pts = L.field_grid((snap.pose.x, snap.pose.y), half_size=1.5, n=15)
        cm = self._costmap
        if cm is not None and cm[0][0] == gen:
            g = self.core.scenario.map.grid.geometry
            ix, iy = g.world_to_grid(pts)
            inside = g.in_bounds(ix, iy)
            keep = np.zeros(pts.shape[0], bool)
            keep[inside] = cm[1][iy[inside], ix[inside]] < 253
            pts = pts[keep]
        if pts.shape[0] == 0:
            return None
        # the field the controller applied, from the scan it saw where it saw it
        forces = L.force_field(
            pts,
            field=snap.field,
            target=snap.lookahead,
            obstacles=scan.points_world(snap.sensor_pose or snap.scan_pose or snap.pose),
            angle_increment=scan.angle_increment,
        )
        return pts, forces

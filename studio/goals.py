"""Goals, start and obstacles from the scene: the goal gizmo's drag, clicks on the map (per the
"click sets" mode), and the path previews shown while the goal is dragged.

A goal is planned on the simulation thread and, if a path exists, handed to the simulator with
that plan (``set_goal(plan=...)``, no second search). At most one goal request is in flight;
while it runs only the newest one is kept (:class:`LatestWins`). Each drag "update" is planned
as a bounded preview (weighted A*, :func:`plan_goal`); the drag's "end" and a click plan once
with the real parameters.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError, PlannerTimedOut
from planner.planning.astar import Plan
from planner.sim.simulator import Simulator, Snapshot
from planner.types import Pose2D
from planner.world.obstacles import DynamicObstacleSpec
from planner.world.unmapped import UnmappedObstacle
from studio import layers as L
from studio.core import StudioCore, goal_tuple
from studio.scene import Scene

MAX_OBSTACLES = 50
DEFAULT_OBSTACLE = {"radius": 0.2, "half_travel": 0.75, "speed": 0.3}
#: what a click in "unmapped box" / "unmapped disc" mode adds: box side, disc radius (m)
DEFAULT_UNMAPPED = {"box": 0.4, "radius": 0.2}
# Goal-drag previews ("update" phase): weighted A* with an expansion budget, so a drag on a
# 1000 x 1000 map replans within ~50 ms; a second, greedier try if the first one runs out of
# budget. The drag's "end" (and a click) plans once with the real parameters. On big maps the
# budget scales with the map (see preview_stages): a goal far away skips the first try, whose
# budget it would exhaust, and the greedier one may expand a sixteenth of the map's cells.
PREVIEW_WEIGHT = 1.5
PREVIEW_MAX_EXPANSIONS = 80_000
PREVIEW_FALLBACK_WEIGHT = 3.0
PREVIEW_FALLBACK_EXPANSIONS = 60_000
#: Weighted A* at PREVIEW_WEIGHT expands about 20-30 cells per cell of straight-line distance
#: on building maps (measured on the 2000 x 2000 bench map, studio.bench); a goal farther than
#: PREVIEW_MAX_EXPANSIONS / this many cells goes straight to the greedier try.
PREVIEW_EXPANSIONS_PER_CELL = 40
#: The greedier try's budget: at least this fraction of the map's cells.
PREVIEW_MAP_FRACTION = 1 / 16


def preview_stages(
    *, weight: float, max_expansions: int, cells: int, distance_cells: float
) -> list[tuple[float, int]]:
    """The ``(heuristic weight, expansion budget)`` tries of a goal-drag preview, in order.

    Args:
        weight: the planner's own heuristic weight (a try never uses less).
        max_expansions: the planner's own limit (0 = none); no budget exceeds it.
        cells: cells of the map (H * W).
        distance_cells: straight-line start-goal distance in cells.

    Example::

        small = preview_stages(weight=1.1, max_expansions=0, cells=960_000, distance_cells=900)
        assert small == [(1.5, 80_000), (3.0, 60_000)]
        far = preview_stages(weight=1.1, max_expansions=0, cells=4_000_000, distance_cells=2600)
        assert far == [(3.0, 250_000)]
    """
    stages: list[tuple[float, int]] = []
    if distance_cells * PREVIEW_EXPANSIONS_PER_CELL <= PREVIEW_MAX_EXPANSIONS:
        stages.append((max(weight, PREVIEW_WEIGHT), PREVIEW_MAX_EXPANSIONS))
    fallback = max(PREVIEW_FALLBACK_EXPANSIONS, int(cells * PREVIEW_MAP_FRACTION))
    stages.append((max(weight, PREVIEW_FALLBACK_WEIGHT), fallback))
    if max_expansions > 0:
        stages = [(w, min(b, max_expansions)) for w, b in stages]
    return stages


def plan_goal(s: Simulator, goal: tuple[float, float], *, preview: bool) -> tuple[Plan, float]:
    """Plan from the robot's pose to ``goal`` with ``s.planner`` (on the simulation thread).

    ``preview`` (a goal-drag "update"): bounded weighted-A* tries (:func:`preview_stages`:
    weight at least :data:`PREVIEW_WEIGHT` within :data:`PREVIEW_MAX_EXPANSIONS` expansions,
    then :data:`PREVIEW_FALLBACK_WEIGHT` with a budget growing with the map); the path may be
    a little longer than the real parameters' (weighted A* stays within ``weight`` x the
    optimum). Otherwise the real options (exact). Returns ``(plan, weight used)``; raises
    PlannerError.
    """
    base = s.planner
    if not preview:
        return base.create_plan(s.robot.pose, goal), base.options.weight
    o = base.options
    geo = base.costmap.geometry
    pose = s.robot.pose
    dist = math.hypot(goal[0] - pose.x, goal[1] - pose.y) / geo.resolution
    stages = preview_stages(
        weight=o.weight,
        max_expansions=o.max_expansions,
        cells=geo.width * geo.height,
        distance_cells=dist,
    )
    for i, (weight, cap) in enumerate(stages):
        opts = dataclasses.replace(o, weight=weight, max_expansions=cap, record_expansions=False)
        try:
            return base.with_options(opts).create_plan(pose, goal), weight
        except PlannerTimedOut:
            if i == len(stages) - 1:
                raise
    raise AssertionError("unreachable")  # pragma: no cover


class LatestWins:
    """At most one command in flight; while one runs, only the newest request is kept."""

    def __init__(
        self,
        launch: Callable[[Any], Future[Any] | None],
        drop: Callable[[Any], None] | None = None,
    ) -> None:
        self._launch_fn = launch
        self._drop_fn = drop
        self._lock = threading.Lock()
        self._busy = False
        self._pending: Any = None
        self._has_pending = False

    def post(self, item: Any) -> None:
        launch = False
        dropped, has_dropped = None, False
        with self._lock:
            if self._busy:
                dropped, has_dropped = self._pending, self._has_pending
                self._pending, self._has_pending = item, True
            else:
                self._busy = launch = True
        if launch:
            self._launch(item)
        elif has_dropped and self._drop_fn is not None:
            self._drop_fn(dropped)

    def _launch(self, item: Any) -> None:
        fut = None
        try:
            fut = self._launch_fn(item)
        finally:
            if fut is None:
                self._next()
        if fut is not None:
            fut.add_done_callback(lambda _f: self._next())

    def _next(self) -> None:
        with self._lock:
            if not self._has_pending:
                self._busy = False
                return
            item, self._pending, self._has_pending = self._pending, None, False
        self._launch(item)

    @property
    def busy(self) -> bool:
        with self._lock:
            return self._busy


@dataclass
class GoalResult:
    ok: bool
    goal: tuple[float, float]
    message: str = ""
    path: NDArray[np.float64] | None = None
    plan_version: int = -1
    planning_time: float = 0.0
    latency: float = 0.0  # posting -> result on the simulation thread (s)
    approximate: bool = False  # a drag preview planned with a raised heuristic weight
    weight: float = 0.0  # the heuristic weight the path was planned with
    adopted_version: int = -1  # the simulator's plan_version once it adopted this path


class Goals:
    """The goal gizmo, clicks on the map and the drag previews of one studio.

    ``preview`` (the newest planned goal path, shown until the simulator has replanned),
    ``preview_gen`` and ``last_goal`` are guarded by ``core.state_lock``; ``dragging`` and
    ``gizmo_goal`` (where the gizmo was last put) belong to the render loop and the gizmo's
    callback.
    """

    def __init__(self, core: StudioCore) -> None:
        self.core = core
        self.preview: GoalResult | None = None
        self.preview_gen = -1
        self.last_goal: GoalResult | None = None
        self.dragging = False
        self.gizmo_goal: tuple[float, float] | None = None
        #: The goal in force with an exact path: where a drag started, or the last goal
        #: planned with the real parameters. A refused drop goes back to it.
        self.exact_goal: tuple[float, float] | None = None
        self._previewing = False
        self._queue = LatestWins(self._launch, self._drop)

    def wire(self, server: Any, scene: Scene) -> None:
        """Connect the goal gizmo's drags and the scene's clicks."""
        core = self.core

        @scene.goal_gizmo.on_update
        def _(event: Any) -> None:
            if core.closing:
                return
            x, y = float(event.target.position[0]), float(event.target.position[1])
            phase = getattr(event, "phase", "update")
            if phase == "start":
                self.dragging = True
                return
            final = phase == "end"
            if final:
                self.dragging = False
            self.request_goal((x, y), client=event.client, final=final)

        @server.scene.on_click()
        def _(event: Any) -> None:
            if core.closing:
                return
            xy = L.ray_ground_intersection(event.ray_origin, event.ray_direction)
            if xy is None:
                return
            self.handle_click(xy, event.client)

    # ------------------------------------------------------------------ requests

    def _in_map(self, xy: tuple[float, float]) -> bool:
        geometry = self.core.scenario.map.grid.geometry
        return bool(geometry.contains_world(np.asarray(xy, np.float64)))

    def handle_click(self, xy: tuple[float, float], client: Any = None) -> Future[Any] | None:
        """A click on the map at ``xy`` (world metres): acts per the "click sets" mode."""
        panels = self.core.panels
        mode = panels.click_mode.value if panels is not None else "goal"
        if not self._in_map(xy):
            self.core.notify(
                client,
                "Outside the map",
                f"({xy[0]:.2f}, {xy[1]:.2f}) is outside the map",
                error=True,
            )
            return None
        if mode == "start":
            return self.set_start(xy, client)
        if mode == "obstacle":
            if panels is not None:
                panels.obstacle_placed()  # Add obstacle is one click: the mode returns
            return self.add_obstacle(xy, client)
        if mode in ("unmapped box", "unmapped disc"):
            return self.add_unmapped(xy, mode.split()[1], client)
        return self.request_goal(xy, client=client, final=True)

    def last_goal_exact(self) -> bool:
        """Whether the goal in force was planned with the real parameters (no drag preview)."""
        with self.core.state_lock:
            lg = self.last_goal
        return lg is None or not lg.approximate

    def request_goal(
        self,
        xy: tuple[float, float],
        *,
        client: Any = None,
        final: bool = True,
        restoring: bool = False,
    ) -> Future[GoalResult]:
        """Plan to ``xy`` on the simulation thread and, if a path exists, make it the goal
        (the drag/click code path; at most one in flight, the latest request wins). The
        returned future resolves when this request was applied or superseded."""
        fut: Future[GoalResult] = Future()
        x, y = float(xy[0]), float(xy[1])
        if not (math.isfinite(x) and math.isfinite(y)):
            fut.set_result(GoalResult(False, (x, y), "the goal must be a finite position"))
            return fut
        runner = self.core.runner
        if final:
            self._previewing = False
        elif not self._previewing and runner is not None:
            # the first preview of a drag: remember the goal in force (exact) to go back to
            self._previewing = True
            if self.last_goal_exact():
                g = runner.latest().goal
                self.exact_goal = (float(g[0]), float(g[1]))
        gen = self.core.generation
        self._queue.post((x, y, client, final, fut, time.perf_counter(), gen, restoring))
        return fut

    @staticmethod
    def _drop(item: Any) -> None:
        x, y, _client, _final, outer, _t, _gen, _restoring = item
        outer.set_result(GoalResult(False, (x, y), "superseded by a newer goal"))

    def _launch(self, item: Any) -> Future[Any] | None:
        x, y, client, final, outer, t_post, gen, restoring = item
        runner = self.core.runner
        if self.core.closing or runner is None:
            outer.cancel()
            return None

        def fn(s: Simulator) -> GoalResult:
            t0 = time.perf_counter()
            try:
                plan, weight = plan_goal(s, (x, y), preview=not final)
            except PlannerError as exc:
                return GoalResult(False, (x, y), f"{type(exc).__name__}: {exc}")
            pv = s.plan_version
            # the simulator adopts this plan instead of planning the same goal again
            s.set_goal(goal_tuple(np.array([x, y]), s.goal_yaw), plan=plan)
            return GoalResult(
                True,
                (x, y),
                "",
                plan.path,
                pv,
                time.perf_counter() - t0,
                approximate=weight > s.planner.options.weight,
                weight=weight,
                adopted_version=s.plan_version,
            )

        inner = runner.call(fn)

        def done(f: Future[Any]) -> None:
            if f.cancelled():
                outer.cancel()
                return
            exc = f.exception()
            if exc is not None:
                res = GoalResult(False, (x, y), f"{type(exc).__name__}: {exc}")
            else:
                res = f.result()
            self._done(res, client, final, gen, t_post, restoring)
            outer.set_result(res)

        inner.add_done_callback(done)
        return inner

    def _done(
        self,
        res: GoalResult,
        client: Any,
        final: bool,
        gen: int,
        t_post: float,
        restoring: bool = False,
    ) -> None:
        core = self.core
        if gen != core.generation:
            return
        if res.ok and res.path is not None:
            with core.state_lock:
                self.preview = res
                self.preview_gen = gen
                self.last_goal = res
            if core.scene is not None:
                core.scene.show_path(res.path)
            # posting -> path handle updated (the server side of a drag step)
            res.latency = time.perf_counter() - t_post
            core.stats.goal_latencies.append(res.latency)
            if final:
                self.gizmo_goal = None  # re-place the gizmo on the goal
                if not res.approximate:
                    self.exact_goal = (float(res.goal[0]), float(res.goal[1]))
        elif final:
            back = self.exact_goal
            if not restoring and back is not None and not self.last_goal_exact():
                # a refused drop (off the map, into a wall) after drag previews the simulator
                # adopted: go back to the goal in force before the drag, planned exactly (never
                # keep the drag's last approximate preview)
                core.notify(
                    client,
                    "Goal not set",
                    f"{res.message}; the goal stays at ({back[0]:.2f}, {back[1]:.2f})",
                    error=True,
                )
                self.request_goal(back, client=client, final=True, restoring=True)
            else:
                core.notify(client, "Goal not set", res.message, error=True)
            self.gizmo_goal = None  # snap the gizmo back to the goal in force

    def set_start(self, xy: tuple[float, float], client: Any = None) -> Future[Any]:
        x, y = float(xy[0]), float(xy[1])

        def fn(s: Simulator) -> str:
            if not bool(s.planner.is_traversable(np.array([x, y]))):
                return f"start ({x:.2f}, {y:.2f}) is inside an obstacle or its inflation"
            s.set_start(Pose2D(x, y, s.start.theta))
            return ""

        fut = self.core.sim().call(fn)

        def done(f: Future[Any]) -> None:
            if f.cancelled():
                return
            msg = f.result() if f.exception() is None else str(f.exception())
            if msg:
                self.core.notify(client, "Start not set", msg, error=True)

        fut.add_done_callback(done)
        return fut

    def add_obstacle(self, xy: tuple[float, float], client: Any = None) -> Future[Any]:
        x, y = float(xy[0]), float(xy[1])
        d = DEFAULT_OBSTACLE
        spec = DynamicObstacleSpec(
            radius=d["radius"],
            waypoints=((x - d["half_travel"], y), (x + d["half_travel"], y)),
            speed=d["speed"],
            loop=False,
        )

        def fn(s: Simulator) -> str:
            if len(s.obstacles) >= MAX_OBSTACLES:
                return f"at most {MAX_OBSTACLES} dynamic obstacles"
            s.set_obstacles(s.obstacles.with_added(spec))
            return ""

        fut = self.core.sim().call(fn)

        def done(f: Future[Any]) -> None:
            if not f.cancelled() and f.exception() is None and f.result():
                self.core.notify(client, "Obstacle not added", f.result(), error=True)

        fut.add_done_callback(done)
        return fut

    def add_unmapped(self, xy: tuple[float, float], shape: str, client: Any = None) -> Future[Any]:
        """A static obstacle in the world at ``xy`` that the robot's map lacks (only its laser
        will see it): a 0.4 m box or a 0.2 m radius disc."""
        x, y = float(xy[0]), float(xy[1])
        d = DEFAULT_UNMAPPED
        ob = (
            UnmappedObstacle.box((x, y), (d["box"], d["box"]))
            if shape == "box"
            else UnmappedObstacle.disc((x, y), d["radius"])
        )

        def fn(s: Simulator) -> str:
            if len(s.unmapped) >= MAX_OBSTACLES:
                return f"at most {MAX_OBSTACLES} unmapped obstacles"
            x0, y0, x1, y1 = ob.bounds()
            g = s.world.geometry
            inside = g.contains_world(np.array([[x0, y0], [x1, y1]]))
            if not bool(np.all(inside)):
                return f"the {shape} at ({x:.2f}, {y:.2f}) would stick out of the world"
            s.set_unmapped((*s.unmapped, ob))
            return ""

        fut = self.core.sim().call(fn)

        def done(f: Future[Any]) -> None:
            if not f.cancelled() and f.exception() is None and f.result():
                self.core.notify(client, "Obstacle not added", f.result(), error=True)

        fut.add_done_callback(done)
        return fut

    def clear_obstacles(self, client: Any = None) -> Future[Any]:
        """Remove the moving obstacles and the unmapped ones added in the studio."""

        def fn(s: Simulator) -> None:
            s.set_obstacles(s.obstacles.cleared())
            if s.unmapped:
                s.set_unmapped(())

        return self.core.sim().call(fn)

    # ------------------------------------------------------------------ for the render loop

    def clear_preview(self) -> None:
        with self.core.state_lock:
            self.preview = None

    def forget_map(self) -> None:
        """A new map or scenario: no preview, and the gizmo goes to the new goal."""
        self.clear_preview()
        self.gizmo_goal = None

    def live_preview(self, gen: int, plan_version: int) -> GoalResult | None:
        """The goal preview to draw: shown until the simulator has replanned."""
        with self.core.state_lock:
            pv = self.preview
            if pv is not None and (self.preview_gen != gen or plan_version != pv.plan_version):
                self.preview = pv = None
        return pv

    def follow_goal(self, scene: Scene, goal: tuple[float, float]) -> None:
        """The goal gizmo follows the goal unless the user is dragging it."""
        if not self.dragging and self.gizmo_goal != goal:
            scene.move_goal_gizmo(goal)
            self.gizmo_goal = goal

    def status_note(self, snap: Snapshot, gen: int) -> str | None:
        with self.core.state_lock:
            lg, pgen = self.last_goal, self.preview_gen
        if (
            lg is not None
            and lg.approximate
            and pgen == gen
            and lg.adopted_version == snap.plan_version
        ):
            return (
                f"goal drag preview: approximate path (A* weight {lg.weight:g}, bounded "
                "search); planned with the real parameters when the goal is released"
            )
        return None

"""Record simulator runs to rosbags (``hybrid-planner run --bag``, the studio's recorder).

Uses the pure-Python ``rosbags`` library, imported lazily inside functions so that
``planner`` imports fast and without it. Three formats, chosen by the output name or
``storage``: a ``.bag`` file is ROS 1 (bag format 2.0, Noetic message definitions); any other
name is a ROS 2 bag directory (metadata version 8, Humble message definitions) with ``mcap``
(default) or ``sqlite3`` storage.

Topics (frames after REP 105: ``map`` -> ``odom`` -> ``base_link`` -> ``base_scan``):

=============== ======================== ==================================================
topic           type                     written
=============== ======================== ==================================================
``/scan``       sensor_msgs/LaserScan    each step, stamped when the scan was taken (the
                                         start of the step), frame ``base_scan``
``/global_path`` nav_msgs/Path           once per plan (when ``plan_version`` changes),
                                         frame ``map``, stamped when it was planned
``/goal``       geometry_msgs/PoseStamped at the start and on each goal change, frame ``map``
``/cmd_vel``    geometry_msgs/Twist      each step (the velocity the robot drives)
``/odom``       nav_msgs/Odometry        each step: ``odom`` -> ``base_link`` pose and the
                                         body-frame twist
``/tf``         tf2_msgs/TFMessage       each step: ``map`` -> ``odom`` (identity: the
                                         simulator has no drift) and ``odom`` -> ``base_link``
``/tf_static``  tf2_msgs/TFMessage       once, latched (ROS 1 ``latching=1``, ROS 2
                                         transient-local QoS): ``base_link`` -> ``base_scan``
``/map``        nav_msgs/OccupancyGrid   latched, at the start and on each map change, when
                                         the recorder is given the map (``record_run``
                                         passes the simulator's), frame ``map``
``/global_costmap`` nav_msgs/OccupancyGrid optional (``global_costmap=True``; ``run --bag
                                         ... --bag-costmap``, the studio's checkbox):
                                         latched, the planner's inflated costmap at the
                                         start and on each change (``costmap_version``),
                                         costmap_2d's cost -> occupancy table
                                         (:mod:`planner.world.cost_translation`)
=============== ======================== ==================================================

Time: simulated time ``t`` is written as ``EPOCH_NS + t`` (``t = 0`` is 2023-11-14 22:13:20
UTC), so stamps are positive and the same for the same run; every header stamp equals the
message's bag (receive) time, and bag times never decrease.

A recording is made in a hidden staging folder ``.NAME.XXXXXXXX.partial`` beside the output
and renamed into place by :meth:`BagRecorder.close`; a recording that fails or is aborted
(an exception, Ctrl-C, or SIGTERM / SIGHUP during :func:`record_run`) leaves nothing at the
output path. A recording killed outright (SIGKILL, power loss) leaves its staging folder; the
next recorder of the same output removes such stale folders (only folders of exactly that
name pattern beside the target whose recorder is gone: each live recording holds a lock on
its folder). An existing output is only replaced with ``overwrite=True``, and only if it is
a bag (a ROS 1 bag file, a ROS 2 bag folder), empty, or a symbolic link (the link is
replaced).

Example::

    from planner.bag.analysis import analyze_bag
    from planner.sim.scenario import load_scenario

    sim = load_scenario("maps/scenarios/house.yaml").make_simulator()
    metrics = record_run(sim, "runs/house")                  # ROS 2 bag, mcap storage
    print(analyze_bag("runs/house").to_dict())

This module holds the recorder (:class:`BagRecorder`, :func:`record_run`); the topics, bag
time and message building are :mod:`planner.bag.writer`, the storage choice, overwrite checks
and staging folders :mod:`planner.bag.staging` (their public names are importable from here
too). The analysis of any bag is :mod:`planner.bag.analysis`; ``hybrid-planner bag analyze``
and the ``--bag`` options of ``run`` are :mod:`planner.cli.bag`.
"""

from __future__ import annotations

import os
import shutil
import signal
import tempfile
import threading
import weakref
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np

from planner.bag.staging import STORAGES as STORAGES
from planner.bag.staging import (
    _check_replaceable,
    _fsync_tree,
    _lock_staging,
    _oserror,
    _remove,
    remove_stale_staging,
    staging_pattern,
    storage_for,
)
from planner.bag.writer import (
    CALLERID,
    EPOCH_NS,
    FRAME_BASE,
    FRAME_MAP,
    FRAME_ODOM,
    FRAME_SCAN,
    LATCHED,
    OPTIONAL_TOPICS,
    TOPICS,
    _Backend,
    _stamp_ns,
)
from planner.errors import BagError

if TYPE_CHECKING:
    from planner.sim.metrics import RunMetrics
    from planner.sim.simulator import Simulator, Snapshot
    from planner.world.costmap import Costmap
    from planner.world.grid import OccupancyGrid


class BagRecorder:
    """Writes simulator snapshots to a bag.

    Call :meth:`record` after each step (and once before the first step to record the start
    at ``t = 0``); it writes what is new since the last call: a scan with a new stamp, a path
    with a new ``plan_version``, a goal with a new value, and odometry / TF / ``cmd_vel`` for
    a new step. Snapshots that repeat a step (a paused run) add nothing; a run that jumps
    back in time (a reset) continues 1 ms after the last message so bag time keeps
    increasing. Calls are serialised by a lock; with ``storage="sqlite3"`` the bag must also
    be opened, written and closed on one thread (SQLite connections are bound to the thread
    that made them), which is why the studio records on the simulation thread.

    Args:
        path: the output: ``*.bag`` for ROS 1, otherwise a ROS 2 bag directory.
        storage: ``"mcap"`` (default for ROS 2), ``"sqlite3"`` or ``"ros1"``; None infers it
            from ``path``.
        overwrite: replace an existing ``path`` (otherwise :class:`BagError`) if it is a bag,
            empty, or a symbolic link; anything else is never replaced.
        laser_offset_x: forward offset of the laser from ``base_link`` (m) for
            ``/tf_static``.
        laser_offset_y: leftward offset of the laser from ``base_link`` (m).
        laser_offset_yaw: mounting yaw of the laser relative to ``base_link`` (rad).
        overwrite_hint: how the refusal to replace an existing ``path`` says to allow it
            (the command line names its ``--bag-overwrite`` flag).
        global_costmap: also write ``/global_costmap`` (the costmap :meth:`record` is given).

    Stale staging folders of killed recordings of ``path`` are removed first
    (:func:`remove_stale_staging`).

    Raises:
        BagError: ``path`` exists (without ``overwrite``), the storage contradicts the name,
            ``rosbags`` is not installed, or the bag cannot be written.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        storage: str | None = None,
        overwrite: bool = False,
        laser_offset_x: float = 0.0,
        laser_offset_y: float = 0.0,
        laser_offset_yaw: float = 0.0,
        overwrite_hint: str = "pass overwrite=True",
        global_costmap: bool = False,
    ) -> None:
        self.path = Path(path).absolute()
        self.global_costmap = bool(global_costmap)
        self._last_costmap: tuple[int, int] | None = None
        self.storage = storage_for(self.path, storage)
        self.overwrite = bool(overwrite)
        self.overwrite_hint = overwrite_hint
        self.laser_offset_x = float(laser_offset_x)
        self.laser_offset_y = float(laser_offset_y)
        self.laser_offset_yaw = float(laser_offset_yaw)
        if os.path.lexists(self.path):
            if not self.overwrite:
                raise BagError(f"{self.path}: already exists; {overwrite_hint} to replace it")
            _check_replaceable(self.path)
        self._lock_fd: int | None = None
        self._last_grid: Any = None
        self._lock = threading.RLock()
        self._state = "open"
        self.counts: dict[str, int] = {
            k: 0 for k in TOPICS if k not in OPTIONAL_TOPICS or self.global_costmap
        }
        self._last_ns: int | None = None
        self._offset_ns = 0
        self._last_step: tuple[int, float] | None = None
        self._last_scan_stamp: float | None = None
        self._last_plan_version: int | None = None
        self._last_goal: tuple[float, float, float | None] | None = None
        self._static_written = False
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if not os.access(self.path.parent, os.W_OK | os.X_OK):
                raise PermissionError(f"the folder {self.path.parent} is not writable")
            self._staging = Path(
                tempfile.mkdtemp(
                    prefix=f".{self.path.name}.", suffix=".partial", dir=self.path.parent
                )
            )
        except OSError as exc:
            raise BagError(f"{self.path}: cannot create the bag here: {_oserror(exc)}") from exc
        self._cleanup_at_exit = weakref.finalize(self, shutil.rmtree, str(self._staging), True)
        try:
            self._lock_fd = _lock_staging(self._staging)
        except OSError as exc:
            self._cleanup()
            raise BagError(f"{self.path}: cannot create the bag here: {_oserror(exc)}") from exc
        remove_stale_staging(self.path)
        self._staged = self._staging / self.path.name
        try:
            optional = frozenset({"/global_costmap"} if self.global_costmap else ())
            self._backend = _Backend(self._staged, self.storage, optional=optional)
        except ImportError as exc:
            self._cleanup()
            raise BagError(
                f"{self.path}: recording bags needs the rosbags package "
                f"(pip install rosbags): {exc}"
            ) from exc
        except Exception as exc:
            self._cleanup()
            raise BagError(f"{self.path}: cannot open the bag for writing: {exc}") from exc

    # ------------------------------------------------------------------ public API

    @property
    def closed(self) -> bool:
        return self._state != "open"

    def record(
        self,
        snapshot: Snapshot,
        grid: OccupancyGrid | None = None,
        costmap: Costmap | None = None,
    ) -> None:
        """Write what ``snapshot`` adds to the bag (see the class docs); ``grid``, the map
        the run is on, is written to ``/map`` when it is not the one written last;
        ``costmap``, the planner's costmap, to ``/global_costmap`` (when asked for) when it
        or the snapshot's ``costmap_version`` changed."""
        with self._lock:
            if self._state != "open":
                raise BagError(f"{self.path}: the recorder is {self._state}")
            try:
                self._record(snapshot, grid)
                if self.global_costmap and costmap is not None:
                    key = (id(costmap), int(snapshot.costmap_version))
                    if key != self._last_costmap:
                        ns = self._last_ns if self._last_ns is not None else self._ns(snapshot.t)
                        self._write("/global_costmap", ns, self._costmap_msg(ns, costmap))
                        self._last_costmap = key
            except Exception as exc:
                self._abort_locked()
                raise BagError(
                    f"{self.path}: recording failed: {type(exc).__name__}: {exc}"
                ) from exc

    def close(self) -> Path:
        """Finish the bag and move it to :attr:`path` (idempotent). Returns the path."""
        with self._lock:
            if self._state == "closed":
                return self.path
            if self._state != "open":
                raise BagError(f"{self.path}: the recording was aborted; no bag was written")
            try:
                self._backend.close()
                _fsync_tree(self._staged)
                self._publish()
            except BagError:
                self._abort_locked()
                raise
            except Exception as exc:
                self._abort_locked()
                raise BagError(f"{self.path}: could not finish the bag: {exc}") from exc
            self._state = "closed"
            self._cleanup()
            return self.path

    def abort(self) -> None:
        """Drop the recording: nothing is written to :attr:`path` (idempotent)."""
        with self._lock:
            if self._state == "open":
                self._abort_locked()

    def __enter__(self) -> BagRecorder:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()

    # ------------------------------------------------------------------ internals

    def _abort_locked(self) -> None:
        try:
            self._backend.abort()
        except Exception:  # best effort: the staging folder goes anyway
            pass
        self._state = "aborted"
        self._cleanup()

    def _cleanup(self) -> None:
        shutil.rmtree(self._staging, ignore_errors=True)
        if self._lock_fd is not None:
            os.close(self._lock_fd)
            self._lock_fd = None

    def _publish(self) -> None:
        target = self.path
        if target.exists() or target.is_symlink():
            if not self.overwrite:
                raise BagError(f"{target}: already exists; {self.overwrite_hint} to replace it")
            _check_replaceable(target)
            old = self._staging / ".replaced"
            os.rename(target, old)
            try:
                os.rename(self._staged, target)
            except BaseException:
                os.rename(old, target)
                raise
            _remove(old)
        else:
            os.rename(self._staged, target)

    def _ns(self, t: float) -> int:
        """Bag time of simulated time ``t``, never before the last message written."""
        ns = _stamp_ns(t) + self._offset_ns
        if self._last_ns is not None and ns < self._last_ns:
            ns = self._last_ns
        return ns

    def _write(self, topic: str, ns: int, msg: Any) -> None:
        self._backend.write(topic, ns, msg)
        self.counts[topic] += 1
        self._last_ns = ns

    def _record(self, s: Snapshot, grid: OccupancyGrid | None = None) -> None:
        b = self._backend
        step_key = (int(s.step), float(s.t))
        if self._last_step is not None and (
            s.step < self._last_step[0] or s.t < self._last_step[1]
        ):
            # The run was reset: continue 1 ms after the last message, forget what was seen.
            t_first = s.scan.stamp if s.scan is not None else s.t
            assert self._last_ns is not None
            self._offset_ns = self._last_ns + 1_000_000 - _stamp_ns(t_first)
            self._last_step = None
            self._last_scan_stamp = None
            self._last_plan_version = None
        new_step = self._last_step != step_key
        scan = s.scan
        new_scan = scan is not None and (
            self._last_scan_stamp is None or scan.stamp > self._last_scan_stamp
        )
        # Plans and goals take effect at the start of the step (when its scan was taken).
        t_start = scan.stamp if (scan is not None and new_scan) else s.t
        ns_start = self._ns(t_start)
        if not self._static_written:
            tf = b.transform(
                ns_start,
                FRAME_BASE,
                FRAME_SCAN,
                self.laser_offset_x,
                self.laser_offset_y,
                0.0,
                self.laser_offset_yaw,
            )
            self._write("/tf_static", ns_start, b.tf_message([tf]))
            self._static_written = True
        if grid is not None and grid is not self._last_grid:
            self._write("/map", ns_start, self._map_msg(ns_start, grid))
            self._last_grid = grid
        if scan is not None and new_scan:
            self._write("/scan", ns_start, self._scan_msg(ns_start, scan, s.t - scan.stamp))
            self._last_scan_stamp = scan.stamp
        goal = (float(s.goal[0]), float(s.goal[1]), s.goal_yaw)
        if goal != self._last_goal:
            yaw = goal[2] if goal[2] is not None else 0.0
            msg = b.pose_stamped(ns_start, FRAME_MAP, goal[0], goal[1], yaw, "/goal")
            self._write("/goal", ns_start, msg)
            self._last_goal = goal
        if s.plan_version != self._last_plan_version and s.plan_version > 0 and len(s.path):
            self._write("/global_path", ns_start, self._path_msg(ns_start, s.path, s.goal_yaw))
            self._last_plan_version = s.plan_version
        if new_step:
            ns = self._ns(s.t)
            p, tw = s.pose, s.twist
            self._write("/cmd_vel", ns, b.twist(tw.v, tw.w))
            self._write("/odom", ns, self._odom_msg(ns, p.x, p.y, p.theta, tw.v, tw.w))
            tfs = [
                b.transform(ns, FRAME_MAP, FRAME_ODOM, 0.0, 0.0, 0.0, 0.0),
                b.transform(ns, FRAME_ODOM, FRAME_BASE, p.x, p.y, 0.0, p.theta),
            ]
            self._write("/tf", ns, b.tf_message(tfs))
            self._last_step = step_key

    def _scan_msg(self, ns: int, scan: Any, period: float) -> Any:
        b = self._backend
        return b.T["sensor_msgs/msg/LaserScan"](
            header=b.header(ns, scan.frame_id or FRAME_SCAN, "/scan"),
            angle_min=float(scan.angle_min),
            angle_max=float(scan.angle_max),
            angle_increment=float(scan.angle_increment),
            time_increment=0.0,
            scan_time=float(period) if period > 0 else 0.0,
            range_min=float(scan.range_min),
            range_max=float(scan.range_max),
            ranges=np.asarray(scan.ranges, dtype=np.float32),
            intensities=np.zeros(0, dtype=np.float32),
        )

    def _path_msg(self, ns: int, path: np.ndarray, goal_yaw: float | None) -> Any:
        b = self._backend
        xy = np.asarray(path, dtype=np.float64)
        d = np.diff(xy, axis=0)
        yaws = np.arctan2(d[:, 1], d[:, 0]) if len(d) else np.zeros(0)
        last = goal_yaw if goal_yaw is not None else (float(yaws[-1]) if len(yaws) else 0.0)
        yaws = np.append(yaws, last)
        poses = [
            b.pose_stamped(ns, FRAME_MAP, x, y, th) for (x, y), th in zip(xy, yaws, strict=True)
        ]
        Path_ = b.T["nav_msgs/msg/Path"]
        return Path_(header=b.header(ns, FRAME_MAP, "/global_path"), poses=poses)

    def _map_msg(self, ns: int, grid: OccupancyGrid) -> Any:
        b = self._backend
        T = b.T
        ox, oy, oyaw = grid.origin
        info = T["nav_msgs/msg/MapMetaData"](
            map_load_time=b.time(ns),
            resolution=float(grid.resolution),
            width=int(grid.width),
            height=int(grid.height),
            origin=b.pose(ox, oy, oyaw),
        )
        return T["nav_msgs/msg/OccupancyGrid"](
            header=b.header(ns, FRAME_MAP, "/map"),
            info=info,
            data=np.ascontiguousarray(grid.data, dtype=np.int8).ravel(),
        )

    def _costmap_msg(self, ns: int, costmap: Costmap) -> Any:
        """``costmap`` as costmap_2d publishes it (cost -> occupancy table), frame ``map``."""
        from planner.world.cost_translation import costmap_to_occupancy

        b = self._backend
        T = b.T
        g = costmap.geometry
        info = T["nav_msgs/msg/MapMetaData"](
            map_load_time=b.time(ns),
            resolution=float(g.resolution),
            width=int(g.width),
            height=int(g.height),
            origin=b.pose(float(g.origin_x), float(g.origin_y), 0.0),
        )
        return T["nav_msgs/msg/OccupancyGrid"](
            header=b.header(ns, FRAME_MAP, "/global_costmap"),
            info=info,
            data=np.ascontiguousarray(costmap_to_occupancy(costmap.cost), dtype=np.int8).ravel(),
        )

    def _odom_msg(self, ns: int, x: float, y: float, theta: float, v: float, w: float) -> Any:
        b = self._backend
        T = b.T
        cov = np.zeros(36, dtype=np.float64)
        return T["nav_msgs/msg/Odometry"](
            header=b.header(ns, FRAME_ODOM, "/odom"),
            child_frame_id=FRAME_BASE,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](
                pose=b.pose(x, y, theta), covariance=cov
            ),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=b.twist(v, w), covariance=cov.copy()
            ),
        )


def record_run(
    sim: Simulator,
    path: str | os.PathLike[str],
    *,
    storage: str | None = None,
    overwrite: bool = False,
    max_steps: int | None = None,
    on_step: Callable[[Snapshot], None] | None = None,
    overwrite_hint: str = "pass overwrite=True",
    global_costmap: bool = False,
) -> RunMetrics:
    """Step ``sim`` to a terminal status (or ``max_steps``) while recording it (and its map,
    on ``/map``) to ``path``; returns ``sim.metrics()``. The start (``t = 0``, or wherever
    ``sim`` stands) is recorded first; ``global_costmap`` adds ``/global_costmap``. On any
    failure, Ctrl-C, SIGTERM or SIGHUP no bag and
    no staging folder is left beside ``path`` (the signals raise :class:`KeyboardInterrupt`
    while recording, on the main thread)."""
    laser = getattr(sim, "laser", None)
    offset = [float(getattr(laser, f"offset_{k}", 0.0) or 0.0) for k in ("x", "y", "yaw")]
    with (
        _SignalsInterrupt(),
        BagRecorder(
            path,
            storage=storage,
            overwrite=overwrite,
            laser_offset_x=offset[0],
            laser_offset_y=offset[1],
            laser_offset_yaw=offset[2],
            overwrite_hint=overwrite_hint,
            global_costmap=global_costmap,
        ) as rec,
    ):

        def costmap() -> Costmap | None:
            return sim.costmap if global_costmap else None

        grid = getattr(sim, "grid", None)
        rec.record(sim.snapshot, grid, costmap())
        n = 0
        while not sim.done and (max_steps is None or n < max_steps):
            sim.step()
            snap = sim.snapshot
            rec.record(snap, getattr(sim, "grid", None), costmap())
            if on_step is not None:
                on_step(snap)
            n += 1
    return sim.metrics()


class _SignalsInterrupt:
    """While active (on the main thread): SIGTERM and SIGHUP raise KeyboardInterrupt, so an
    interrupted recording is aborted and cleaned up like one stopped with Ctrl-C."""

    _SIGNALS = tuple(getattr(signal, n) for n in ("SIGTERM", "SIGHUP") if hasattr(signal, n))

    def __init__(self) -> None:
        self._old: dict[int, Any] = {}

    @staticmethod
    def _raise(signum: int, _frame: Any) -> None:
        raise KeyboardInterrupt(f"signal {signal.Signals(signum).name}")

    def __enter__(self) -> None:
        if threading.current_thread() is not threading.main_thread():
            return
        for sig in self._SIGNALS:
            try:
                self._old[sig] = signal.signal(sig, self._raise)
            except (ValueError, OSError):  # pragma: no cover - not settable here
                pass

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old.clear()


__all__ = [
    "BagRecorder",
    "CALLERID",
    "EPOCH_NS",
    "TOPICS",
    "LATCHED",
    "record_run",
    "remove_stale_staging",
    "staging_pattern",
    "storage_for",
]

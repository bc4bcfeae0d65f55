"""SimRunner: a simulator stepped by one background thread, fed by a command queue.

UI-agnostic (the studio uses it; so can a notebook). Callers never touch the simulator:
they post commands (set params, set goal, set start, pause, resume, step, reset, speed,
obstacles, or any function to run on the simulation thread) and read the latest immutable
:class:`planner.sim.simulator.Snapshot`. Each command returns a ``Future`` that resolves once the
simulation thread has applied it (with the command's exception, e.g. a
:class:`planner.errors.ParameterError`, for bad values). An exception inside a step becomes
the ``error`` status with its message; the thread keeps serving commands.

Example::

    from planner.sim.scenario import load_scenario

    sim = load_scenario("maps/scenarios/house.yaml").make_simulator()
    runner = SimRunner(sim, real_time_factor=5.0)
    runner.start()
    runner.set_goal((3.0, 1.0)).result()
    snap = runner.latest()
    runner.stop()
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future
from typing import Any

from planner.config.params import Params
from planner.sim.simulator import Simulator, Snapshot
from planner.types import Pose2D
from planner.world.obstacles import DynamicObstacles

log = logging.getLogger(__name__)

#: At most this many simulation steps per tick, so a slow machine drops real-time instead of
#: falling into a spiral of ever longer catch-up bursts.
MAX_STEPS_PER_TICK = 400


class SimRunner:
    """Owns a :class:`Simulator` and steps it from a daemon thread.

    Args:
        sim: the simulator (owned by the runner from now on).
        real_time_factor: simulated seconds per wall second (e.g. 0.5 to 20).
        tick_hz: how often the thread publishes a snapshot and drains commands.
        paused: start paused.
    """

    def __init__(
        self,
        sim: Simulator,
        *,
        real_time_factor: float = 1.0,
        tick_hz: float = 60.0,
        paused: bool = False,
    ) -> None:
        self._sim = sim
        self._rtf = float(real_time_factor)
        self._tick = 1.0 / float(tick_hz)
        self._paused = paused
        self._queue: queue.Queue[tuple[Callable[[Simulator], Any], Future[Any]]] = queue.Queue()
        self._lock = threading.Lock()
        self._latest: Snapshot = sim.snapshot
        self._version = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._budget = 0.0  # simulated seconds owed to real time
        # A command taken off the queue while waiting, applied first by the next drain.
        self._front: tuple[Callable[[Simulator], Any], Future[Any]] | None = None
        self._listeners: list[Callable[[Snapshot], None]] = []
        self.steps_per_second = 0.0
        self.last_error: str | None = None

    # ------------------------------------------------------------------ lifecycle

    def start(self) -> SimRunner:
        if self._thread is not None:
            raise RuntimeError("runner already started")
        self._thread = threading.Thread(target=self._loop, name="sim-runner", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the thread and wait for it (pending commands are cancelled)."""
        self._stop.set()
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join(timeout)
        if self._front is not None:
            self._front[1].cancel()
            self._front = None
        while True:
            try:
                _, fut = self._queue.get_nowait()
            except queue.Empty:
                break
            fut.cancel()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    # ------------------------------------------------------------------ reading

    def latest(self) -> Snapshot:
        """The newest snapshot (immutable; safe to read from any thread)."""
        with self._lock:
            return self._latest

    @property
    def version(self) -> int:
        """Increments each time a new snapshot is published."""
        with self._lock:
            return self._version

    @property
    def paused(self) -> bool:
        return self._paused

    @property
    def real_time_factor(self) -> float:
        return self._rtf

    @property
    def params(self) -> Params:
        """The parameters in force (read-only; change them with :meth:`set_params`)."""
        return self._sim.params

    # ------------------------------------------------------------------ commands

    def call(self, fn: Callable[[Simulator], Any]) -> Future[Any]:
        """Run ``fn(sim)`` on the simulation thread; the future holds its result."""
        fut: Future[Any] = Future()
        if self._stop.is_set():
            fut.cancel()
            return fut
        self._queue.put((fn, fut))
        if self._thread is None:  # not started: apply synchronously (tests, scripts)
            self._drain()
        return fut

    def set_params(self, params: Params) -> Future[Any]:
        return self.call(lambda s: s.set_params(params))

    def set_goal(self, goal: tuple[float, ...]) -> Future[Any]:
        return self.call(lambda s: s.set_goal(goal))

    def set_start(self, start: Pose2D) -> Future[Any]:
        return self.call(lambda s: s.set_start(start))

    def set_obstacles(self, obstacles: DynamicObstacles) -> Future[Any]:
        return self.call(lambda s: s.set_obstacles(obstacles))

    def reset(self) -> Future[Any]:
        return self.call(lambda s: s.reset())

    def replace_simulator(self, sim: Simulator) -> Future[Any]:
        """Swap in another simulator (a new map or scenario) on the simulation thread."""

        def swap(_: Simulator) -> None:
            self._sim = sim
            self._budget = 0.0

        return self.call(swap)

    def pause(self) -> Future[Any]:
        return self.call(lambda s: self._set_paused(True))

    def resume(self) -> Future[Any]:
        return self.call(lambda s: self._set_paused(False))

    def step(self, n: int = 1) -> Future[Any]:
        """Advance ``n`` steps now (works while paused)."""

        def run(s: Simulator) -> None:
            for _ in range(int(n)):
                self._safe_step(s)

        return self.call(run)

    def set_real_time_factor(self, factor: float) -> Future[Any]:
        f = float(factor)
        if not (0.0 < f <= 1000.0):
            raise ValueError(f"real-time factor must be in (0, 1000], got {factor!r}")

        def apply(_: Simulator) -> None:
            self._rtf = f

        return self.call(apply)

    # ------------------------------------------------------------------ the thread

    def _set_paused(self, paused: bool) -> None:
        self._paused = paused
        self._budget = 0.0

    def _publish(self) -> None:
        snap = self._sim.snapshot
        with self._lock:
            if snap is not self._latest:
                self._latest = snap
                self._version += 1

    def add_step_listener(self, fn: Callable[[Snapshot], None]) -> Future[Any]:
        """Call ``fn(snapshot)`` on the simulation thread after every step (e.g. a bag
        recorder that must see each step). A listener that raises is removed and logged."""

        def add(_: Simulator) -> None:
            self._listeners.append(fn)

        return self.call(add)

    def remove_step_listener(self, fn: Callable[[Snapshot], None]) -> Future[Any]:
        def remove(_: Simulator) -> None:
            if fn in self._listeners:
                self._listeners.remove(fn)

        return self.call(remove)

    def _safe_step(self, sim: Simulator) -> None:
        if sim.done:
            return
        try:
            sim.step()
        except Exception as exc:  # the thread must survive any bug in a step
            msg = f"{type(exc).__name__}: {exc}"
            log.exception("simulation step failed")
            self.last_error = msg
            sim._set_status("error", msg)
            sim._snapshot = None
        for fn in list(self._listeners):
            try:
                fn(sim.snapshot)
            except Exception:
                log.exception("step listener failed; removed")
                self._listeners.remove(fn)

    def _drain(self) -> None:
        while True:
            if self._front is not None:
                (fn, fut), self._front = self._front, None
            else:
                try:
                    fn, fut = self._queue.get_nowait()
                except queue.Empty:
                    break
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                result = fn(self._sim)
            except Exception as exc:
                self._publish()
                fut.set_exception(exc)
                continue
            # Publish first, so a caller woken by the future reads the new state.
            self._publish()
            fut.set_result(result)
        self._publish()

    def _loop(self) -> None:
        last = time.perf_counter()
        window_t0, window_steps = last, 0
        while not self._stop.is_set():
            try:
                self._drain()
                now = time.perf_counter()
                elapsed, last = now - last, now
                sim = self._sim
                if not self._paused and not sim.done:
                    dt = sim.params.local_planner.dt
                    self._budget += elapsed * self._rtf
                    n = min(int(self._budget / dt), MAX_STEPS_PER_TICK)
                    for _ in range(n):
                        self._safe_step(sim)
                        if sim.done:
                            break
                    self._budget = max(0.0, self._budget - n * dt)
                    if n == MAX_STEPS_PER_TICK:
                        self._budget = 0.0  # cannot keep up: drop the backlog
                    window_steps += n
                else:
                    self._budget = 0.0
                self._publish()
                if now - window_t0 >= 1.0:
                    self.steps_per_second = window_steps / (now - window_t0)
                    window_t0, window_steps = now, 0
            except Exception:  # never die silently
                log.exception("simulation runner loop error")
            # Sleep until the next tick, waking early for a command.
            remaining = self._tick - (time.perf_counter() - last)
            if remaining > 0:
                try:
                    self._front = self._queue.get(timeout=remaining)
                except queue.Empty:
                    continue

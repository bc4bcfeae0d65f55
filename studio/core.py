"""The state the parts of the simulator studio share (:class:`StudioCore`): its settings, the
server, runner, scene and panels once started, the loaded scenario, the locks, and the
helpers every part uses (notify a client, post to the runner, deliver a download).

Locks: ``frame_lock`` (re-entrant) is held by the render loop for a whole frame and by a map
switch; ``state_lock`` guards the small shared fields the callbacks and the render loop both
touch (goal preview, parameters in flight, the running sweep and recording).
"""

from __future__ import annotations

import dataclasses
import threading
from collections import deque
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.config.params import Params
from planner.sim.runner import SimRunner
from planner.sim.scenario import Scenario
from planner.sim.simulator import Simulator
from studio import clients
from studio.panels import Panels
from studio.scene import Scene, ViewOptions
from studio.targets import Entry


def goal_tuple(goal: NDArray[np.float64], yaw: float | None) -> tuple[float, ...]:
    g = (float(goal[0]), float(goal[1]))
    return g if yaw is None else (*g, float(yaw))


@dataclasses.dataclass
class RenderStats:
    """Render-loop timing (for the benchmark)."""

    frames: int = 0
    started: float = 0.0
    frame_times: deque[float] = dataclasses.field(default_factory=lambda: deque(maxlen=600))
    frame_starts: deque[float] = dataclasses.field(default_factory=lambda: deque(maxlen=600))
    goal_latencies: deque[float] = dataclasses.field(default_factory=lambda: deque(maxlen=600))

    def rate(self) -> float:
        s = list(self.frame_starts)
        if len(s) < 2:
            return 0.0
        return (len(s) - 1) / (s[-1] - s[0])


class StudioCore(clients.CoreState):
    """Settings and shared state of one simulator studio (see the module docstring)."""

    def __init__(
        self,
        scenario: Scenario,
        entry: Entry,
        entries: list[Entry],
        *,
        host: str,
        port: int,
        export_dir: Path | None,
        real_time_factor: float,
        max_upload_bytes: int,
    ) -> None:
        super().__init__(host=host, port=port, export_dir=export_dir)
        self.real_time_factor = real_time_factor
        self.max_upload_bytes = max_upload_bytes
        self.scenario = scenario
        self.entry = entry
        self.entries = entries
        self.view = ViewOptions()
        self.runner: SimRunner | None = None
        self.scene: Scene | None = None
        self.panels: Panels | None = None
        self.stats = RenderStats()
        self.frame_lock = threading.RLock()
        self.state_lock = threading.Lock()
        self.generation = 0  # +1 per map / scenario switch
        #: the frame to draw instead of the live one (studio.replay), or None
        self.replay_frame: Callable[[ViewOptions], Any] | None = None
        self.tmpdir: Path | None = None

    def sim(self) -> SimRunner:
        """The runner (the studio must be started)."""
        assert self.runner is not None, "studio not started"
        return self.runner

    def temp_dir(self) -> Path:
        """The studio's temporary folder (removed on stop)."""
        assert self.tmpdir is not None, "studio not started"
        return self.tmpdir

    def current_params(self) -> Params:
        if self.runner is None:
            return self.scenario.params
        return self.runner.params

    def current_scenario(self, timeout: float = 5.0) -> Scenario:
        """The scenario as it stands (start, goal, parameters, obstacles from the simulator)."""

        def fn(s: Simulator) -> Any:
            return s.start, goal_tuple(s.goal, s.goal_yaw), s.params, tuple(s.obstacles.specs)

        start, goal, params, obstacles = self.sim().call(fn).result(timeout)
        return self.scenario.with_changes(
            start=start, goal=goal, params=params, obstacles=obstacles
        )

    def deliver(self, client: Any, filename: str, data: bytes) -> None:
        """An export: downloaded by ``client`` and, with an export folder, saved there."""
        self.last_download = (filename, data)
        clients.send_download(client, filename, data)
        if self.export_dir is not None:
            path = clients.save_export(self.notifier, client, self.export_dir, filename, data)
            if path is not None:
                self.last_saved = path

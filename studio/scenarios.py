"""Switching the studio's map / scenario: the dropdown's entries (bundled, then uploaded) and
the switch itself, which replaces the runner's simulator and redraws the map. On any error the
current map stays (and the client is told why).
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import CancelledError
from typing import Any

from planner.errors import HybridPlannerError
from planner.sim.scenario import Scenario, scenario_for_map
from studio.clients import fit_camera
from studio.core import StudioCore
from studio.goals import Goals
from studio.param_history import ParamHistory
from studio.recording import BagRecording
from studio.render import RenderLoop
from studio.sessions import Sessions
from studio.targets import Entry, load_target


class Scenarios:
    """The map / scenario of one studio and the dropdown's entries (``core.entries``)."""

    def __init__(
        self, core: StudioCore, goals: Goals, recording: BagRecording, render: RenderLoop
    ) -> None:
        self.core = core
        self.goals = goals
        self.recording = recording
        self.render = render
        #: the parameter choice on a switch (:mod:`studio.sessions`), once wired
        self.sessions: Sessions | None = None
        #: called (under the frame lock) after a new map is drawn
        self.on_switch: list[Callable[[], None]] = []
        #: the undo history: a switch's parameter change is one undoable step (once wired)
        self.history: ParamHistory | None = None

    def entry_labels(self) -> tuple[str, ...]:
        return tuple(e.label for e in self.core.entries)

    def current_entry_label(self) -> str:
        return self.core.entry.label

    def load_entry(self, label: str, client: Any = None) -> bool:
        """Switch to a bundled (or previously uploaded) map / scenario by its label."""
        core = self.core
        entry = next((e for e in core.entries if e.label == label), None)
        if entry is None:
            core.notify(client, "Unknown map", str(label), error=True)
            return False
        if entry == core.entry:
            return True
        try:
            if entry.kind == "upload":
                sc = scenario_for_map(entry.path, params=core.current_params())
            else:  # a scenario, a bare map or a session zip
                sc, _ = load_target(entry.path)
        except HybridPlannerError as exc:
            core.notify(client, "Map not loaded", str(exc), error=True)
            return False
        if self.sessions is not None and entry.kind != "upload":
            sc = self.sessions.params_for(sc, client)
        return self.switch(sc, entry, client)

    def add_upload(self, entry: Entry) -> None:
        """Forget an earlier upload of the same label (the new one replaces it)."""
        self.core.entries = [e for e in self.core.entries if e.label != entry.label]

    def switch(self, sc: Scenario, entry: Entry, client: Any = None) -> bool:
        """Replace the simulator with one for ``sc`` (the current map stays on any error)."""
        core = self.core
        try:
            sim = sc.make_simulator()
        except HybridPlannerError as exc:
            core.notify(client, "Map not loaded", str(exc), error=True)
            return False
        self.recording.stop(client)  # finalised before the simulator is replaced
        before = core.current_params() if core.runner is not None else None
        with core.frame_lock:
            runner = core.sim()
            fut = runner.replace_simulator(sim)
            try:
                fut.result(10.0)
            except (CancelledError, TimeoutError):
                return False
            runner.call(self.render.drop_ghost)
            core.scenario = sc
            core.entry = entry
            if entry not in core.entries:
                core.entries.insert(0, entry)
            core.generation += 1
            self.goals.forget_map()
            self.render.forget_map()
            assert core.scene is not None and core.server is not None
            core.scene.set_map(sc.map.grid)
            for hook in self.on_switch:
                hook()
            fit_camera(core.server, sc.map.grid.geometry)
            if core.panels is not None:
                core.panels.set_entries(self.entry_labels(), entry.label)
        if self.history is not None and before is not None:
            self.history.record(before, sc.params)  # undo puts the old parameters back
        core.notify(client, "Loaded", f"{entry.label} ({sc.description or sc.name})")
        return True

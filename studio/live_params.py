"""Parameter changes from the controls: validated against the whole tree (cross-field rules
included), posted to the simulation thread as one command, tracked while in flight.

A control with a change in flight is not overwritten by the render loop's sync, and a revert
shows the newest value still on its way (never a stale one).
"""

from __future__ import annotations

from collections.abc import Mapping
from concurrent.futures import Future
from typing import Any

from planner.config.params import Params, coerce_value, get_value, param_info, with_values
from planner.errors import ParameterError
from planner.sim.runner import SimRunner
from planner.sim.simulator import Simulator
from studio.core import StudioCore


class LiveParams:
    """Parameter changes of one studio. ``pending`` (changes in flight per path) and
    ``requested`` (the last valid value posted per path) are guarded by ``core.state_lock``."""

    def __init__(self, core: StudioCore) -> None:
        self.core = core
        self.pending: dict[str, int] = {}
        self.requested: dict[str, Any] = {}

    def _revert(self, paths: list[str]) -> None:
        panels = self.core.panels
        if panels is not None:
            for path in paths:
                if path in panels.params:
                    panels.revert_param(path)

    def set_values(self, values: Mapping[str, Any], client: Any = None) -> Future[Any] | None:
        """Validate a set of parameter changes together (cross-field rules included) and post
        them as one command (the path of every slider change and of *Apply best*). Invalid
        values notify the client and put the controls back; returns the command's future."""
        core = self.core
        if core.closing:
            return None
        values = dict(values)
        paths = list(values)
        try:
            with_values(core.current_params(), values)
        except ParameterError as exc:
            core.notify(client, "Invalid parameter", str(exc), error=True)
            self._revert(paths)
            return None
        with core.state_lock:
            for path in paths:
                self.pending[path] = self.pending.get(path, 0) + 1
                self.requested[path] = values[path]

        def fn(s: Simulator) -> Any:
            return s.set_params(with_values(s.params, values))

        fut = core.sim().call(fn)

        def done(f: Future[Any]) -> None:
            with core.state_lock:
                for path in paths:
                    n = self.pending.get(path, 1) - 1
                    if n <= 0:
                        self.pending.pop(path, None)
                    else:
                        self.pending[path] = n
            if f.cancelled():
                return
            exc = f.exception()
            if exc is not None:
                core.notify(client, "Invalid parameter", str(exc), error=True)
                if not core.closing:
                    self._revert(paths)

        fut.add_done_callback(done)
        return fut

    def shown_value(self, path: str) -> Any:
        """What a parameter's control should show: the newest value still on its way to the
        simulator, else the value in force (so reverting never shows a stale value)."""
        with self.core.state_lock:
            if self.pending.get(path, 0) > 0 and path in self.requested:
                return coerce_value(param_info(path), self.requested[path])
        return get_value(self.core.current_params(), path)

    def in_force(self, runner: SimRunner) -> tuple[set[str], Params]:
        """(paths with a change in flight, ``runner``'s parameters), read under one lock:
        every change not pending any more is already in those parameters, so a control synced
        from them is never set back to a stale value."""
        with self.core.state_lock:
            return set(self.pending), runner.params

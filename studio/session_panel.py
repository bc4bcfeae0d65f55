"""The Files tab's session controls: what a switch does with the tuned parameters, putting
the scenario's own parameters back, and the session zip export (the behaviour is
:mod:`studio.sessions`)."""

from __future__ import annotations

from typing import Any, Protocol

import viser

#: The choices of the "on switching scenario" dropdown.
KEEP_TUNED = "keep my tuned parameters"
USE_SCENARIO = "use the scenario's own parameters"
SWITCH_CHOICES = (KEEP_TUNED, USE_SCENARIO)


class SessionActions(Protocol):
    """What the session controls call (the simulator studio implements it)."""

    def set_keep_params(self, choice: str) -> bool: ...

    def use_scenario_params(self, client: Any = None) -> object: ...

    def export_session(self, client: Any = None) -> object: ...


class SessionPanel:
    """Built inside the Files tab (the caller opens the tab's context)."""

    def __init__(self, gui: Any, actions: SessionActions) -> None:
        self.on_switch = gui.add_dropdown(
            "on switching scenario",
            SWITCH_CHOICES,
            initial_value=KEEP_TUNED,
            hint="keep: the tuned robot parameters stay (the new scenario's seed, time limit "
            "and laser apply); own: the new scenario's parameters replace them",
        )
        self.use_own = gui.add_button(
            "Use this scenario's parameters",
            icon=viser.Icon.ARROW_BACK_UP,
            hint="put the current scenario's own parameters back (the tuned ones are lost)",
        )

        @self.on_switch.on_update
        def _(event: Any) -> None:
            if not actions.set_keep_params(str(event.target.value)):
                self.on_switch.value = KEEP_TUNED

        @self.use_own.on_click
        def _(event: Any) -> None:
            actions.use_scenario_params(event.client)

    def add_export(self, gui: Any, actions: SessionActions) -> None:
        """The "Session (zip)" export button (inside the Export folder)."""
        self.export = gui.add_button(
            "Session (zip: map + scenario + parameters)",
            icon=viser.Icon.FILE_ZIP,
            hint="one file that hybrid-planner run / sweep and Upload here all open",
        )

        @self.export.on_click
        def _(event: Any) -> None:
            actions.export_session(event.client)

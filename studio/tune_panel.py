"""The Tune tab's choices beyond the ticked parameters: sweep any numeric parameter (pick it
and add it to the sweep), and the metric the ranking puts first."""

from __future__ import annotations

from typing import Any

import viser

from planner.config.params import iter_params, param_info
from studio.param_controls import param_hint

#: The ranking choices of the Tune tab: label -> ``rank_by`` of the sweep (summary keys,
#: ``-`` = higher is better). Success comes first in each: a fast failure never wins.
RANK_CHOICES: dict[str, tuple[str, ...]] = {
    "success, then time to goal": ("-success_rate", "time_to_goal_mean", "-min_clearance_mean"),
    "success, then clearance": ("-success_rate", "-min_clearance_mean", "time_to_goal_mean"),
    "success, then fewer replans": ("-success_rate", "replans_mean", "time_to_goal_mean"),
    "success, then smoothness": ("-success_rate", "oscillation_mean", "time_to_goal_mean"),
}
DEFAULT_RANK = "success, then time to goal"


def sweepable_params() -> tuple[str, ...]:
    """Every numeric parameter a sweep can vary (ints and floats; not the seed, which
    repeats vary)."""
    out = []
    for info in iter_params():
        if info.spec.kind in (int, float) and info.path != "simulation.seed":
            out.append(info.path)
    return tuple(sorted(out))


class TuneChoices:
    """Built inside the Tune tab (the caller opens its context). ``add_checkbox(path)`` adds
    a ticked parameter to the "Parameters to sweep" folder."""

    def __init__(self, gui: Any, folder: Any, checkboxes: dict[str, Any]) -> None:
        self.gui = gui
        self.folder = folder
        self.checkboxes = checkboxes
        paths = sweepable_params()
        self.pick = gui.add_dropdown(
            "any parameter",
            paths,
            initial_value="apf_local.max_speed" if "apf_local.max_speed" in paths else paths[0],
            hint="every numeric parameter of the tree; Add puts it in the sweep",
        )
        self.add = gui.add_button("Add to the sweep", icon=viser.Icon.PLUS)
        self.rank = gui.add_dropdown(
            "rank by",
            tuple(RANK_CHOICES),
            initial_value=DEFAULT_RANK,
            hint="what the ranked table and Apply best put first (after success)",
        )

        @self.add.on_click
        def _(event: Any) -> None:
            self.add_checkbox(str(self.pick.value))

    def add_checkbox(self, path: str) -> Any:
        """Tick ``path`` for the sweep (added to the folder if it is not there yet)."""
        if path not in sweepable_params():
            return None
        box = self.checkboxes.get(path)
        if box is None:
            info = param_info(path)
            with self.folder:
                box = self.gui.add_checkbox(path, True, hint=param_hint(info))
            self.checkboxes[path] = box
        box.value = True
        return box

    def rank_by(self) -> tuple[str, ...]:
        return RANK_CHOICES.get(str(self.rank.value), RANK_CHOICES[DEFAULT_RANK])

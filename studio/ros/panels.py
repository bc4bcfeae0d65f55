"""The ROS studio's GUI: the status panel, and the Parameters (live controls of the nodes'
parameters), Goal, View and Files tabs."""

from __future__ import annotations

import html
from collections.abc import Callable
from pathlib import Path
from typing import Any

import viser

from studio import layers as L
from studio.ros.params import RosParams


class RosPanels:
    """Builds the GUI on ``server``: parameter controls through ``params``; the View tab's
    toggles call ``on_toggle()``, *Clear trajectory* ``on_clear_trajectory()``."""

    def __init__(
        self,
        server: viser.ViserServer,
        params: RosParams,
        *,
        status: str,
        export_dir: Path | None,
        on_toggle: Callable[[], None],
        on_clear_trajectory: Callable[[], None],
    ) -> None:
        gui = server.gui
        self.status = gui.add_markdown(status)
        self.toggles: dict[str, Any] = {}
        tabs = gui.add_tab_group()
        with tabs.add_tab("Parameters", viser.Icon.ADJUSTMENTS):
            gui.add_markdown(
                "Changes go through the nodes' dynamic_reconfigure servers "
                "(`/apf_local`, `/astar_global`, `/inflation_layer`, `/simulation`), "
                "generated from the parameter tree; the nodes apply them at once."
            )
            params.build_controls(gui)
            reload_btn = gui.add_button(
                "Reload from the nodes",
                icon=viser.Icon.REFRESH,
                hint="read the parameter server again",
            )
        with tabs.add_tab("Goal", viser.Icon.TARGET):
            gui.add_markdown(
                "Click on the map or drag the gizmo to send a goal on "
                "`/move_base_simple/goal` (a drag sends when released)."
            )
            self.face_travel = gui.add_checkbox(
                "face travel direction",
                True,
                hint="goal heading = direction from the robot to the goal",
            )
            self.goal_yaw_deg = gui.add_slider(
                "goal yaw [deg]",
                min=-180.0,
                max=180.0,
                step=5.0,
                initial_value=0.0,
                hint="goal heading when 'face travel direction' is off",
            )
            clear_btn = gui.add_button("Clear trajectory", icon=viser.Icon.TRASH)
        with tabs.add_tab("View", viser.Icon.EYE):
            for attr, label in (
                ("costmap", "inflated costmap"),
                ("trajectory", "trajectory (from /odom)"),
                ("laser", "laser hits"),
                ("forces", "forces at robot"),
            ):
                h = gui.add_checkbox(label, True)
                self.toggles[attr] = h
                h.on_update(lambda _e: on_toggle())
            with gui.add_folder("Legend", expand_by_default=False):
                gui.add_markdown(L.legend_markdown())
        with tabs.add_tab("Files", viser.Icon.FOLDER):
            ros1 = gui.add_button("Parameters (ROS 1 YAML)", icon=viser.Icon.DOWNLOAD)
            ros2 = gui.add_button("Parameters (ROS 2 YAML)", icon=viser.Icon.DOWNLOAD)
            note = (
                f"Exports are also saved in `{html.escape(str(export_dir))}`."
                if export_dir is not None
                else "Exports download in the browser."
            )
            gui.add_markdown(note)

        def on_reload(event: Any) -> None:
            params.reload(event.client)

        reload_btn.on_click(on_reload)
        clear_btn.on_click(lambda _e: on_clear_trajectory())
        for button, layout in ((ros1, "ros1"), (ros2, "ros2")):

            def on_export(event: Any, layout: str = layout) -> None:
                params.export_params(layout, event.client)

            button.on_click(on_export)

    def visible(self) -> dict[str, bool]:
        """The View tab's toggles."""
        return {k: bool(h.value) for k, h in self.toggles.items()}

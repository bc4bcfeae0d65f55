"""The state the parts of the ROS studio share (:class:`RosCore`): its settings, the bridge,
the server and scene once started, the connection state the display shows, and the goal and
robot pose that the goal handling and the view both use."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from planner.types import Pose2D
from studio.clients import CoreState
from studio.ros.graph import Tf, master_uri
from studio.ros.scene import RosScene


class RosCore(CoreState):
    """Settings and shared state of one ROS studio."""

    def __init__(
        self, *, host: str, port: int, export_dir: Path | None, bridge: Any, own_bridge: bool
    ) -> None:
        super().__init__(host=host, port=port, export_dir=export_dir)
        self.bridge: Any = bridge
        self.own_bridge = own_bridge
        self.master_uri = master_uri()
        self.tf: Tf | None = None
        self.scene: RosScene | None = None
        self.state = "idle"  # the bridge's connection state as the display last showed it
        self.goal: tuple[float, float, float] | None = None  # the last goal sent from here
        self.robot_pose: Pose2D | None = None  # from /odom (and tf)
        self.dragging = False  # the goal gizmo is being dragged

    def clients(self) -> list[Any]:
        if self.server is None:
            return []
        return list(self.server.get_clients().values())

    @property
    def global_frame(self) -> str:
        frame = getattr(self.bridge, "global_frame", "map")
        return str(frame)

    def not_connected(self) -> str:
        return f"not connected to the ROS master at {self.master_uri} (state {self.state})"

"""The state the parts of the ROS studio share (:class:`RosCore`): its settings, the bridge,
the server and scene once started, the connection state the display shows, and the goal and
robot pose that the goal handling and the view both use."""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

import viser

from planner.types import Pose2D
from studio.clients import Notifier
from studio.ros.graph import Tf, master_uri
from studio.ros.scene import RosScene


class RosCore:
    """Settings and shared state of one ROS studio."""

    def __init__(
        self, *, host: str, port: int, export_dir: Path | None, bridge: Any, own_bridge: bool
    ) -> None:
        self.host = host
        self.requested_port = port
        self.export_dir = export_dir
        self.bridge: Any = bridge
        self.own_bridge = own_bridge
        self.master_uri = master_uri()
        self.tf: Tf | None = None
        self.server: viser.ViserServer | None = None
        self.scene: RosScene | None = None
        self.notifier = Notifier()
        self.last_download: tuple[str, bytes] | None = None
        self.last_saved: Path | None = None
        self.state = "idle"  # the bridge's connection state as the display last showed it
        self.stopped = False
        self.goal: tuple[float, float, float] | None = None  # the last goal sent from here
        self.robot_pose: Pose2D | None = None  # from /odom (and tf)
        self.dragging = False  # the goal gizmo is being dragged

    @property
    def messages(self) -> deque[str]:
        return self.notifier.messages

    @property
    def closing(self) -> bool:
        return self.stopped

    def notify(self, client: Any, title: str, body: str, *, error: bool = False) -> None:
        """A notification to ``client`` (None: only the status panel's message list)."""
        self.notifier.notify(client, title, body, error=error)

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

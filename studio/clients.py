"""What a studio sends to its browser clients besides the scene: notifications (mirrored in
the status panel's message list), file downloads (also saved into the export folder) and the
top-down camera that fits a map. Shared by the simulator studio and the ROS one; every send
tolerates a client that went away.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from pathlib import Path
from typing import Any

import viser

from planner.world.grid import GridGeometry
from studio import files as F
from studio import layers as L
from studio.server import server_url

log = logging.getLogger(__name__)

MESSAGES_KEPT = 50


class Notifier:
    """Notifications to the client that caused them, and the list of recent messages."""

    def __init__(self, maxlen: int = MESSAGES_KEPT) -> None:
        self.messages: deque[str] = deque(maxlen=maxlen)
        #: when each of ``messages`` came (time.monotonic s)
        self.stamps: deque[float] = deque(maxlen=maxlen)

    def recent(self, *, max_age: float = 30.0, n: int = 3) -> list[str]:
        """The last ``n`` messages of the last ``max_age`` seconds (oldest first)."""
        now = time.monotonic()
        fresh = [m for m, t in zip(self.messages, self.stamps, strict=False) if now - t <= max_age]
        return fresh[-n:]

    def notify(self, client: Any, title: str, body: str, *, error: bool = False) -> None:
        """A notification to ``client`` (None: only the message list and the log)."""
        self.messages.append(f"{title}: {body}")
        self.stamps.append(time.monotonic())
        (log.warning if error else log.info)("%s: %s", title, body)
        if client is None:
            return
        try:
            client.add_notification(
                title,
                body,
                color="red" if error else "blue",
                auto_close_seconds=12.0 if error else 5.0,
                with_close_button=True,
            )
        except Exception:  # the client may be gone
            log.debug("notification to a closed client dropped")


class CoreState:
    """The state both studios' parts share: where the studio serves, the server once
    started, the notifications, the last download and export, whether it is stopping."""

    def __init__(self, *, host: str, port: int, export_dir: Path | None) -> None:
        self.host = host
        self.requested_port = port
        self.export_dir = export_dir
        self.server: viser.ViserServer | None = None
        self.notifier = Notifier()
        self.last_download: tuple[str, bytes] | None = None
        self.last_saved: Path | None = None
        self.stopped = False

    @property
    def messages(self) -> deque[str]:
        return self.notifier.messages

    @property
    def closing(self) -> bool:
        return self.stopped

    def notify(self, client: Any, title: str, body: str, *, error: bool = False) -> None:
        """A notification to the client that caused it (None: only the status panel's message
        list)."""
        self.notifier.notify(client, title, body, error=error)


class CoreFacade:
    """The read-only views of a :class:`CoreState` that both studio facades expose."""

    _core: CoreState

    @property
    def host(self) -> str:
        return self._core.host

    @property
    def export_dir(self) -> Path | None:
        return self._core.export_dir

    @property
    def server(self) -> viser.ViserServer | None:
        return self._core.server

    @property
    def messages(self) -> deque[str]:
        return self._core.messages

    @property
    def last_download(self) -> tuple[str, bytes] | None:
        return self._core.last_download

    @property
    def last_saved(self) -> Path | None:
        return self._core.last_saved

    @property
    def port(self) -> int:
        """The port served on (the requested one until the server has started)."""
        if self._core.server is None:
            return self._core.requested_port
        return int(self._core.server.get_port())

    @property
    def url(self) -> str:
        return server_url(self.host, self.port)

    @property
    def closing(self) -> bool:
        return self._core.closing


def send_download(client: Any, filename: str, data: bytes) -> None:
    """Offer ``data`` to ``client`` as a download (nothing if the client is None or gone)."""
    if client is None:
        return
    try:
        client.send_file_download(filename, data, save_immediately=True)
    except Exception:
        log.debug("download to a closed client dropped")


def save_export(
    notifier: Notifier, client: Any, export_dir: Path, filename: str, data: bytes
) -> Path | None:
    """Save an export into ``export_dir`` (atomically, sanitised name) and say so; None (and
    an error notification) if it cannot be saved."""
    try:
        path = F.save_export(export_dir, filename, data)
    except (OSError, F.UploadError) as exc:
        notifier.notify(client, "Export not saved", str(exc), error=True)
        return None
    notifier.notify(client, "Exported", f"saved {path}")
    return path


def fit_camera(server: viser.ViserServer, geometry: GridGeometry) -> None:
    """Point the initial camera (and every connected client's) straight down at the map,
    fitted with a margin into the part of the window left of the control panel."""
    g = geometry
    cx, cy, wm, hm = L.map_extent(g.width, g.height, g.resolution, g.origin_x, g.origin_y)
    fov = math.radians(45.0)
    t = math.tan(0.5 * fov)
    aspect = 1.6  # a typical browser window
    # fit the map (10 % margin) into the ~70 % of the window left of the control panel
    h = max(1.1 * hm / (2.0 * t), 1.1 * wm / (2.0 * t * aspect * 0.68), 1.0)
    # ... by looking at a point right of the map centre
    cx_view = cx + 0.15 * (2.0 * h * t * aspect)
    pos, look = (cx_view, cy, h), (cx_view, cy, 0.0)
    cam = server.initial_camera
    cam.position = pos
    cam.look_at = look
    cam.up = (0.0, 1.0, 0.0)
    cam.fov = fov
    for client in server.get_clients().values():
        try:
            client.camera.position = pos
            client.camera.look_at = look
        except Exception:
            log.debug("camera update for a closed client dropped")

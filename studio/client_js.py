"""The studio's small client-side script (``static/studio_client.js``) and its channel back.

viser 1.1 has no keyboard events, no hover position and no way to tell that a number box holds
text it could not parse (its client then sends nothing). The studio adds these in one script,
loaded once per page from a GUI HTML element (an ``<img onerror>``: viser renders HTML
elements with ``innerHTML``, where ``<script>`` tags do not run). The script talks back
through one hidden text control: each message is a JSON object ``{"cmd": ..., "seq": n, ...}``
written as that control's value (viser's own ``GuiUpdateMessage``, so the origin guard and the
client bookkeeping apply as to any control).

:class:`ClientBridge` owns the three GUI elements (loader, configuration, map information) and
dispatches the messages to handlers registered with :meth:`ClientBridge.on`.

The map information (origin, resolution, size and the costmap as zlib + base64) lets the page
show the cell and cost under the cursor without a round trip (``DecompressionStream``).
"""

from __future__ import annotations

import base64
import html
import json
import logging
import threading
import zlib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.world.grid import GridGeometry

log = logging.getLogger(__name__)

SCRIPT_PATH = Path(__file__).resolve().parent.parent / "static" / "studio_client.js"
#: A bridge message longer than this is refused (a stroke of points is a few kB).
MAX_MESSAGE_CHARS = 200_000
#: Costmaps with more cells than this are not sent to the page (the cursor shows no cost).
MAX_COST_CELLS = 16_000_000

Handler = Callable[[Any, dict[str, Any]], object]


def loader_html(script: str) -> str:
    """HTML that runs ``script`` once per page (an image that fails to load runs its
    ``onerror``; the script itself returns early if it already ran)."""
    b64 = base64.b64encode(script.encode("utf-8")).decode("ascii")
    code = (
        "if(!window.__hpLoaded){window.__hpLoaded=1;"
        f"(0,eval)(new TextDecoder().decode(Uint8Array.from(atob('{b64}'),c=>c.charCodeAt(0))))}}"
    )
    return (
        f'<img alt="" src="data:," style="display:none" onerror="{html.escape(code, quote=True)}">'
    )


def data_html(element_id: str, attr: str, payload: dict[str, Any]) -> str:
    """A hidden ``<div id=element_id data-attr='json'>`` (the script reads it)."""
    text = html.escape(json.dumps(payload, separators=(",", ":")), quote=True)
    return f'<div id="{element_id}" data-{attr}="{text}" style="display:none"></div>'


def map_info(
    geometry: GridGeometry, cost: NDArray[np.uint8] | None, key: object = None
) -> dict[str, Any]:
    """The map information the page needs for the cursor readout: origin [m], resolution
    [m/cell], width and height [cells], and the costmap ``cost[iy, ix]`` (H, W) uint8 as
    zlib-compressed base64 (row 0 at the map origin, as the grid), or None if too big."""
    info: dict[str, Any] = {
        "origin": [float(geometry.origin_x), float(geometry.origin_y)],
        "resolution": float(geometry.resolution),
        "width": int(geometry.width),
        "height": int(geometry.height),
        "cost": None,
        "cost_key": None,
    }
    if cost is not None and cost.shape == (geometry.height, geometry.width):
        if cost.size <= MAX_COST_CELLS:
            raw = np.ascontiguousarray(cost, dtype=np.uint8).tobytes()
            info["cost"] = base64.b64encode(zlib.compress(raw, 6)).decode("ascii")
            info["cost_key"] = repr(key)
    return info


class ClientBridge:
    """The client script's GUI elements and its message channel (see the module docstring).

    Args:
        gui: the server's GUI API (``server.gui``); the elements go in its current container.
    """

    def __init__(self, gui: Any) -> None:
        self._lock = threading.Lock()
        self._handlers: dict[str, Handler] = {}
        self._config: dict[str, Any] = {}
        self._last_seq: dict[Any, int] = {}
        self.channel = gui.add_text("hp-bridge", "", visible=False)
        self._config["bridge"] = self.channel._impl.uuid  # internal (viser 1.1): the uuid
        try:
            script = SCRIPT_PATH.read_text(encoding="utf-8")
        except OSError as exc:  # a missing asset must not stop the studio
            log.warning(
                "cannot read %s (%s): no keyboard shortcuts or cursor readout", SCRIPT_PATH, exc
            )
            script = ""
        self.config_el = gui.add_html(data_html("hp-config", "cfg", self._config))
        self.mapinfo_el = gui.add_html(data_html("hp-mapinfo", "info", {}))
        self.reply_el = gui.add_html(data_html("hp-reply", "reply", {}))
        self.loader_el = gui.add_html(loader_html(script) if script else "")

        @self.channel.on_update
        def _(event: Any) -> None:
            self._dispatch(event.client, str(event.target.value))

    @property
    def uuid(self) -> str:
        return str(self._config["bridge"])

    def on(self, cmd: str, fn: Handler) -> None:
        """Handle the script's ``cmd`` messages: ``fn(client, message_dict)``."""
        self._handlers[cmd] = fn

    def set_config(self, **values: Any) -> None:
        """Merge ``values`` into the configuration the script reads (JSON-serialisable)."""
        with self._lock:
            self._config.update(values)
            self.config_el.content = data_html("hp-config", "cfg", self._config)

    def config(self) -> dict[str, Any]:
        with self._lock:
            return dict(self._config)

    def set_map_info(self, info: dict[str, Any]) -> None:
        self.mapinfo_el.content = data_html("hp-mapinfo", "info", info)

    def reply(self, client: Any, payload: dict[str, Any]) -> bool:
        """Send ``payload`` to one client's script only (the ``#hp-reply`` element of that page;
        the other pages keep theirs). False if the client is gone or None."""
        conn = getattr(client, "_websock_connection", None)  # internal (viser 1.1)
        if conn is None:
            return False
        try:
            from viser._messages import GuiUpdateMessage

            content = data_html("hp-reply", "reply", payload)
            conn.queue_message(GuiUpdateMessage(self.reply_el._impl.uuid, {"content": content}))
        except (AttributeError, TypeError) as exc:
            log.debug("cannot reply to a client: %r", exc)
            return False
        return True

    def dispatch(self, client: Any, text: str) -> bool:
        """Handle one message as if the script had sent it (tests use this); True if a
        handler ran."""
        return self._dispatch(client, text)

    def _dispatch(self, client: Any, text: str) -> bool:
        if not text or len(text) > MAX_MESSAGE_CHARS:
            return False
        try:
            msg = json.loads(text)
        except ValueError:
            log.debug("unreadable client message %.80r", text)
            return False
        if not isinstance(msg, dict) or not isinstance(msg.get("cmd"), str):
            return False
        fn = self._handlers.get(msg["cmd"])
        if fn is None:
            log.debug("unknown client command %r", msg["cmd"])
            return False
        try:
            fn(client, msg)
        except Exception:  # a bad message must never break the server
            log.exception("client command %r failed", msg["cmd"])
            return False
        return True

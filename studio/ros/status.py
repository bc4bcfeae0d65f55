"""The ROS studio's status panel: topic rates and ages, the connection state, the nodes'
status lines (all dynamic text HTML-escaped: viser's markdown renders raw HTML)."""

from __future__ import annotations

import html
from collections import deque
from collections.abc import Mapping

RATE_WINDOW = 3.0
RATE_TOPICS = ("map", "costmap", "path", "odom", "scan", "forces")
STALE_AFTER = 5.0  # s without /odom and /scan before the status says so


class RateMeter:
    """Message rates (Hz over the last few seconds) and ages from the bridge's versions."""

    def __init__(self, window: float = RATE_WINDOW) -> None:
        self.window = window
        self._hist: deque[tuple[float, dict[str, int]]] = deque()
        self._last_change: dict[str, float] = {}
        self._last: dict[str, int] = {}

    def update(self, now: float, versions: Mapping[str, int]) -> None:
        for k, v in versions.items():
            if self._last.get(k) != v:
                self._last_change[k] = now
        self._last = dict(versions)
        self._hist.append((now, dict(versions)))
        while len(self._hist) > 2 and now - self._hist[1][0] >= self.window:
            self._hist.popleft()

    def rate(self, key: str) -> float:
        if len(self._hist) < 2:
            return 0.0
        (t0, v0), (t1, v1) = self._hist[0], self._hist[-1]
        if t1 - t0 <= 0:
            return 0.0
        return max(0, v1.get(key, 0) - v0.get(key, 0)) / (t1 - t0)

    def age(self, key: str, now: float) -> float | None:
        t = self._last_change.get(key)
        return None if t is None else now - t


def state_line(state: str, uri: str) -> tuple[str, str]:
    """(colour, text) of the connection state."""
    u = html.escape(uri)
    if state == "connected":
        return "#128a3a", f"connected to {u}"
    if state == "disconnected":
        return "#d0202a", f"DISCONNECTED - lost the ROS master at {u}, reconnecting..."
    if state == "connecting":
        return "#c77700", f"connecting to {u}..."
    if state == "stopped":
        return "#666666", "stopped"
    return "#c77700", f"waiting for a ROS master at {u}..."


def ros_status_markdown(
    *,
    state: str,
    uri: str,
    rates: Mapping[str, float],
    ages: Mapping[str, float | None],
    apf_status: str | None,
    sim_status: str | None,
    goal: tuple[float, float, float] | None,
    seeded: bool,
    messages: list[str],
) -> str:
    """The status panel (dynamic text HTML-escaped: viser's markdown renders raw HTML)."""
    e = html.escape
    colour, text = state_line(state, uri)
    lines = [
        f'<div style="font-size:1.1em;font-weight:bold;color:{colour}">&#9679; {text}</div>',
        "",
        "| topic | rate | last |",
        "|---|---|---|",
    ]
    for key in RATE_TOPICS:
        age = ages.get(key)
        last = "-" if age is None else f"{age:.1f} s ago"
        lines.append(f"| {e(key)} | {rates.get(key, 0.0):.1f} Hz | {last} |")
    live = [a for a in (ages.get("odom"), ages.get("scan")) if a is not None]
    if state == "connected" and not live:
        lines += ["", "*no /odom or /scan received yet: are the nodes running?*"]
    elif state == "connected" and min(live) > STALE_AFTER:
        lines += [
            "",
            "*no /odom or /scan for a while: are the nodes running on this master? (nodes "
            "started on a master that went away must be started again)*",
        ]
    lines += [
        "",
        f"**apf_local**: {e(apf_status or '-')}",
        "",
        f"**sim / robot**: {e(sim_status or '-')}",
    ]
    if goal is not None:
        lines += ["", f"**goal sent**: ({goal[0]:.2f}, {goal[1]:.2f}, {goal[2]:.2f} rad)"]
    if not seeded:
        lines += ["", "*parameters: defaults (not read from the parameter server yet)*"]
    if messages:
        lines += ["", "**messages**", ""]
        lines += [f"- {e(m)}" for m in messages[-4:]]
    return "\n".join(lines)

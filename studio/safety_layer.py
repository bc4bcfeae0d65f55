"""Scene layer of the speed and safety fixes (issue 12): the collision predictor's trail, the
tracked moving obstacles with velocity arrows, and the regulated speed limit.

Pure-numpy helpers (tested without a server) and :class:`SafetyLayer`, which owns its scene
handles and updates them from a :class:`~planner.sim.simulator.Snapshot`:

* the predicted footprint trail: the rollout of the command that was sent, drawn as its
  centre line plus the footprint outline at a few poses along it, coloured by the
  predictor's behaviour (free green, slowdown amber, approach orange, stop/evade red);
* tracked obstacles: a circle per track and an arrow of its velocity (1 s of motion);
* the regulated speed limit: a label above the robot (``v 0.42 / 0.50 m/s``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from studio import layers as L

Z_TRAIL = 0.025
Z_TRACKS = 0.05
BEHAVIOUR_RGB = {
    "free": (40, 170, 80),
    "slowdown": (230, 170, 20),
    "approach": (240, 120, 20),
    "stop": (220, 40, 40),
    "evade": (220, 40, 160),
}
TRACK_RGB = (150, 60, 200)
#: footprint outlines drawn along the trail
TRAIL_OUTLINES = 4


def trail_segments(
    trail: NDArray[np.float64] | None, outline: NDArray[np.float64], z: float = Z_TRAIL
) -> NDArray[np.float32]:
    """(S, 2, 3) segments: the trail's centre line (N, 3 poses ``x, y, theta``) and the
    footprint ``outline`` (P, 2, robot frame) at :data:`TRAIL_OUTLINES` poses along it."""
    if trail is None or trail.shape[0] < 2:
        return np.zeros((0, 2, 3), np.float32)
    parts = [L.polyline_segments(trail[:, :2], z)]
    picks = np.unique(np.linspace(0, trail.shape[0] - 1, TRAIL_OUTLINES + 1).astype(int)[1:])
    for k in picks:
        x, y, th = trail[k]
        c, s = math.cos(th), math.sin(th)
        pts = np.stack(
            [x + c * outline[:, 0] - s * outline[:, 1], y + s * outline[:, 0] + c * outline[:, 1]],
            1,
        )
        parts.append(L.polygon_segments(pts, z))
    return np.concatenate(parts).astype(np.float32)


def track_segments(tracked: NDArray[np.float64] | None, z: float = Z_TRACKS) -> NDArray[np.float32]:
    """(S, 2, 3) segments: a circle per track (K, 5 ``x, y, vx, vy, r``)."""
    if tracked is None or tracked.shape[0] == 0:
        return np.zeros((0, 2, 3), np.float32)
    return np.concatenate(
        [L.circle_segments((float(t[0]), float(t[1])), float(t[4]), z) for t in tracked]
    ).astype(np.float32)


def track_arrows(tracked: NDArray[np.float64] | None, z: float = Z_TRACKS) -> NDArray[np.float32]:
    """(K, 2, 3) arrows from each track's centre to where it will be in 1 s."""
    if tracked is None or tracked.shape[0] == 0:
        return np.zeros((0, 2, 3), np.float32)
    out = np.zeros((tracked.shape[0], 2, 3), np.float32)
    out[:, 0, :2] = tracked[:, :2]
    out[:, 1, :2] = tracked[:, :2] + tracked[:, 2:4]
    out[:, :, 2] = z
    return out


def speed_text(v: float, limit: float) -> str:
    """The label text: measured speed over the regulated limit."""
    lim = "-" if not math.isfinite(limit) else f"{limit:.2f}"
    return f"v {v:.2f} / {lim} m/s"


def _colours(seg: NDArray[np.float32], rgb: tuple[int, int, int]) -> NDArray[np.uint8]:
    """(S, 2, 3) one colour for every segment end."""
    return np.tile(np.array(rgb, np.uint8), (seg.shape[0], 2, 1))


class SafetyLayer:
    """The trail, track and speed-limit handles (created once; properties set per frame)."""

    def __init__(self, server: Any) -> None:
        sc = server.scene
        empty = np.zeros((0, 2, 3), np.float32)
        # trail and tracks start empty: hidden until they have segments (a new page's first
        # frame then builds only what it draws)
        self.trail = sc.add_line_segments(
            "/safety/trail",
            empty,
            BEHAVIOUR_RGB["free"],
            thickness=2.0,
            thickness_units="screen",
            visible=False,
        )
        self.tracks = sc.add_line_segments(
            "/safety/tracks",
            empty,
            TRACK_RGB,
            thickness=2.5,
            thickness_units="screen",
            visible=False,
        )
        self.arrows = sc.add_arrows(
            "/safety/velocities",
            np.zeros((1, 2, 3), np.float32),
            TRACK_RGB,
            shaft_radius=0.015,
            head_radius=0.04,
            head_length=0.08,
            visible=False,
        )
        self.label = sc.add_label("/safety/speed", "", position=(0.0, 0.0, 0.45))
        self._n_arrows = 1

    def update(self, snap: Any, outline: NDArray[np.float64]) -> None:
        """Set the handles from ``snap``; ``outline`` (P, 2) is the footprint in the robot
        frame."""
        seg = trail_segments(snap.predicted, outline)
        rgb = BEHAVIOUR_RGB.get(snap.prediction, BEHAVIOUR_RGB["free"])
        self.trail.points = seg
        self.trail.colors = _colours(seg, rgb)
        self.trail.visible = seg.shape[0] > 0
        tracks = track_segments(snap.tracked)
        self.tracks.points = tracks
        self.tracks.colors = _colours(tracks, TRACK_RGB)
        self.tracks.visible = tracks.shape[0] > 0
        arrows = track_arrows(snap.tracked)
        if arrows.shape[0]:
            self.arrows.points = arrows
            self.arrows.colors = np.tile(np.array(TRACK_RGB, np.uint8), (arrows.shape[0], 1))
            self.arrows.visible = True
        else:
            self.arrows.visible = False
        p = snap.pose
        self.label.position = (p.x, p.y, 0.45)
        self.label.text = speed_text(snap.twist.v, snap.speed_limit)

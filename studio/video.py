"""Video export of a run (MP4 or GIF), rendered on the server from the studio's layers.

Each frame is drawn with Pillow from the same pure layers the scene uses
(:mod:`studio.layers`: occupancy colours, the translucent costmap overlay, laser hits from the
scan, the force arrows), plus the path, the trajectory so far, the robot with its heading, the
start and the goal, and a caption (t, speed, clearance). MP4 is encoded with the ffmpeg binary
that the ``imageio-ffmpeg`` wheel ships (H.264, yuv420p); GIF with Pillow. Nothing is
downloaded at run time.

:func:`render_video` takes the run's snapshots (``planner.sim.simulator.Snapshot``, in time
order), reports progress through ``on_progress(fraction)`` and returns the file's bytes.
"""

from __future__ import annotations

import io
import math
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw

from planner.errors import HybridPlannerError
from planner.sim.simulator import Snapshot
from planner.world.grid import OccupancyGrid
from studio import big_map as BM
from studio import layers as L

FORMATS = ("MP4", "GIF")
MAX_SIDE = 960  # px, the longest side of a frame
FPS = {"MP4": 20, "GIF": 10}
MAX_FRAMES = {"MP4": 1200, "GIF": 200}
MAX_SIDE_OF = {"MP4": MAX_SIDE, "GIF": 640}
CAPTION_H = 22


class VideoError(HybridPlannerError):
    """A video cannot be made (no frames, no encoder, the encoder failed)."""


def frame_indices(times: Sequence[float], fps: int, max_frames: int) -> NDArray[np.int64]:
    """Which snapshots become frames: one per ``1 / fps`` s of simulated time (real time),
    thinned evenly to at most ``max_frames`` (a long run plays faster)."""
    t = np.asarray(times, dtype=np.float64)
    if t.size == 0:
        return np.zeros(0, np.int64)
    duration = float(t[-1] - t[0])
    n = int(min(max_frames, max(2, math.floor(duration * fps) + 1)))
    want = np.linspace(t[0], t[-1], n)
    idx = np.clip(np.searchsorted(t, want - 1e-9, side="left"), 0, t.size - 1)
    return np.asarray(np.unique(idx), dtype=np.int64)


class FrameRenderer:
    """Draws snapshots of one map into RGB frames (H, W, 3) uint8 (H, W even)."""

    def __init__(
        self,
        grid: OccupancyGrid,
        cost: NDArray[np.uint8] | None = None,
        *,
        max_side: int = MAX_SIDE,
    ) -> None:
        g = grid.geometry
        self.geometry = g
        if max_side < 2:
            raise ValueError(f"max_side must be at least 2 px, got {max_side}")
        k = max(1, min(8, max_side // max(g.width, g.height)))
        # a map bigger than a frame: f x f cells per pixel, each pixel keeping its block's most
        # important cell (studio.big_map: one-cell walls never vanish, as in the scene)
        f = BM.overview_factor(g.height, g.width, max_px=max_side)
        data = BM.reduce_occupancy(grid.data, f) if f > 1 else grid.data
        base = L.occupancy_rgb(data).astype(np.float64)
        if cost is not None and cost.shape == grid.data.shape:
            ov = L.costmap_rgba(BM.reduce_cost(cost, f) if f > 1 else cost).astype(np.float64)
            a = ov[..., 3:4] / 255.0
            base = base * (1.0 - a) + ov[..., :3] * a
        img = Image.fromarray(np.rint(base).astype(np.uint8)[::-1])  # row 0 at the bottom
        if f > 1:  # one pixel per block (the last blocks may reach past the map: unknown)
            bw, bh = img.size
            w, h = bw, bh
            s = max_side / max(w, h)
            if s >= 1.1:  # back up to the frame's size (nearest: every block stays drawn)
                w, h = max(1, math.floor(w * s)), max(1, math.floor(h * s))
                img = img.resize((w, h), Image.Resampling.NEAREST)
            # pixels per metre along x and y (the rounded sizes differ a little)
            self._sx = w / (bw * f * g.resolution)
            self._sy = h / (bh * f * g.resolution)
        else:
            w, h = g.width * k, g.height * k
            img = img.resize((w, h), Image.Resampling.NEAREST)
            self._sx = self._sy = k / g.resolution
        self.px_per_m = min(self._sx, self._sy)
        # even sizes (H.264 with yuv420p; CAPTION_H is even): an odd side gets one white row
        # at the top or column at the right, so that no map cell is cut off
        self.w, self.map_h = w + w % 2, h + h % 2
        self.h = self.map_h + CAPTION_H
        self.base = Image.new("RGB", (self.w, self.h), (255, 255, 255))
        # the image's bottom row is the map's row 0, at the frame's bottom
        self.base.paste(img, (0, CAPTION_H + self.map_h - h))

    def px(self, x: float, y: float) -> tuple[float, float]:
        """Frame pixel (u right, v down) of the world point (x, y) [m]."""
        g = self.geometry
        u = (x - g.origin_x) * self._sx
        v = CAPTION_H + self.map_h - (y - g.origin_y) * self._sy
        return u, v

    def _line(
        self, d: ImageDraw.ImageDraw, pts: NDArray[np.float64], rgb: tuple[int, ...], w: int
    ) -> None:
        if pts.shape[0] < 2:
            return
        d.line([self.px(float(x), float(y)) for x, y in pts], fill=rgb, width=w)

    def render(self, s: Snapshot, robot_radius: float, goal_tolerance: float) -> NDArray[np.uint8]:
        img = self.base.copy()
        d = ImageDraw.Draw(img)
        self._line(d, L.decimate_polyline(s.path, 2000), L.PATH_RGB, 3)
        self._line(d, L.decimate_polyline(s.trajectory, 4000), L.TRAJECTORY_RGB, 2)
        hits, _ = L.scan_layers(s.sensor_pose or s.pose, s.scan, 0.0)
        for x, y, _z in hits[:: max(1, hits.shape[0] // 720)]:
            u, v = self.px(float(x), float(y))
            d.rectangle((u - 1, v - 1, u + 1, v + 1), fill=L.LASER_HIT_RGB)
        # start, goal and tolerance
        m = max(4.0, 0.09 * self.px_per_m)
        u, v = self.px(s.start.x, s.start.y)
        d.ellipse((u - m, v - m, u + m, v + m), fill=L.START_RGB)
        gx, gy = s.goal
        u, v = self.px(gx, gy)
        tol = max(3.0, goal_tolerance * self.px_per_m)
        d.ellipse((u - tol, v - tol, u + tol, v + tol), outline=L.GOAL_RGB, width=2)
        d.ellipse((u - m * 0.8, v - m * 0.8, u + m * 0.8, v + m * 0.8), fill=L.GOAL_RGB)
        for xy, r in zip(np.asarray(s.obstacles_xy), np.asarray(s.obstacles_r), strict=False):
            u, v = self.px(float(xy[0]), float(xy[1]))
            rr = max(2.0, float(r) * self.px_per_m)
            d.ellipse((u - rr, v - rr, u + rr, v + rr), fill=L.OBSTACLE_RGB)
        # robot (at least 5 px so it stays visible on a big map) and its heading
        p = s.pose
        u, v = self.px(p.x, p.y)
        rr = max(5.0, robot_radius * self.px_per_m)
        d.ellipse(
            (u - rr, v - rr, u + rr, v + rr), fill=(90, 140, 230), outline=L.FOOTPRINT_RGB, width=2
        )
        d.line(
            (u, v, u + rr * math.cos(p.theta), v - rr * math.sin(p.theta)),
            fill=(255, 255, 255),
            width=2,
        )
        # forces at the robot
        pts, colours = L.force_arrows(
            (p.x, p.y), s.forces.attractive, s.forces.repulsive, s.forces.total
        )
        for (a, b), c in zip(pts[:, :, :2], colours, strict=False):
            d.line(
                (*self.px(float(a[0]), float(a[1])), *self.px(float(b[0]), float(b[1]))),
                fill=tuple(int(x) for x in c),
                width=2,
            )
        clear = f"{s.clearance:.2f} m" if math.isfinite(s.clearance) else "-"
        d.rectangle((0, 0, self.w, CAPTION_H - 1), fill=(255, 255, 255))
        d.text(
            (6, 5),
            f"t = {s.t:6.2f} s   v = {s.twist.v:.2f} m/s   clearance {clear}   {s.status}",
            fill=(20, 20, 20),
        )
        return np.asarray(img, dtype=np.uint8)


def _encode_mp4(
    size: tuple[int, int], fps: int, produce: Callable[[Callable[[NDArray[np.uint8]], None]], None]
) -> bytes:
    try:
        import imageio_ffmpeg
    except ImportError as exc:  # the project's setup installs it
        raise VideoError(f"MP4 needs the imageio-ffmpeg package ({exc}); choose GIF") from exc
    fd, name = tempfile.mkstemp(prefix="hp-video-", suffix=".mp4")
    os.close(fd)
    path = Path(name)
    try:
        writer = imageio_ffmpeg.write_frames(
            str(path),
            size,
            fps=fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            macro_block_size=2,
            quality=7,
            ffmpeg_log_level="error",
        )
        writer.send(None)

        def put(f: NDArray[np.uint8]) -> None:
            writer.send(np.ascontiguousarray(f))

        try:
            produce(put)
        finally:
            writer.close()
        return path.read_bytes()
    except (OSError, RuntimeError) as exc:
        raise VideoError(f"the MP4 encoder failed: {exc}") from exc
    finally:
        path.unlink(missing_ok=True)


def render_video(
    snaps: Sequence[Snapshot],
    grid: OccupancyGrid,
    *,
    fmt: str = "MP4",
    robot_radius: float,
    goal_tolerance: float,
    cost: NDArray[np.uint8] | None = None,
    on_progress: Callable[[float], object] | None = None,
    cancelled: Callable[[], bool] | None = None,
) -> bytes:
    """The run ``snaps`` as an MP4 or GIF (bytes). Raises :class:`VideoError`."""
    if fmt not in FORMATS:
        raise VideoError(f"unknown video format {fmt!r} (one of {', '.join(FORMATS)})")
    if len(snaps) < 2:
        raise VideoError("the run has fewer than 2 steps: nothing to film (play it first)")
    fps = FPS[fmt]
    idx = frame_indices([s.t for s in snaps], fps, MAX_FRAMES[fmt])
    r = FrameRenderer(grid, cost, max_side=MAX_SIDE_OF[fmt])
    n = len(idx)

    def produce(put: Callable[[NDArray[np.uint8]], None]) -> None:
        for k, i in enumerate(idx):
            if cancelled is not None and cancelled():
                raise VideoError("video export cancelled")
            put(r.render(snaps[int(i)], robot_radius, goal_tolerance))
            if on_progress is not None and (k % 5 == 0 or k == n - 1):
                on_progress((k + 1) / n)

    if fmt == "MP4":
        return _encode_mp4((r.w, r.h), fps, produce)
    frames: list[Image.Image] = []
    produce(
        lambda f: frames.append(Image.fromarray(f).quantize(colors=128, dither=Image.Dither.NONE))
    )
    buf = io.BytesIO()
    frames[0].save(
        buf,
        format="GIF",
        save_all=True,
        append_images=frames[1:],
        duration=int(1000 / fps),
        loop=0,
        optimize=False,
    )
    return buf.getvalue()

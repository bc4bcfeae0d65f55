"""A PNG of a bag's driven trajectory over its global plans (``bag analyze --png``).

:func:`render_trajectory_png` draws a :class:`planner.bag.analysis.BagAnalysis`: the paths
(earlier plans light and thin, the last one wide), the odometry trajectory, start, end and
goal markers, a ``/map`` if the bag has one, a metre grid, a scale bar, a title with the
metrics and a legend. Pillow is imported when drawing.
"""

from __future__ import annotations

import io
import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from planner.bag.analysis import BagAnalysis

_PATH_RGB = (31, 97, 199)
_ODOM_RGB = (235, 110, 0)
_START_RGB = (20, 150, 60)
_GOAL_RGB = (210, 30, 40)
_GRID_RGB = (228, 231, 236)
_TEXT_RGB = (40, 40, 40)


def _nice_step(target: float) -> float:
    """The smallest of 1, 2, 5 x 10^k at least ``target``."""
    if target <= 0 or not math.isfinite(target):
        return 1.0
    k = math.floor(math.log10(target))
    for m in (1.0, 2.0, 5.0, 10.0):
        if m * 10**k >= target - 1e-12:
            return m * 10**k
    return 10.0 ** (k + 1)


def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except (TypeError, OSError, ValueError):
        return ImageFont.load_default()


def _draw_map(
    img: Any,
    cells: NDArray[np.int8],
    geometry: tuple[float, float, float],
    box: tuple[float, float, float, float],
    px: Any,
) -> None:
    """Paste an occupancy grid (occupied dark, unknown light grey, free untouched) into
    ``box`` of ``img``, where ``px`` maps world metres to image pixels."""
    from PIL import Image

    ox, oy, res = geometry
    h = cells.shape[0]
    grey = np.full(cells.shape, 255, dtype=np.uint8)
    grey[cells < 0] = 236
    occ = cells >= 50
    grey[occ] = 95
    grey[(cells > 0) & ~occ] = 215
    alpha = np.where(grey < 255, 255, 0).astype(np.uint8)
    src = Image.fromarray(np.dstack([grey, grey, grey, alpha])[::-1].copy(), "RGBA")
    # Image pixel (u, v) -> map pixel (col, row of the flipped grid), an affine map.
    (u0, v0), (u1, _) = px(ox, oy + h * res), px(ox + res, oy + h * res)
    k = (u1 - u0) or 1.0  # image pixels per cell
    x0, y0, x1, y1 = (int(round(v)) for v in box)
    size = (max(1, x1 - x0), max(1, y1 - y0))
    data = (1.0 / k, 0.0, (x0 - u0) / k, 0.0, 1.0 / k, (y0 - v0) / k)
    tile = src.transform(size, Image.Transform.AFFINE, data, resample=Image.Resampling.NEAREST)
    img.paste(tile.convert("RGB"), (x0, y0), tile)


def _path_legend(n: int) -> str:
    if n <= 1:
        return "global path" if n else "global path (none)"
    return f"global path (last of {n}; earlier ones light)"


def _metres(v: float) -> str:
    return f"{v:g} m" if v >= 1 else f"{v * 100:g} cm"


def render_trajectory_png(
    a: BagAnalysis, out: str | os.PathLike[str], *, max_size: tuple[int, int] = (1000, 800)
) -> Path:
    """Draw the paths (blue; earlier plans light and thin, the last one wide), the odometry
    trajectory (orange, thinner, on top), start, end and goal markers, a ``/map`` if the bag
    has one, a metre grid and a scale bar; written atomically to ``out``."""
    from PIL import Image, ImageDraw

    from planner.fileio import write_bytes_atomic

    ss = 2  # drawn at twice the size, then downsampled: smooth lines
    groups = [a.plot_xy, *a.paths]
    if a.goal_xy is not None:
        groups.append(np.asarray([a.goal_xy], dtype=np.float64))
    pts = np.vstack([g for g in groups if len(g)])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if not len(pts):
        pts = np.zeros((1, 2))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    span = np.maximum(hi - lo, 1.0)
    span = span + 2.0 * max(0.3, 0.08 * float(span.max()))
    lo, hi = centre - 0.5 * span, centre + 0.5 * span

    pad_l, pad_r, pad_b, head = 56, 24, 40, 86
    max_w, max_h = max_size
    scale = min((max_w - pad_l - pad_r) / span[0], (max_h - head - pad_b) / span[1])
    plot_w, plot_h = int(round(span[0] * scale)), int(round(span[1] * scale))
    width = max(plot_w + pad_l + pad_r, 640)
    height = plot_h + head + pad_b
    x_off = pad_l + (width - pad_l - pad_r - plot_w) // 2

    img = Image.new("RGB", (width * ss, height * ss), (255, 255, 255))
    d = ImageDraw.Draw(img)
    f_small, f_text, f_title = _font(11 * ss), _font(13 * ss), _font(15 * ss)

    def px(x: float, y: float) -> tuple[float, float]:
        return (
            (x_off + (x - lo[0]) * scale) * ss,
            (head + (hi[1] - y) * scale) * ss,
        )

    def line(xy: NDArray[np.float64], rgb: tuple[int, int, int], w: int) -> None:
        if len(xy) >= 2:
            d.line([px(x, y) for x, y in xy], fill=rgb, width=w * ss, joint="curve")
        elif len(xy) == 1:
            dot(float(xy[0, 0]), float(xy[0, 1]), w, rgb)

    def dot(x: float, y: float, r: float, rgb: tuple[int, int, int], edge: Any = None) -> None:
        cx, cy = px(x, y)
        d.ellipse(
            (cx - r * ss, cy - r * ss, cx + r * ss, cy + r * ss),
            fill=rgb,
            outline=edge,
            width=ss if edge else 0,
        )

    # Plot frame, metre grid with labels.
    x0, y0 = px(lo[0], hi[1])
    x1, y1 = px(hi[0], lo[1])
    step = _nice_step(70.0 / scale)
    gx = math.ceil(lo[0] / step) * step
    while gx <= hi[0] + 1e-9:
        a_, _ = px(gx, 0.0)
        d.line([(a_, y0), (a_, y1)], fill=_GRID_RGB, width=ss)
        label = f"{gx:g}"
        tw = d.textlength(label, font=f_small)
        d.text((a_ - tw / 2, y1 + 4 * ss), label, fill=(110, 110, 110), font=f_small)
        gx += step
    gy = math.ceil(lo[1] / step) * step
    while gy <= hi[1] + 1e-9:
        _, b_ = px(0.0, gy)
        d.line([(x0, b_), (x1, b_)], fill=_GRID_RGB, width=ss)
        label = f"{gy:g}"
        tw = d.textlength(label, font=f_small)
        d.text((x0 - tw - 6 * ss, b_ - 7 * ss), label, fill=(110, 110, 110), font=f_small)
        gy += step
    if a.map_data is not None and a.map_geometry is not None:
        _draw_map(img, a.map_data, a.map_geometry, (x0, y0, x1, y1), px)
        d = ImageDraw.Draw(img)
    d.rectangle((x0, y0, x1, y1), outline=(150, 150, 150), width=ss)
    frame = a.path_frame or a.odom_frame or "?"
    d.text(
        (x1 - d.textlength(f"x, y in m ({frame})", font=f_small), y1 + 20 * ss),
        f"x, y in m ({frame})",
        fill=(110, 110, 110),
        font=f_small,
    )

    # Paths (earlier plans thin, the last one bold), trajectory, markers.
    for path in a.paths[:-1]:
        line(path, (150, 180, 225), 2)
    if a.paths:
        line(a.paths[-1], _PATH_RGB, 5)
    line(a.plot_xy, _ODOM_RGB, 2)
    sx, sy = a.plot_xy[0]
    ex, ey = a.plot_xy[-1]
    dot(float(ex), float(ey), 5, _ODOM_RGB, (60, 60, 60))
    dot(float(sx), float(sy), 7, _START_RGB, (255, 255, 255))
    if a.goal_xy is not None:
        gx_, gy_ = px(*a.goal_xy)
        r = 9 * ss
        d.ellipse((gx_ - r, gy_ - r, gx_ + r, gy_ + r), outline=_GOAL_RGB, width=3 * ss)
        d.line([(gx_ - r, gy_), (gx_ + r, gy_)], fill=_GOAL_RGB, width=2 * ss)
        d.line([(gx_, gy_ - r), (gx_, gy_ + r)], fill=_GOAL_RGB, width=2 * ss)

    # Scale bar, bottom left inside the plot.
    bar = _nice_step(0.18 * span[0])
    if bar * scale > 0.4 * plot_w:
        bar = _nice_step(0.08 * span[0])
    bx0, by = x0 + 14 * ss, y1 - 16 * ss
    bx1 = bx0 + bar * scale * ss
    label = _metres(bar)
    tw = d.textlength(label, font=f_text)
    d.rectangle(
        (bx0 - 8 * ss, by - 24 * ss, max(bx1, bx0 + tw) + 8 * ss, by + 8 * ss),
        fill=(255, 255, 255),
        outline=(200, 200, 200),
        width=ss,
    )
    d.line([(bx0, by), (bx1, by)], fill=(0, 0, 0), width=3 * ss)
    for bx in (bx0, bx1):
        d.line([(bx, by - 5 * ss), (bx, by + 5 * ss)], fill=(0, 0, 0), width=2 * ss)
    d.text(((bx0 + bx1) / 2 - tw / 2, by - 22 * ss), label, fill=(0, 0, 0), font=f_text)

    # Title and legend.
    title = f"{a.bag.name}  ({a.kind})"
    d.text((12 * ss, 8 * ss), title, fill=_TEXT_RGB, font=f_title)
    if a.time_to_goal is not None:
        ttg = f"{a.time_to_goal:.2f} s"
    elif a.goal_reached is False and a.final_goal_distance is not None:
        ttg = f"not reached ({a.final_goal_distance:.2f} m off)"
    else:
        ttg = "n/a"
    mc = a.min_clearance
    clr = f"{mc:.2f} m (from the surface)" if mc is not None else "n/a"
    summary = (
        f"distance {a.distance:.2f} m   time to goal {ttg}   min clearance {clr}   "
        f"replans {a.replans if a.replans is not None else 'n/a'}   "
        f"path points {a.path_points if a.path_points is not None else 'n/a'}"
    )
    d.text((12 * ss, 30 * ss), summary, fill=_TEXT_RGB, font=f_text)
    lx, ly = 12.0 * ss, 60.0 * ss
    items: list[tuple[str, str, tuple[int, int, int]]] = [
        ("line", _path_legend(len(a.paths)), _PATH_RGB),
        ("line", "odometry trajectory", _ODOM_RGB),
        ("dot", "start", _START_RGB),
        ("dot", "end", _ODOM_RGB),
        ("goal", "goal", _GOAL_RGB),
    ]
    for kind, text, rgb in items:
        if kind == "line":
            d.line([(lx, ly), (lx + 24 * ss, ly)], fill=rgb, width=3 * ss)
            lx += 30 * ss
        elif kind == "dot":
            r = 6 * ss
            d.ellipse((lx, ly - r, lx + 2 * r, ly + r), fill=rgb, outline=(60, 60, 60), width=ss)
            lx += 2 * r + 6 * ss
        else:
            r = 7 * ss
            d.ellipse((lx, ly - r, lx + 2 * r, ly + r), outline=rgb, width=2 * ss)
            d.line([(lx, ly), (lx + 2 * r, ly)], fill=rgb, width=ss)
            d.line([(lx + r, ly - r), (lx + r, ly + r)], fill=rgb, width=ss)
            lx += 2 * r + 6 * ss
        d.text((lx, ly - 8 * ss), text, fill=_TEXT_RGB, font=f_text)
        lx += d.textlength(text, font=f_text) + 18 * ss

    img = img.resize((width, height), Image.Resampling.LANCZOS)
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=True)
    return write_bytes_atomic(out, buf.getvalue())


__all__ = ["render_trajectory_png"]

"""Small line charts drawn with Pillow (the headless core never imports matplotlib).

One figure holds a grid of panels; each panel has a left and a right y axis with one line
series each (e.g. a sweep's success rate and mean minimum clearance against a parameter's
value). Numeric x values are spaced linearly; categorical ones (``x_labels``) evenly.

Example::

    panel = Panel(
        title="apf_local.att_gain",
        x=[1.0, 1.5, 2.0],
        left=Series("success rate", [1.0, 0.5, 1.0]),
        right=Series("min clearance (m)", [0.2, 0.25, 0.22]),
        left_range=(0.0, 1.0),
    )
    png = panels_png([panel], title="sweep")
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from PIL import Image, ImageDraw, ImageFont

RGB = tuple[int, int, int]
BLUE: RGB = (31, 100, 180)
ORANGE: RGB = (214, 110, 20)
_AXIS: RGB = (60, 60, 60)
_GRID: RGB = (225, 225, 225)
_MUTED: RGB = (110, 110, 110)

_FontT = ImageFont.FreeTypeFont | ImageFont.ImageFont


@dataclass(frozen=True)
class Series:
    """One line: a label for the axis/legend and one value per x (None = no point)."""

    label: str
    values: Sequence[float | None]
    color: RGB = BLUE
    marker: str = "circle"  # or "square"
    fmt: Callable[[float], str] | None = None  # tick labels of its axis


@dataclass(frozen=True)
class Panel:
    """A panel with two y axes. ``x_labels`` makes the x axis categorical."""

    title: str
    x: Sequence[float]
    left: Series
    right: Series
    x_labels: Sequence[str] | None = None
    x_title: str = ""
    left_range: tuple[float, float] | None = None
    right_range: tuple[float, float] | None = None


def _font(size: int) -> _FontT:
    try:
        return ImageFont.load_default(size=size)
    except (TypeError, ValueError, OSError):  # Pillow without FreeType: the bitmap font
        return ImageFont.load_default()


def nice_ticks(lo: float, hi: float, n: int = 5) -> list[float]:
    """About ``n`` round tick values; the first is <= ``lo`` and the last >= ``hi``."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return [0.0]
    if hi <= lo:
        return [lo]
    raw = (hi - lo) / max(1, n - 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    step = next(m * mag for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * mag >= raw * 0.999)
    first = math.floor(lo / step + 1e-9)
    last = math.ceil(hi / step - 1e-9)
    return [round(k * step, 12) for k in range(first, min(last, first + 50) + 1)]


def _fmt_num(v: float) -> str:
    return f"{v:.4g}"


def _padded_range(values: Sequence[float | None]) -> tuple[float, float]:
    vals = [v for v in values if v is not None and math.isfinite(v)]
    if not vals:
        return (0.0, 1.0)
    lo, hi = min(vals), max(vals)
    if hi - lo < 1e-12:
        pad = abs(hi) * 0.1 or 0.5
        return (lo - pad, hi + pad)
    ticks = nice_ticks(lo, hi)
    return (min(ticks[0], lo), max(ticks[-1], hi))


def _text_size(draw: ImageDraw.ImageDraw, text: str, font: _FontT) -> tuple[int, int]:
    box = draw.textbbox((0, 0), text, font=font)
    return int(box[2] - box[0]), int(box[3] - box[1])


def _vertical_text(
    img: Image.Image, text: str, font: _FontT, color: RGB, centre: tuple[int, int], *, cw: bool
) -> None:
    probe = ImageDraw.Draw(img)
    w, h = _text_size(probe, text, font)
    tile = Image.new("RGBA", (w + 4, h + 6), (255, 255, 255, 0))
    ImageDraw.Draw(tile).text((2, 0), text, font=font, fill=color + (255,))
    tile = tile.rotate(-90 if cw else 90, expand=True)
    img.paste(tile, (centre[0] - tile.width // 2, centre[1] - tile.height // 2), tile)


def _marker(draw: ImageDraw.ImageDraw, x: float, y: float, kind: str, color: RGB) -> None:
    r = 4
    box = (x - r, y - r, x + r, y + r)
    if kind == "square":
        draw.rectangle(box, fill=color, outline=(255, 255, 255))
    else:
        draw.ellipse(box, fill=color, outline=(255, 255, 255))


def _draw_panel(img: Image.Image, panel: Panel, x0: int, y0: int, w: int, h: int) -> None:
    draw = ImageDraw.Draw(img)
    f_title, f_tick, f_axis = _font(15), _font(12), _font(13)
    left_pad, right_pad, top_pad, bottom_pad = 62, 62, 30, 50
    px0, px1 = x0 + left_pad, x0 + w - right_pad
    py0, py1 = y0 + top_pad, y0 + h - bottom_pad
    tw, _ = _text_size(draw, panel.title, f_title)
    draw.text((x0 + (w - tw) // 2, y0 + 6), panel.title, font=f_title, fill=_AXIS)

    # x scale
    xs = [float(v) for v in panel.x]
    if panel.x_labels is not None:
        n = len(xs)
        pos = [px0 + (px1 - px0) * (i + 0.5) / max(1, n) for i in range(n)]
        ticks = list(zip(pos, panel.x_labels, strict=True))
    else:
        lo, hi = (min(xs), max(xs)) if xs else (0.0, 1.0)
        if hi - lo < 1e-12:
            lo, hi = lo - 0.5, hi + 0.5
        span = hi - lo
        lo, hi = lo - 0.08 * span, hi + 0.08 * span

        def sx(v: float) -> float:
            return px0 + (px1 - px0) * (v - lo) / (hi - lo)

        pos = [sx(v) for v in xs]
        tick_vals = sorted(set(xs)) if len(set(xs)) <= 6 else nice_ticks(min(xs), max(xs))
        ticks = [(sx(v), _fmt_num(v)) for v in tick_vals if lo <= v <= hi]

    # y scales
    def y_scale(rng: tuple[float, float]) -> Callable[[float], float]:
        a, b = rng
        return lambda v: py1 - (py1 - py0) * (v - a) / ((b - a) or 1.0)

    lrange = panel.left_range or _padded_range(panel.left.values)
    rrange = panel.right_range or _padded_range(panel.right.values)
    ly, ry = y_scale(lrange), y_scale(rrange)
    lticks = [t for t in nice_ticks(*lrange) if lrange[0] - 1e-9 <= t <= lrange[1] + 1e-9]
    rticks = [t for t in nice_ticks(*rrange) if rrange[0] - 1e-9 <= t <= rrange[1] + 1e-9]

    # grid, frame, ticks
    for t in lticks:
        draw.line([(px0, ly(t)), (px1, ly(t))], fill=_GRID)
    draw.rectangle((px0, py0, px1, py1), outline=_AXIS)
    lfmt = panel.left.fmt or _fmt_num
    rfmt = panel.right.fmt or _fmt_num
    for t in lticks:
        label = lfmt(t)
        lw, lh = _text_size(draw, label, f_tick)
        draw.line([(px0 - 4, ly(t)), (px0, ly(t))], fill=_AXIS)
        draw.text((px0 - 7 - lw, ly(t) - lh / 2 - 2), label, font=f_tick, fill=panel.left.color)
    for t in rticks:
        label = rfmt(t)
        _, lh = _text_size(draw, label, f_tick)
        draw.line([(px1, ry(t)), (px1 + 4, ry(t))], fill=_AXIS)
        draw.text((px1 + 7, ry(t) - lh / 2 - 2), label, font=f_tick, fill=panel.right.color)
    for x, label in ticks:
        lw, _ = _text_size(draw, label, f_tick)
        draw.line([(x, py1), (x, py1 + 4)], fill=_AXIS)
        draw.text((x - lw / 2, py1 + 6), label, font=f_tick, fill=_AXIS)
    if panel.x_title:
        xw, _ = _text_size(draw, panel.x_title, f_axis)
        draw.text(((px0 + px1 - xw) / 2, py1 + 26), panel.x_title, font=f_axis, fill=_MUTED)
    _vertical_text(
        img, panel.left.label, f_axis, panel.left.color, (x0 + 14, (py0 + py1) // 2), cw=False
    )
    _vertical_text(
        img, panel.right.label, f_axis, panel.right.color, (x0 + w - 12, (py0 + py1) // 2), cw=True
    )

    # series: both lines first, then the markers on top
    drawn = []
    for series, scale in ((panel.left, ly), (panel.right, ry)):
        pts = [
            (p, scale(v))
            for p, v in zip(pos, series.values, strict=True)
            if v is not None and math.isfinite(v)
        ]
        if len(pts) > 1:
            draw.line(pts, fill=series.color, width=2)
        drawn.append((series, pts))
    for series, pts in drawn:
        for p, v in pts:
            _marker(draw, p, v, series.marker, series.color)


def panels_png(
    panels: Sequence[Panel],
    *,
    title: str,
    subtitle: str = "",
    columns: int = 3,
    panel_size: tuple[int, int] = (430, 300),
    legend: Sequence[Series] = (),
) -> bytes:
    """Render the panels in a grid (``columns`` wide) under a title; returns PNG bytes."""
    pw, ph = panel_size
    cols = max(1, min(columns, len(panels) or 1))
    rows = max(1, math.ceil(len(panels) / cols))
    head = 64 if (subtitle or legend) else 40
    img = Image.new("RGB", (cols * pw, head + rows * ph), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    f_head, f_sub = _font(18), _font(13)
    draw.text((12, 10), title, font=f_head, fill=(20, 20, 20))
    x = 12
    if subtitle:
        draw.text((x, 38), subtitle, font=f_sub, fill=_MUTED)
        x += _text_size(draw, subtitle, f_sub)[0] + 24
    for s in legend:
        draw.line([(x, 46), (x + 26, 46)], fill=s.color, width=2)
        _marker(draw, x + 13, 46, s.marker, s.color)
        draw.text((x + 32, 38), s.label, font=f_sub, fill=s.color)
        x += 32 + _text_size(draw, s.label, f_sub)[0] + 24
    if not panels:
        draw.text((12, head + 20), "nothing to plot", font=f_sub, fill=_MUTED)
    for i, panel in enumerate(panels):
        r, c = divmod(i, cols)
        _draw_panel(img, panel, c * pw, head + r * ph, pw, ph)
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=True)
    return buf.getvalue()

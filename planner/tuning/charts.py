"""Two more small Pillow charts for tuning studies (next to :mod:`planner.tuning.plotting`'s
line panels): horizontal bars (parameter importances) and a scatter with a highlighted
subset (the Pareto front). The headless core never imports matplotlib.

Example::

    png = bars_png(["att_gain", "rep_gain"], [0.7, 0.3], title="importances")
    assert png.startswith(b"\\x89PNG")
    png = scatter_png([(1.0, 0.2), (2.0, 0.3)], [True, False], title="front", x_label="t (s)",
                      y_label="clearance (m)")
"""

from __future__ import annotations

import io
from collections.abc import Sequence

from PIL import Image, ImageDraw

from planner.tuning.plotting import (
    _AXIS,
    _GRID,
    _MUTED,
    BLUE,
    ORANGE,
    _fmt_num,
    _font,
    _padded_range,
    _text_size,
    _vertical_text,
    nice_ticks,
)


def _png(img: Image.Image) -> bytes:
    buf = io.BytesIO()
    img.save(buf, format="PNG", optimize=True)
    return buf.getvalue()


def bars_png(
    labels: Sequence[str], values: Sequence[float], *, title: str, subtitle: str = ""
) -> bytes:
    """Horizontal bars, one per label (values >= 0, e.g. importances summing to 1)."""
    f_head, f_sub, f_tick = _font(18), _font(13), _font(13)
    probe = ImageDraw.Draw(Image.new("RGB", (1, 1)))
    label_w = max([_text_size(probe, s, f_tick)[0] for s in labels] + [40]) + 20
    w, bar_h, head = max(640, label_w + 420), 30, 70
    h = head + bar_h * max(1, len(labels)) + 50
    img = Image.new("RGB", (w, h), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    draw.text((12, 10), title, font=f_head, fill=(20, 20, 20))
    if subtitle:
        draw.text((12, 38), subtitle, font=f_sub, fill=_MUTED)
    x0, x1 = label_w, w - 60
    top = max([float(v) for v in values] + [1e-12])
    ticks = nice_ticks(0.0, top, 5)
    hi = ticks[-1] or 1.0
    for t in ticks:
        x = x0 + (x1 - x0) * t / hi
        draw.line([(x, head - 4), (x, h - 40)], fill=_GRID)
        tw, _ = _text_size(draw, _fmt_num(t), f_tick)
        draw.text((x - tw / 2, h - 36), _fmt_num(t), font=f_tick, fill=_AXIS)
    if not labels:
        draw.text((12, head + 10), "nothing to plot", font=f_sub, fill=_MUTED)
    for i, (label, v) in enumerate(zip(labels, values, strict=True)):
        y = head + i * bar_h
        lw, lh = _text_size(draw, label, f_tick)
        draw.text((x0 - 10 - lw, y + (bar_h - lh) / 2 - 2), label, font=f_tick, fill=_AXIS)
        xe = x0 + (x1 - x0) * max(0.0, float(v)) / hi
        draw.rectangle((x0, y + 5, max(x0 + 1, xe), y + bar_h - 5), fill=BLUE)
        draw.text((xe + 6, y + (bar_h - lh) / 2 - 2), f"{float(v):.3f}", font=f_tick, fill=_MUTED)
    draw.line([(x0, head - 4), (x0, h - 40)], fill=_AXIS)
    return _png(img)


def scatter_png(
    points: Sequence[tuple[float, float]],
    highlight: Sequence[bool],
    *,
    title: str,
    x_label: str,
    y_label: str,
    subtitle: str = "",
    labels: Sequence[str] | None = None,
) -> bytes:
    """A scatter of ``(x, y)`` points; ``highlight`` ones drawn large in orange and joined
    in x order (a Pareto front), the rest small and blue; optional text next to each
    highlighted point."""
    w, h = 760, 520
    img = Image.new("RGB", (w, h), (255, 255, 255))
    draw = ImageDraw.Draw(img)
    f_head, f_sub, f_tick, f_axis = _font(18), _font(13), _font(12), _font(13)
    draw.text((12, 10), title, font=f_head, fill=(20, 20, 20))
    if subtitle:
        draw.text((12, 38), subtitle, font=f_sub, fill=_MUTED)
    px0, px1, py0, py1 = 80, w - 30, 70, h - 60
    xr = _padded_range([p[0] for p in points])
    yr = _padded_range([p[1] for p in points])

    def sx(v: float) -> float:
        return px0 + (px1 - px0) * (v - xr[0]) / ((xr[1] - xr[0]) or 1.0)

    def sy(v: float) -> float:
        return py1 - (py1 - py0) * (v - yr[0]) / ((yr[1] - yr[0]) or 1.0)

    for t in nice_ticks(*yr):
        if yr[0] - 1e-9 <= t <= yr[1] + 1e-9:
            draw.line([(px0, sy(t)), (px1, sy(t))], fill=_GRID)
            lw, lh = _text_size(draw, _fmt_num(t), f_tick)
            draw.text((px0 - 8 - lw, sy(t) - lh / 2 - 2), _fmt_num(t), font=f_tick, fill=_AXIS)
    for t in nice_ticks(*xr):
        if xr[0] - 1e-9 <= t <= xr[1] + 1e-9:
            lw, _ = _text_size(draw, _fmt_num(t), f_tick)
            draw.line([(sx(t), py1), (sx(t), py1 + 4)], fill=_AXIS)
            draw.text((sx(t) - lw / 2, py1 + 6), _fmt_num(t), font=f_tick, fill=_AXIS)
    draw.rectangle((px0, py0, px1, py1), outline=_AXIS)
    xw, _ = _text_size(draw, x_label, f_axis)
    draw.text(((px0 + px1 - xw) / 2, py1 + 28), x_label, font=f_axis, fill=_MUTED)
    _vertical_text(img, y_label, f_axis, _MUTED, (20, (py0 + py1) // 2), cw=False)
    if not points:
        draw.text((px0 + 10, py0 + 10), "nothing to plot", font=f_sub, fill=_MUTED)
    for (x, y), hl in zip(points, highlight, strict=True):
        if not hl:
            draw.ellipse((sx(x) - 3, sy(y) - 3, sx(x) + 3, sy(y) + 3), fill=BLUE)
    front = sorted((p, i) for i, (p, hl) in enumerate(zip(points, highlight, strict=True)) if hl)
    if len(front) > 1:
        draw.line([(sx(p[0]), sy(p[1])) for p, _ in front], fill=ORANGE, width=2)
    for (x, y), i in front:
        draw.ellipse((sx(x) - 6, sy(y) - 6, sx(x) + 6, sy(y) + 6), fill=ORANGE, outline=_AXIS)
        if labels is not None:
            draw.text((sx(x) + 8, sy(y) - 16), labels[i], font=f_tick, fill=_AXIS)
    return _png(img)

"""RViz on a private X server for the tests: Xvfb with its screen in a file, screenshots
read from that file, the view's framing (world <-> screen pixels), xdotool input.

Xvfb runs with ``-fbdir``: it keeps its screen as an XWD image in a file, so a screenshot is a
read of that file (no screenshot tool needed). RViz draws with Mesa's software GL
(``LIBGL_ALWAYS_SOFTWARE=1``).
"""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from planner.ros1.launch import RVIZ_CONFIG, ros_tool

SCREEN = (1280, 800)
BACKGROUND = (48, 48, 48)  # nav.rviz's Background Color


def rviz_test_problem() -> str | None:
    """Why the RViz tests cannot run here, or None."""
    if ros_tool("rviz") is None:
        return "rviz not installed (bash scripts/setup_ros.sh --rviz, or bash tests/run.sh)"
    for tool, pkg in (("Xvfb", "xvfb"), ("xdotool", "xdotool")):
        if shutil.which(tool) is None:
            return f"{tool} not installed (apt-get install {pkg}, or bash tests/run.sh)"
    return None


def free_display() -> int:
    """An X display number with neither a lock file nor a socket."""
    for n in range(90, 200):
        if not Path(f"/tmp/.X{n}-lock").exists() and not Path(f"/tmp/.X11-unix/X{n}").exists():
            return n
    raise RuntimeError("no free X display number in 90..199")


def xvfb_args(display: int, fbdir: Path) -> list[str]:
    w, h = SCREEN
    return [
        shutil.which("Xvfb") or "Xvfb",
        f":{display}",
        "-screen",
        "0",
        f"{w}x{h}x24",
        "-fbdir",
        str(fbdir),
        "-nolisten",
        "tcp",
        "-noreset",
    ]


def wait_for_xvfb(display: int, proc: subprocess.Popen[Any], timeout: float = 15.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if Path(f"/tmp/.X11-unix/X{display}").exists():
            return
        if proc.poll() is not None:
            raise RuntimeError(f"Xvfb :{display} exited with status {proc.returncode}")
        time.sleep(0.05)
    raise RuntimeError(f"Xvfb :{display} did not start in {timeout:g} s")


def read_xwd(path: Path) -> np.ndarray:
    """The RGB pixels (H x W x 3, uint8) of Xvfb's XWD screen file (24-bit TrueColor,
    32 bits per pixel)."""
    data = path.read_bytes()
    h = struct.unpack(">25I", data[:100])
    header_size, width, height = h[0], h[4], h[5]
    byte_order, bits_per_pixel, bytes_per_line, ncolors = h[7], h[11], h[12], h[19]
    if bits_per_pixel != 32:
        raise ValueError(f"{path}: {bits_per_pixel} bits per pixel, expected 32")
    off = header_size + ncolors * 12
    raw = np.frombuffer(data, np.uint8, count=bytes_per_line * height, offset=off)
    px = raw.reshape(height, bytes_per_line)[:, : width * 4].reshape(height, width, 4)
    rgb = px[:, :, [2, 1, 0]] if byte_order == 0 else px[:, :, [1, 2, 3]]
    return np.ascontiguousarray(rgb)


def save_png(img: np.ndarray, path: Path) -> None:
    from PIL import Image

    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(img).save(path, optimize=True)


@dataclass(frozen=True)
class Box:
    left: int
    top: int
    right: int  # exclusive
    bottom: int  # exclusive

    @property
    def width(self) -> int:
        return self.right - self.left

    @property
    def height(self) -> int:
        return self.bottom - self.top

    @property
    def centre(self) -> tuple[float, float]:
        return (self.left + self.right) / 2.0, (self.top + self.bottom) / 2.0


def bbox(mask: np.ndarray) -> Box | None:
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    return Box(int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1)


def colour_mask(img: np.ndarray, rgb: tuple[int, int, int], tol: int) -> np.ndarray:
    d = np.abs(img.astype(np.int16) - np.array(rgb, np.int16))
    return np.asarray((d <= tol).all(axis=2))


@dataclass(frozen=True)
class View:
    """nav.rviz's TopDownOrtho view: ``scale`` pixels per metre, centred on (x, y) of the
    fixed frame in the middle of the render panel ``panel`` (screen pixels)."""

    scale: float
    x: float
    y: float
    angle: float
    panel: Box

    def to_px(self, wx: float, wy: float) -> tuple[float, float]:
        cx, cy = self.panel.centre
        return cx + self.scale * (wx - self.x), cy - self.scale * (wy - self.y)

    def to_world(self, px: float, py: float) -> tuple[float, float]:
        cx, cy = self.panel.centre
        return self.x + (px - cx) / self.scale, self.y - (py - cy) / self.scale


def config_view(config: Path = RVIZ_CONFIG) -> dict[str, Any]:
    """The ``Views: Current:`` block of an RViz config."""
    cfg = yaml.safe_load(config.read_text(encoding="utf-8"))
    view: dict[str, Any] = cfg["Visualization Manager"]["Views"]["Current"]
    return view


def find_view(img: np.ndarray, config: Path = RVIZ_CONFIG) -> View:
    """The view of a screenshot: the render panel is where the background colour shows (the
    map is framed with a margin on every side), the framing comes from the config."""
    bg = colour_mask(img, BACKGROUND, 0)
    # Whole rows and columns of background (the margins around the map); the widgets'
    # text and icons have a few such pixels too, never 100 in a line.
    cols = np.nonzero(bg.sum(axis=0) >= 100)[0]
    rows = np.nonzero(bg.sum(axis=1) >= 100)[0]
    panel = None
    if len(cols) and len(rows):
        panel = Box(int(cols.min()), int(rows.min()), int(cols.max()) + 1, int(rows.max()) + 1)
    if panel is None:
        raise AssertionError("no render panel (background colour) on the screen")
    v = config_view(config)
    return View(float(v["Scale"]), float(v["X"]), float(v["Y"]), float(v["Angle"]), panel)


def xdotool(display: int, *args: str, timeout: float = 10.0) -> str:
    env = dict(os.environ, DISPLAY=f":{display}")
    r = subprocess.run(["xdotool", *args], env=env, capture_output=True, text=True, timeout=timeout)
    return r.stdout


def rviz_window(
    display: int, timeout: float, proc: subprocess.Popen[Any] | None = None
) -> str | None:
    """The id of RViz's visible main window (its title ends in "RViz"), waiting for it (not
    longer than ``proc``, the launch, runs)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and (proc is None or proc.poll() is None):
        ids = xdotool(display, "search", "--onlyvisible", "--name", "RViz$").split()
        if ids:
            return ids[-1]
        time.sleep(0.25)
    return None


def park_pointer(display: int) -> None:
    """Move the pointer to the screen's bottom-right corner (off the render panel)."""
    xdotool(display, "mousemove", str(SCREEN[0] - 1), str(SCREEN[1] - 1))


def drag(display: int, start: tuple[float, float], end: tuple[float, float]) -> None:
    """Press the left button at ``start``, move to ``end`` in steps, release."""
    x0, y0 = start
    x1, y1 = end
    xdotool(display, "mousemove", str(round(x0)), str(round(y0)))
    time.sleep(0.15)
    xdotool(display, "mousedown", "1")
    for k in range(1, 6):
        f = k / 5.0
        xdotool(
            display, "mousemove", str(round(x0 + f * (x1 - x0))), str(round(y0 + f * (y1 - y0)))
        )
        time.sleep(0.05)
    xdotool(display, "mouseup", "1")

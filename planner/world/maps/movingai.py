"""Moving AI benchmarks (``load_movingai_map``, ``load_movingai_scen``).

``.`` ``G`` ``S`` are passable (0), ``@`` ``O`` ``T`` ``W`` blocked (100); resolution 1 m,
origin (0, 0); the first text row is the top of the map.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.errors import MapLoadError
from planner.fileio import read_bytes_limited
from planner.world.grid import OCC_FREE, OCC_OCCUPIED, OccupancyGrid
from planner.world.maps.diagnostics import _fail, _show

_MOVINGAI_PASSABLE = b".GS"
_MOVINGAI_BLOCKED = b"@OTW"
_INT_RE = re.compile(r"[+-]?[0-9]+")
#: Moving AI files larger than this are refused (the largest benchmark maps are ~2 MB).
MAX_MOVINGAI_BYTES = 64 << 20
#: Cells of a Moving AI map (the header's width x height), refused above this.
MAX_MOVINGAI_CELLS = 50_000_000


def _read_text(path: str | os.PathLike[str], what: str) -> tuple[str, str]:
    p = Path(path)
    src = str(p)
    raw = read_bytes_limited(p, limit=MAX_MOVINGAI_BYTES, what=f"{what} file", error=MapLoadError)
    try:
        return raw.decode("utf-8"), src
    except UnicodeDecodeError as exc:
        raise _fail(src, f"{what} file is not text (UTF-8/ASCII): {exc.reason}") from None


def load_movingai_map(path: str | os.PathLike[str]) -> OccupancyGrid:
    """Load a Moving AI ``.map`` file as a 1 m/cell grid with origin (0, 0, 0).

    Returns an (H, W) int8 grid, 0 passable (``.`` ``G`` ``S``), 100 blocked (``@`` ``O``
    ``T`` ``W``); ``data[iy] = text_row[H - 1 - iy]``.
    """
    text, src = _read_text(path, "Moving AI map")
    return load_movingai_map_text(text, source=src)


def load_movingai_map_text(text: str, *, source: str = "<text>") -> OccupancyGrid:
    """Parse Moving AI ``.map`` text (``type``/``height``/``width``/``map`` header, then rows).

    See :func:`load_movingai_map`. Errors name ``source`` and the line.
    """
    if not isinstance(text, str):
        raise _fail(source, f"expected text, got {type(text).__name__}")
    lines = text.splitlines()
    header: dict[str, str] = {}
    i = 0
    while True:
        if i >= len(lines):
            raise _fail(source, "missing 'map' line (header must end with 'map')")
        line = lines[i].strip()
        i += 1
        if not line:
            continue
        if line.lower() == "map":
            break
        parts = line.split()
        if len(parts) != 2 or parts[0].lower() not in ("type", "height", "width"):
            raise _fail(source, f"line {i}: unexpected header line {_show(lines[i - 1])}")
        header[parts[0].lower()] = parts[1]
    dims: dict[str, int] = {}
    for key in ("height", "width"):
        if key not in header:
            raise _fail(source, f"missing '{key}' in the header")
        value = header[key]
        if not _INT_RE.fullmatch(value) or len(value) > 12 or int(value) <= 0:
            raise _fail(source, f"'{key}' must be a positive integer, got {_show(value)}")
        dims[key] = int(value)
    height, width = dims["height"], dims["width"]
    if height * width > MAX_MOVINGAI_CELLS:
        raise _fail(source, f"{width}x{height} cells is more than {MAX_MOVINGAI_CELLS:,} cells")
    first = i
    rows = [row.rstrip(" \t") for row in lines[first : first + height]]
    if len(rows) < height:
        raise _fail(source, f"expected {height} map rows after line {first}, found {len(rows)}")
    for k, row in enumerate(rows):
        if len(row) != width:
            raise _fail(
                source,
                f"line {first + k + 1} (map row {k}): expected {width} characters, got {len(row)}",
            )
    for k, extra in enumerate(lines[first + height :]):
        if extra.strip():
            raise _fail(
                source,
                f"line {first + height + k + 1}: unexpected text after the {height} map rows",
            )
    buf = "".join(rows).encode("latin-1", errors="replace")
    chars = np.frombuffer(buf, dtype=np.uint8).reshape(height, width)
    lut = np.full(256, -2, dtype=np.int8)
    lut[np.frombuffer(_MOVINGAI_PASSABLE, dtype=np.uint8)] = OCC_FREE
    lut[np.frombuffer(_MOVINGAI_BLOCKED, dtype=np.uint8)] = OCC_OCCUPIED
    values = lut[chars]
    bad = np.argwhere(values == -2)
    if bad.size:
        r, c = (int(v) for v in bad[0])
        raise _fail(
            source,
            f"line {first + r + 1} (map row {r}, column {c}): invalid map character "
            f"{rows[r][c]!r}; expected one of . G S @ O T W",
        )
    return OccupancyGrid(np.flipud(values), resolution=1.0, origin=(0.0, 0.0, 0.0), source=source)


@dataclass(frozen=True)
class ScenarioQuery:
    """One Moving AI scenario problem.

    ``start`` and ``goal`` are ``(x_col, y_row_from_top)`` exactly as in the file;
    ``optimal_length`` is in cells (diagonal moves cost sqrt(2)).
    """

    bucket: int
    map_name: str
    width: int
    height: int
    start: tuple[int, int]
    goal: tuple[int, int]
    optimal_length: float

    def to_grid(self, height: int | None = None) -> tuple[tuple[int, int], tuple[int, int]]:
        """Start and goal as grid cells ``((ix, iy), (ix, iy))`` with ``iy = height - 1 - y``.

        ``height`` defaults to the map height recorded in the scenario line.
        """
        h = self.height if height is None else height
        return (
            (self.start[0], h - 1 - self.start[1]),
            (self.goal[0], h - 1 - self.goal[1]),
        )


def load_movingai_scen(path: str | os.PathLike[str]) -> list[ScenarioQuery]:
    """Load a Moving AI ``.scen`` file ("version 1" header or the older header-less format).

    Columns (tab or space separated): bucket map width height sx sy gx gy optimal.
    """
    text, src = _read_text(path, "Moving AI scenario")
    return load_movingai_scen_text(text, source=src)


def load_movingai_scen_text(text: str, *, source: str = "<text>") -> list[ScenarioQuery]:
    """Parse ``.scen`` text; see :func:`load_movingai_scen`. Errors name source and line."""
    if not isinstance(text, str):
        raise _fail(source, f"expected text, got {type(text).__name__}")
    out: list[ScenarioQuery] = []
    first = True
    for lineno, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped:
            continue
        if first and stripped.lower().startswith("version"):
            # "version 1" / "version 1.0"; the old format has no header line at all
            first = False
            parts = stripped.split()
            try:
                ok = len(parts) == 2 and math.isfinite(float(parts[1]))
            except ValueError:
                ok = False
            if not ok:
                raise _fail(source, f"line {lineno}: bad version line {_show(line)}")
            continue
        first = False
        if "\t" in stripped:
            fields = [f.strip() for f in stripped.split("\t")]
        else:
            fields = stripped.split()
        if len(fields) != 9:
            raise _fail(
                source,
                f"line {lineno}: expected 9 columns (bucket map width height sx sy gx gy "
                f"optimal), got {len(fields)}",
            )
        ints: list[int] = []
        for label, field in zip(
            ("bucket", "width", "height", "start x", "start y", "goal x", "goal y"),
            (fields[0], *fields[2:8]),
            strict=True,
        ):
            if not _INT_RE.fullmatch(field) or len(field) > 12:
                raise _fail(
                    source, f"line {lineno}: {label} must be an integer, got {_show(field)}"
                )
            ints.append(int(field))
        bucket, width, height, sx, sy, gx, gy = ints
        if bucket < 0:
            raise _fail(source, f"line {lineno}: bucket must be >= 0, got {bucket}")
        if width <= 0 or height <= 0:
            raise _fail(source, f"line {lineno}: map size must be positive, got {width}x{height}")
        for label, x, y in (("start", sx, sy), ("goal", gx, gy)):
            if not (0 <= x < width and 0 <= y < height):
                raise _fail(
                    source,
                    f"line {lineno}: {label} ({x}, {y}) is outside the {width}x{height} map",
                )
        try:
            optimal = float(fields[8])
        except ValueError:
            optimal = math.nan
        if not math.isfinite(optimal) or optimal < 0:
            raise _fail(
                source,
                f"line {lineno}: optimal length must be a finite number >= 0, "
                f"got {_show(fields[8])}",
            )
        if not fields[1]:
            raise _fail(source, f"line {lineno}: empty map name")
        out.append(
            ScenarioQuery(
                bucket=bucket,
                map_name=fields[1],
                width=width,
                height=height,
                start=(sx, sy),
                goal=(gx, gy),
                optimal_length=optimal,
            )
        )
    return out

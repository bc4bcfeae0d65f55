"""Load ROS map_server maps (``load_map_yaml``, ``load_map_bytes``).

A YAML file names an image (PGM, PNG or BMP) and says how to read it::

    image: house.pgm          # relative to the YAML's folder, or absolute
    resolution: 0.05          # metres per pixel
    origin: [-5.0, -4.0, 0.0] # pose (x, y, yaw) of the LOWER-LEFT pixel
    negate: 0
    occupied_thresh: 0.65
    free_thresh: 0.196
    mode: trinary             # or scale, raw

Pixel -> occupancy (see ``shared/notes/navigation-formulas.md``)::

    avg = mean of the colour channels (alpha averaged in for trinary, or if there is no alpha)
    if negate: avg = 255 - avg
    raw:  value = avg (ros1 truncates, nav2 rounds); values > 100 become -1 (unknown)
    occ = (255 - avg) / 255
    ros1: occ >  occupied_thresh -> 100; occ <  free_thresh -> 0; else -1 / scaled
    nav2: occ >= occupied_thresh -> 100; occ <= free_thresh -> 0; else -1 / scaled
    scale, between the thresholds: ros1 int(1 + 98 * r), nav2 rint(100 * r),
        r = (occ - free_thresh) / (occupied_thresh - free_thresh)
    scale + alpha: nav2 -> any pixel with alpha < 255 is unknown;
                   ros1 -> a pixel between the thresholds with alpha == 0 is unknown

Image row 0 is the TOP of the map; grid row 0 is the BOTTOM, so rows are flipped on load
and on save. Problems the user should know about but that do not stop loading are returned
as :class:`MapWarning` objects (never through Python's ``warnings`` module).
"""

from __future__ import annotations

import io
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import MapLoadError
from planner.fileio import read_bytes_limited
from planner.world.grid import OCC_FREE, OCC_OCCUPIED, OCC_UNKNOWN, OccupancyGrid
from planner.world.maps.diagnostics import MapWarning, _fail, _show
from planner.world.maps.image import DEFAULT_MAX_PIXELS, MAX_IMAGE_BYTES, _decode_image
from planner.world.maps.map_yaml import (
    MAX_EXTENT,
    MAX_YAML_BYTES,
    _MapParams,
    _parse_params,
    _parse_yaml_doc,
)
from planner.world.maps.semantics import (
    _SEMANTICS,
    SAVER_UNKNOWN,
    Semantics,
    _is_free,
    _is_occupied,
)

_RES_MIN_OK = 0.005
_RES_MAX_OK = 1.0


@dataclass(frozen=True)
class LoadedMap:
    """Result of loading a map_server map.

    Attributes:
        grid: the occupancy grid, (H, W) int8, row 0 at the bottom of the image.
        warnings: non-fatal problems, in the order they were found.
        yaml_path: the YAML file read, or None for :func:`load_map_bytes`.
        image_path: the image file read, or None for :func:`load_map_bytes`.
        meta: parsed YAML fields: ``image`` (str or None), ``resolution`` (m/px), ``origin``
            ((x, y, yaw) in m, m, rad), ``negate`` (bool), ``occupied_thresh``,
            ``free_thresh``, ``mode`` and the ``semantics`` used.
    """

    grid: OccupancyGrid
    warnings: tuple[MapWarning, ...]
    yaml_path: Path | None
    image_path: Path | None
    meta: dict[str, Any]


def _check_options(semantics: str, max_pixels: int) -> None:
    if semantics not in _SEMANTICS:
        raise ValueError(f"semantics must be 'nav2' or 'ros1', got {semantics!r}")
    if isinstance(max_pixels, bool) or not isinstance(max_pixels, int) or max_pixels <= 0:
        raise ValueError(f"max_pixels must be a positive integer, got {max_pixels!r}")


def _pixels_to_occupancy(
    pixels: NDArray[np.uint8], params: _MapParams, semantics: str, name: str
) -> tuple[NDArray[np.int8], list[MapWarning]]:
    """(H, W, C) uint8 pixels -> (H, W) int8 occupancy, still top row first, plus warnings.

    Every possible channel sum is classified once in float64 (a lookup table), so the
    arithmetic is exactly the note's per-pixel formula without (H, W) float temporaries.
    """
    found: list[MapWarning] = []
    n_chan = pixels.shape[2]
    has_alpha = n_chan == 4
    n_colour = 1 if n_chan == 1 else 3
    n_avg = n_chan if (params.mode == "trinary" or not has_alpha) else n_colour

    sums = pixels[:, :, :n_avg].sum(axis=2, dtype=np.uint16)
    avg = np.arange(255 * n_avg + 1, dtype=np.float64) / n_avg
    if params.negate:
        avg = 255.0 - avg

    mid_lut: NDArray[np.bool_] | None = None
    if params.mode == "raw":
        value = np.floor(avg) if semantics == "ros1" else np.floor(avg + 0.5)
        out_of_range = value > OCC_OCCUPIED
        lut = np.where(out_of_range, OCC_UNKNOWN, value).astype(np.int8)
        n_bad = int(np.count_nonzero(out_of_range[sums]))
        if n_bad:
            found.append(
                MapWarning(
                    "raw_out_of_range",
                    f"{name}: {n_bad} pixel(s) have raw values above 100 and were loaded as "
                    "unknown (-1)",
                )
            )
    else:
        occ = (255.0 - avg) / 255.0
        occupied = _is_occupied(occ, params.occupied_thresh, semantics)
        free = _is_free(occ, params.free_thresh, semantics) & ~occupied
        lut = np.where(occupied, OCC_OCCUPIED, np.where(free, OCC_FREE, OCC_UNKNOWN)).astype(
            np.int8
        )
        if params.mode == "scale":
            mid_lut = ~occupied & ~free
            ratio = (occ - params.free_thresh) / (params.occupied_thresh - params.free_thresh)
            if semantics == "ros1":
                scaled = np.trunc(1.0 + 98.0 * ratio)
            else:
                scaled = np.rint(ratio * 100.0)
            scaled = np.clip(scaled, 0, 100)
            lut = np.where(mid_lut, scaled, lut).astype(np.int8)

    data = lut[sums]

    if params.mode == "scale" and has_alpha:
        alpha = pixels[:, :, 3]
        if semantics == "nav2":
            data[alpha != 255] = OCC_UNKNOWN
        elif mid_lut is not None:
            data[mid_lut[sums] & (alpha == 0)] = OCC_UNKNOWN

    if n_colour == 3:
        rgb = pixels[:, :, :3]
        n_colour_px = int(
            np.count_nonzero((rgb[:, :, 0] != rgb[:, :, 1]) | (rgb[:, :, 1] != rgb[:, :, 2]))
        )
        if n_colour_px:
            found.append(
                MapWarning(
                    "colour_image",
                    f"{name}: {n_colour_px} pixel(s) are coloured (channels differ); the "
                    "channels are averaged, so colours load as shades of grey",
                )
            )

    if params.mode != "raw":
        grey = SAVER_UNKNOWN if not params.negate else 255 - SAVER_UNKNOWN
        occ_grey = np.array([(255.0 - grey) / 255.0])
        grey_is_free = bool(
            _is_free(occ_grey, params.free_thresh, semantics)[0]
            and not _is_occupied(occ_grey, params.occupied_thresh, semantics)[0]
        )
        if grey_is_free:
            colour_sum = pixels[:, :, :n_colour].sum(axis=2, dtype=np.uint16)
            affected = int(
                np.count_nonzero((colour_sum == SAVER_UNKNOWN * n_colour) & (data == OCC_FREE))
            )
            found.append(
                MapWarning(
                    "unknown_as_free",
                    f"{name}: free_thresh {params.free_thresh} makes map_saver's unknown grey "
                    f"(205, occupancy {(255 - SAVER_UNKNOWN) / 255:.5f}) load as FREE; "
                    f"{affected} pixel(s) of this image are affected. Use free_thresh 0.196 "
                    "to keep unknown space unknown.",
                )
            )
    return data, found


def _finish(
    pixels: NDArray[np.uint8],
    params: _MapParams,
    semantics: str,
    *,
    src: str,
    image_name: str,
    yaml_path: Path | None,
    image_path: Path | None,
) -> LoadedMap:
    height, width = pixels.shape[:2]
    if max(height, width) * params.resolution > MAX_EXTENT:
        raise _fail(
            src,
            f"the map is {width}x{height} pixels at {params.resolution:g} m/pixel, more than "
            f"{MAX_EXTENT:g} m across",
        )
    if params.width is not None and params.width != width:
        raise _fail(src, f"'width: {params.width}' disagrees with the image width {width}")
    if params.height is not None and params.height != height:
        raise _fail(src, f"'height: {params.height}' disagrees with the image height {height}")

    found: list[MapWarning] = []
    if not params.origin_given:
        found.append(MapWarning("origin_missing", f"{src}: no 'origin' key; using [0, 0, 0]"))
    if params.origin[2] != 0.0:
        found.append(
            MapWarning(
                "origin_yaw",
                f"{src}: origin yaw {params.origin[2]} rad is not supported; the grid is "
                "treated as axis-aligned (yaw ignored)",
            )
        )
    if not _RES_MIN_OK <= params.resolution <= _RES_MAX_OK:
        found.append(
            MapWarning(
                "resolution",
                f"{src}: resolution {params.resolution} m/pixel is outside the usual range "
                f"{_RES_MIN_OK}..{_RES_MAX_OK} m; check the units",
            )
        )
    top_down, pixel_warnings = _pixels_to_occupancy(pixels, params, semantics, image_name)
    found.extend(pixel_warnings)

    n_unknown = int(np.count_nonzero(top_down == OCC_UNKNOWN))
    if n_unknown == top_down.size:
        found.append(MapWarning("all_unknown", f"{src}: every cell is unknown"))
    elif not np.any(top_down == OCC_FREE):
        found.append(MapWarning("empty_map", f"{src}: the map has no free cells"))

    grid = OccupancyGrid(
        np.flipud(top_down), resolution=params.resolution, origin=params.origin, source=src
    )
    meta: dict[str, Any] = {
        "image": params.image,
        "resolution": params.resolution,
        "origin": params.origin,
        "negate": params.negate,
        "occupied_thresh": params.occupied_thresh,
        "free_thresh": params.free_thresh,
        "mode": params.mode,
        "semantics": semantics,
    }
    return LoadedMap(
        grid=grid, warnings=tuple(found), yaml_path=yaml_path, image_path=image_path, meta=meta
    )


# --------------------------------------------------------------------------------------------
# public map_server API


def load_map_yaml(
    path: str | os.PathLike[str],
    *,
    semantics: Semantics = "nav2",
    max_pixels: int = DEFAULT_MAX_PIXELS,
) -> LoadedMap:
    """Load a ROS map_server map (YAML + PGM/PNG/BMP image).

    Args:
        path: the YAML file. Its ``image`` is relative to the YAML's folder (or absolute).
        semantics: ``"nav2"`` (inclusive thresholds, ``rint`` scaling) or ``"ros1"``
            (strict thresholds, ``1 + 98 * r`` scaling); see the module docstring.
        max_pixels: refuse images with more pixels than this (checked from the header).

    Returns:
        :class:`LoadedMap` with an (H, W) int8 grid (0 free .. 100 occupied, -1 unknown; row 0
        is the bottom image row), warnings, the two paths and the parsed YAML fields.

    Raises:
        MapLoadError: any problem with the files; the message names the file.
        ValueError: invalid ``semantics`` or ``max_pixels`` argument.
    """
    _check_options(semantics, max_pixels)
    yaml_path = Path(path)
    src = str(yaml_path)
    raw = read_bytes_limited(
        yaml_path, limit=MAX_YAML_BYTES, what="map YAML file", error=MapLoadError
    )
    params = _parse_params(_parse_yaml_doc(raw, src), src, require_image=True)
    assert params.image is not None
    image_path = Path(params.image)
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path
    try:
        image_bytes = read_bytes_limited(
            image_path, limit=MAX_IMAGE_BYTES, what="map image", error=MapLoadError
        )
    except MapLoadError as exc:
        raise _fail(src, f"{exc} (from image: {_show(params.image, 80)})") from None
    pixels = _decode_image(io.BytesIO(image_bytes), str(image_path), max_pixels)
    return _finish(
        pixels,
        params,
        semantics,
        src=src,
        image_name=str(image_path),
        yaml_path=yaml_path,
        image_path=image_path,
    )


def load_map_bytes(
    yaml_bytes: bytes,
    image_bytes: bytes,
    *,
    image_name: str,
    yaml_name: str = "<uploaded YAML>",
    semantics: Semantics = "nav2",
    max_pixels: int = DEFAULT_MAX_PIXELS,
) -> LoadedMap:
    """Load an uploaded map: YAML bytes plus image bytes (same rules as :func:`load_map_yaml`).

    The YAML's ``image`` key is optional and ignored in favour of ``image_bytes``;
    ``image_name`` and ``yaml_name`` are only used in messages and as the grid's source.
    ``yaml_path`` and ``image_path`` of the result are None.
    """
    _check_options(semantics, max_pixels)
    if not isinstance(yaml_bytes, bytes | bytearray | memoryview):
        raise _fail(yaml_name, f"expected YAML bytes, got {type(yaml_bytes).__name__}")
    if not isinstance(image_bytes, bytes | bytearray | memoryview):
        raise _fail(image_name, f"expected image bytes, got {type(image_bytes).__name__}")
    params = _parse_params(
        _parse_yaml_doc(bytes(yaml_bytes), yaml_name), yaml_name, require_image=False
    )
    pixels = _decode_image(io.BytesIO(bytes(image_bytes)), image_name, max_pixels)
    return _finish(
        pixels,
        params,
        semantics,
        src=f"{yaml_name} + {image_name}",
        image_name=image_name,
        yaml_path=None,
        image_path=None,
    )

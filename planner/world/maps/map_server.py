"""Load ROS map_server maps (``load_map_yaml``, ``load_map_bytes``).

A YAML file names an image (PGM, PNG or BMP) and says how to read it::

    image: house.pgm          # relative to the YAML's folder, or absolute
    resolution: 0.05          # metres per pixel
    origin: [-5.0, -4.0, 0.0] # pose (x, y, yaw) of the LOWER-LEFT pixel
    negate: 0
    occupied_thresh: 0.65
    free_thresh: 0.196
    mode: trinary             # or scale, raw

Pixel -> occupancy follows one real loader, chosen by ``semantics``: ``ros1`` (ROS 1
map_server, noetic), ``nav2-humble`` or ``nav2-jazzy`` (Nav2 Jazzy >= 1.3.7, Kilted, Rolling);
the rules, read from each loader's source, are in :mod:`planner.world.maps.loader_rules`.
``strict=True`` refuses a YAML without a key both real loaders require (``image``,
``resolution``, ``origin`` with 3 numbers, ``negate``, ``occupied_thresh``, ``free_thresh``);
otherwise a missing key takes its usual default and a ``missing_keys`` warning says so.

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
from planner.world.maps.loader_rules import pixels_to_occupancy
from planner.world.maps.map_yaml import (
    MAX_EXTENT,
    MAX_YAML_BYTES,
    _MapParams,
    _parse_params,
    _parse_yaml_doc,
)
from planner.world.maps.semantics import (
    DEFAULT_SEMANTICS,
    SAVER_UNKNOWN,
    Semantics,
    resolve_semantics,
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


def _check_options(semantics: str, max_pixels: int) -> Semantics:
    sem = resolve_semantics(semantics)
    if isinstance(max_pixels, bool) or not isinstance(max_pixels, int) or max_pixels <= 0:
        raise ValueError(f"max_pixels must be a positive integer, got {max_pixels!r}")
    return sem


def _pixels_to_occupancy(
    pixels: NDArray[np.uint8], params: _MapParams, semantics: Semantics, name: str
) -> tuple[NDArray[np.int8], list[MapWarning]]:
    """(H, W, C) uint8 pixels -> (H, W) int8 occupancy, still top row first, plus warnings
    (the rules: :mod:`planner.world.maps.loader_rules`)."""
    found: list[MapWarning] = []
    n_colour = 1 if pixels.shape[2] == 1 else 3

    def classify(px: NDArray[np.uint8]) -> NDArray[np.int8]:
        return pixels_to_occupancy(
            px,
            mode=params.mode,
            negate=params.negate,
            occupied_thresh=params.occupied_thresh,
            free_thresh=params.free_thresh,
            semantics=semantics,
        )

    data = classify(pixels)

    if params.mode == "raw":
        n_odd = int(np.count_nonzero((data > OCC_OCCUPIED) | (data < OCC_UNKNOWN)))
        if n_odd:
            found.append(
                MapWarning(
                    "raw_out_of_range",
                    f"{name}: {n_odd} pixel(s) have raw values outside -1..100, kept as "
                    f"{semantics} does (ROS 1 keeps 101..127 and wraps 128..255 negative)",
                )
            )
        elif semantics != "ros1":
            grey = pixels[:, :, :n_colour].mean(axis=2)
            if params.negate:
                grey = 255.0 - grey
            n_unk = int(np.count_nonzero((data == OCC_UNKNOWN) & (np.rint(grey) > 100)))
            if n_unk:
                found.append(
                    MapWarning(
                        "raw_out_of_range",
                        f"{name}: {n_unk} pixel(s) have raw values above 100 and were loaded "
                        "as unknown (-1)",
                    )
                )

    if n_colour == 3:
        rgb = pixels[:, :, :3]
        n_colour_px = int(
            np.count_nonzero((rgb[:, :, 0] != rgb[:, :, 1]) | (rgb[:, :, 1] != rgb[:, :, 2]))
        )
        if n_colour_px:
            how = "luma-weighted" if semantics == "nav2-jazzy" else "averaged"
            found.append(
                MapWarning(
                    "colour_image",
                    f"{name}: {n_colour_px} pixel(s) are coloured (channels differ); the "
                    f"channels are {how}, so colours load as shades of grey",
                )
            )

    if params.mode != "raw":
        grey = SAVER_UNKNOWN if not params.negate else 255 - SAVER_UNKNOWN
        if int(classify(np.array([[[grey]]], dtype=np.uint8))[0, 0]) == OCC_FREE:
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
    semantics: Semantics,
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
    missing = [k for k in params.missing if k != "origin"]
    if missing:
        found.append(
            MapWarning(
                "missing_keys",
                f"{src}: no {', '.join(repr(k) for k in missing)} (defaults used; the real "
                "loaders refuse this)",
            )
        )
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
    semantics: Semantics | str = DEFAULT_SEMANTICS,
    strict: bool = False,
    max_pixels: int = DEFAULT_MAX_PIXELS,
) -> LoadedMap:
    """Load a ROS map_server map (YAML + PGM/PNG/BMP image).

    Args:
        path: the YAML file. Its ``image`` is relative to the YAML's folder (or absolute).
        semantics: the loader whose rules apply: ``"ros1"``, ``"nav2-humble"`` or
            ``"nav2-jazzy"`` (``"nav2"`` means ``"nav2-jazzy"``); see the module docstring.
        strict: refuse a YAML that lacks a key the real loaders require.
        max_pixels: refuse images with more pixels than this (checked from the header).

    Returns:
        :class:`LoadedMap` with an (H, W) int8 grid (0 free .. 100 occupied, -1 unknown; row 0
        is the bottom image row), warnings, the two paths and the parsed YAML fields.

    Raises:
        MapLoadError: any problem with the files; the message names the file.
        ValueError: invalid ``semantics`` or ``max_pixels`` argument.
    """
    sem = _check_options(semantics, max_pixels)
    yaml_path = Path(path)
    src = str(yaml_path)
    raw = read_bytes_limited(
        yaml_path, limit=MAX_YAML_BYTES, what="map YAML file", error=MapLoadError
    )
    params = _parse_params(_parse_yaml_doc(raw, src), src, require_image=True, strict=strict)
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
        sem,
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
    semantics: Semantics | str = DEFAULT_SEMANTICS,
    strict: bool = False,
    max_pixels: int = DEFAULT_MAX_PIXELS,
) -> LoadedMap:
    """Load an uploaded map: YAML bytes plus image bytes (same rules as :func:`load_map_yaml`).

    The YAML's ``image`` key is optional and ignored in favour of ``image_bytes``;
    ``image_name`` and ``yaml_name`` are only used in messages and as the grid's source.
    ``yaml_path`` and ``image_path`` of the result are None.
    """
    sem = _check_options(semantics, max_pixels)
    if not isinstance(yaml_bytes, bytes | bytearray | memoryview):
        raise _fail(yaml_name, f"expected YAML bytes, got {type(yaml_bytes).__name__}")
    if not isinstance(image_bytes, bytes | bytearray | memoryview):
        raise _fail(image_name, f"expected image bytes, got {type(image_bytes).__name__}")
    params = _parse_params(
        _parse_yaml_doc(bytes(yaml_bytes), yaml_name), yaml_name, require_image=False, strict=strict
    )
    pixels = _decode_image(io.BytesIO(bytes(image_bytes)), image_name, max_pixels)
    return _finish(
        pixels,
        params,
        sem,
        src=f"{yaml_name} + {image_name}",
        image_name=image_name,
        yaml_path=None,
        image_path=None,
    )

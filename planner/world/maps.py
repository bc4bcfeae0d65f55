"""Load and save occupancy maps: ROS map_server YAML + image, and Moving AI ``.map``/``.scen``.

ROS map_server maps (``load_map_yaml``, ``load_map_bytes``, ``save_map``)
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

Moving AI benchmarks (``load_movingai_map``, ``load_movingai_scen``)
    ``.`` ``G`` ``S`` are passable (0), ``@`` ``O`` ``T`` ``W`` blocked (100); resolution 1 m,
    origin (0, 0); the first text row is the top of the map.

Every loader raises :class:`planner.errors.MapLoadError` (and nothing else) for bad input; the
message names the file and the problem.
"""

from __future__ import annotations

import io
import json
import math
import os
import re
import shutil
import tempfile
import warnings
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Literal

import numpy as np
import yaml
from numpy.typing import NDArray
from PIL import Image, UnidentifiedImageError

from planner.errors import MapLoadError, ParameterError
from planner.world.grid import OCC_FREE, OCC_OCCUPIED, OCC_UNKNOWN, OccupancyGrid

Semantics = Literal["nav2", "ros1"]
MapMode = Literal["trinary", "scale", "raw"]

DEFAULT_OCCUPIED_THRESH = 0.65
DEFAULT_FREE_THRESH = 0.196
DEFAULT_MAX_PIXELS = 50_000_000
#: Pillow format names accepted for map images (PPM covers PGM and PBM).
IMAGE_FORMATS: tuple[str, ...] = ("PNG", "PPM", "BMP")
#: A map YAML is a handful of lines; anything larger is refused before parsing.
MAX_YAML_BYTES = 1 << 20
#: Grey levels written by map_saver.
SAVER_FREE = 254
SAVER_OCCUPIED = 0
SAVER_UNKNOWN = 205

_IMAGE_MODES = frozenset({"L", "LA", "P", "RGB", "RGBA", "1"})
_MODES: tuple[str, ...] = ("trinary", "scale", "raw")
_SEMANTICS: tuple[str, ...] = ("nav2", "ros1")
_RES_MIN_OK = 0.005
_RES_MAX_OK = 1.0


@dataclass(frozen=True)
class MapWarning:
    """A non-fatal problem found while loading a map, for the UI to show.

    Codes: ``unknown_as_free``, ``colour_image``, ``origin_yaw``, ``origin_missing``,
    ``resolution``, ``raw_out_of_range``, ``empty_map``, ``all_unknown``.
    """

    code: str
    message: str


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


@dataclass(frozen=True)
class _MapParams:
    image: str | None
    resolution: float
    origin: tuple[float, float, float]
    origin_given: bool
    negate: bool
    occupied_thresh: float
    free_thresh: float
    mode: str
    width: int | None
    height: int | None


# --------------------------------------------------------------------------------------------
# small helpers


def _show(value: object, limit: int = 60) -> str:
    """repr() shortened for error messages."""
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _fail(src: str, problem: str) -> MapLoadError:
    return MapLoadError(f"{src}: {problem}")


def _as_float(value: object, key: str, src: str) -> float:
    """A YAML number (or a numeric string, as yaml-cpp accepts ``5e-2``) -> float."""
    if isinstance(value, bool):
        raise _fail(src, f"{key!r} must be a number, got {_show(value)}")
    try:
        if isinstance(value, int | float):
            return float(value)
        if isinstance(value, str):
            return float(value.strip())
    except (ValueError, OverflowError):
        pass
    raise _fail(src, f"{key!r} must be a number, got {_show(value)}")


def _as_int(value: object, key: str, src: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise _fail(src, f"{key!r} must be a positive integer, got {_show(value)}")
    if value <= 0:
        raise _fail(src, f"{key!r} must be a positive integer, got {_show(value)}")
    return value


def _as_bool01(value: object, key: str, src: str) -> bool:
    if isinstance(value, bool):
        return value
    if isinstance(value, int) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in ("0", "1", "true", "false"):
        return value.strip().lower() in ("1", "true")
    raise _fail(src, f"{key!r} must be 0, 1, true or false, got {_show(value)}")


def _is_free(occ: NDArray[np.float64], free_thresh: float, semantics: str) -> NDArray[np.bool_]:
    """The free test of the note: ros1 strict ``<``, nav2 inclusive ``<=``."""
    if semantics == "ros1":
        return occ < free_thresh
    return occ <= free_thresh


def _is_occupied(
    occ: NDArray[np.float64], occupied_thresh: float, semantics: str
) -> NDArray[np.bool_]:
    """The occupied test of the note: ros1 strict ``>``, nav2 inclusive ``>=``."""
    if semantics == "ros1":
        return occ > occupied_thresh
    return occ >= occupied_thresh


def _check_options(semantics: str, max_pixels: int) -> None:
    if semantics not in _SEMANTICS:
        raise ValueError(f"semantics must be 'nav2' or 'ros1', got {semantics!r}")
    if isinstance(max_pixels, bool) or not isinstance(max_pixels, int) or max_pixels <= 0:
        raise ValueError(f"max_pixels must be a positive integer, got {max_pixels!r}")


# --------------------------------------------------------------------------------------------
# YAML


def _parse_yaml_doc(raw: bytes, src: str) -> Mapping[Any, Any]:
    """YAML bytes -> the top-level mapping (MapLoadError on anything else)."""
    if len(raw) > MAX_YAML_BYTES:
        raise _fail(src, f"YAML file is {len(raw)} bytes, more than {MAX_YAML_BYTES}")
    try:
        doc = yaml.safe_load(raw)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise _fail(src, f"YAML syntax error{where}: {exc.problem or exc}") from exc
    except Exception as exc:  # ReaderError (bad encoding), RecursionError, ...
        raise _fail(src, f"cannot parse YAML: {exc}") from exc
    if not isinstance(doc, Mapping):
        raise _fail(src, f"YAML must be a mapping of keys to values, got {type(doc).__name__}")
    return doc


def _parse_params(doc: Mapping[Any, Any], src: str, *, require_image: bool) -> _MapParams:
    """Validate the map_server keys of a YAML mapping (the one parser of the YAML dict)."""
    image: str | None = None
    if "image" in doc:
        value = doc["image"]
        if not isinstance(value, str) or not value.strip():
            raise _fail(src, f"'image' must be a non-empty file name, got {_show(value)}")
        image = value.strip()
    elif require_image:
        raise _fail(src, "missing required key 'image' (the map image file)")

    if "resolution" not in doc:
        raise _fail(src, "missing required key 'resolution' (metres per pixel)")
    resolution = _as_float(doc["resolution"], "resolution", src)
    if not math.isfinite(resolution) or resolution <= 0:
        raise _fail(src, f"'resolution' must be a positive number, got {_show(doc['resolution'])}")

    origin_given = "origin" in doc
    origin = (0.0, 0.0, 0.0)
    if origin_given:
        value = doc["origin"]
        bad = f"'origin' must be a list of 2 or 3 finite numbers [x, y, yaw], got {_show(value)}"
        if not isinstance(value, list | tuple) or len(value) not in (2, 3):
            raise _fail(src, bad)
        try:
            nums = [_as_float(v, "origin", src) for v in value]
        except MapLoadError:
            raise _fail(src, bad) from None
        if not all(math.isfinite(v) for v in nums):
            raise _fail(src, bad)
        origin = (nums[0], nums[1], nums[2] if len(nums) == 3 else 0.0)

    negate = _as_bool01(doc["negate"], "negate", src) if "negate" in doc else False

    def thresh(key: str, default: float) -> float:
        if key not in doc:
            return default
        v = _as_float(doc[key], key, src)
        if not 0.0 <= v <= 1.0:  # also rejects NaN
            raise _fail(src, f"{key!r} must be between 0 and 1, got {_show(doc[key])}")
        return v

    occupied_thresh = thresh("occupied_thresh", DEFAULT_OCCUPIED_THRESH)
    free_thresh = thresh("free_thresh", DEFAULT_FREE_THRESH)
    if free_thresh >= occupied_thresh:
        raise _fail(
            src,
            f"free_thresh ({free_thresh}) must be smaller than occupied_thresh ({occupied_thresh})",
        )

    mode = "trinary"
    if "mode" in doc:
        value = doc["mode"]
        if not isinstance(value, str) or value.strip().lower() not in _MODES:
            raise _fail(src, f"unknown 'mode' {_show(value)}; expected trinary, scale or raw")
        mode = value.strip().lower()

    width = _as_int(doc["width"], "width", src) if "width" in doc else None
    height = _as_int(doc["height"], "height", src) if "height" in doc else None

    return _MapParams(
        image=image,
        resolution=resolution,
        origin=origin,
        origin_given=origin_given,
        negate=negate,
        occupied_thresh=occupied_thresh,
        free_thresh=free_thresh,
        mode=mode,
        width=width,
        height=height,
    )


# --------------------------------------------------------------------------------------------
# image decoding


@contextmanager
def _quiet_pil() -> Iterator[None]:
    """Silence Pillow's warnings (DecompressionBombWarning, palette notes) while decoding."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def _decode_image(fp: IO[bytes], name: str, max_pixels: int) -> NDArray[np.uint8]:
    """Decode an 8-bit image (the one image decoder) -> (H, W, C) uint8, C in {1, 3, 4}.

    C == 1 is greyscale, 3 is RGB, 4 is RGBA (LA is widened to RGBA, P and 1 are converted).
    The pixel count is checked against ``max_pixels`` from the header, before decoding.
    """
    with _quiet_pil():
        try:
            im = Image.open(fp, formats=IMAGE_FORMATS)
        except UnidentifiedImageError as exc:
            raise _fail(name, "not a readable PGM, PNG or BMP image") from exc
        except Image.DecompressionBombError as exc:
            raise _fail(name, f"image has too many pixels: {exc}") from exc
        except Exception as exc:
            raise _fail(name, f"cannot read image header: {exc}") from exc
        try:
            width, height = im.size
            if width <= 0 or height <= 0:
                raise _fail(name, f"image has no pixels ({width}x{height})")
            if width * height > max_pixels:
                raise _fail(
                    name,
                    f"image is {width}x{height} = {width * height} pixels, more than "
                    f"max_pixels={max_pixels}",
                )
            if im.mode not in _IMAGE_MODES:
                raise _fail(
                    name,
                    f"unsupported image mode {im.mode!r} (16-bit, float and CMYK images are "
                    "not supported; use 8-bit greyscale, RGB or RGBA)",
                )
            try:
                im.load()
                if im.mode == "1":
                    conv: Image.Image = im.convert("L")
                elif im.mode == "P":
                    conv = im.convert("RGBA" if "transparency" in im.info else "RGB")
                elif im.mode == "LA":
                    conv = im.convert("RGBA")
                else:
                    conv = im
                arr = np.asarray(conv, dtype=np.uint8)
            except MapLoadError:
                raise
            except Exception as exc:  # truncated data, bad chunks, decoder errors
                raise _fail(name, f"truncated or corrupt image: {exc}") from exc
        finally:
            im.close()
    if arr.ndim == 2:
        arr = arr[:, :, None]
    if arr.ndim != 3 or arr.shape[2] not in (1, 3, 4) or arr.shape[:2] != (height, width):
        raise _fail(name, f"unexpected decoded image shape {arr.shape}")
    return arr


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
    try:
        raw = yaml_path.read_bytes()
    except FileNotFoundError:
        raise _fail(src, "map YAML file not found") from None
    except IsADirectoryError:
        raise _fail(src, "is a directory, not a map YAML file") from None
    except OSError as exc:
        raise _fail(src, f"cannot read map YAML file: {exc.strerror or exc}") from None
    params = _parse_params(_parse_yaml_doc(raw, src), src, require_image=True)
    assert params.image is not None
    image_path = Path(params.image)
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path
    if not image_path.is_file():
        raise _fail(src, f"image file not found: {image_path} (from 'image: {params.image}')")
    try:
        fh = image_path.open("rb")
    except OSError as exc:
        raise _fail(str(image_path), f"cannot open image: {exc.strerror or exc}") from None
    with fh:
        pixels = _decode_image(fh, str(image_path), max_pixels)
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


# --------------------------------------------------------------------------------------------
# saving

_SAFE_YAML_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


def _yaml_float(x: float) -> str:
    """A float spelled so that YAML 1.1 (PyYAML) and yaml-cpp both read it back exactly."""
    text = repr(float(x))
    if "e" in text and "." not in text:
        mant, exp = text.split("e")
        text = f"{mant}.0e{exp}"
    return text


def _saver_thresholds_ok(occupied_thresh: float, free_thresh: float) -> str | None:
    """None if 254/0/205 read back as free/occupied/unknown under both semantics, else why."""
    for semantics in _SEMANTICS:
        for grey, want in ((SAVER_FREE, 0), (SAVER_OCCUPIED, 100), (SAVER_UNKNOWN, -1)):
            occ = np.array([(255.0 - grey) / 255.0])
            is_occ = bool(_is_occupied(occ, occupied_thresh, semantics)[0])
            is_free = bool(_is_free(occ, free_thresh, semantics)[0]) and not is_occ
            got = 100 if is_occ else (0 if is_free else -1)
            if got != want:
                return f"grey {grey} would load as {got} instead of {want} ({semantics})"
    return None


def _pgm_bytes(grid: OccupancyGrid, occupied_thresh: float, free_thresh: float) -> bytes:
    data = grid.data.astype(np.int16)
    free_max = round(free_thresh * 100)
    occ_min = round(occupied_thresh * 100)
    valid = (data >= 0) & (data <= 100)
    pixels = np.full(data.shape, SAVER_UNKNOWN, dtype=np.uint8)
    pixels[valid & (data >= occ_min)] = SAVER_OCCUPIED
    pixels[valid & (data <= free_max)] = SAVER_FREE
    header = (
        f"P5\n# CREATOR: planner.world.maps.save_map {grid.resolution:.3f} m/pix\n"
        f"{grid.width} {grid.height}\n255\n"
    ).encode("ascii")
    return header + np.flipud(pixels).tobytes()


def _yaml_text(
    image_name: str, grid: OccupancyGrid, occupied_thresh: float, free_thresh: float
) -> str:
    name = image_name if _SAFE_YAML_NAME.fullmatch(image_name) else json.dumps(image_name)
    ox, oy, oyaw = grid.origin
    return (
        f"image: {name}\n"
        f"mode: trinary\n"
        f"resolution: {_yaml_float(grid.resolution)}\n"
        f"origin: [{_yaml_float(ox)}, {_yaml_float(oy)}, {_yaml_float(oyaw)}]\n"
        f"negate: 0\n"
        f"occupied_thresh: {_yaml_float(occupied_thresh)}\n"
        f"free_thresh: {_yaml_float(free_thresh)}\n"
    )


def _write_temp(folder: Path, final: Path, payload: bytes) -> Path:
    """Write ``payload`` to a new hidden temp file next to ``final``; return its path."""
    fd, name = tempfile.mkstemp(dir=folder, prefix=f".{final.name}.", suffix=".tmp")
    tmp = Path(name)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(payload)
            fh.flush()
            os.fsync(fh.fileno())
        try:
            mode = final.stat().st_mode & 0o777
        except OSError:
            mode = 0o644
        os.chmod(tmp, mode)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return tmp


def save_map(
    grid: OccupancyGrid,
    yaml_path: str | os.PathLike[str],
    *,
    image_name: str | None = None,
    occupied_thresh: float = DEFAULT_OCCUPIED_THRESH,
    free_thresh: float = DEFAULT_FREE_THRESH,
) -> tuple[Path, Path]:
    """Save ``grid`` in map_saver format: an 8-bit PGM (P5) plus a trinary YAML.

    Cell value v -> pixel: 0 <= v <= round(100 * free_thresh) -> 254 (free);
    v >= round(100 * occupied_thresh) -> 0 (occupied); everything else (-1, values in
    between) -> 205 (unknown). Rows are flipped (grid row 0 becomes the bottom image row).
    With the default thresholds, a trinary grid (0 / 100 / -1) reloads exactly under both
    semantics. Both files are written to temp files in the target folder and moved into place
    with ``os.replace``, the YAML last; on failure neither file is left half-written and files
    that existed before are restored.

    Args:
        grid: the grid to save (its origin yaw is written as is).
        yaml_path: where to write the YAML; its folder must exist.
        image_name: plain file name of the image, next to the YAML (default: YAML stem + .pgm).
        occupied_thresh, free_thresh: written to the YAML and used for the pixel rule.

    Returns:
        (yaml_path, image_path).

    Raises:
        ParameterError: bad thresholds (including ones under which map_saver's grey levels
            would not read back as free/occupied/unknown), bad ``image_name``, non-finite origin.
        OSError: the files could not be written.
    """
    yaml_p = Path(yaml_path)
    folder = yaml_p.parent
    name = image_name if image_name is not None else yaml_p.stem + ".pgm"
    if (
        not name
        or "/" in name
        or "\\" in name
        or name in (".", "..")
        or name == yaml_p.name
        or any(ord(c) < 32 for c in name)
    ):
        raise ParameterError(
            f"image_name must be a plain file name different from the YAML's, got {name!r}"
        )
    for key, val in (("occupied_thresh", occupied_thresh), ("free_thresh", free_thresh)):
        if not (isinstance(val, int | float) and 0.0 <= float(val) <= 1.0):
            raise ParameterError(f"{key} must be a number between 0 and 1, got {val!r}")
    occupied_thresh = float(occupied_thresh)
    free_thresh = float(free_thresh)
    if free_thresh >= occupied_thresh:
        raise ParameterError(
            f"free_thresh ({free_thresh}) must be smaller than occupied_thresh ({occupied_thresh})"
        )
    why = _saver_thresholds_ok(occupied_thresh, free_thresh)
    if why is not None:
        raise ParameterError(
            f"thresholds occupied_thresh={occupied_thresh}, free_thresh={free_thresh} would "
            f"not round-trip map_saver images: {why}"
        )
    if not all(math.isfinite(v) for v in grid.origin):
        raise ParameterError(f"grid origin must be finite, got {grid.origin}")

    image_p = folder / name
    pgm = _pgm_bytes(grid, occupied_thresh, free_thresh)
    text = _yaml_text(name, grid, occupied_thresh, free_thresh).encode("utf-8")

    temps: list[Path] = []
    try:
        tmp_img = _write_temp(folder, image_p, pgm)
        temps.append(tmp_img)
        tmp_yaml = _write_temp(folder, yaml_p, text)
        temps.append(tmp_yaml)
        backup: Path | None = None
        if image_p.exists():
            fd, bname = tempfile.mkstemp(dir=folder, prefix=f".{name}.", suffix=".bak")
            os.close(fd)
            backup = Path(bname)
            temps.append(backup)
            shutil.copy2(image_p, backup)
        os.replace(tmp_img, image_p)
        try:
            os.replace(tmp_yaml, yaml_p)
        except BaseException:
            # put the image back the way it was
            if backup is not None:
                os.replace(backup, image_p)
            else:
                image_p.unlink(missing_ok=True)
            raise
    finally:
        for tmp in temps:
            try:
                tmp.unlink(missing_ok=True)
            except OSError:
                pass
    return yaml_p, image_p


# --------------------------------------------------------------------------------------------
# Moving AI


_MOVINGAI_PASSABLE = b".GS"
_MOVINGAI_BLOCKED = b"@OTW"
_INT_RE = re.compile(r"[+-]?[0-9]+")


def _read_text(path: str | os.PathLike[str], what: str) -> tuple[str, str]:
    p = Path(path)
    src = str(p)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise _fail(src, f"{what} file not found") from None
    except IsADirectoryError:
        raise _fail(src, f"is a directory, not a {what} file") from None
    except OSError as exc:
        raise _fail(src, f"cannot read {what} file: {exc.strerror or exc}") from None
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
        if not _INT_RE.fullmatch(value) or int(value) <= 0:
            raise _fail(source, f"'{key}' must be a positive integer, got {_show(value)}")
        dims[key] = int(value)
    height, width = dims["height"], dims["width"]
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
            if not _INT_RE.fullmatch(field):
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

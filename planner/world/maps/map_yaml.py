"""The map_server YAML: the top-level mapping read safely and its keys validated."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from planner.errors import MapLoadError
from planner.fileio import load_yaml
from planner.world.maps.diagnostics import _fail, _show
from planner.world.maps.semantics import _MODES, DEFAULT_FREE_THRESH, DEFAULT_OCCUPIED_THRESH

#: A map YAML is a handful of lines; anything larger is refused before parsing.
MAX_YAML_BYTES = 1 << 20
#: Bounds that keep every coordinate computation finite and exact enough: an origin within
#: 10^6 m of (0, 0), a resolution from 10^-4 to 10^3 m/pixel, a map at most 10^6 m wide.
MAX_ORIGIN = 1e6
MIN_RESOLUTION = 1e-4
MAX_RESOLUTION = 1e3
MAX_EXTENT = 1e6
#: Keys a scenario YAML has and a map YAML has not (a scenario given where a map is expected).
_SCENARIO_KEYS = ("map", "start", "goal")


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
    #: keys the real loaders require that the YAML lacks (defaults were used)
    missing: tuple[str, ...] = ()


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


def _parse_yaml_doc(raw: bytes, src: str) -> Mapping[Any, Any]:
    """YAML bytes -> the top-level mapping (MapLoadError on anything else)."""
    if len(raw) > MAX_YAML_BYTES:
        raise _fail(src, f"YAML file is {len(raw):,} bytes, more than {MAX_YAML_BYTES:,}")
    doc = load_yaml(raw, source=src, error=MapLoadError)
    if not isinstance(doc, Mapping):
        what = "empty" if doc is None else f"a {type(doc).__name__}"
        raise _fail(src, f"YAML must be a mapping of keys to values, got {what}")
    return doc


#: Keys both ROS 1 map_server and Nav2's map_io require (``mode`` is optional in both).
REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")


def check_map_yaml(
    raw: bytes, src: str, *, require_image: bool = False, strict: bool = False
) -> dict[str, Any]:
    """Parse and validate map YAML bytes without an image (an upload's YAML, before its image
    arrives); returns the parsed mapping. Raises MapLoadError as the loaders do."""
    doc = _parse_yaml_doc(raw, src)
    _parse_params(doc, src, require_image=require_image, strict=strict)
    return dict(doc)


def is_scenario_doc(doc: object) -> bool:
    """True if a parsed YAML mapping is a scenario (it has ``map``, ``start`` or ``goal``), not
    a map_server map (decided on the keys, never on the text)."""
    return isinstance(doc, Mapping) and any(k in doc for k in _SCENARIO_KEYS)


def _parse_params(
    doc: Mapping[Any, Any], src: str, *, require_image: bool, strict: bool = False
) -> _MapParams:
    """Validate the map_server keys of a YAML mapping (the one parser of the YAML dict).
    ``strict``: every key of :data:`REQUIRED_KEYS` must be there (``image`` only with
    ``require_image``) and ``origin`` must have 3 numbers, as the real loaders demand."""
    if is_scenario_doc(doc) and ("resolution" not in doc or "image" not in doc):
        keys = ", ".join(k for k in _SCENARIO_KEYS if k in doc)
        raise _fail(
            src,
            f"this is a scenario YAML (it has {keys}), not a map YAML (image, resolution, origin)",
        )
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
    if not MIN_RESOLUTION <= resolution <= MAX_RESOLUTION:
        raise _fail(
            src,
            f"'resolution' {resolution:.6g} m/pixel is outside {MIN_RESOLUTION:g}.."
            f"{MAX_RESOLUTION:g} m/pixel",
        )

    missing = tuple(k for k in REQUIRED_KEYS if k not in doc and (k != "image" or require_image))
    if strict and missing:
        raise _fail(
            src,
            f"missing required key(s) {', '.join(repr(k) for k in missing)} (ROS 1 map_server "
            "and Nav2 require image, resolution, origin, negate, occupied_thresh, free_thresh)",
        )
    if strict and isinstance(doc.get("origin"), list | tuple) and len(doc["origin"]) != 3:
        raise _fail(src, f"'origin' must have 3 elements [x, y, yaw], got {_show(doc['origin'])}")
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
        if max(abs(nums[0]), abs(nums[1])) > MAX_ORIGIN or (
            len(nums) == 3 and abs(nums[2]) > 2 * math.pi + 1e-9
        ):
            raise _fail(
                src,
                f"'origin' {_show(value)} is out of range: x and y within +-{MAX_ORIGIN:g} m, "
                "yaw within +-2 pi rad",
            )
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
        missing=missing,
    )

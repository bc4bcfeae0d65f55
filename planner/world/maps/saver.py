"""Save an occupancy grid in map_saver format (``save_map``): an 8-bit PGM plus a trinary
YAML, written atomically."""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import tempfile
from pathlib import Path

import numpy as np

from planner.errors import ParameterError
from planner.world.grid import OccupancyGrid
from planner.world.maps.loader_rules import pixels_to_occupancy
from planner.world.maps.semantics import (
    _SEMANTICS,
    DEFAULT_FREE_THRESH,
    DEFAULT_OCCUPIED_THRESH,
    SAVER_FREE,
    SAVER_OCCUPIED,
    SAVER_UNKNOWN,
)

_SAFE_YAML_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.\-]*")


def _yaml_float(x: float) -> str:
    """A float spelled so that YAML 1.1 (PyYAML) and yaml-cpp both read it back exactly."""
    text = repr(float(x))
    if "e" in text and "." not in text:
        mant, exp = text.split("e")
        text = f"{mant}.0e{exp}"
    return text


def _saver_thresholds_ok(occupied_thresh: float, free_thresh: float) -> str | None:
    """None if 254/0/205 read back as free/occupied/unknown under every loader's semantics,
    else why."""
    for semantics in _SEMANTICS:
        for grey, want in ((SAVER_FREE, 0), (SAVER_OCCUPIED, 100), (SAVER_UNKNOWN, -1)):
            got = int(
                pixels_to_occupancy(
                    np.array([[[grey]]], dtype=np.uint8),
                    mode="trinary",
                    negate=False,
                    occupied_thresh=occupied_thresh,
                    free_thresh=free_thresh,
                    semantics=semantics,  # type: ignore[arg-type]
                )[0, 0]
            )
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


def encode_map(grid: OccupancyGrid, *, image_name: str) -> tuple[bytes, bytes]:
    """``(yaml bytes, pgm bytes)`` of ``grid`` in map_saver format (default thresholds), in
    memory: what :func:`save_map` writes, for an archive (the YAML's ``image`` is
    ``image_name``)."""
    if not _SAFE_YAML_NAME.fullmatch(image_name):
        raise ParameterError(f"image_name must be a plain file name, got {image_name!r}")
    occ, free = DEFAULT_OCCUPIED_THRESH, DEFAULT_FREE_THRESH
    text = _yaml_text(image_name, grid, occ, free).encode("utf-8")
    return text, _pgm_bytes(grid, occ, free)

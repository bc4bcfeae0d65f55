"""Uploads and exports: size caps, zip handling, safe file names, atomic saves (no server).

Uploaded YAML never makes the studio read a path on the server: the map YAML's ``image`` key
only picks the matching member of an uploaded zip; the image bytes always come from the upload.
Exports are written only inside the configured export folder, under sanitised names.
"""

from __future__ import annotations

import io
import re
import zipfile
from dataclasses import dataclass
from pathlib import Path, PurePosixPath
from typing import Any

import yaml

from planner.errors import HybridPlannerError, MapLoadError
from planner.fileio import load_yaml, short_repr, write_bytes_atomic, write_text_atomic
from planner.world.maps import LoadedMap, check_map_yaml, load_map_bytes
from planner.world.maps.semantics import DEFAULT_SEMANTICS, resolve_semantics

IMAGE_SUFFIXES = (".pgm", ".png", ".bmp", ".ppm", ".pbm", ".pnm")
YAML_SUFFIXES = (".yaml", ".yml")
MAX_PARAMS_BYTES = 1_000_000
#: A map YAML upload is a handful of lines.
MAX_MAP_YAML_BYTES = 1 << 20
#: Pixels of an uploaded map image (checked from the header, before decoding): 4 Mpx, a
#: 2000 x 2000 map (100 m square at 5 cm), far below the command line's 50 Mpx, so an upload
#: cannot take the server's memory (a 35 KB PNG can declare 25 Mpx).
MAX_UPLOAD_PIXELS = 4_000_000
#: Members of an uploaded zip (a map needs two).
MAX_ZIP_MEMBERS = 100
_UNSAFE = re.compile(r"[^A-Za-z0-9_.\-]+")


class UploadError(HybridPlannerError, ValueError):
    """An uploaded file was refused (too big, wrong kind, incomplete archive)."""


@dataclass(frozen=True)
class MapUpload:
    """A map upload split into its two files."""

    yaml_name: str
    yaml_bytes: bytes
    image_name: str
    image_bytes: bytes


def kind_of(name: str) -> str:
    """``"zip"``, ``"yaml"``, ``"image"`` or ``"other"`` from a file name."""
    low = name.lower()
    if low.endswith(".zip"):
        return "zip"
    if low.endswith(YAML_SUFFIXES):
        return "yaml"
    if low.endswith(IMAGE_SUFFIXES):
        return "image"
    return "other"


def base_name(name: str) -> str:
    """The last component of a client-supplied name (either slash style)."""
    return PurePosixPath(str(name).replace("\\", "/")).name


def check_size(name: str, content: bytes, max_bytes: int) -> None:
    if len(content) > max_bytes:
        raise UploadError(
            f"{base_name(name)}: {len(content):,} bytes is more than the upload limit of "
            f"{max_bytes:,} bytes"
        )


SCENARIO_UPLOAD_HINT = (
    "; its map is a path on your machine: upload a session zip instead (Files > Export > "
    "Session (zip) holds the map, scenario and parameters), or a map .zip / .yaml + image"
)


def check_map_yaml_upload(name: str, yaml_bytes: bytes) -> dict[str, Any]:
    """The uploaded map YAML parsed and validated (the one bounded loader, the map's key
    rules); raises MapLoadError naming ``name`` (a scenario YAML is told so, and what to
    upload instead)."""
    check_size(name, yaml_bytes, MAX_MAP_YAML_BYTES)
    try:
        return check_map_yaml(bytes(yaml_bytes), base_name(name))
    except MapLoadError as exc:
        if "this is a scenario YAML" in str(exc):
            raise MapLoadError(str(exc) + SCENARIO_UPLOAD_HINT) from None
        raise


def _image_of(yaml_bytes: bytes, name: str) -> str | None:
    """The ``image`` value of a map YAML, or None if it has none.

    Raises:
        UploadError: the YAML does not parse (bad syntax, too deep, an alias bomb, ...).
    """
    doc = load_yaml(bytes(yaml_bytes), source=base_name(name), error=UploadError)
    if isinstance(doc, dict) and isinstance(doc.get("image"), str):
        return str(doc["image"])
    return None


def image_key(yaml_bytes: bytes) -> str | None:
    """The ``image`` value of a map YAML, if it parses (with the one bounded loader: no
    traceback, whatever the bytes) and has one; else None."""
    try:
        return _image_of(yaml_bytes, "<uploaded YAML>")
    except UploadError:
        return None


def split_zip(name: str, content: bytes, max_bytes: int) -> MapUpload:
    """A zip holding one map YAML and its image -> the two files (sizes capped, never
    extracted to disk)."""
    zname = base_name(name)
    try:
        zf = zipfile.ZipFile(io.BytesIO(content))
    except Exception:  # BadZipFile, ValueError, OSError, NotImplementedError, ...
        raise UploadError(f"{zname}: not a valid zip archive") from None
    with zf:
        if len(zf.infolist()) > MAX_ZIP_MEMBERS:
            raise UploadError(
                f"{zname}: {len(zf.infolist())} files in the archive, more than "
                f"{MAX_ZIP_MEMBERS}; put one map YAML and its image in the zip"
            )
        members = [
            i
            for i in zf.infolist()
            if not i.is_dir()
            and not i.filename.startswith("__MACOSX/")
            and not base_name(i.filename).startswith(".")
        ]
        total = sum(i.file_size for i in members)
        if total > max_bytes:
            raise UploadError(
                f"{zname}: unpacks to {total:,} bytes, more than the upload limit of "
                f"{max_bytes:,} bytes"
            )
        yamls = [i for i in members if kind_of(i.filename) == "yaml"]
        images = [i for i in members if kind_of(i.filename) == "image"]
        if not yamls:
            raise UploadError(f"{zname}: no map YAML (.yaml) in the archive")
        if len(yamls) > 1:
            names = ", ".join(base_name(i.filename) for i in yamls)
            raise UploadError(f"{zname}: several YAML files ({names}); put one map per zip")

        def read(info: zipfile.ZipInfo) -> bytes:
            try:
                with zf.open(info) as fh:
                    data = fh.read(max_bytes + 1)
            except Exception as exc:  # bad CRC, encrypted, unknown method, corrupt deflate
                raise UploadError(
                    f"{zname}: cannot read {short_repr(base_name(info.filename))} "
                    f"({' '.join(str(exc).split())[:80]})"
                ) from None
            if len(data) > max_bytes:
                raise UploadError(f"{zname}: {base_name(info.filename)} is too large")
            return data

        ybytes = read(yamls[0])
        wanted = _image_of(ybytes, base_name(yamls[0].filename))
        pick = None
        if wanted is not None:
            wb = base_name(wanted)
            pick = next((i for i in images if base_name(i.filename) == wb), None)
            if pick is None:
                raise UploadError(
                    f"{zname}: the map YAML names image {short_repr(wanted)}, which is not in "
                    "the archive"
                )
        elif len(images) == 1:
            pick = images[0]
        if pick is None:
            raise UploadError(
                f"{zname}: no map image (.pgm, .png or .bmp) in the archive"
                if not images
                else f"{zname}: several images and the YAML names none"
            )
        return MapUpload(base_name(yamls[0].filename), ybytes, base_name(pick.filename), read(pick))


def load_upload(
    upload: MapUpload,
    *,
    max_pixels: int = MAX_UPLOAD_PIXELS,
    semantics: str = DEFAULT_SEMANTICS,
) -> LoadedMap:
    """Validate an uploaded map with the planner's loader (raises MapLoadError), read with
    the loader ``semantics`` (ros1 | nav2-humble | nav2-jazzy); images of more than
    ``max_pixels`` are refused from their header, before decoding."""
    return load_map_bytes(
        upload.yaml_bytes,
        upload.image_bytes,
        image_name=base_name(upload.image_name),
        yaml_name=base_name(upload.yaml_name),
        max_pixels=max_pixels,
        semantics=resolve_semantics(semantics),
    )


def sanitize_filename(name: str, *, default: str = "export", max_len: int = 96) -> str:
    """A safe plain file name: letters, digits, ``_.-`` only, no leading dot, no path."""
    s = _UNSAFE.sub("_", base_name(str(name))).strip("._-")
    s = re.sub(r"\.{2,}", ".", s)
    if not s:
        s = default
    if len(s) > max_len:
        stem, dot, suffix = s.rpartition(".")
        s = (
            (stem[: max_len - len(suffix) - 1] + "." + suffix)
            if dot and len(suffix) < 10
            else s[:max_len]
        )
    return s


def saved_names(upload: MapUpload) -> tuple[str, str]:
    """``(yaml name, image name)`` an upload is saved under (sanitised, never equal)."""
    img_name = sanitize_filename(upload.image_name, default="map.pgm")
    yaml_name = sanitize_filename(upload.yaml_name, default="map.yaml")
    if not yaml_name.lower().endswith(YAML_SUFFIXES):
        yaml_name += ".yaml"
    if yaml_name == img_name:
        yaml_name = "map_" + yaml_name
    return yaml_name, img_name


def write_uploaded_map(folder: Path, upload: MapUpload) -> Path:
    """Write an already validated upload into ``folder`` (YAML's ``image`` rewritten to the
    saved image's name); returns the YAML path."""
    folder.mkdir(parents=True, exist_ok=True)
    yaml_name, img_name = saved_names(upload)
    try:
        doc = check_map_yaml(upload.yaml_bytes, yaml_name)
    except MapLoadError as exc:
        raise UploadError(str(exc)) from None
    doc["image"] = img_name
    write_bytes_atomic(folder / img_name, upload.image_bytes)
    return write_text_atomic(folder / yaml_name, yaml.safe_dump(doc, sort_keys=False))


def export_target(export_dir: Path, filename: str) -> Path:
    """Where an export named ``filename`` goes inside ``export_dir`` (never outside it)."""
    root = Path(export_dir).resolve()
    target = (root / sanitize_filename(filename)).resolve()
    if target.parent != root:
        raise UploadError(f"refusing to write {filename!r} outside {root}")
    return target


def save_export(export_dir: Path, filename: str, data: bytes) -> Path:
    """Atomically write an export into ``export_dir``; returns the path written."""
    target = export_target(export_dir, filename)
    return write_bytes_atomic(target, data)


def unique_target(folder: Path, name: str) -> Path:
    """A free path for ``name`` (sanitised) inside ``folder``: ``name`` itself, else the same
    name with ``_2``, ``_3``, ... before its suffix (never an existing file or folder)."""
    root = Path(folder).resolve()
    safe = sanitize_filename(name)
    stem, dot, suffix = safe.rpartition(".")
    if not dot or not stem or len(suffix) > 8:
        stem, suffix = safe, ""
    n = 1
    while True:
        candidate = safe if n == 1 else f"{stem}_{n}" + (f".{suffix}" if suffix else "")
        target = export_target(root, candidate)
        if not (target.exists() or target.is_symlink()):
            return target
        n += 1
        if n > 10_000:
            raise UploadError(f"no free name for {safe!r} in {root}")


def zip_folder(folder: Path) -> bytes:
    """A folder (e.g. a ROS 2 bag directory) as an in-memory zip whose members sit under the
    folder's name (``run/metadata.yaml``, ...)."""
    root = Path(folder)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for p in sorted(root.rglob("*")):
            if p.is_file() and not p.is_symlink():
                zf.write(p, f"{root.name}/{p.relative_to(root).as_posix()}")
    return buf.getvalue()


def download_of(path: Path, *, max_bytes: int) -> tuple[str, bytes]:
    """``(file name, bytes)`` offering ``path`` as one download: a file as it is, a folder
    zipped (``<name>.zip``). Raises UploadError above ``max_bytes``, OSError on read errors."""
    p = Path(path)
    if p.is_dir():
        size = sum(f.stat().st_size for f in p.rglob("*") if f.is_file())
        if size > max_bytes:
            raise UploadError(f"{p.name}: {size:,} bytes is too large to download")
        return f"{p.name}.zip", zip_folder(p)
    size = p.stat().st_size
    if size > max_bytes:
        raise UploadError(f"{p.name}: {size:,} bytes is too large to download")
    return p.name, p.read_bytes()

"""Session files: one self-contained zip with everything a run needs, so a tuned session
moves between machines, the studio and the command line without broken paths.

Layout of a session zip (all members at the top level, plain names)::

    scenario.yaml      the scenario; its ``map`` names the map YAML below
    <map>.yaml         the map_server YAML (its ``image`` names the image below)
    <map>.pgm|.png     the map image
    params.yaml        the full parameter tree (ROS 1 layout), applied over the scenario's

``hybrid-planner run``, ``hybrid-planner sweep`` (a zip in ``scenarios:``) and the studio's
upload read it with :func:`read_session`: the archive is never extracted to disk, members are
matched by plain name only (absolute names, ``..`` and backslashes are refused), and the
member count, each member's size and the total (as read, not as the header claims) are
capped.

Example::

    from planner.sim.scenario import load_scenario

    sc = load_scenario("maps/scenarios/u_trap.yaml")
    data = session_bytes(sc)
    back = read_session(data, source="u_trap_session.zip")
    assert back.start == sc.start and back.params == sc.params
"""

from __future__ import annotations

import io
import os
import re
import zipfile
from pathlib import Path, PurePosixPath
from typing import Any

import yaml

from planner.config.params import Params, from_yaml, to_yaml
from planner.errors import HybridPlannerError, MapLoadError, ScenarioError
from planner.fileio import load_yaml, read_bytes_limited
from planner.sim.scenario import Scenario, load_target, parse_scenario
from planner.world.maps import LoadedMap, load_map_bytes
from planner.world.maps.saver import encode_map

SCENARIO_MEMBER = "scenario.yaml"
PARAMS_MEMBER = "params.yaml"
#: The largest session zip read, and the most bytes its members may unpack to.
MAX_SESSION_BYTES = 60_000_000
#: Members of a session zip (it needs four).
MAX_SESSION_MEMBERS = 16
#: Pixels of a session's map image (50 Mpx, as the command line's map loader).
MAX_SESSION_PIXELS = 50_000_000
_IMAGE_SUFFIXES = (".pgm", ".png", ".bmp", ".ppm", ".pbm", ".pnm")


class SessionError(ScenarioError):
    """A session zip was refused (not a zip, unsafe or missing members, too large)."""


def is_session_path(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` names a session zip (by its suffix)."""
    return str(path).lower().endswith(".zip")


# ============================================================================ writing


def _map_files(m: LoadedMap, path: Path, *, taken: set[str]) -> tuple[str, bytes, str, bytes]:
    """``(yaml name, yaml bytes, image name, image bytes)`` of one map: its files as they are
    when they can be read, else its grid in map_saver format. Names avoid ``taken``."""
    ypath = Path(m.yaml_path or path)
    image = m.meta.get("image") if isinstance(m.meta, dict) else None
    ipath = m.image_path or (ypath.parent / image if isinstance(image, str) else None)
    yname = _unique(_safe_member(ypath.name, "map.yaml"), taken)
    if not yname.lower().endswith((".yaml", ".yml")):
        yname = _unique(yname + ".yaml", taken)
    taken.add(yname)
    try:
        if m.yaml_path is None or ipath is None:  # not read from files
            raise FileNotFoundError(ypath)
        ybytes = ypath.read_bytes()
        ibytes = Path(ipath).read_bytes()
        doc = load_yaml(ybytes, source=yname, error=SessionError)
        if not isinstance(doc, dict):
            raise SessionError(f"{yname}: the map YAML is not a mapping")
    except OSError:  # a map loaded from memory (an uploaded session): its grid as map_saver
        iname = _unique(Path(yname).stem + ".pgm", taken)
        taken.add(iname)
        ytext, ibytes = encode_map(m.grid, image_name=iname)
        return yname, ytext, iname, ibytes
    iname = _unique(_safe_member(Path(ipath).name, "map.pgm"), taken)
    taken.add(iname)
    doc["image"] = iname  # the image sits next to it in the zip
    return yname, yaml.safe_dump(doc, sort_keys=False).encode(), iname, ibytes


def _unique(name: str, taken: set[str]) -> str:
    """``name``, or ``<n>_name`` when it is taken."""
    out, n = name, 2
    while out in taken:
        out, n = f"{n}_{name}", n + 1
    return out


def _safe_member(name: str, default: str) -> str:
    """A plain member name (letters, digits, ``_.-``) for ``name``."""
    s = re.sub(r"[^A-Za-z0-9_.\-]+", "_", name).strip("._-")
    return s or default


def session_bytes(sc: Scenario, *, params: Params | None = None) -> bytes:
    """A session zip of ``sc`` (with ``params`` instead of its own, if given): the scenario,
    its map YAML and image (and the world's, when the world is another map), and the robot's
    parameter file (ROS 1 layout)."""
    p = params if params is not None else sc.params
    full = sc.with_changes(params=p)
    doc: dict[str, Any] = full.to_dict()
    taken = {SCENARIO_MEMBER, PARAMS_MEMBER}
    files: list[tuple[str, bytes]] = []
    if not full.mapless:
        yname, ybytes, iname, ibytes = _map_files(full.map, full.map_path, taken=taken)
        doc["map"] = yname
        files += [(yname, ybytes), (iname, ibytes)]
    if "world" in doc and full.world_path is not None:
        wname, wbytes, winame, wibytes = _map_files(full.world_map, full.world_path, taken=taken)
        doc["world"] = wname
        files += [(wname, wbytes), (winame, wibytes)]
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        zf.writestr(SCENARIO_MEMBER, yaml.safe_dump(doc, sort_keys=False))
        for name, body in files:
            zf.writestr(name, body)
        zf.writestr(PARAMS_MEMBER, to_yaml(p, layout="ros1"))
    return buf.getvalue()


# ============================================================================ reading


def _plain_name(name: str, source: str) -> str:
    """The member's file name; absolute names, ``..`` and backslashes are refused."""
    if "\\" in name or name.startswith("/") or "\x00" in name:
        raise SessionError(f"{source}: unsafe member name {name!r} in the archive")
    parts = PurePosixPath(name).parts
    if any(p in ("..", "") for p in parts) or (parts and ":" in parts[0]):
        raise SessionError(f"{source}: unsafe member name {name!r} in the archive")
    return parts[-1] if parts else ""


def read_zip_members(
    data: bytes, *, source: str, max_bytes: int, max_members: int = MAX_SESSION_MEMBERS
) -> dict[str, bytes]:
    """The files of a zip held in memory, by plain name (folders, ``__MACOSX/`` and hidden
    files skipped). Each member is read with a cap (a header that lies about its size does
    not help); the total is capped at ``max_bytes``.

    Raises:
        SessionError: not a zip, too many members, an unsafe or repeated name, a member that
            cannot be read (encrypted, corrupt), more than ``max_bytes`` unpacked.
    """
    try:
        zf = zipfile.ZipFile(io.BytesIO(bytes(data)))
    except Exception:  # BadZipFile, ValueError, OSError, NotImplementedError, ...
        raise SessionError(f"{source}: not a valid zip archive") from None
    out: dict[str, bytes] = {}
    total = 0
    with zf:
        infos = zf.infolist()
        if len(infos) > max_members:
            raise SessionError(
                f"{source}: {len(infos)} files in the archive, more than {max_members}"
            )
        for info in infos:
            if info.is_dir() or info.filename.startswith("__MACOSX/"):
                continue
            name = _plain_name(info.filename, source)
            if not name or name.startswith("."):
                continue
            if name in out:
                raise SessionError(f"{source}: {name!r} is in the archive twice")
            left = max_bytes - total
            try:
                with zf.open(info) as fh:
                    body = fh.read(left + 1)
            except Exception as exc:  # bad CRC, encrypted, unknown method, corrupt deflate
                raise SessionError(
                    f"{source}: cannot read {name!r} ({' '.join(str(exc).split())[:80]})"
                ) from None
            total += len(body)
            if total > max_bytes:
                raise SessionError(
                    f"{source}: unpacks to more than {max_bytes:,} bytes (the limit)"
                )
            out[name] = body
    return out


def read_session(
    data: bytes,
    *,
    source: str,
    max_bytes: int = MAX_SESSION_BYTES,
    max_pixels: int = MAX_SESSION_PIXELS,
    base_params: Params | None = None,
) -> Scenario:
    """The scenario of a session zip (map loaded from the zip's bytes, ``params.yaml``
    applied over the scenario's parameters). ``base_params`` are what the scenario's
    overrides apply to (defaults when None).

    Raises:
        SessionError: an unsafe or incomplete archive, or a member that does not load (the
            message names the zip and the member).
    """
    members = read_zip_members(data, source=source, max_bytes=max_bytes)
    if SCENARIO_MEMBER not in members:
        raise SessionError(
            f"{source}: no {SCENARIO_MEMBER} in the archive (a session zip holds "
            f"{SCENARIO_MEMBER}, the map YAML and image, and {PARAMS_MEMBER})"
        )
    where = f"{source}:{SCENARIO_MEMBER}"
    doc = load_yaml(members[SCENARIO_MEMBER], source=where, error=SessionError)
    if not isinstance(doc, dict) or not isinstance(doc.get("map"), str):
        raise SessionError(f"{where}: key 'map': expected the name of the map YAML in the zip")
    loaded: dict[str, LoadedMap] = {}
    for key in ("map", "world"):
        ref = doc.get(key)
        if not isinstance(ref, str) or ref.strip().lower() == "none":
            continue
        yname = PurePosixPath(ref.replace("\\", "/")).name
        if yname not in members:
            raise SessionError(f"{where}: key '{key}': {ref!r} is not in the archive")
        loaded[ref] = _load_member_map(members, yname, source, max_pixels)
    sc = parse_scenario(
        doc, source=where, base_dir=Path("."), base_params=base_params, loaded_maps=loaded
    )
    if PARAMS_MEMBER in members:
        try:
            params = from_yaml(
                members[PARAMS_MEMBER], base=sc.params, source=f"{source}:{PARAMS_MEMBER}"
            )
        except HybridPlannerError as exc:
            raise SessionError(str(exc)) from None
        sc = sc.with_changes(params=params)
    return sc


def _load_member_map(
    members: dict[str, bytes], yname: str, source: str, max_pixels: int
) -> LoadedMap:
    """The map YAML ``yname`` of the zip and the image it names (or the only image)."""
    mdoc = load_yaml(members[yname], source=f"{source}:{yname}", error=SessionError)
    image = mdoc.get("image") if isinstance(mdoc, dict) else None
    iname = PurePosixPath(str(image).replace("\\", "/")).name if image else None
    if iname is None or iname not in members:
        images = [n for n in members if n.lower().endswith(_IMAGE_SUFFIXES)]
        if iname is None and len(images) == 1:
            iname = images[0]
        else:
            raise SessionError(f"{source}:{yname}: the map image {image!r} is not in the archive")
    try:
        return load_map_bytes(
            members[yname],
            members[iname],
            image_name=f"{source}:{iname}",
            yaml_name=f"{source}:{yname}",
            max_pixels=max_pixels,
        )
    except MapLoadError as exc:
        raise SessionError(str(exc)) from None


def load_session(path: str | os.PathLike[str], *, base_params: Params | None = None) -> Scenario:
    """:func:`read_session` of the file ``path``."""
    data = read_bytes_limited(path, limit=MAX_SESSION_BYTES, what="session zip", error=SessionError)
    sc = read_session(data, source=str(path), base_params=base_params)
    return sc.with_changes(path=Path(path).resolve())


def load_any(path: str | os.PathLike[str], *, params: Params | None = None) -> Scenario:
    """A session zip, a scenario YAML or a bare map YAML (automatic start and goal)."""
    if is_session_path(path):
        return load_session(path, base_params=params)
    return load_target(path, params=params)


__all__ = [
    "MAX_SESSION_BYTES",
    "PARAMS_MEMBER",
    "SCENARIO_MEMBER",
    "SessionError",
    "is_session_path",
    "load_any",
    "load_session",
    "read_session",
    "read_zip_members",
    "session_bytes",
]

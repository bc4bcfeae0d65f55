"""Reading a bag for :func:`planner.bag.analysis.analyze_bag`: what a path holds (a ROS 1
``.bag`` file, a ROS 2 bag folder, a ``.mcap`` / ``.db3`` file), message type names in either
spelling, and an open rosbags ``AnyReader`` (:class:`_Bag`) whose messages are deserialised
with the Humble definitions when a ROS 2 bag has none of its own.

Anything that is not a readable bag (a truncated or corrupt file, a folder without
``metadata.yaml``, a FIFO) raises :class:`BagError` with the file and the problem.
``rosbags`` is imported lazily inside :class:`_Bag`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from planner.errors import BagError

_ROS1_MAGIC = b"#ROSBAG V2.0\n"


def normalize_msgtype(name: str) -> str:
    """``pkg/Name`` (ROS 1) or ``pkg/msg/Name`` (ROS 2) -> ``pkg/msg/Name``."""
    parts = [p for p in name.strip().split("/") if p]
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return "/".join(parts)


def _describe(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) < 300 else text[:300] + "..."


def _files_of(p: Path) -> list[Path]:
    if p.is_file():
        return [p]
    try:
        return sorted(x for x in p.iterdir() if x.suffix in (".mcap", ".db3", ".bag"))
    except OSError:
        return []


def _open_problem(p: Path, exc: BaseException) -> str:
    """Why a bag could not be opened, in words: rosbags' own errors say it; a Python error
    from deep inside a reader (``ord() expected a character``, an index or struct error)
    means a truncated or corrupt file."""
    if (type(exc).__module__ or "").startswith("rosbags"):
        return _describe(exc)
    sizes = []
    for f in _files_of(p):
        try:
            sizes.append(f"{f.name}: {f.stat().st_size} bytes")
        except OSError:
            pass
    where = f" ({', '.join(sizes)})" if sizes else ""
    return f"the file is truncated or corrupt{where}"


def _head(p: Path) -> bytes:
    try:
        with p.open("rb") as fh:
            return fh.read(len(_ROS1_MAGIC))
    except OSError as exc:
        raise BagError(f"{p}: cannot read: {_describe(exc)}") from exc


def _check_bag_path(p: Path) -> bool:
    """Raise :class:`BagError` unless ``p`` can be a bag; True for a ROS 1 bag file."""
    if not p.exists():
        raise BagError(f"{p}: no such bag (file or directory)")
    if p.is_dir():
        if not (p / "metadata.yaml").is_file():
            inside = sorted(x.name for x in p.iterdir())[:5]
            hint = f" (it holds {', '.join(inside)})" if inside else " (it is empty)"
            raise BagError(
                f"{p}: not a ROS 2 bag: the directory has no metadata.yaml{hint}; "
                "give the bag directory, a .bag file, or a .mcap / .db3 file"
            )
        return False
    if not p.is_file():  # a FIFO or a device would block or never end
        raise BagError(f"{p}: not a bag: not a regular file or directory")
    suffix = p.suffix.lower()
    if suffix in (".mcap", ".db3"):
        return False
    if _head(p) == _ROS1_MAGIC:
        return True
    if suffix == ".bag":
        raise BagError(f"{p}: not a ROS 1 bag (no '#ROSBAG V2.0' header)")
    raise BagError(
        f"{p}: not a bag: expected a ROS 1 .bag file, a ROS 2 bag directory or a .mcap / .db3 file"
    )


class _Bag:
    """An open AnyReader with a deserializer that falls back to the Humble definitions."""

    def __init__(self, path: Path, read_path: Path) -> None:
        try:
            from rosbags.highlevel import AnyReader
            from rosbags.typesys import Stores, get_typestore
        except ImportError as exc:
            raise BagError(
                f"{path}: reading bags needs the rosbags package (pip install rosbags): {exc}"
            ) from exc
        self.path = path
        self.fallback = get_typestore(Stores.ROS2_HUMBLE)
        try:
            self.reader = AnyReader([read_path], default_typestore=self.fallback)
            self.reader.open()
        except Exception as exc:  # any failure here means a bad bag
            raise BagError(f"{path}: not a valid bag: {_open_problem(path, exc)}") from exc

    def close(self) -> None:
        try:
            self.reader.close()
        except Exception:  # closing a broken reader must not hide its error
            pass

    @property
    def kind(self) -> str:
        if not self.reader.is2:
            return "ROS 1"
        p = self.path
        if p.is_file():
            return "ROS 2 " + ("mcap" if p.suffix.lower() == ".mcap" else "sqlite3")
        names = [x.suffix for x in p.iterdir()]
        if ".mcap" in names:
            return "ROS 2 mcap"
        if ".db3" in names:
            return "ROS 2 sqlite3"
        return "ROS 2"

    def deserialize(self, raw: bytes, msgtype: str) -> Any:
        if self.reader.is2 and msgtype not in self.reader.typestore.types:
            return self.fallback.deserialize_cdr(raw, msgtype)
        return self.reader.deserialize(raw, msgtype)

    def messages(self, connections: list[Any]) -> Any:
        """(connection, time ns, message) for ``connections`` in time order."""
        if not connections:
            return
        conn = None
        try:
            for conn, ns, raw in self.reader.messages(connections=connections):
                yield conn, int(ns), self.deserialize(raw, conn.msgtype)
        except BagError:
            raise
        except Exception as exc:  # a truncated or corrupt file
            where = f" (reading {conn.topic})" if conn is not None else ""
            raise BagError(f"{self.path}: corrupt bag{where}: {_data_problem(exc)}") from exc


def _data_problem(exc: BaseException) -> str:
    """rosbags' own words for its errors; a bare Python error from decoding garbage (an index
    or key error, a bad UTF-8 string) as "truncated or corrupt data" with its kind."""
    if (type(exc).__module__ or "").startswith("rosbags"):
        return _describe(exc)
    return f"truncated or corrupt data ({type(exc).__name__}: {_describe(exc)})"


__all__ = ["normalize_msgtype"]

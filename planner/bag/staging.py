"""Where a recording goes: the output's storage (:func:`storage_for`), whether an existing
output may be replaced, and the hidden staging folders ``.NAME.XXXXXXXX.partial`` a bag is
written in beside its output (their locks, and the removal of stale ones left by killed
recordings, :func:`remove_stale_staging`).

Used by :class:`planner.bag.record.BagRecorder`, whose docs say how a recording is staged and
published; the public names here are also importable from :mod:`planner.bag.record`.
"""

from __future__ import annotations

import os
import re
import shutil
import stat
import time
from pathlib import Path

from planner.errors import BagError

STORAGES = ("mcap", "sqlite3", "ros1")


def storage_for(path: str | os.PathLike[str], storage: str | None = None) -> str:
    """The storage for an output ``path``: ``ros1`` for ``*.bag``, else ``storage`` or
    ``mcap``. Raises :class:`BagError` for a contradiction (``x.bag`` with ``sqlite3``)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if storage is not None and storage not in STORAGES:
        raise BagError(f"{p}: unknown bag storage {storage!r} (choose from {', '.join(STORAGES)})")
    if suffix == ".bag":
        if storage not in (None, "ros1"):
            raise BagError(
                f"{p}: a .bag name means a ROS 1 bag, but storage {storage!r} was asked for; "
                "give a directory name (no .bag) for a ROS 2 bag"
            )
        return "ros1"
    if storage == "ros1":
        raise BagError(f"{p}: a ROS 1 bag needs a name ending in .bag")
    if suffix in (".mcap", ".db3"):
        raise BagError(
            f"{p}: a ROS 2 bag is a directory; give its name without {suffix} "
            f"(storage {suffix[1:] if suffix == '.mcap' else 'sqlite3'} is chosen with storage=)"
        )
    return storage or "mcap"


def _oserror(exc: OSError) -> str:
    """An OSError as one short line (its strerror and file, not errno noise)."""
    if exc.strerror and exc.filename:
        return f"{exc.strerror}: {exc.filename}"
    return exc.strerror or str(exc)


def _check_replaceable(path: Path) -> None:
    """Raise :class:`BagError` unless ``path`` may be replaced by a new bag: a symbolic link
    (the link is replaced, not what it points to), an empty file or folder, a ROS 1 bag file
    or a ROS 2 bag folder (with ``metadata.yaml``). Anything else is not a bag we may delete."""
    try:
        st = os.lstat(path)
        if stat.S_ISLNK(st.st_mode):
            return
        if stat.S_ISREG(st.st_mode):
            if st.st_size == 0:
                return
            with path.open("rb") as fh:
                if fh.read(13) == b"#ROSBAG V2.0\n":
                    return
            what = "a file that is not a ROS 1 bag"
        elif stat.S_ISDIR(st.st_mode):
            if (path / "metadata.yaml").is_file() or not any(path.iterdir()):
                return
            what = "a folder that is not a ROS 2 bag (no metadata.yaml)"
        else:
            what = "not a regular file or folder"
    except OSError as exc:
        raise BagError(f"{path}: cannot check what is there: {_oserror(exc)}") from exc
    raise BagError(f"{path}: exists and is {what}; refusing to replace it with a bag")


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        try:
            path.unlink()
        except FileNotFoundError:
            pass


#: The random part ``tempfile.mkdtemp`` puts in a staging folder's name.
_STAGING_RANDOM = r"[a-z0-9_]{8}"
#: The file in a staging folder its recorder holds an exclusive ``flock`` on.
_LOCK_NAME = ".lock"
#: A staging folder without a lock file is taken for one being created for this long (s).
_UNLOCKED_GRACE = 10.0


def staging_pattern(name: str) -> re.Pattern[str]:
    """The names of the staging folders of recordings of an output called ``name``:
    ``.NAME.XXXXXXXX.partial`` (``XXXXXXXX`` as ``tempfile.mkdtemp`` makes it)."""
    return re.compile(rf"\.{re.escape(name)}\.{_STAGING_RANDOM}\.partial")


def _in_use(folder: Path) -> bool:
    """Whether a staging folder belongs to a live recording (its lock is held), or might
    (unknown: left alone)."""
    try:
        import fcntl
    except ImportError:  # no flock (Windows): only folders a day old count as stale
        try:
            return time.time() - folder.stat().st_mtime < 86400.0
        except OSError:
            return True
    try:
        fd = os.open(folder / _LOCK_NAME, os.O_RDWR)
    except FileNotFoundError:
        # no lock yet: a folder being created this instant, or one killed before its lock
        try:
            return time.time() - folder.stat().st_mtime < _UNLOCKED_GRACE
        except OSError:
            return True
    except OSError:
        return True
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        return True
    finally:
        os.close(fd)  # also releases a lock just taken
    return False


def remove_stale_staging(target: str | os.PathLike[str]) -> list[Path]:
    """Remove the staging folders that killed recordings (SIGKILL, power loss) of
    ``target`` left beside it; returns the ones removed. Only directories (not links) named
    exactly like :func:`staging_pattern` in ``target``'s folder whose recorder is gone are
    touched; anything else, and anything that cannot be removed, is left alone."""
    target = Path(target).absolute()
    pattern = staging_pattern(target.name)
    try:
        entries = list(os.scandir(target.parent))
    except OSError:
        return []
    removed: list[Path] = []
    for entry in entries:
        try:
            if not pattern.fullmatch(entry.name) or not entry.is_dir(follow_symlinks=False):
                continue
        except OSError:
            continue
        folder = Path(entry.path)
        if _in_use(folder):
            continue
        shutil.rmtree(folder, ignore_errors=True)
        if not os.path.lexists(folder):
            removed.append(folder)
    return removed


def _lock_staging(folder: Path) -> int | None:
    """Create and lock ``folder``'s lock file; the descriptor (None without flock)."""
    try:
        import fcntl
    except ImportError:
        return None
    fd = os.open(folder / _LOCK_NAME, os.O_RDWR | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BaseException:
        os.close(fd)
        raise
    return fd


def _fsync_tree(path: Path) -> None:
    files = [path] if path.is_file() else [p for p in path.rglob("*") if p.is_file()]
    for f in files:
        fd = os.open(f, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


__all__ = [
    "STORAGES",
    "remove_stale_staging",
    "staging_pattern",
    "storage_for",
]

"""Atomic file writes: a temp file in the target's folder, fsync, then ``os.replace``.

A reader sees either the old file or the complete new one, never a half-written file, and a
failed write leaves no temp file behind.
"""

from __future__ import annotations

import errno
import os
import stat
import tempfile
from pathlib import Path


def write_bytes_atomic(target: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``target`` atomically; returns the resolved path.

    A target that exists and is not a regular file (``/dev/null``, ``/dev/stdout``, a FIFO)
    is written to in place: replacing it would put a regular file where the device was. A
    folder is refused. Every ``OSError`` names ``target`` (``exc.filename``), never the
    temp file.
    """
    name = os.fspath(target)
    path = Path(target).resolve()
    try:
        st = os.stat(path)
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise _named(exc, name) from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise IsADirectoryError(errno.EISDIR, "is a folder, not a file", name)
    if st is not None and not stat.S_ISREG(st.st_mode):
        try:
            with open(path, "wb") as fh:
                fh.write(data)
        except OSError as exc:
            raise _named(exc, name) from None
        return path
    tmp: str | None = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException as exc:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
        if isinstance(exc, OSError):
            raise _named(exc, name) from None
        raise
    return path


def _named(exc: OSError, target: str) -> OSError:
    """``exc`` as the same OSError type naming ``target`` (not a temp file or a parent)."""
    code = exc.errno
    if isinstance(exc, FileExistsError | NotADirectoryError) and code in (
        errno.EEXIST,
        errno.ENOTDIR,
    ):
        # mkdir of a parent that is a file: say so rather than "File exists"
        return NotADirectoryError(errno.ENOTDIR, "a parent folder is a file", target)
    if code == errno.ENOENT:  # a pseudo file system such as /proc: no new files there
        return PermissionError(errno.EACCES, "cannot create a file there", target)
    text = exc.strerror or str(exc)
    return type(exc)(code, text, target) if code is not None else OSError(text, target)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(target: str | os.PathLike[str], text: str) -> Path:
    """Write UTF-8 ``text`` to ``target`` atomically; returns the resolved path."""
    return write_bytes_atomic(target, text.encode("utf-8"))


def check_writable(target: str | os.PathLike[str], *, folder: bool = False) -> None:
    """Raise the ``OSError`` a later write of ``target`` would raise, without writing: a
    folder where a file is expected (or a file where a folder is, with ``folder``), a parent
    that is a file, a read-only place. Commands call it before long work."""
    name = os.fspath(target)
    path = Path(target).resolve()
    if path.exists():
        is_dir = path.is_dir()
        if folder and not is_dir:
            raise NotADirectoryError(errno.ENOTDIR, "is a file, not a folder", name)
        if not folder and is_dir:
            raise IsADirectoryError(errno.EISDIR, "is a folder, not a file", name)
        if not folder and not path.is_file():
            return  # a device or FIFO: written in place
        where = path if folder else path.parent
    else:
        where = path.parent
        while not where.exists():
            where = where.parent
        if not where.is_dir():
            raise NotADirectoryError(errno.ENOTDIR, "a parent folder is a file", name)
    if not os.access(where, os.W_OK | os.X_OK):
        raise PermissionError(errno.EACCES, "permission denied", name)
    # root passes os.access everywhere; a read-only mount or /proc still refuses a file
    try:
        fd, probe = tempfile.mkstemp(prefix=".write-check.", suffix=".tmp", dir=where)
    except OSError as exc:
        raise _named(exc, name) from None
    os.close(fd)
    os.unlink(probe)


def load_yaml(text: str | bytes, *, source: str, error: type[Exception]) -> object:
    """``yaml.safe_load`` that raises ``error("<source>: not valid YAML at line N")`` instead
    of a yaml traceback."""
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise error(f"{source}: not valid YAML{where}") from None
    except (RecursionError, ValueError) as exc:
        raise error(f"{source}: cannot parse YAML ({exc})") from None

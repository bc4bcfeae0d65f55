"""Atomic file writes: a temp file in the target's folder, fsync, then ``os.replace``.

A reader sees either the old file or the complete new one, never a half-written file, and a
failed write leaves no temp file behind.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_bytes_atomic(target: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``target`` atomically; returns the resolved path."""
    path = Path(target).resolve()
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual mode
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_text_atomic(target: str | os.PathLike[str], text: str) -> Path:
    """Write UTF-8 ``text`` to ``target`` atomically; returns the resolved path."""
    return write_bytes_atomic(target, text.encode("utf-8"))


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

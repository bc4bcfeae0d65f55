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
from typing import Any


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


def load_yaml(
    text: str | bytes,
    *,
    source: str,
    error: type[Exception],
    max_depth: int | None = None,
    max_expanded: int | None = None,
) -> object:
    """The one YAML loader: ``yaml.safe_load`` with bounds, raising ``error("<source>: ...")``
    with a one-line message instead of a yaml traceback.

    Refused: invalid YAML (``not valid YAML at line N``), nesting deeper than ``max_depth``,
    aliases expanding beyond ``max_expanded`` (alias bombs) or into themselves, duplicate
    mapping keys (named with their line), more than one document, integers too long to convert.
    Defaults: :data:`MAX_YAML_DEPTH`, :data:`MAX_YAML_EXPANDED`.
    """
    import yaml

    max_depth = MAX_YAML_DEPTH if max_depth is None else max_depth
    max_expanded = MAX_YAML_EXPANDED if max_expanded is None else max_expanded
    try:
        loader = _bounded_loader(text, max_depth)
    except yaml.YAMLError as exc:  # a reader error: bad bytes
        raise error(f"{source}: not valid YAML ({_clip(str(exc))})") from None
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _expanded_weight(node, max_expanded)
        return loader.construct_document(node)
    except _YamlRefused as exc:
        raise error(f"{source}: {exc}") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark
        where = f" at line {mark.line + 1}" if mark is not None else ""
        problem = f": {_clip(exc.problem)}" if exc.problem else ""
        raise error(f"{source}: not valid YAML{where}{problem}") from None
    except yaml.YAMLError as exc:
        raise error(f"{source}: not valid YAML ({_clip(str(exc))})") from None
    except RecursionError:
        raise error(f"{source}: YAML nested too deeply") from None
    except (ValueError, OverflowError, TypeError) as exc:  # int digits limit, bad timestamps
        raise error(f"{source}: cannot read a YAML value ({_clip(str(exc))})") from None
    finally:
        loader.dispose()


# --------------------------------------------------------------------------------------------
# reading: bounded files, bounded YAML, bounded reprs (helpers of load_yaml above)

#: Default cap of :func:`read_bytes_limited`.
MAX_READ_BYTES = 1 << 20
#: YAML nesting deeper than this is refused (the parser would recurse without bound).
MAX_YAML_DEPTH = 64
#: YAML whose nodes, aliases expanded, weigh more than this (one per node plus one per
#: character of each scalar) is refused: a 330-byte "billion laughs" expands to 10^9 nodes.
MAX_YAML_EXPANDED = 2_000_000


class _YamlRefused(Exception):
    """Raised inside the bounded loader; :func:`load_yaml` turns it into the caller's error."""


def short_repr(value: object, limit: int = 60) -> str:
    """``repr(value)`` for messages, bounded in size and in work whatever ``value`` is (a
    shared or recursive structure from YAML aliases, a 10^6-character string, a huge int)."""
    import reprlib

    r = reprlib.Repr()
    r.maxlevel = 3
    r.maxlist = r.maxtuple = r.maxdict = r.maxset = r.maxfrozenset = r.maxdeque = 6
    r.maxarray = 6
    r.maxstring = max(limit, 12)
    r.maxlong = 40
    r.maxother = max(limit, 12)
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 128:
        text = f"an integer of about {int(value.bit_length() * 0.30103) + 1} digits"
    else:
        try:
            text = r.repr(value)
        except Exception:  # a repr that fails (too many digits, broken __repr__)
            text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _clip(text: str, limit: int = 100) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def read_bytes_limited(
    path: str | os.PathLike[str],
    *,
    limit: int = MAX_READ_BYTES,
    what: str = "file",
    error: type[Exception] = OSError,
) -> bytes:
    """The bytes of the regular file ``path`` (symlinks followed), at most ``limit`` of them.

    The size is checked by reading (``limit + 1`` bytes), not from ``stat``, and devices,
    FIFOs and sockets are refused before opening (``/dev/zero`` never ends, a FIFO blocks).

    Raises:
        error: ``"<path>: <what> not found"``, ``"... is a directory ..."``, ``"... is not a
            regular file ..."``, ``"... is larger than N bytes"`` or ``"cannot read ..."``.
    """
    src = _clip(str(path), 200)
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{src}: {what} not found") from None
    except (OSError, ValueError) as exc:  # ENAMETOOLONG, ELOOP, a NUL in the name
        raise error(
            f"{src}: cannot read {what}: {_clip(str(getattr(exc, 'strerror', None) or exc))}"
        ) from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{src}: is a directory, not a {what}")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{src}: is not a regular file (a device, FIFO or socket), not a {what}")
    if st.st_size > limit:  # a shortcut; the read below is the check (/proc says 0 bytes)
        raise error(f"{src}: {what} is larger than {limit:,} bytes")
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise error(f"{src}: cannot read {what}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise error(f"{src}: {what} is larger than {limit:,} bytes")
    return data


def _bounded_loader(text: str | bytes, max_depth: int) -> Any:
    """A ``yaml.SafeLoader`` that refuses duplicate keys and nesting beyond ``max_depth``."""
    import yaml
    from yaml.constructor import SafeConstructor

    class Loader(yaml.SafeLoader):
        _depth = 0

        def compose_node(self, parent: Any, index: Any) -> Any:
            self._depth += 1
            try:
                if self._depth > max_depth:
                    mark = self.peek_event().start_mark
                    raise _YamlRefused(
                        f"YAML nested deeper than {max_depth} levels at line {mark.line + 1}"
                    )
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1

        def construct_mapping(self, node: Any, deep: bool = False) -> Any:
            if isinstance(node, yaml.MappingNode):
                seen: dict[Any, int] = {}
                for key_node, _ in node.value:
                    if key_node.tag == "tag:yaml.org,2002:merge":
                        continue
                    key = self.construct_object(key_node, deep=True)
                    try:
                        first = seen.get(key)
                    except TypeError:  # unhashable: the constructor reports it
                        continue
                    line = key_node.start_mark.line + 1
                    if first is not None:
                        raise _YamlRefused(
                            f"duplicate key {short_repr(key)} at line {line} (first at line "
                            f"{first}); ROS's map_server would silently keep the last value, "
                            "so remove one of them"
                        )
                    seen[key] = line
            return SafeConstructor.construct_mapping(self, node, deep=deep)

    return Loader(text)


def _expanded_weight(root: Any, budget: int) -> None:
    """Raise _YamlRefused if the node graph, aliases expanded, weighs more than ``budget``
    (memoised per node, so a bomb is measured without being expanded; a recursive alias is
    refused)."""
    import yaml

    weights: dict[int, int] = {}
    active: set[int] = set()

    def weigh(node: Any) -> int:
        nid = id(node)
        if nid in weights:
            return weights[nid]
        if nid in active:
            line = node.start_mark.line + 1
            raise _YamlRefused(f"recursive YAML alias at line {line} (a value contains itself)")
        active.add(nid)
        if isinstance(node, yaml.ScalarNode):
            w = 1 + len(node.value)
        elif isinstance(node, yaml.SequenceNode):
            w = 1 + sum(weigh(n) for n in node.value)
        else:
            w = 1 + sum(weigh(k) + weigh(v) for k, v in node.value)
        active.discard(nid)
        if w > budget:
            raise _YamlRefused(
                f"YAML expands to more than {budget:,} nodes and characters (aliases such as "
                "a 'billion laughs' bomb); write the values out"
            )
        weights[nid] = w
        return w

    weigh(root)

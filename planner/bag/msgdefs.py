"""The ROS 1 message definitions ``rosbag record`` writes: genmsg's full text and md5sum.

``rosbag record`` stores each connection's definition as genmsg's "full text": the type's
``.msg`` file verbatim (comments included), then every type it depends on, each after a line
of 80 ``=`` and ``MSG: pkg/Name``. Debian's ``rosbag check`` compares a bag's definitions with
the installed messages and lists a (no-op) migration for each one whose text differs, so a
condensed definition (what ``rosbags`` generates from its typestore) shows up as six
migrations although the md5sums agree.

:func:`ros1_definition` reads the full text and md5sum of the installed ROS 1 message
(the ``_full_text`` and ``_md5sum`` literals of genpy's generated module, read with :mod:`ast`
from Debian's ``/usr/lib/python3/dist-packages``; nothing is imported or executed, so this works
from any interpreter). Without ROS installed it returns None and the writer falls back to the
typestore's condensed text (same md5sum; ``rosbag check`` would then list no-op migrations).

Example::

    found = ros1_definition("nav_msgs/msg/Odometry")   # (text, md5) or None without ROS
    found is None or found[0].startswith("# This represents an estimate")
"""

from __future__ import annotations

import ast
import functools
import os
from pathlib import Path

#: Where Debian installs genpy's message modules (python3-nav-msgs, ...).
SYSTEM_DIST_PACKAGES = Path("/usr/lib/python3/dist-packages")


def _from_source(pkg: str, name: str, root: Path) -> tuple[str, str] | None:
    path = root / pkg / "msg" / f"_{name}.py"
    try:
        tree = ast.parse(path.read_text(encoding="utf-8"))
    except (OSError, SyntaxError, ValueError):
        return None
    found: dict[str, str] = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef) and node.name == name:
            for stmt in node.body:
                if (
                    isinstance(stmt, ast.Assign)
                    and len(stmt.targets) == 1
                    and isinstance(stmt.targets[0], ast.Name)
                    and stmt.targets[0].id in ("_full_text", "_md5sum")
                    and isinstance(stmt.value, ast.Constant)
                    and isinstance(stmt.value.value, str)
                ):
                    found[stmt.targets[0].id] = stmt.value.value
    if "_full_text" in found and "_md5sum" in found:
        return found["_full_text"], found["_md5sum"]
    return None


@functools.lru_cache(maxsize=64)
def ros1_definition(msgtype: str) -> tuple[str, str] | None:
    """(genmsg full text, md5sum) of ``pkg/msg/Name`` (or ``pkg/Name``) as installed, or None
    when no ROS 1 message package provides it."""
    parts = msgtype.split("/")
    if len(parts) not in (2, 3):
        raise ValueError(f"not a message type: {msgtype!r}")
    pkg, name = parts[0], parts[-1]
    root = Path(os.environ.get("HYBRID_PLANNER_ROS1_MSGS", SYSTEM_DIST_PACKAGES))
    return _from_source(pkg, name, root)

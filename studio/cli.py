"""The ``hybrid-planner studio`` subcommand (registered through an entry point, so the
headless ``planner`` package never imports the studio).

``studio --ros`` serves the ROS mode (:mod:`studio.ros_app`) on the graph at
``ROS_MASTER_URI``. It needs rospy: when the current interpreter cannot import it, the same
command is re-executed with the ROS interpreter (``$HYBRID_PLANNER_ROS_PYTHON``, else the
repository's ``.venv-ros/bin/python`` made by ``bash scripts/setup_ros.sh``).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

#: Set in the environment of the re-executed command (so it never re-executes again).
REEXEC_ENV = "HYBRID_PLANNER_STUDIO_ROS_REEXEC"


def register(sub: Any) -> None:
    """Add the ``studio`` subparser to ``hybrid-planner``'s subcommands."""
    s = sub.add_parser("studio", help="serve the web studio (viser)")
    s.add_argument("target", nargs="?", help="map YAML or scenario YAML (default: the house)")
    s.add_argument(
        "--host",
        default="127.0.0.1",
        help="address to bind (default 127.0.0.1; 0.0.0.0 exposes it on the network)",
    )
    s.add_argument("--port", type=int, default=8080)
    s.add_argument("--export-dir", help="also save exports into this folder")
    s.add_argument(
        "--ros",
        action="store_true",
        help="connect to the running ROS 1 master (ROS_MASTER_URI) instead of simulating: "
        "show what the nodes publish, send goals, tune their parameters live",
    )
    s.set_defaults(func=run)


def _rospy_importable() -> bool:
    try:
        import rospy  # noqa: F401
    except ImportError:
        return False
    return True


def ros_command(args: argparse.Namespace, python: str | Path) -> list[str]:
    """The ``studio --ros`` command line for the ROS interpreter ``python``."""
    cmd = [str(python), "-m", "planner.cli.main", "studio", "--ros", "--host", str(args.host)]
    cmd += ["--port", str(int(args.port))]
    if args.export_dir:
        cmd += ["--export-dir", str(Path(args.export_dir).expanduser().resolve())]
    return cmd


def _reexec_ros(args: argparse.Namespace) -> int:
    from planner.ros1.launch import REPO_ROOT, ros_python

    if os.environ.get(REEXEC_ENV):
        print(
            f"error: studio --ros: {sys.executable} cannot import rospy; run bash "
            "scripts/setup_ros.sh",
            file=sys.stderr,
        )
        return 2
    py = ros_python()
    if py is None or not os.access(py, os.X_OK):
        where = os.environ.get("HYBRID_PLANNER_ROS_PYTHON") or str(
            REPO_ROOT / ".venv-ros" / "bin" / "python"
        )
        print(
            f"error: studio --ros needs rospy, which {sys.executable} cannot import, and the "
            f"ROS interpreter {where} is missing: run bash scripts/setup_ros.sh",
            file=sys.stderr,
        )
        return 2
    cmd = ros_command(args, py)
    env = dict(os.environ)
    env[REEXEC_ENV] = "1"
    env.pop("PYTHONHOME", None)
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        os.execve(str(py), cmd, env)
    except OSError as exc:
        print(f"error: cannot run {py}: {exc} (run bash scripts/setup_ros.sh)", file=sys.stderr)
        return 2
    return 2  # not reached


def run(args: argparse.Namespace) -> int:
    export_dir = Path(args.export_dir) if args.export_dir else None
    if getattr(args, "ros", False):
        if args.target:
            print(
                "error: studio --ros takes no map or scenario: the map comes from the ROS "
                "graph (/map); start the stack with `hybrid-planner ros launch SCENARIO`",
                file=sys.stderr,
            )
            return 2
        if not _rospy_importable():
            return _reexec_ros(args)
        from studio.ros_app import serve_ros

        return int(serve_ros(host=args.host, port=args.port, export_dir=export_dir))
    from studio.app import serve

    return int(serve(args.target, host=args.host, port=args.port, export_dir=export_dir))

"""``hybrid-planner bag analyze BAG`` (the seed's metrics and a trajectory PNG from a ROS 1 or
ROS 2 bag) and the ``--bag`` options that make ``run`` record its first run to a rosbag.

The analysis is :mod:`planner.bag.analysis`, the image :mod:`planner.bag.plot`, the recorder
:mod:`planner.bag.record`; errors are reported by :func:`planner.cli.common.run_command`.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import Any

from planner.errors import BagError


def add_record_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--bag OUT``, ``--bag-storage``, ``--bag-overwrite`` and ``--bag-costmap`` to a
    command (``run``);
    pass :func:`record_options` of the parsed args to :func:`planner.bag.record.record_run`."""
    parser.add_argument(
        "--bag",
        metavar="OUT",
        help="record the run to a rosbag: OUT.bag for ROS 1, otherwise a ROS 2 bag directory",
    )
    parser.add_argument(
        "--bag-storage",
        choices=("mcap", "sqlite3"),
        default=None,
        help="ROS 2 bag storage (default mcap)",
    )
    parser.add_argument(
        "--bag-overwrite", action="store_true", help="replace an existing bag at OUT"
    )
    parser.add_argument(
        "--bag-costmap",
        action="store_true",
        help="also record /global_costmap (nav_msgs/OccupancyGrid, latched, on each change)",
    )


def record_options(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments for :func:`planner.bag.record.record_run` from
    :func:`add_record_arguments`' options."""
    return {
        "storage": getattr(args, "bag_storage", None),
        "overwrite": bool(getattr(args, "bag_overwrite", False)),
        "overwrite_hint": "add --bag-overwrite",
        "global_costmap": bool(getattr(args, "bag_costmap", False)),
    }


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``bag`` (with ``bag analyze``) on the ``hybrid-planner`` subparsers."""
    b: argparse.ArgumentParser = subparsers.add_parser(
        "bag", help="rosbag tools (analyze a recorded or real-robot bag)"
    )
    bsub = b.add_subparsers(dest="bag_command", required=True)
    a = bsub.add_parser(
        "analyze",
        aliases=["analyse"],
        help="path points, driven distance, time to goal, min obstacle distance, replans "
        "and a trajectory PNG from a ROS 1 or ROS 2 bag",
    )
    a.add_argument("bag", help="ROS 1 .bag file, ROS 2 bag directory (or its .mcap / .db3 file)")
    a.add_argument("--json", metavar="OUT", help="write the metrics as JSON")
    a.add_argument(
        "--png",
        metavar="OUT",
        help="trajectory image (default: BAG's stem + _trajectory.png beside a .bag file, "
        "in the current folder for a bag directory)",
    )
    a.add_argument("--no-png", action="store_true", help="do not draw the trajectory image")
    for name, default in (
        ("odom", "/odom"),
        ("path", "/global_path"),
        ("scan", "/scan"),
        ("goal", "/goal"),
    ):
        a.add_argument(
            f"--{name}-topic", default=default, metavar="TOPIC", help=f"default {default}"
        )
    a.add_argument(
        "--goal-tolerance",
        type=float,
        default=None,
        metavar="M",
        help="time to goal counts only within this distance of the goal (default 0.1 m, "
        "the stack's xy_goal_tolerance)",
    )
    a.add_argument(
        "--robot-radius",
        type=float,
        default=None,
        metavar="M",
        help="min clearance is from the robot's surface: nearest scan point minus this "
        "(default 0.105 m, the stack's robot_radius)",
    )
    a.set_defaults(func=cmd_bag_analyze)
    return b


def default_png_path(bag: str | os.PathLike[str]) -> Path:
    """``BAG``'s stem + ``_trajectory.png``: beside a bag file, in the cwd for a directory."""
    p = Path(bag)
    if p.is_dir():
        name = p.resolve().name or "bag"
        return Path.cwd() / f"{name}_trajectory.png"
    return p.with_name(f"{p.stem}_trajectory.png")


def cmd_bag_analyze(args: argparse.Namespace) -> int:
    """``hybrid-planner bag analyze``: print the metrics, write the PNG and ``--json``.
    Raises :class:`BagError` (one ``error:`` line, exit status 2 through ``run_command``)."""
    from planner.bag.analysis import (
        DEFAULT_GOAL_TOLERANCE,
        DEFAULT_ROBOT_RADIUS,
        analyze_bag,
    )
    from planner.bag.plot import render_trajectory_png
    from planner.bag.report import format_report
    from planner.fileio import write_text_atomic

    tol = getattr(args, "goal_tolerance", None)
    radius = getattr(args, "robot_radius", None)
    analysis = analyze_bag(
        args.bag,
        odom_topic=args.odom_topic,
        path_topic=args.path_topic,
        scan_topic=args.scan_topic,
        goal_topic=args.goal_topic,
        goal_tolerance=DEFAULT_GOAL_TOLERANCE if tol is None else tol,
        robot_radius=DEFAULT_ROBOT_RADIUS if radius is None else radius,
    )
    png: Path | None = None
    if not args.no_png:
        png = Path(args.png) if args.png else default_png_path(args.bag)
        try:
            render_trajectory_png(analysis, png)
        except OSError as exc:
            raise BagError(f"{png}: cannot write the trajectory image: {exc}") from exc
    print(format_report(analysis, png=png))
    if args.json:
        data = analysis.to_dict()
        data["trajectory_png"] = str(png) if png is not None else None
        try:
            write_text_atomic(args.json, json.dumps(data, indent=2, allow_nan=False) + "\n")
        except OSError as exc:
            raise BagError(f"{args.json}: cannot write the JSON: {exc}") from exc
        print(f"{'json':<22} {args.json}")
    return 0

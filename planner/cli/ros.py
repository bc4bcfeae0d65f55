"""``hybrid-planner ros launch [SCENARIO]``: start the ROS 1 stack on a scenario (roscore if
none runs, then roslaunch of the simulated robot, astar_global and apf_local); the launching
itself is :func:`planner.ros1.launch.run_launch`.

Also runs as ``python -m planner.cli.ros launch ...`` (the same options), e.g. from an
interpreter without the console script::

    python -m planner.cli.ros launch wall_goal --free-port --no-sim
    python -m planner.cli.ros launch house --rviz     # with RViz (rviz/nav.rviz)
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

from planner.cli.common import run_command


def add_cli(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``ros`` (with ``ros launch``) on the ``hybrid-planner`` subparsers."""
    r: argparse.ArgumentParser = subparsers.add_parser(
        "ros", help="run the stack on ROS 1 (roscore, roslaunch)"
    )
    rsub = r.add_subparsers(dest="ros_command", required=True)
    la = rsub.add_parser(
        "launch",
        help="start a roscore if none runs, then the simulated robot, astar_global and "
        "apf_local on a scenario",
    )
    la.add_argument(
        "scenario",
        nargs="?",
        help="scenario YAML or bundled scenario name (default: house)",
    )
    la.add_argument(
        "--params",
        metavar="FILE",
        help="parameter YAML exported by the studio (ROS 1 or ROS 2 layout; default: the "
        "scenario's parameters)",
    )
    la.add_argument(
        "--set",
        action="append",
        metavar="SECTION.KEY=VALUE",
        help="override a parameter, e.g. --set apf_local.max_speed=0.2 (repeatable)",
    )
    port = la.add_mutually_exclusive_group()
    port.add_argument(
        "--port",
        type=int,
        default=None,
        help="start a roscore on this port (default: use the master at ROS_MASTER_URI, or "
        "start one on its port)",
    )
    port.add_argument(
        "--free-port", action="store_true", help="start a private roscore on a free port"
    )
    la.add_argument(
        "--no-goal", action="store_true", help="do not send the scenario's goal at start"
    )
    la.add_argument(
        "--no-sim",
        action="store_true",
        help="only the planners (a real robot provides /map, /scan, /odom and TF)",
    )
    la.add_argument(
        "--real-time-factor",
        type=float,
        default=1.0,
        metavar="X",
        help="simulated seconds per wall second (default 1)",
    )
    la.add_argument("--record", metavar="BAG", help="also run `rosbag record` into this file")
    la.add_argument(
        "--duration", type=float, metavar="S", help="stop everything after S wall seconds"
    )
    la.add_argument(
        "--python", metavar="EXE", help="interpreter for the nodes (default: .venv-ros)"
    )
    la.add_argument(
        "--rviz",
        action="store_true",
        help="also start RViz (Debian's rviz, `scripts/setup_ros.sh --rviz`) with the "
        "package's rviz/nav.rviz on $DISPLAY",
    )
    la.set_defaults(func=cmd_ros_launch)
    return r


def cmd_ros_launch(args: argparse.Namespace) -> int:
    """``hybrid-planner ros launch``: roslaunch's exit status (0 after a requested stop)."""
    from planner.ros1.launch import run_launch

    return run_launch(
        args.scenario,
        params=args.params,
        sets=args.set,
        port=0 if args.free_port else args.port,
        publish_goal=not args.no_goal,
        sim=not args.no_sim,
        real_time_factor=args.real_time_factor,
        record=args.record,
        duration=args.duration,
        python=args.python,
        rviz=args.rviz,
    )


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m planner.cli.ros launch ...`` (the same as ``hybrid-planner ros launch``)."""
    ap = argparse.ArgumentParser(prog="hybrid-planner")
    sub = ap.add_subparsers(dest="command", required=True)
    add_cli(sub)
    args = ap.parse_args(["ros", *(sys.argv[1:] if argv is None else argv)])
    return run_command(args)


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""ROS 1 node: the A* global planner (launch name astar_global).

The code is planner.ros_nodes.main_global_planner.

Run by roslaunch with launch-prefix set to the ROS interpreter (.venv-ros/bin/python, see
scripts/setup_ros.sh). Started by another interpreter that cannot import the project (plain
rosrun with /usr/bin/python3), it re-executes itself with $HYBRID_PLANNER_ROS_PYTHON or the
repository's .venv-ros/bin/python.
"""

import os
import sys
from pathlib import Path

try:
    from planner.ros_nodes import main_global_planner
except ImportError:
    here = Path(__file__).resolve()
    python = os.environ.get("HYBRID_PLANNER_ROS_PYTHON") or str(
        here.parents[3] / ".venv-ros" / "bin" / "python"
    )
    if os.environ.get("_HYBRID_PLANNER_REEXEC") or not os.access(python, os.X_OK):
        raise
    os.environ["_HYBRID_PLANNER_REEXEC"] = "1"
    os.execv(python, [python, str(here), *sys.argv[1:]])

if __name__ == "__main__":
    sys.exit(main_global_planner())

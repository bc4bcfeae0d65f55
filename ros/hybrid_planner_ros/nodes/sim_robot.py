#!/usr/bin/env python3
"""ROS 1 node: the simulated robot of a scenario (launch name sim_robot).

The code is planner.ros1.nodes.main_sim_robot.

Started by any interpreter: _reexec switches to the ROS interpreter when needed.
"""

import sys

from _reexec import ensure_project_interpreter

ensure_project_interpreter(__file__)

from planner.ros1.nodes import main_sim_robot  # noqa: E402 - after the interpreter check

if __name__ == "__main__":
    sys.exit(main_sim_robot())

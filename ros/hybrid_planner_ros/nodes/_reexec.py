"""Shared start-up of the node scripts: make sure the interpreter can import the project.

roslaunch starts the scripts with ``launch-prefix`` set to the ROS interpreter
(``.venv-ros/bin/python``, see ``scripts/setup_ros.sh``). Started by another interpreter that
cannot import ``planner`` (plain ``rosrun`` with ``/usr/bin/python3``), a script re-executes
itself with ``$HYBRID_PLANNER_ROS_PYTHON`` or the repository's ``.venv-ros/bin/python``.
"""

import importlib.util
import os
import sys
from pathlib import Path


def ensure_project_interpreter(script: str) -> None:
    """Re-execute ``script`` with the ROS interpreter unless ``planner`` imports here."""
    if importlib.util.find_spec("planner") is not None:
        return
    here = Path(script).resolve()
    python = os.environ.get("HYBRID_PLANNER_ROS_PYTHON") or str(
        here.parents[3] / ".venv-ros" / "bin" / "python"
    )
    if os.environ.get("_HYBRID_PLANNER_REEXEC") or not os.access(python, os.X_OK):
        raise ImportError(
            f"{here.name}: cannot import the planner package and no ROS interpreter at "
            f"{python} (run bash scripts/setup_ros.sh)"
        )
    os.environ["_HYBRID_PLANNER_REEXEC"] = "1"
    os.execv(python, [python, str(here), *sys.argv[1:]])

"""The three ROS 1 nodes of the hybrid stack: thin rospy adapters over the navigation core.

Nothing here plans, steers or simulates: the nodes convert messages
(:mod:`planner.ros1.conversions`), read parameters (:mod:`planner.ros1.params`) and run
:mod:`planner.navigation` (the same core as the simulator). rospy and the message packages are
imported only inside the node classes, so this package imports without ROS.

Nodes (launch names as in the exported YAML; the scripts live in
``ros/hybrid_planner_ros/nodes/``):

* ``astar_global`` (:class:`GlobalPlannerNode`, :mod:`.global_planner`);
* ``apf_local`` (:class:`LocalPlannerNode`, :mod:`.local_planner`);
* ``sim_robot`` (:class:`SimRobotNode`, :mod:`.sim_robot`).

Parameters: each node reads the whole parameter tree from the exported ROS 1 YAML layout
(``{astar_global: ..., inflation_layer: ..., apf_local: ...}`` and the simulated robot's
``simulation`` block, loaded at the launch root): its own section from its private namespace
(``~weight``, ``~att_gain``, ...) and the others by relative name
(``inflation_layer/inflation_radius``, ``apf_local/robot_radius``). Keys that are not in the
tree are ignored (extras such as ``~scenario``). Live changes go through dynamic_reconfigure
servers generated from the tree (:mod:`planner.ros1.reconfigure`): ``astar_global`` serves
``/astar_global``, ``/inflation_layer`` and ``/obstacle_layer``, ``apf_local``
``/apf_local``, ``sim_robot`` ``/simulation``; each node follows the servers it does not
host. A refused value (out of range, wrong type, against a cross-field rule) is logged with
the tree's message and the previous value stays. So ``dynparam set /apf_local max_speed
0.1`` takes effect at once.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from planner.ros1.conversions import (
    COST_TRANSLATION,
    compose,
    costmap_to_occupancy,
    fill_grid_msg,
    fill_pose,
    grid_from_msg,
    path_from_msg,
    path_yaws,
    pose_from_msg,
    pose_from_transform,
    quaternion_to_yaw,
    scan_from_msg,
    yaw_to_quaternion,
)
from planner.ros1.nodes.global_planner import GlobalPlannerNode
from planner.ros1.nodes.local_planner import LocalPlannerNode
from planner.ros1.nodes.sim_robot import SimRobotNode
from planner.ros1.params import (
    NODE_KEYS,
    ParamUpdate,
    ParamWatcher,
    apply_overrides,
    overrides_from_namespaces,
    read_namespaces,
)


def _run(default_name: str, build: Any, argv: Sequence[str] | None) -> int:
    import sys

    import rospy

    rospy.myargv(list(sys.argv if argv is None else argv))
    rospy.init_node(default_name)
    try:
        node = build()
    except (ValueError, OSError) as exc:
        rospy.logfatal("%s: %s", default_name, exc)
        return 1
    if hasattr(node, "spin"):
        node.spin()
    else:
        rospy.spin()
    return 0


def main_global_planner(argv: Sequence[str] | None = None) -> int:
    return _run("astar_global_planner", GlobalPlannerNode, argv)


def main_local_planner(argv: Sequence[str] | None = None) -> int:
    return _run("apf_local_planner", LocalPlannerNode, argv)


def main_sim_robot(argv: Sequence[str] | None = None) -> int:
    return _run("sim_robot", SimRobotNode, argv)


__all__ = [
    "COST_TRANSLATION",
    "NODE_KEYS",
    "GlobalPlannerNode",
    "LocalPlannerNode",
    "ParamUpdate",
    "ParamWatcher",
    "SimRobotNode",
    "apply_overrides",
    "compose",
    "costmap_to_occupancy",
    "fill_grid_msg",
    "fill_pose",
    "grid_from_msg",
    "main_global_planner",
    "main_local_planner",
    "main_sim_robot",
    "overrides_from_namespaces",
    "path_from_msg",
    "path_yaws",
    "pose_from_msg",
    "pose_from_transform",
    "quaternion_to_yaw",
    "read_namespaces",
    "scan_from_msg",
    "yaw_to_quaternion",
]

<?xml version="1.0"?>
<package format="2">
  <name>hybrid_planner_ros</name>
  <version>0.1.0</version>
  <description>
    ROS 1 nodes of Hybrid Planner Studio: an A* global planner (astar_global), an artificial
    potential field local planner (apf_local) and a Stage-like simulated robot (sim_robot).
    The nodes are thin rospy adapters over the project's Python package (planner/); they run
    with the interpreter made by scripts/setup_ros.sh (.venv-ros/bin/python).
  </description>
  <maintainer email="dev@hybrid-planner.invalid">Hybrid Planner Studio</maintainer>
  <license>MIT</license>

  <buildtool_depend>catkin</buildtool_depend>

  <exec_depend>rospy</exec_depend>
  <exec_depend>roslaunch</exec_depend>
  <exec_depend>rosbag</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>tf2_ros</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rviz</exec_depend>
</package>
